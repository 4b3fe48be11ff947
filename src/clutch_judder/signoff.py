"""Supplier material sign-off: a policy of criteria evaluated on a sign-off campaign.

The sign-off policy (packaged ``data/policies/signoff.toml``, or any file of that format) is
versioned data: each criterion names a results column (docs/architecture.md, archive
columns), a bound (``min`` / ``max``), a threshold and the physical basis of that threshold.
``evaluate_policy`` is a pure function of a results table; ``run_signoff`` runs the
sign-off campaign with the material under test added (``campaigns.with_material``) and
evaluates the policy on its archive.

A curve is held flat beyond its table (``FrictionCurve``), so where a take-up slips faster
than the table reaches, dmu/dv = 0 is assumed rather than measured; ``extrapolation_rows``
lists those runs and the ``[extrapolation]`` section of the policy bounds them.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from importlib import resources
from typing import Any, Callable

import numpy as np
import pandas as pd
import pyarrow as pa

from clutch_judder import archive
from clutch_judder.campaigns import Campaign, load_campaign, with_material
from clutch_judder.errors import InputError
from clutch_judder.materials import (ID_PATTERN, Material, import_csv, load_database,
                                     load_material)
from clutch_judder.textfile import read_toml

POLICY_SCHEMA = 1
DEFAULT_POLICY = "signoff.toml"
PASS, FAIL = "PASS", "FAIL"
BOUNDS = ("min", "max")
RUNS_COMPLETED = "runs-completed"
EXTRAPOLATION = "extrapolation"

TOP_REQUIRED = ("schema", "policy", "criteria", "extrapolation")
TOP_OPTIONAL = ("regression",)
POLICY_KEYS = ("name", "version", "description")
CRITERION_REQUIRED = ("id", "title", "column", "bound", "threshold", "unit", "basis")
CRITERION_OPTIONAL = ("subtract", "reference", "floor", "drivers", "per_driver")
EXTRAPOLATION_KEYS = ("max_beyond_table_m_s", "basis")
REGRESSION_KEYS = ("rel", "exact", "not_compared", "abs_floor")

FLOAT_COLUMNS = tuple(c for c, (t, _, _) in archive.RESULT_COLUMNS.items()
                      if t == pa.float64())


@dataclass(frozen=True)
class Criterion:
    """One sign-off criterion (field meanings in the policy file's header)."""

    id: str
    title: str
    column: str
    bound: str
    threshold: float
    unit: str
    basis: str
    subtract: str | None = None
    reference: str | None = None
    floor: float | None = None
    drivers: tuple[str, ...] | None = None
    per_driver: bool = False

    def measure_text(self) -> str:
        """What is measured, e.g. ``dmu_dv_min_s_m - critical_dmu_dv_s_m``."""
        if self.subtract:
            return f"{self.column} - {self.subtract}"
        if self.reference:
            return f"{self.column} / {self.column}[{self.reference}]"
        return self.column

    def threshold_text(self) -> str:
        """``>= 0`` or ``<= 1.2 (values <= 0.05 exempt)``."""
        text = f"{'>=' if self.bound == 'min' else '<='} {self.threshold:g}"
        if self.floor is not None:
            text += f" (exempt if {self.column} <= {self.floor:g})"
        return text


@dataclass(frozen=True)
class RegressionTolerances:
    """How ``regress`` compares a column: exactly, not at all, or within max(abs, rel |old|)."""

    rel: float
    exact: tuple[str, ...]
    not_compared: tuple[str, ...]
    abs_floor: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"rel": self.rel, "exact": list(self.exact),
                "not_compared": list(self.not_compared), "abs_floor": dict(self.abs_floor)}


@dataclass(frozen=True)
class Policy:
    """A loaded, validated sign-off policy; ``text`` and ``sha256`` are the file's."""

    name: str
    version: str
    description: str
    criteria: tuple[Criterion, ...]
    max_beyond_table_m_s: float
    extrapolation_basis: str
    regression: RegressionTolerances
    path: Path
    text: str
    sha256: str


@dataclass(frozen=True)
class CriterionResult:
    """The verdict of one criterion: the worst measured value, its run, PASS/FAIL."""

    id: str
    title: str
    measure: str
    threshold: str
    unit: str
    measured: float
    run_id: str
    passed: bool
    detail: str
    basis: str
    n_runs: int

    @property
    def verdict(self) -> str:
        return PASS if self.passed else FAIL


