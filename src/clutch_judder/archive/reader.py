"""Reading an archive back: ``read_archive`` and ``Archive`` (results, provenance, time
histories, materials), with what a reader finds damaged reported, never trusted.

``read_archive`` checks results.parquet against the expected schema and adds the committed
runs (markers) it lacks, in planned order, so a live or killed archive reads with every
committed run; a damaged results.parquet is rebuilt from the markers, with a note
(``Archive.notes``). Schema version 1 (a consolidated ``timeseries.parquet`` plus
``runs/<id>.timeseries.parquet``, float64) is still read.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa

from clutch_judder.archive.files import (check_schema_version, lenient_provenance, marker_ids,
                                         read_checked, read_marker_checked, read_provenance,
                                         run_file, safe_child, timeseries_file,
                                         verified_timeseries_file)
from clutch_judder.archive.schema import (MARKER_SUFFIX, MATERIAL_SCHEMA, MATERIALS_NAME,
                                          PLAN_NAME, RESULTS_NAME, RUNS_DIR, TIMESERIES_DIR,
                                          TIMESERIES_NAME, one_line, result_schema,
                                          results_table, stored_timeseries_schema,
                                          timeseries_schema, validate_run_id)
from clutch_judder.errors import ArchiveError


@dataclass
class Archive:
    """A campaign archive read back: the results table, its provenance and its location."""

    results: pd.DataFrame
    provenance: dict[str, Any]
    path: Path
    # What reading skipped or rebuilt, one line each (the CLI prints them as notes), and
    # the runs whose time histories could not be read: run id -> why.
    notes: list[str] = field(default_factory=list)
    unreadable: dict[str, str] = field(default_factory=dict)

    def skip_unreadable(self, run_id: str, reason: str) -> None:
        """Record that ``run_id``'s time histories are left out of a report, and why."""
        self.unreadable[run_id] = reason
        self.notes.append(f"{reason}; its figures are left out (run --resume simulates it "
                          "again)")

    @property
    def schema_version(self) -> int:
        """The archive layout's version (1: consolidated ``timeseries.parquet``)."""
        try:
            return int(self.provenance.get("schema_version", 1))
        except (TypeError, ValueError):
            return 1

    def _check_run(self, run_id: str) -> None:
        validate_run_id(run_id)
        if run_id not in set(self.results["run_id"]):
            raise ArchiveError(f"{self.path}: no run {run_id!r} in the results")

    def timeseries_run_ids(self) -> list[str]:
        """The runs (planned order) whose time histories the archive holds."""
        ids = list(self.results["run_id"])
        if self.schema_version < 2:
            return _legacy_timeseries_ids(self.path, ids)
        folder = safe_child(self.path, TIMESERIES_DIR)
        held = {p.name.removesuffix(".parquet") for p in folder.glob("*.parquet")} \
            if folder.is_dir() else set()  # one listing, not one lookup per run
        return [run_id for run_id in ids if run_id in held]

    def timeseries(self, run_id: str | None = None) -> pd.DataFrame:
        """Time histories of one run (or of every run that kept them), as float64, read lazily.

        Empty (with every column) for a run whose histories were not kept.
        """
        if run_id is not None:
            self._check_run(run_id)
        ids = list(self.results["run_id"]) if run_id is None else [run_id]
        if self.schema_version < 2:
            return _legacy_timeseries(self.path, ids, run_id)
        tables = [read_checked(verified_timeseries_file(self.path, i),
                               stored_timeseries_schema())
                  for i in ids if timeseries_file(self.path, i).exists()]
        stored = pa.concat_tables([stored_timeseries_schema().empty_table(), *tables])
        return stored.cast(timeseries_schema()).to_pandas()

    def materials(self) -> pd.DataFrame:
        """The mu-v tables of the materials used (empty if none were stored)."""
        path = self.path / MATERIALS_NAME
        if not path.exists():
            return MATERIAL_SCHEMA.empty_table().to_pandas()
        try:
            return read_checked(path, MATERIAL_SCHEMA).to_pandas()
        except ArchiveError as exc:  # derived from the campaign: a resume rewrites it
            self.notes.append(f"{exc}; the friction curves are left out (run --resume "
                              "with the campaign file rebuilds it)")
            return MATERIAL_SCHEMA.empty_table().to_pandas()


def _legacy_timeseries(root: Path, ids: list[str], run_id: str | None) -> pd.DataFrame:
    """Schema 1: the consolidated ``timeseries.parquet`` (row-group filter on run_id) of a
    finished campaign, else the ``runs/<id>.timeseries.parquet`` of an interrupted one."""
    consolidated = root / TIMESERIES_NAME
    if consolidated.exists():
        filters = None if run_id is None else [("run_id", "==", run_id)]
        return read_checked(consolidated, timeseries_schema(), filters=filters).to_pandas()
    tables = [read_checked(p, timeseries_schema()) for p in
              (run_file(root, i, "timeseries") for i in ids) if p.exists()]
    return pa.concat_tables([timeseries_schema().empty_table(), *tables]).to_pandas()


