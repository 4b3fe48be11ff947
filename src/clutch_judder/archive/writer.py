"""Writing a campaign archive incrementally: ``ArchiveWriter``, what is kept, and the gate a
worker asks before it sends its time histories back.

Layout of an archive directory (docs/architecture.md "Archive")::

    plan.json                      planned run ids, what to keep, provenance (written first)
    results.parquet                one row per completed run, in planned order
    materials.parquet              material, slip_speed_m_s, mu
    timeseries/<run_id>.parquet    a kept run's time histories (a Parquet dataset, one file
                                   per run, each history stored once), written before ...
    runs/<run_id>.result.parquet   ... the run's result row: the run's commit marker (with
                                   the SHA-256 of that time-series file, checked on read)

Which runs keep time histories is the campaign's ``[archive]`` (``settings.ArchiveSettings``):
"worst" keeps the files of the current ``worst_n`` worst runs while the campaign runs, and
removes a file as soon as its run drops out (a run that is not among the worst when it
arrives can never become so later, so nothing is written twice); ``finalize`` prunes again,
so an interrupted and resumed archive keeps exactly the same files. Scores are computed from
the float64 signals before storage.

``ArchiveWriter.resume`` redoes a run whose marker or time-series file is damaged and
rebuilds plan.json (``repair``, from the campaign's plan) and materials.parquet. Rows are
ordered by the planned run order, never by completion order, so the same inputs give the
same data whatever the number of jobs and however often interrupted; ``wall_time_s`` is the
only column that is not deterministic.
"""

from __future__ import annotations

import heapq
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import pandas as pd
import pyarrow as pa

from clutch_judder.archive.files import (NewerSchemaError, atomic_write_parquet, plain_child,
                                         read_checked, read_marker_checked,
                                         recorded_timeseries_sha256, run_file,
                                         timeseries_file, verified_timeseries_file,
                                         write_run_marker, write_timeseries_file)
from clutch_judder.archive.provenance import (keep_settings, metadata_bytes, plan_provenance,
                                              run_provenance)
from clutch_judder.archive.repair import plan_or_rebuilt
from clutch_judder.archive.schema import (ARCHIVE_SCHEMA_VERSION, FLOAT64, MATERIAL_COLUMNS,
                                          MATERIAL_SCHEMA, MATERIALS_NAME, PLAN_NAME,
                                          RESULTS_NAME, RUNS_DIR, STRING, TIMESERIES_DIR,
                                          check_record, results_table,
                                          stored_timeseries_schema, timeseries_table,
                                          validate_run_id)
from clutch_judder.atomicfile import atomic_write_text, fsync_dir, remove_stale_temp_files
from clutch_judder.errors import ArchiveError
from clutch_judder.settings import ArchiveSettings


# Longest results.parquet lags behind the committed runs while a campaign runs [s]. Each
# rewrite holds every row so far (~5 ms at 1,000 rows): after every run that made a campaign
# O(n^2). ``read_archive`` adds the committed runs a lagging results.parquet lacks.
RESULTS_REWRITE_S = 2.0


