"""CI regression: run the reference-materials campaign and compare it with a baseline.

The baseline (``tests/baseline/regression.parquet``) is a results table written by the tool
itself (``regress --update``), never by hand. Its Parquet metadata (key ``clutch_judder``)
holds the provenance of the run that made it (tool version, git revision, campaign text and
hash, vehicle and material hashes) and the tolerances it is to be compared with, taken from
the ``[regression]`` section of the sign-off policy when it was written; so a baseline and
its tolerances always travel together.

Comparison per column (``RegressionTolerances``): identity and outcome columns (ids, status,
verdict, hashes, event counts) exactly; physical scores within ``max(abs_floor, rel |old|)``;
NaN equals NaN and differs from any number; wall time and solver step counts not at all.
A run missing from either side is a regression.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from clutch_judder.archive.files import atomic_write_parquet, read_provenance
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import result_schema
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.errors import ArchiveError, InputError
from clutch_judder.inputs.files import require_file
from clutch_judder.run.pipeline import run_campaign
from clutch_judder.scoring.columns import RESULT_COLUMNS
from clutch_judder.signoff.policy import Policy
from clutch_judder.signoff.tolerances import RegressionTolerances

TOLERANCES_KEY = "regression_tolerances"
RESULT_NAMES = tuple(c.name for c in RESULT_COLUMNS)  # the registry, in order
NON_DETERMINISTIC = ("wall_time_s",)  # blanked in the baseline so it holds only results


@dataclass(frozen=True)
class Change:
    """One difference between the current results and the baseline.

    ``kind``: ``moved`` (a score differs), ``changed`` (an exact column differs),
    ``missing`` (a baseline run is not in the current results), ``new`` (a current run
    is not in the baseline). ``regressed`` is False for a move within tolerance.
    """

    run_id: str
    column: str
    kind: str
    baseline: object
    current: object
    delta: float
    tolerance: str
    regressed: bool


@dataclass(frozen=True)
class Baseline:
    """A baseline read back: its results, provenance and tolerances."""

    results: pd.DataFrame
    provenance: dict
    tolerances: RegressionTolerances
    path: Path


@dataclass(frozen=True)
class RegressOutcome:
    """What ``run_regress`` did: the changes found, whether it updated, where the archive is."""

    changes: tuple[Change, ...]
    updated: bool
    baseline_path: Path
    archive_dir: Path
    n_runs: int
    notes: tuple[str, ...]

    @property
    def regressed(self) -> bool:
        return any(c.regressed for c in self.changes)


# --------------------------------------------------------------------------- baseline file

def tolerances_from_dict(doc: object, source: Path) -> RegressionTolerances:
    """Tolerances stored in a baseline's provenance (written by ``write_baseline``)."""
    try:
        return RegressionTolerances(float(doc["rel"]), tuple(doc["exact"]),
                                    tuple(doc["not_compared"]),
                                    {str(k): float(v) for k, v in doc["abs_floor"].items()})
    except (TypeError, KeyError, ValueError, AttributeError):
        raise InputError(source, TOLERANCES_KEY, "missing or malformed tolerances in the "
                                                 "baseline metadata; rewrite it with "
                                                 "regress --update") from None


def read_baseline(path: str | Path, require_all_columns: bool = True) -> Baseline:
    """Read a baseline, checking it has every results column (unless
    ``require_all_columns`` is False: ``--update`` over a baseline written before a column
    existed); faults are InputErrors."""
    path = require_file(Path(path), missing="baseline not found; create it with regress --update")
    try:
        provenance = read_provenance(path)
        table = pq.read_table(path)
    except (ArchiveError, OSError, pa.ArrowException) as exc:
        raise InputError(path, None, f"not a baseline: {' '.join(str(exc).split())}") from None
    missing = [c for c in RESULT_NAMES if c not in table.column_names]
    if missing and require_all_columns:
        raise InputError(path, None, f"baseline lacks columns {missing}; rewrite it with "
                                     "regress --update")
    tolerances = tolerances_from_dict(provenance.get(TOLERANCES_KEY), path)
    return Baseline(table.to_pandas(), provenance, tolerances, path)