def _legacy_timeseries_ids(root: Path, ids: list[str]) -> list[str]:
    """Schema 1: the runs with rows in ``timeseries.parquet`` (or a per-run file)."""
    consolidated = root / TIMESERIES_NAME
    if consolidated.exists():
        held = set(read_checked(consolidated, pa.schema([timeseries_schema().field("run_id")]))
                   .column("run_id").to_pylist())
        return [i for i in ids if i in held]
    return [i for i in ids if run_file(root, i, "timeseries").exists()]


def read_archive(directory: str | Path) -> Archive:
    """Open an archive directory, checking ``results.parquet`` against the expected schema."""
    root = Path(directory)
    if not root.is_dir():
        raise ArchiveError(f"{root}: " + ("not a directory; give the archive directory"
                                          if root.exists() else "archive directory not found"))
    path = root / RESULTS_NAME
    if not path.exists() and not (root / PLAN_NAME).exists() and not marker_ids(root):
        raise ArchiveError(not_an_archive(root))
    notes: list[str] = []
    plan = _readable_plan(root, notes)
    try:
        table, prov = read_checked(path, result_schema()), read_provenance(path)
    except ArchiveError as exc:
        prov = plan[1] if plan is not None else stored_provenance(root)
        if not prov or not marker_ids(root):
            raise
        table = results_table([])
        notes.append(f"{exc}; rebuilt from the run markers in {RUNS_DIR}/ "
                     "(run --resume with the campaign file rewrites it)")
    check_schema_version(path, prov)
    table = _with_committed_runs(root, table, plan[0] if plan else None, notes)
    return Archive(results=table.to_pandas(), provenance=prov, path=root, notes=notes)


def not_an_archive(root: Path) -> str:
    """The message for a directory that holds no archive (no results.parquet, no plan): it
    names up to three archives found one or two levels below (the campaign folder and its
    time stamps), the folder one probably meant."""
    below = sorted(p.parent for pattern in ("*/" + RESULTS_NAME, "*/*/" + RESULTS_NAME)
                   for p in root.glob(pattern))
    hint = (f"; archives below it: {', '.join(str(p) for p in below[-3:])}" if below
            else "; give a folder that 'clutch-judder run' wrote (<out>/<campaign>/<stamp>)")
    return f"{root}: not a clutch-judder archive (no {RESULTS_NAME}){hint}"


def _with_committed_runs(root: Path, table: pa.Table, planned: list[str] | None,
                         notes: list[str]) -> pa.Table:
    """``results.parquet`` plus the committed runs it does not hold yet, in planned order.

    While a campaign runs, the writer rewrites results.parquet at most every
    ``RESULTS_REWRITE_S`` (and at the end), but commits each run at once with its marker
    ``runs/<id>.result.parquet``: a live or interrupted archive read here shows every
    committed run. A marker that cannot be read is left out with a note (a resume runs it
    again). Without a readable plan (``planned`` None) the markers follow results.parquet's
    rows in run-id order, with a note.
    """
    markers = marker_ids(root)
    if not markers:
        return table
    listed = table.column("run_id").to_pylist()
    have = set(listed)
    if planned is None:
        order = {run_id: i for i, run_id in enumerate(listed)}
        order.update({r: len(order) + i for i, r in enumerate(markers) if r not in have})
    else:
        order = {run_id: i for i, run_id in enumerate(planned)}
    missing = sorted((r for r in markers if r in order and r not in have), key=order.get)
    extra = [row for row in (_read_marker(root, r, notes) for r in missing) if row is not None]
    if planned is None and extra:
        notes.append(f"{root / PLAN_NAME}: missing or unreadable; {len(extra)} committed runs "
                     "not in results.parquet follow it in run-id order (run --resume with "
                     "the campaign file rebuilds the plan)")
    if not extra:
        return table
    rows = sorted(table.to_pylist() + extra, key=lambda r: order.get(r["run_id"], len(order)))
    return results_table(rows)


def _readable_plan(root: Path, notes: list[str]) -> tuple[list[str], dict[str, Any]] | None:
    """(planned run ids, provenance) of ``plan.json``; None (with a note if the file exists)
    when it is missing or unreadable; an ``ArchiveError`` for a newer schema's plan."""
    path = root / PLAN_NAME
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
        ids = [str(run_id) for run_id in plan["planned_run_ids"]]
        prov = plan["provenance"]
        if not isinstance(prov, dict):
            raise TypeError("provenance is not a table")
    except FileNotFoundError:
        return None
    except (OSError, ValueError, TypeError, KeyError) as exc:
        notes.append(f"{path}: unreadable plan ({one_line(exc)})")
        return None
    check_schema_version(path, plan)
    return ids, prov


def _read_marker(root: Path, run_id: str, notes: list[str]) -> dict[str, Any] | None:
    """The result row a run's commit marker holds; None (with a note) if it is damaged."""
    try:
        return read_marker_checked(root, run_id)
    except ArchiveError as exc:
        notes.append(f"{exc}; the run is left out (run --resume simulates it again)")
        return None


def stored_provenance(directory: Path) -> dict[str, Any]:
    """The archive's provenance as its files hold it: results.parquet's, else the first
    readable commit marker's (its own part); {} if none is readable."""
    candidates = [directory / RESULTS_NAME] + [
        directory / RUNS_DIR / f"{r}{MARKER_SUFFIX}" for r in marker_ids(directory)]
    for path in candidates:
        found = lenient_provenance(path) if path.exists() else {}
        if found:
            return found
    return {}