class ArchiveWriter:
    """Writes a campaign archive incrementally, one completed run at a time.

    ``add`` makes the run durable (``timeseries/<id>.parquet`` if the run keeps its time
    histories, then ``runs/<id>.result.parquet``, the commit marker) and drops the histories
    of a run that is no longer among those kept; ``results.parquet`` (every completed run in
    planned order) is rewritten after the first run, then at most every
    ``RESULTS_REWRITE_S``, and by ``finalize``. ``resume`` reopens the archive from
    ``plan.json`` and ``runs/``; the finished archive is then the same as that of an
    uninterrupted campaign. ``keep`` (``settings.ArchiveSettings``) says which runs keep time
    histories. One writer per directory at a time.
    """

    def __init__(self, directory: str | Path, planned_run_ids: list[str],
                 provenance: Mapping[str, Any], keep: ArchiveSettings = ArchiveSettings()):
        directory = Path(directory)
        if (directory / PLAN_NAME).exists():
            raise ArchiveError(f"{directory}: already holds an archive; resume it instead")
        ids = [validate_run_id(r) for r in planned_run_ids]
        if len(set(ids)) != len(ids):
            raise ArchiveError(f"{directory}: planned run ids are not unique")
        prov = plan_provenance(provenance, keep)
        metadata_bytes(prov)  # fail now, before anything is written, if not plain JSON
        (directory / RUNS_DIR).mkdir(parents=True, exist_ok=True)
        (directory / TIMESERIES_DIR).mkdir(exist_ok=True)
        plan = {"format": "clutch_judder.plan", "schema_version": ARCHIVE_SCHEMA_VERSION,
                "planned_run_ids": ids, "provenance": prov}
        atomic_write_text(directory / PLAN_NAME, json.dumps(plan, indent=1, sort_keys=True))
        self._attach(directory, ids, prov)
        self._write_results()

    def _attach(self, directory: Path, ids: list[str], prov: dict[str, Any]) -> None:
        self.directory = directory
        self._root = directory.resolve()
        self.planned_run_ids = list(ids)
        self.provenance = prov
        self.keep = keep_settings(prov)
        self._order = {run_id: i for i, run_id in enumerate(ids)}
        self._rows: dict[str, dict[str, Any]] = {}
        self._kept: set[str] = set()    # runs that keep their histories, of those in _rows
        self._stored: set[str] = set()  # runs with a time-series file on disk
        self._n_failed = 0
        self._results_at = -math.inf    # monotonic time of the last rewrite after an add
        self._materials = MATERIAL_SCHEMA.empty_table()
        self.notes: list[str] = []      # what a resume found damaged and redid or rebuilt

    @classmethod
    def resume(cls, directory: str | Path,
               rebuild_plan: Callable[[], tuple[list[str], Mapping[str, Any]]] | None = None
               ) -> ArchiveWriter:
        """Reopen an archive written by an interrupted campaign; refuse if it holds no plan.

        ``rebuild_plan()`` gives (planned run ids, ``plan_provenance``) of the campaign being
        resumed: a missing or unreadable ``plan.json`` of an archive that holds
        committed runs is rebuilt from it (with the stored provenance of a readable results
        file or marker, so the archive reads as before). A run whose commit marker cannot be
        read, or whose time-series file fails its checksum, is redone: its files are removed
        and the reason is in ``notes``, as is every file rebuilt.
        """
        self = cls.__new__(cls)  # an alternative constructor: ``_reopen`` is its __init__
        self._reopen(Path(directory), rebuild_plan)
        return self

    def _reopen(self, directory: Path,
                rebuild_plan: Callable[[], tuple[list[str], Mapping[str, Any]]] | None) -> None:
        """``resume``'s construction: the plan (``repair.plan_or_rebuilt``), the committed runs
        as read back (a damaged one dropped, to be redone), the kept set, the materials."""
        notes: list[str] = []
        ids, prov = plan_or_rebuilt(directory, rebuild_plan, notes)
        self._attach(directory, ids, prov)
        self.notes = notes
        for folder in (directory / RUNS_DIR, directory / TIMESERIES_DIR):
            folder.mkdir(exist_ok=True)
        for folder in (directory, directory / RUNS_DIR, directory / TIMESERIES_DIR):
            remove_stale_temp_files(folder)
        for run_id in ids:
            self._load_run(run_id)
        self._stored = {i for i in ids if timeseries_file(directory, i).exists()}
        for run_id in sorted(self._stored & set(self._rows), key=self._order.get):
            self._check_stored(run_id)
        self._kept = kept_run_ids(self._rows.values(), self.keep, self._order)
        self._materials = self._stored_materials()
        self._write_results()

    def _load_run(self, run_id: str) -> None:
        if not run_file(self.directory, run_id, "result").exists():
            return
        try:
            row = read_marker_checked(self.directory, run_id)
        except NewerSchemaError:
            raise  # not damage: a newer version's run, never to be redone by this one
        except ArchiveError as exc:
            self.notes.append(f"{exc}; the run is simulated again")
            return
        self._rows[run_id] = row
        self._n_failed += row["status"] == "failed"

    def _check_stored(self, run_id: str) -> None:
        """Redo a committed run whose time-series file is damaged (checksum, or unreadable
        where no checksum was recorded): its marker goes first (the run is then not
        committed, whatever happens next), then the file."""
        try:
            path = verified_timeseries_file(self.directory, run_id)
            if recorded_timeseries_sha256(self.directory, run_id) is None:
                read_checked(path, stored_timeseries_schema())  # no checksum: readable at least
        except ArchiveError as exc:
            run_file(self.directory, run_id, "result").unlink(missing_ok=True)
            fsync_dir(self.directory / RUNS_DIR)
            timeseries_file(self.directory, run_id).unlink(missing_ok=True)
            self._stored.discard(run_id)
            row = self._rows.pop(run_id)
            self._n_failed -= row["status"] == "failed"
            self.notes.append(f"{exc}; the run is simulated again")

    def _stored_materials(self) -> pa.Table:
        """``materials.parquet`` as stored; empty (to be rewritten from the campaign by
        ``add_materials``) if it is unreadable, with a note."""
        path = self.directory / MATERIALS_NAME
        if not path.exists():
            if self._rows:
                self.notes.append(f"{path}: missing; rebuilt from the campaign's materials")
            return MATERIAL_SCHEMA.empty_table()
        try:
            return read_checked(path, MATERIAL_SCHEMA)
        except ArchiveError as exc:
            self.notes.append(f"{exc}; rebuilt from the campaign's materials")
            return MATERIAL_SCHEMA.empty_table()

    def completed(self) -> set[str]:
        """Run ids whose result row is in the archive (ok or failed)."""
        return set(self._rows)

    def n_failed(self) -> int:
        """How many archived runs failed."""
        return self._n_failed

    def timeseries_gate(self, run_id: str) -> TimeseriesGate:
        """What a worker about to run ``run_id`` needs to know to send back its time
        histories only if they can still be kept (``TimeseriesGate.wants``). A launch
        series' id is not a planned row (its rows are ``<id>__L01`` ..): its gate keeps
        everything and the parent decides per row."""
        if run_id not in self._order:
            return TimeseriesGate("all", run_id, -1)
        threshold = None
        if self.keep.timeseries == "worst" and len(self._kept) >= self.keep.worst_n:
            threshold = max(severity_key(self._rows[i], self._order) for i in self._kept)
        return TimeseriesGate(self.keep.timeseries, run_id, self._order[run_id], threshold)

    def add(self, record: Mapping[str, Any], timeseries: pd.DataFrame | None = None) -> None:
        """Make one completed run durable (its commit marker last)."""
        row = check_record(record)
        run_id = row["run_id"]
        if run_id not in self._order:
            raise ArchiveError(f"{self.directory}: run {run_id!r} is not in the plan")
        kept = self._kept_with(row)
        provenance = run_provenance(self.provenance, row["material"])
        digest = None
        if timeseries is not None and run_id in kept:
            table = timeseries_table(run_id, timeseries)
            digest = write_timeseries_file(table, self._file(TIMESERIES_DIR, run_id, ""),
                                           provenance)
            self._stored.add(run_id)
        write_run_marker(self._file(RUNS_DIR, run_id, ".result"), row, provenance, digest)
        previous = self._rows.get(run_id)
        self._n_failed += (row["status"] == "failed") - (
            previous is not None and previous["status"] == "failed")
        self._rows[run_id] = row
        self._kept = kept
        self._prune(kept)  # a re-run without time series must not keep a stale one either
        if time.monotonic() - self._results_at >= RESULTS_REWRITE_S:
            self._write_results()
            self._results_at = time.monotonic()


    def _file(self, folder: str, run_id: str, kind: str) -> Path:
        """``run_file`` (folder ``runs``, kind ".result") or ``timeseries_file`` (folder
        ``timeseries``, kind ""), checked the same way, without resolving every path."""
        name = f"{validate_run_id(run_id)}{kind}.parquet"
        return plain_child(self._root, folder, name)

    def _kept_with(self, row: dict[str, Any]) -> set[str]:
        """The runs that keep their histories once ``row`` is added.

        Each rule is a filter or the worst N of a total order, so the kept runs of the rows
        so far plus the new row are those of the old kept set plus the new row: O(N) per
        run, not O(runs). A run added again (a resume's redo) is ranked among all rows.
        """
        if row["run_id"] in self._rows:
            rows = {**self._rows, row["run_id"]: row}.values()
        else:
            rows = [*(self._rows[i] for i in self._kept), row]
        return kept_run_ids(rows, self.keep, self._order)

    def _prune(self, kept: set[str]) -> None:
        """Remove the time-series files of runs that are not (or no longer) kept."""
        for run_id in sorted(self._stored - kept):
            self._file(TIMESERIES_DIR, run_id, "").unlink(missing_ok=True)
            self._stored.discard(run_id)

    def add_materials(self, frame: pd.DataFrame) -> None:
        """Store mu-v tables (columns material, slip_speed_m_s, mu); replaces same materials."""
        missing = [c for c in MATERIAL_COLUMNS if c not in frame.columns]
        if missing:
            raise ArchiveError(f"materials table: missing columns {missing}")
        new = pa.Table.from_arrays(
            [pa.array([str(m) for m in frame["material"]], STRING),
             pa.array(np.asarray(frame["slip_speed_m_s"], dtype=np.float64), FLOAT64),
             pa.array(np.asarray(frame["mu"], dtype=np.float64), FLOAT64)], schema=MATERIAL_SCHEMA)
        replaced = set(new.column("material").to_pylist())
        kept = [i for i, m in enumerate(self._materials.column("material").to_pylist())
                if m not in replaced]
        merged = pa.concat_tables([self._materials.take(pa.array(kept, pa.int64())), new])
        names = merged.column("material").to_pylist()
        order = sorted(range(len(names)), key=lambda i: (names[i], i))  # stable per material
        self._materials = merged.take(pa.array(order, pa.int64()))
        atomic_write_parquet(self._materials, self.directory / MATERIALS_NAME, self.provenance)

    def _write_results(self) -> None:
        """Rewrite results.parquet, after one fsync of ``runs/`` for the markers since the last
        rewrite (their renames; each marker's data was fsync'ed before its rename)."""
        fsync_dir(self.directory / RUNS_DIR)
        rows = sorted(self._rows.values(), key=lambda r: self._order[r["run_id"]])
        atomic_write_parquet(results_table(rows), self.directory / RESULTS_NAME, self.provenance)

    def finalize(self) -> Path:
        """Prune the time histories to the kept runs, write ``materials.parquet`` and
        ``results.parquet``; returns the archive directory."""
        self._prune(kept_run_ids(self._rows.values(), self.keep, self._order))
        fsync_dir(self.directory / TIMESERIES_DIR)
        atomic_write_parquet(self._materials, self.directory / MATERIALS_NAME, self.provenance)
        self._write_results()
        return self.directory