# --------------------------------------------------------------------------- policy loading

def default_policy_path() -> Path:
    """The packaged sign-off policy."""
    return Path(str(resources.files("clutch_judder") / "data" / "policies" / DEFAULT_POLICY))


class _Ctx:
    """Errors name the file, the dotted field and (best effort) the line of the key."""

    def __init__(self, path: Path, text: str):
        self.path, self.lines = path, text.splitlines()

    def error(self, field: str, reason: str, key: str | None = None,
              block: int | None = None) -> InputError:
        return InputError(self.path, field, reason, line=self._line(key, block))

    def _line(self, key: str | None, block: int | None) -> int | None:
        if key is None:
            return None
        seen = -1
        pattern = re.compile(rf"\s*\"?{re.escape(key)}\"?\s*=")
        for number, line in enumerate(self.lines, start=1):
            if line.strip().startswith("[[criteria]]"):
                seen += 1
            if (block is None or seen == block) and pattern.match(line):
                return number
        return None


def _check_keys(ctx: _Ctx, table: Any, where: str, required: tuple, optional: tuple = (),
                block: int | None = None) -> dict:
    if not isinstance(table, dict):
        raise ctx.error(where or "<top>", "expected a table")
    prefix = f"{where}." if where else ""
    for key in table:
        if key not in required + optional:
            raise ctx.error(prefix + key, f"unknown key; known keys: "
                                          f"{', '.join(required + optional)}", key, block)
    for key in required:
        if key not in table:
            raise ctx.error(prefix + key, "missing required key")
    return table


def _text(ctx: _Ctx, value: Any, where: str, key: str, block: int | None = None) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ctx.error(where, "expected a non-empty string", key, block)
    return value