def write_baseline(results: pd.DataFrame, path: str | Path, provenance: dict,
                   tolerances: RegressionTolerances) -> Path:
    """Write ``results`` as the baseline (atomically), with provenance and tolerances."""
    frame = results[list(RESULT_NAMES)].copy()
    for column in NON_DETERMINISTIC:
        frame[column] = math.nan
    table = pa.Table.from_pandas(frame, schema=result_schema(), preserve_index=False)
    meta = {**provenance, TOLERANCES_KEY: tolerances.to_dict()}
    return atomic_write_parquet(table, path, meta)


# --------------------------------------------------------------------------- comparison

def _is_nan(value: object) -> bool:
    return isinstance(value, float) and math.isnan(value)


def _compare_value(column: str, old: object, new: object, tol: RegressionTolerances
                   ) -> tuple[bool, bool, float, str]:
    """(differs, regressed, |delta|, tolerance text) of one cell."""
    if column in tol.exact or not isinstance(old, (int, float)) or isinstance(old, bool):
        same = old == new or (_is_nan(old) and _is_nan(new))
        return not same, not same, math.nan, "exact"
    old, new = float(old), float(new)
    floor = tol.abs_floor.get(column, 0.0)
    text = f"max({floor:g}, {tol.rel:g} x |baseline|)"
    if math.isnan(old) or math.isnan(new):
        differs = math.isnan(old) != math.isnan(new)
        return differs, differs, math.nan, text
    delta = abs(new - old)
    return delta != 0.0, delta > max(floor, tol.rel * abs(old)), delta, text


def _compared_columns(tol: RegressionTolerances) -> list[str]:
    return [c for c in RESULT_NAMES if c not in tol.not_compared and c != "run_id"]


def compare_results(current: pd.DataFrame, baseline: pd.DataFrame,
                    tolerances: RegressionTolerances) -> list[Change]:
    """Every difference between two results tables, run by run and column by column."""
    old = baseline.set_index("run_id", drop=False)
    new = current.set_index("run_id", drop=False)
    changes = [Change(r, "run", "missing", "present", "absent", math.nan, "exact", True)
               for r in old.index if r not in new.index]
    changes += [Change(r, "run", "new", "absent", "present", math.nan, "exact", True)
                for r in new.index if r not in old.index]
    columns = [c for c in _compared_columns(tolerances) if c in old.columns]
    for run_id in [r for r in old.index if r in new.index]:
        for column in columns:
            a, b = old.at[run_id, column], new.at[run_id, column]
            a = a.item() if hasattr(a, "item") else a
            b = b.item() if hasattr(b, "item") else b
            differs, regressed, delta, text = _compare_value(column, a, b, tolerances)
            if differs:
                kind = "moved" if text != "exact" else "changed"
                changes.append(Change(run_id, column, kind, a, b, delta, text, regressed))
    return changes


def summary_by_material(changes: list[Change], results: pd.DataFrame) -> dict[str, int]:
    """Regressed cells per material id (from the run ids)."""
    material = dict(zip(results["run_id"], results["material"]))
    counts: dict[str, int] = {}
    for change in changes:
        if change.regressed:
            key = material.get(change.run_id, change.run_id.split("__")[0])
            counts[key] = counts.get(key, 0) + 1
    return dict(sorted(counts.items()))


# --------------------------------------------------------------------------- orchestration

SHORT_HASH = 12  # characters of a SHA-256 or git revision shown to a reader


def short(value: object) -> str:
    """A hash or revision cut to ``SHORT_HASH`` characters (a '-dirty' mark kept)."""
    text = "" if value is None else str(value)
    dirty = text.endswith("-dirty")
    core = text.removesuffix("-dirty")
    return (core[:SHORT_HASH] if len(core) > SHORT_HASH else core) + ("-dirty" if dirty else "")


def causes(baseline_provenance: dict, provenance: dict) -> list[str]:
    """What changed between the baseline's inputs and this run's, from the hashes and the
    revision, inputs first: each material file, the vehicle, the campaign, the policy, then
    the code. Empty when nothing recorded differs."""
    found = []
    old_m = baseline_provenance.get("material_sha256") or {}
    new_m = provenance.get("material_sha256") or {}
    for material in sorted(set(old_m) | set(new_m)):
        a, b = old_m.get(material), new_m.get(material)
        if a != b:
            found.append(f"material {material}: file changed (sha256 {short(a) or 'absent'} -> "
                         f"{short(b) or 'absent'})")
    for key, what in (("vehicle_sha256", "vehicle file"), ("campaign_sha256", "campaign file"),
                      ("policy_sha256", "policy file")):
        a, b = baseline_provenance.get(key), provenance.get(key)
        if a != b and (a or b):
            found.append(f"{what} changed ({key} {short(a) or 'absent'} -> {short(b) or 'absent'})")
    a, b = baseline_provenance.get("git_revision"), provenance.get("git_revision")
    if a != b:
        found.append(f"code: git revision {short(a) or 'unknown'} -> {short(b) or 'unknown'}")
    return found