def severity_key(row: Mapping[str, Any], order: Mapping[str, int]) -> tuple:
    """Sort key, worst run first: verdict 'fail' first, then by judder amplitude [m/s^2]
    (largest first, NaN last), then planned order; a total order, so 'the worst N' is one
    set whatever order the runs complete in."""
    amplitude = float(row["amplitude_m_s2"])
    return (row["verdict"] != "fail", -amplitude if math.isfinite(amplitude) else math.inf,
            order[row["run_id"]])


def worst_first(rows: list[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """``rows`` (results records) worst first: runs that ended in an error, then
    ``severity_key`` (verdict 'fail', the judder amplitude, planned order)."""
    order = {row["run_id"]: i for i, row in enumerate(rows)}
    return sorted(rows, key=lambda row: (row["status"] == "ok", severity_key(row, order)))


def kept_run_ids(rows, keep: ArchiveSettings, order: Mapping[str, int]) -> set[str]:
    """The completed runs (status ok) among ``rows`` that keep their time histories."""
    ok = [row for row in rows if row["status"] == "ok"]
    if keep.timeseries == "all":
        return {row["run_id"] for row in ok}
    if keep.timeseries == "failing":
        return {row["run_id"] for row in ok if row["verdict"] == "fail"}
    if keep.timeseries == "none":
        return set()
    worst = heapq.nsmallest(keep.worst_n, ok, key=lambda row: severity_key(row, order))
    return {row["run_id"] for row in worst}


@dataclass(frozen=True)
class TimeseriesGate:
    """Whether a run's time histories can still be kept, decided where the run executes.

    A worker that knows its run will not keep its histories need not send ~1 MB back to
    the parent (``pipeline`` drops them in the worker). Made by
    ``ArchiveWriter.timeseries_gate`` when the run is handed out: ``mode`` is the archive's
    ``[archive] timeseries``; ``threshold`` (mode "worst") the ``severity_key`` of the
    ``worst_n``-th worst run archived by then (None while fewer are archived). Runs only
    ever join the archive, so that run can only move up: a run that does not rank before it
    now cannot be among the worst N when it arrives, nor later. The parent decides again
    with every row (``ArchiveWriter.add``); the gate only skips what it would drop.
    """

    mode: str
    run_id: str
    index: int                      # the run's planned position
    threshold: tuple | None = None

    def wants(self, record: Mapping[str, Any]) -> bool:
        """True unless ``record`` (this gate's run) certainly will not keep its histories."""
        if record.get("run_id") != self.run_id:
            return True  # not the run this gate was made for (a series' other launch)
        if record.get("status") != "ok" or self.mode == "none":
            return False
        if self.mode == "failing":
            return record.get("verdict") == "fail"
        if self.mode != "worst" or self.threshold is None:
            return True
        try:
            return severity_key(record, {self.run_id: self.index}) < self.threshold
        except (TypeError, ValueError, KeyError):
            return True  # let the parent's checks judge a malformed record