def _number(ctx: _Ctx, value: Any, where: str, key: str, block: int | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(float(value)):
        raise ctx.error(where, f"expected a finite number, got {value!r}"[:120], key, block)
    return float(value)


def _column(ctx: _Ctx, value: Any, where: str, key: str, block: int | None,
            columns: tuple[str, ...] = FLOAT_COLUMNS) -> str:
    name = _text(ctx, value, where, key, block)
    if name not in columns:
        raise ctx.error(where, f"{name!r} is not a numeric results column", key, block)
    return name


def _parse_criterion(ctx: _Ctx, index: int, table: Any) -> Criterion:
    where = f"criteria[{index}]"
    _check_keys(ctx, table, where, CRITERION_REQUIRED, CRITERION_OPTIONAL, index)
    f = lambda key: f"{where}.{key}"  # noqa: E731
    cid = _text(ctx, table["id"], f("id"), "id", index)
    if not ID_PATTERN.fullmatch(cid):
        raise ctx.error(f("id"), f"{cid!r} is not a valid id ([a-z0-9][a-z0-9._-]*)", "id", index)
    bound = table["bound"]
    if bound not in BOUNDS:
        raise ctx.error(f("bound"), f"must be \"min\" or \"max\", got {bound!r}", "bound", index)
    crit = Criterion(
        id=cid, title=_text(ctx, table["title"], f("title"), "title", index),
        column=_column(ctx, table["column"], f("column"), "column", index), bound=bound,
        threshold=_number(ctx, table["threshold"], f("threshold"), "threshold", index),
        unit=_text(ctx, table["unit"], f("unit"), "unit", index),
        basis=_text(ctx, table["basis"], f("basis"), "basis", index),
        subtract=(_column(ctx, table["subtract"], f("subtract"), "subtract", index)
                  if "subtract" in table else None),
        reference=(_text(ctx, table["reference"], f("reference"), "reference", index)
                   if "reference" in table else None),
        floor=(_number(ctx, table["floor"], f("floor"), "floor", index)
               if "floor" in table else None),
        drivers=_drivers(ctx, table, f("drivers"), index),
        per_driver=_flag(ctx, table.get("per_driver", False), f("per_driver"), index))
    _check_criterion(ctx, crit, where, index)
    return crit


def _drivers(ctx: _Ctx, table: dict, where: str, index: int) -> tuple[str, ...] | None:
    if "drivers" not in table:
        return None
    value = table["drivers"]
    if not isinstance(value, list) or not value or \
            not all(isinstance(v, str) and v for v in value):
        raise ctx.error(where, "expected a non-empty array of driver names", "drivers", index)
    return tuple(dict.fromkeys(value))


def _flag(ctx: _Ctx, value: Any, where: str, index: int) -> bool:
    if not isinstance(value, bool):
        raise ctx.error(where, "expected true or false", "per_driver", index)
    return value


def _check_criterion(ctx: _Ctx, crit: Criterion, where: str, index: int) -> None:
    """Rules a single criterion must obey to be satisfiable and meaningful."""
    if crit.subtract and crit.reference:
        raise ctx.error(f"{where}.reference", "cannot be combined with subtract", "reference",
                        index)
    if crit.reference is not None:
        if not ID_PATTERN.fullmatch(crit.reference):
            raise ctx.error(f"{where}.reference", f"{crit.reference!r} is not a material id",
                            "reference", index)
        if crit.bound != "max" or crit.threshold <= 0.0:
            raise ctx.error(f"{where}.threshold", "a ratio to a reference needs bound = \"max\" "
                                                  "and a threshold > 0", "threshold", index)
    if crit.floor is not None and (crit.reference is None or crit.floor < 0.0):
        raise ctx.error(f"{where}.floor", "needs a reference and must be >= 0", "floor", index)
    plain = crit.subtract is None and crit.reference is None
    if plain and crit.column == "damping_ratio" and not -1.0 < crit.threshold < 1.0:
        raise ctx.error(f"{where}.threshold", f"a damping ratio limit of {crit.threshold:g} "
                                              "is outside (-1, 1)", "threshold", index)
    if plain and "amplitude" in crit.column and crit.bound == "max" and crit.threshold <= 0.0:
        raise ctx.error(f"{where}.threshold", "an amplitude is >= 0: a limit <= 0 can never be "
                                              "met", "threshold", index)


def _check_contradictions(ctx: _Ctx, criteria: list[Criterion]) -> None:
    """Ids are unique; a min and a max on the same measure and drivers must leave a range."""
    for j, b in enumerate(criteria):
        for i, a in enumerate(criteria[:j]):
            if a.id == b.id:
                raise ctx.error(f"criteria[{j}].id", f"duplicate id {b.id!r} (criteria[{i}])",
                                "id", j)
            same = (a.column, a.subtract, a.reference) == (b.column, b.subtract, b.reference)
            shared = a.drivers is None or b.drivers is None or set(a.drivers) & set(b.drivers)
            if same and shared and a.bound != b.bound:
                low, high = (a, b) if a.bound == "min" else (b, a)
                if low.threshold > high.threshold:
                    raise ctx.error(f"criteria[{j}].threshold",
                                    f"contradicts criteria[{i}] ({a.id!r}): {a.measure_text()} "
                                    f"cannot be >= {low.threshold:g} and <= {high.threshold:g}",
                                    "threshold", j)


def _parse_extrapolation(ctx: _Ctx, doc: dict) -> tuple[float, str]:
    table = _check_keys(ctx, doc.get("extrapolation"), "extrapolation", EXTRAPOLATION_KEYS)
    beyond = _number(ctx, table["max_beyond_table_m_s"], "extrapolation.max_beyond_table_m_s",
                     "max_beyond_table_m_s")
    if beyond < 0.0:
        raise ctx.error("extrapolation.max_beyond_table_m_s", "must be >= 0",
                        "max_beyond_table_m_s")
    return beyond, _text(ctx, table["basis"], "extrapolation.basis", "basis")


def _column_list(ctx: _Ctx, value: Any, where: str, key: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise ctx.error(where, "expected an array of results column names", key)
    for i, item in enumerate(value):
        if item not in archive.RESULT_COLUMNS:
            raise ctx.error(f"{where}[{i}]", f"{item!r} is not a results column", key)
    return tuple(value)


def _parse_regression(ctx: _Ctx, doc: dict) -> RegressionTolerances:
    table = _check_keys(ctx, doc.get("regression"), "regression", REGRESSION_KEYS[:1],
                        REGRESSION_KEYS[1:])
    rel = _number(ctx, table["rel"], "regression.rel", "rel")
    if rel < 0.0:
        raise ctx.error("regression.rel", "must be >= 0", "rel")
    exact = _column_list(ctx, table.get("exact", []), "regression.exact", "exact")
    skipped = _column_list(ctx, table.get("not_compared", []), "regression.not_compared",
                           "not_compared")
    floors = table.get("abs_floor", {})
    if not isinstance(floors, dict):
        raise ctx.error("regression.abs_floor", "expected a table of column = floor")
    both = set(exact) & set(skipped)
    if both:
        raise ctx.error("regression.not_compared", f"{sorted(both)} also listed in exact",
                        "not_compared")
    checked = {}
    for key, value in floors.items():
        where = f"regression.abs_floor.{key}"
        _column(ctx, key, where, key, None)
        if key in exact or key in skipped:
            raise ctx.error(where, "column is also listed in exact / not_compared", key)
        checked[key] = _number(ctx, value, where, key)
        if checked[key] < 0.0:
            raise ctx.error(where, "must be >= 0", key)
    return RegressionTolerances(rel, exact, skipped, checked)


def load_policy(path: str | Path | None = None) -> Policy:
    """Load and validate a sign-off policy file (default: the packaged one).

    Any fault raises one ``InputError`` naming the file, the dotted field and the reason:
    unknown or missing keys, wrong types, unknown results columns, unsatisfiable or
    mutually contradicting thresholds, duplicate criterion ids.
    """
    path = Path(path) if path is not None else default_policy_path()
    data, text, doc = read_toml(path)
    ctx = _Ctx(path, text)
    _check_keys(ctx, doc, "", TOP_REQUIRED, TOP_OPTIONAL)
    if doc["schema"] != POLICY_SCHEMA or isinstance(doc["schema"], bool):
        raise ctx.error("schema", f"unsupported schema {doc['schema']!r}; this tool reads "
                                  f"{POLICY_SCHEMA}", "schema")
    head = _check_keys(ctx, doc["policy"], "policy", POLICY_KEYS)
    blocks = doc["criteria"]
    if not isinstance(blocks, list) or not blocks:
        raise ctx.error("criteria", "expected one or more [[criteria]] blocks")
    criteria = [_parse_criterion(ctx, i, block) for i, block in enumerate(blocks)]
    _check_contradictions(ctx, criteria)
    beyond, basis = _parse_extrapolation(ctx, doc)
    regression = (_parse_regression(ctx, doc) if "regression" in doc
                  else RegressionTolerances(0.0, (), ()))
    return Policy(_text(ctx, head["name"], "policy.name", "name"),
                  _text(ctx, head["version"], "policy.version", "version"),
                  _text(ctx, head["description"], "policy.description", "description"),
                  tuple(criteria), beyond, basis, regression, path, text,
                  hashlib.sha256(data).hexdigest())


def check_policy_against_campaign(policy: Policy, campaign: Campaign) -> None:
    """Every reference material and driver a criterion names must be in the campaign."""
    materials = {m.id for m in campaign.materials}
    for i, crit in enumerate(policy.criteria):
        if crit.reference and crit.reference not in materials:
            raise InputError(policy.path, f"criteria[{i}].reference",
                             f"reference material {crit.reference!r} is not in campaign "
                             f"{campaign.name!r} ({campaign.path})")
        unknown = [d for d in crit.drivers or () if d not in campaign.drivers]
        if unknown:
            raise InputError(policy.path, f"criteria[{i}].drivers",
                             f"drivers {unknown} are not defined in campaign {campaign.name!r}")


# --------------------------------------------------------------------------- evaluation

def _measures(crit: Criterion, runs: pd.DataFrame, results: pd.DataFrame) -> pd.DataFrame:
    """Per run of the material: run_id, driver, value (the measure) and exempt (bool)."""
    value = runs[crit.column].astype(float)
    exempt = pd.Series(False, index=runs.index)
    if crit.subtract:
        value = value - runs[crit.subtract].astype(float)
    elif crit.reference:
        ref = results[(results["material"] == crit.reference) & (results["status"] == "ok")]
        ref = ref.set_index(["driver", "variant"])[crit.column].astype(float)
        ref = ref[~ref.index.duplicated()]
        keys = list(zip(runs["driver"], runs["variant"]))
        ref_value = pd.Series([ref.get(k, math.nan) for k in keys], index=runs.index)
        with np.errstate(divide="ignore", invalid="ignore"):
            value = pd.Series(value.to_numpy() / ref_value.to_numpy(), index=runs.index)
        if crit.floor is not None:
            exempt = runs[crit.column].astype(float) <= crit.floor
    return pd.DataFrame({"run_id": runs["run_id"], "driver": runs["driver"],
                         "value": value, "exempt": exempt})


def criterion_values(crit: Criterion, results: pd.DataFrame, material_id: str) -> pd.DataFrame:
    """The criterion's measure in every ok run of the material it applies to (for plots).

    Columns: run_id, driver, variant, value, exempt.
    """
    ok = results[(results["material"] == material_id) & (results["status"] == "ok")]
    scope = ok if crit.drivers is None else ok[ok["driver"].isin(crit.drivers)]
    return _measures(crit, scope, results).assign(variant=scope["variant"])


def _worst(crit: Criterion, measures: pd.DataFrame) -> tuple[float, str, bool, str]:
    """(measured, run_id, passed, detail) of the worst run; NaN is worst of all."""
    if measures.empty:
        return math.nan, "", False, "no run of the material this criterion applies to"
    nan = measures[measures["value"].isna()]
    if not nan.empty:
        return (math.nan, str(nan["run_id"].iloc[0]), False,
                f"not measurable (NaN) in {len(nan)} of {len(measures)} runs")
    judged = measures[~measures["exempt"]]
    pool = judged if not judged.empty else measures
    ordered = pool["value"].to_numpy()
    pick = int(ordered.argmin() if crit.bound == "min" else ordered.argmax())
    value, run = float(ordered[pick]), str(pool["run_id"].iloc[pick])
    if judged.empty:
        return value, run, True, f"all {len(measures)} runs at or below the floor {crit.floor:g}"
    ok = judged["value"] >= crit.threshold if crit.bound == "min" \
        else judged["value"] <= crit.threshold
    n_bad = int((~ok).sum())
    detail = f"{n_bad} of {len(judged)} runs outside the limit" if n_bad else \
        f"all {len(judged)} runs within the limit"
    if len(judged) < len(measures):
        detail += f"; {len(measures) - len(judged)} exempt (<= floor {crit.floor:g})"
    return value, run, n_bad == 0, detail


def _result(crit: Criterion, measures: pd.DataFrame, suffix: str = "") -> CriterionResult:
    measured, run_id, passed, detail = _worst(crit, measures)
    return CriterionResult(crit.id + suffix, crit.title, crit.measure_text(),
                           crit.threshold_text(), crit.unit, measured, run_id, passed, detail,
                           crit.basis, len(measures))


def _completed(runs: pd.DataFrame) -> CriterionResult:
    failed = runs[runs["status"] != "ok"]
    run_id = str(failed["run_id"].iloc[0]) if len(failed) else ""
    detail = (f"{len(failed)} of {len(runs)} runs failed: {failed['error'].iloc[0]}"
              if len(failed) else f"all {len(runs)} runs simulated and scored")
    if runs.empty:
        detail = "the material has no runs in the results"
    return CriterionResult(RUNS_COMPLETED, "Every run of the material simulated", "status",
                           "== 0", "failed runs", float(len(failed)), run_id,
                           len(failed) == 0 and not runs.empty, detail,
                           "a sign-off passes on evidence: a run that failed shows nothing",
                           len(runs))


def _beyond_table_m_s(row: pd.Series, table_range_m_s: tuple[float, float]) -> float:
    """How far [m/s] a run's reached slip range lies outside the table (0 if inside)."""
    v_min, v_max = table_range_m_s
    high = float(row["slip_speed_max_m_s"]) - v_max
    locked = math.isfinite(float(row["lockup_time_s"]))
    low = v_min if locked else 0.0  # a locked take-up slips down to 0 m/s
    return max(high, low, 0.0) if math.isfinite(high) else math.nan


def extrapolation_rows(results: pd.DataFrame, material_id: str,
                       table_range_m_s: tuple[float, float]) -> list[dict]:
    """Runs of the material whose reached slip lies outside the mu-v table [m/s].

    Each row: run_id, slip_speed_max_m_s, table range, beyond_m_s, and how mu was taken
    there (held flat at the end value: dmu/dv = 0 assumed).
    """
    v_min, v_max = table_range_m_s
    rows = []
    runs = results[(results["material"] == material_id) & (results["status"] == "ok")]
    for _, row in runs.iterrows():
        beyond = _beyond_table_m_s(row, table_range_m_s)
        if beyond > 0.0 or not math.isfinite(beyond):
            reached = float(row["slip_speed_max_m_s"])
            how = []
            if reached > v_max:
                how.append(f"{v_max:g}-{reached:.2f} m/s: mu held at mu({v_max:g}) (dmu/dv = 0)")
            if v_min > 0.0 and math.isfinite(float(row["lockup_time_s"])):
                how.append(f"0-{v_min:g} m/s: mu held at mu({v_min:g}) (dmu/dv = 0)")
            rows.append({"run_id": str(row["run_id"]), "slip_speed_max_m_s": reached,
                         "table_min_m_s": v_min, "table_max_m_s": v_max, "beyond_m_s": beyond,
                         "how": "; ".join(how) or "reached slip range unknown"})
    return rows


def _extrapolation(runs: pd.DataFrame, policy: Policy,
                   table_range_m_s: tuple[float, float]) -> CriterionResult:
    beyond = pd.Series([_beyond_table_m_s(r, table_range_m_s) for _, r in runs.iterrows()],
                       index=runs.index, dtype=float)
    crit = Criterion(EXTRAPOLATION, "Reached slip speeds inside the mu-v table",
                     "slip_speed_max_m_s", "max", policy.max_beyond_table_m_s, "m/s",
                     policy.extrapolation_basis)
    measures = pd.DataFrame({"run_id": runs["run_id"], "driver": runs["driver"],
                             "value": beyond, "exempt": False})
    result = _result(crit, measures)
    return CriterionResult(result.id, result.title,
                           f"reached slip beyond the table {table_range_m_s[0]:g}-"
                           f"{table_range_m_s[1]:g} m/s", result.threshold, result.unit,
                           result.measured, result.run_id, result.passed, result.detail,
                           result.basis, result.n_runs)


def evaluate_policy(results: pd.DataFrame, policy: Policy, material_id: str,
                    table_range_m_s: tuple[float, float] | None = None
                    ) -> list[CriterionResult]:
    """Every criterion of ``policy`` on the runs of ``material_id`` in ``results``.

    ``results`` is a results table (archive columns); reference criteria look up the
    reference material's run with the same driver and variant in the same table. Each
    criterion reports the worst value over the (ok) runs it applies to and that run's id;
    ``per_driver`` criteria give one result per driver (id ``<id>[<driver>]``). With
    ``table_range_m_s`` (the mu-v table's first and last slip speed [m/s]) the
    extrapolation criterion is added. Pure: reads nothing, writes nothing.
    """
    runs = results[results["material"] == material_id]
    ok = runs[runs["status"] == "ok"]
    out = [_completed(runs)]
    for crit in policy.criteria:
        scope = ok if crit.drivers is None else ok[ok["driver"].isin(crit.drivers)]
        measures = _measures(crit, scope, results)
        if crit.per_driver:
            drivers = sorted(set(runs["driver"]) if crit.drivers is None else crit.drivers)
            out += [_result(crit, measures[measures["driver"] == d], f"[{d}]") for d in drivers]
        else:
            out.append(_result(crit, measures))
    if table_range_m_s is not None:
        out.append(_extrapolation(ok, policy, table_range_m_s))
    return out


def overall_verdict(criteria: list[CriterionResult]) -> str:
    """PASS when every criterion passes."""
    return PASS if criteria and all(c.passed for c in criteria) else FAIL


# --------------------------------------------------------------------------- the material

_NOT_ID_CHARS = re.compile(r"[^a-z0-9._-]+")


def sanitise_id(stem: str) -> str:
    """A material id from a file stem: lower case, other characters to '-', max 64."""
    text = _NOT_ID_CHARS.sub("-", stem.lower())
    text = re.sub(r"_{2,}", "_", text).lstrip("._-")[:64].rstrip("._-")
    if not ID_PATTERN.fullmatch(text):
        raise InputError(stem, "--id", "cannot make a material id from the file name; give --id")
    return text


def resolve_material(spec: str, database_dir: str | Path, material_id: str | None = None,
                     supplier: str = "") -> Material:
    """The material under test: a ``.csv`` (imported), a material ``.toml``, or a database id.

    A CSV gets the id ``material_id`` or its sanitised file stem, and ``supplier``.
    """
    path = Path(spec)
    if path.suffix.lower() == ".csv":
        mid = material_id or sanitise_id(path.stem)
        return import_csv(path, mid, name=f"{path.stem} (imported from {path.name})",
                          supplier=supplier, test_conditions="supplier CSV, imported by signoff")
    if path.suffix.lower() == ".toml" or path.exists():
        return load_material(path)
    database = load_database(database_dir)
    if spec not in database:
        raise InputError(database_dir, "MATERIAL", f"{spec!r} is not a material id in the "
                                                   "database, nor a .toml or .csv file")
    return database[spec]


def _check_not_shadowing(material: Material, campaign: Campaign) -> None:
    """A material under test must not reuse the id of different data in the campaign."""
    for other in campaign.materials:
        if other.id == material.id and other.sha256 != material.sha256:
            raise InputError(material.path or material.id, "id",
                             f"{material.id!r} is already a material of campaign "
                             f"{campaign.name!r} with different data; choose another --id")


# --------------------------------------------------------------------------- orchestration

@dataclass(frozen=True)
class SignoffOutcome:
    """What a sign-off found: its verdict, criteria, extrapolations and where it went."""

    verdict: str
    material: Material
    policy: Policy
    criteria: tuple[CriterionResult, ...]
    extrapolated: tuple[dict, ...]
    archive_dir: Path
    report_path: Path | None


def signoff_provenance(campaign: Campaign, material: Material, policy: Policy) -> dict:
    """The campaign's provenance plus the policy and the material under test."""
    from clutch_judder.pipeline import campaign_provenance

    return {**campaign_provenance(campaign), "signoff_material": material.id,
            "policy_name": policy.name, "policy_version": policy.version,
            "policy_sha256": policy.sha256, "policy_toml": policy.text}


def prepare_signoff(material: Material, campaign_path: str | Path, policy: Policy,
                    database_dir: str | Path | None = None) -> Campaign:
    """The sign-off campaign with the material added, checked against the policy."""
    campaign = load_campaign(campaign_path, database_dir)
    check_policy_against_campaign(policy, campaign)
    _check_not_shadowing(material, campaign)
    return with_material(campaign, material)


def run_signoff(material: Material, campaign: Campaign, policy: Policy, archive_dir: Path,
                jobs: int | None = None, progress: Callable | None = None,
                render: bool = True, backend: str = "process", address: str | None = None,
                notify: Callable[[str], None] | None = None) -> SignoffOutcome:
    """Run the prepared campaign into ``archive_dir``, evaluate the policy, write the report.

    ``backend``, ``address`` and ``notify`` are those of ``pipeline.run_campaign``.

    The archive is created here with the sign-off provenance and then completed by
    ``pipeline.run_campaign`` (as a resume of it), so it is an ordinary campaign archive.
    """
    from clutch_judder.executor import make_executor
    from clutch_judder.pipeline import run_campaign

    archive_dir = Path(archive_dir)
    # bad jobs / backend / unreachable scheduler: fail before the archive is created
    make_executor(jobs, backend, address, campaign.execution.run_timeout_s)
    archive.ArchiveWriter(archive_dir, [r.run_id for r in campaign.runs],
                          signoff_provenance(campaign, material, policy))
    run_campaign(campaign, archive_dir.parent, jobs=jobs, resume_dir=archive_dir,
                 backend=backend, progress=progress, render=False, address=address,
                 notify=notify)
    results = archive.read_archive(archive_dir).results
    curve = material.curve()
    table_range = (curve.v_min_m_s, curve.v_max_m_s)
    criteria = evaluate_policy(results, policy, material.id, table_range)
    outcome = SignoffOutcome(overall_verdict(criteria), material, policy, tuple(criteria),
                             tuple(extrapolation_rows(results, material.id, table_range)),
                             archive_dir, None)
    archive.atomic_write_text(archive_dir / "signoff.json", outcome_json(outcome))
    if render:
        from clutch_judder.report.signoff import render_signoff_report
        path = render_signoff_report(archive_dir, outcome, campaign.scoring.band_hz)
        outcome = SignoffOutcome(**{**outcome.__dict__, "report_path": path})
    return outcome


def outcome_json(outcome: SignoffOutcome) -> str:
    """The verdict and criteria as JSON (for CI pipelines reading the archive)."""
    m = outcome.material
    doc = {"verdict": outcome.verdict, "material": {
        "id": m.id, "name": m.name, "revision": m.revision, "sha256": m.sha256,
        "supplier": m.supplier, "path": str(m.path) if m.path else None},
        "policy": {"name": outcome.policy.name, "version": outcome.policy.version,
                   "sha256": outcome.policy.sha256},
        "criteria": [{**asdict(c), "verdict": c.verdict,
                      "measured": c.measured if math.isfinite(c.measured) else None}
                     for c in outcome.criteria],
        "extrapolated": list(outcome.extrapolated)}
    return json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n"