def _notes(baseline: Baseline | None, provenance: dict) -> list[str]:
    """What to say before the table: what changed since the baseline (material, vehicle,
    campaign, policy or code: ``causes``), and columns the baseline lacks."""
    if baseline is None:
        return ["no baseline yet: writing the first one"]
    notes = []
    added = [c for c in RESULT_NAMES if c not in baseline.results.columns]
    if added:
        notes.append(f"columns new since the baseline (not compared): {', '.join(added)}")
    found = causes(baseline.provenance, provenance)
    inputs = [c for c in found if not c.startswith("code:")]
    if inputs:
        notes += [f"changed: {c}" for c in found]
    elif found:
        notes.append(f"changed: no input file, only the {found[0]}")
    else:
        notes.append("changed: nothing recorded (same inputs and git revision)")
    return notes


def run_changes(changes: list[Change]) -> list[dict]:
    """Per run with a change, worst first: the verdict change (baseline -> current, '' if
    the same), the largest relative change |delta| / |baseline| of a compared score (its
    column and size; NaN where no score moved), and how many cells regressed."""
    runs: dict[str, dict] = {}
    for change in changes:
        entry = runs.setdefault(change.run_id, {"run_id": change.run_id, "verdict": "",
                                                "column": "", "relative": math.nan,
                                                "regressed": 0, "kind": ""})
        entry["regressed"] += change.regressed
        if change.kind in ("missing", "new"):
            entry["kind"] = change.kind
        if change.column == "verdict":
            entry["verdict"] = f"{change.baseline or '-'} -> {change.current or '-'}"
        old = change.baseline
        if isinstance(old, (int, float)) and not isinstance(old, bool) and old and \
                math.isfinite(change.delta):
            relative = change.delta / abs(float(old))
            if not relative <= entry["relative"]:  # NaN (none yet) or larger
                entry["relative"], entry["column"] = relative, change.column
    return sorted(runs.values(), key=lambda e: (-e["regressed"], -(0 if math.isnan(
        e["relative"]) else e["relative"]), e["run_id"]))


def run_regress(campaign_path: str | Path, baseline_path: str | Path, policy: Policy,
                database_dir: str | Path | None = None, out_root: str | Path = "reports",
                jobs: int | None = None, update: bool = False, backend: str = "process",
                address: str | None = None,
                notify: Callable[[str], None] | None = None,
                allow_large: bool = False) -> RegressOutcome:
    """Run the regression campaign; compare with, or (``update``) rewrite, the baseline.

    ``backend``, ``address`` and ``notify`` are those of ``pipeline.run_campaign``;
    ``allow_large`` that of ``campaign.expand.load_campaign``.

    Comparison uses the tolerances stored in the baseline; ``update`` stores those of
    ``policy`` and reports what changed against the previous baseline, if there was one.
    """
    baseline_path = Path(baseline_path)
    baseline = None if update and not baseline_path.exists() else \
        read_baseline(baseline_path, require_all_columns=not update)
    campaign = load_campaign(campaign_path, database_dir, allow_large=allow_large)
    done = run_campaign(campaign, Path(out_root), jobs=jobs, backend=backend, address=address,
                        notify=notify)
    current = read_archive(done.archive_dir)
    current_provenance = {**current.provenance, "policy_sha256": policy.sha256}
    tolerances = policy.regression if update else baseline.tolerances
    changes = compare_results(current.results, baseline.results, tolerances) if baseline \
        else []
    notes = _notes(baseline, current_provenance)
    if update:
        write_baseline(current.results, baseline_path, current_provenance, tolerances)
    return RegressOutcome(tuple(changes), update, baseline_path, Path(done.archive_dir),
                          len(current.results), tuple(notes))
