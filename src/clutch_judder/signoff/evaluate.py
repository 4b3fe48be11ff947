"""Sign-off evaluation: every criterion of a policy on a results table, pure.

A curve is held flat beyond its table (``FrictionCurve``), so where a take-up slips faster
than the table reaches, dmu/dv = 0 is assumed rather than measured; ``extrapolation_rows``
lists those runs and the ``[extrapolation]`` section of the policy bounds them. A mu(v, T, p)
table is held flat beyond its measured temperatures and pressures too: the runs that went
there (results columns ``temperature_beyond_data_c``, ``pressure_beyond_data_mpa``) are
listed the same way, and each axis the material has adds a criterion that allows none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from clutch_judder.materials.smoothing import SmoothedCurve
from clutch_judder.model.friction import ValidRange
from clutch_judder.scoring.window import MIN_JUDDER_WINDOW_S, not_applicable
from clutch_judder.signoff import gradients, probability
from clutch_judder.signoff.explain import (column_sentence, gradient_sentence,
                                           probability_sentence, runs_text)
from clutch_judder.signoff.policy import Criterion, Policy

PASS, FAIL = "PASS", "FAIL"
RUNS_COMPLETED = "runs-completed"
EXTRAPOLATION = "extrapolation"
# Per condition axis of a mu(v, T, p) table: (criterion id, results column, unit, what).
CONDITION_AXES = {
    "temperature_c": ("extrapolation-temperature", "temperature_beyond_data_c", "degC",
                      "interface temperature", "C"),
    "pressure_mpa": ("extrapolation-pressure", "pressure_beyond_data_mpa", "MPa",
                     "contact pressure", "MPa"),
}
CONDITION_BASIS = ("beyond its measured {what} range a mu(v, T, p) table is held at its end "
                   "node: mu there is assumed, not measured, so no run may go there")


@dataclass(frozen=True)
class CriterionResult:
    """The verdict of one criterion: the worst measured value, its run, PASS/FAIL.

    ``why`` is one sentence in physical terms; ``runs_showing`` the runs outside the limit;
    for a gradient criterion judged on the curve, ``classification`` ("negative beyond
    noise" | "within noise" | "holds") and ``gradient`` (the worst run's assessment:
    range, slopes [s/m], bound, what would pass).
    """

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
    why: str = ""
    runs_showing: tuple[str, ...] = ()
    classification: str = ""
    gradient: dict | None = None
    probability: dict | None = None

    @property
    def verdict(self) -> str:
        return PASS if self.passed else FAIL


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
    na = pd.Series([not_applicable(row, crit.column) for row in runs.to_dict("records")],
                   index=runs.index, dtype=bool)
    return pd.DataFrame({"run_id": runs["run_id"], "driver": runs["driver"],
                         "value": value, "exempt": exempt, "na": na})


def _applicable(measures: pd.DataFrame) -> pd.DataFrame:
    """The runs a criterion judges: not those whose envelope score is NaN because the
    take-up locked before a judder window (``scoring.window.not_applicable``)."""
    return measures[~measures["na"]] if "na" in measures else measures


def criterion_values(crit: Criterion, results: pd.DataFrame, material_id: str) -> pd.DataFrame:
    """The criterion's measure in every ok run of the material it applies to (for plots).

    Columns: run_id, driver, variant, value, exempt.
    """
    ok = results[(results["material"] == material_id) & (results["status"] == "ok")]
    scope = ok if crit.drivers is None else ok[ok["driver"].isin(crit.drivers)]
    return _measures(crit, scope, results).assign(variant=scope["variant"])


def _worst(crit: Criterion, measures: pd.DataFrame) -> tuple[float, str, bool, str]:
    """(measured, run_id, passed, detail) of the worst run; NaN is worst of all. Runs without
    a judder window are left out of an envelope criterion and counted in the detail."""
    if measures.empty:
        return math.nan, "", False, "no run of the material this criterion applies to"
    applicable = _applicable(measures)
    n_na = len(measures) - len(applicable)
    if applicable.empty:
        return (math.nan, str(measures["run_id"].iloc[0]), True,
                f"not applicable: all {n_na} runs locked within {MIN_JUDDER_WINDOW_S:g} s of "
                "contact, before a judder window (their jolt is peak_amplitude_m_s2's to judge)")
    value, run, passed, detail = _worst_applicable(crit, applicable)
    if n_na:
        detail += f"; {n_na} without a judder window (locked within {MIN_JUDDER_WINDOW_S:g} s)"
    return value, run, passed, detail


def _worst_applicable(crit: Criterion, measures: pd.DataFrame) -> tuple[float, str, bool, str]:
    """``_worst`` over runs the criterion judges."""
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


def _outside(crit: Criterion, measures: pd.DataFrame) -> tuple[str, ...]:
    """Runs (not exempt) whose measure is outside the limit or not measurable."""
    judged = _applicable(measures)
    judged = judged[~judged["exempt"]]
    value = judged["value"]
    ok = value >= crit.threshold if crit.bound == "min" else value <= crit.threshold
    return tuple(str(r) for r in judged.loc[~ok.fillna(False).astype(bool), "run_id"])


def _result(crit: Criterion, measures: pd.DataFrame, suffix: str = "",
            results: pd.DataFrame | None = None) -> CriterionResult:
    measured, run_id, passed, detail = _worst(crit, measures)
    why = column_sentence(crit, results, run_id, measured) if results is not None else ""
    return CriterionResult(crit.id + suffix, crit.title, crit.measure_text(),
                           crit.threshold_text(), crit.unit, measured, run_id, passed, detail,
                           crit.basis, len(measures), why, _outside(crit, measures))


def _gradient_detail(assessed: list) -> str:
    counts = gradients.classification_counts(assessed)
    return "; ".join(f"{n} {label}" for label, n in counts.items() if n) + \
        f" (of {len(assessed)} runs)"


def _gradient_result(crit: Criterion, scope: pd.DataFrame, curve: SmoothedCurve,
                     law=None, suffix: str = "") -> CriterionResult:
    """A curve-gradient criterion: every run judged on the smoothed curve with its band (a
    mu(v, T, p) ``law`` at the conditions each run visited)."""
    assessed = gradients.assess_runs(crit, curve, scope, law)
    worst = gradients.worst_assessment(assessed)
    if worst is None:
        return _result(crit, pd.DataFrame({"run_id": [], "driver": [], "value": [],
                                           "exempt": []}), suffix)
    row, a = worst
    failing = gradients.failing_runs(assessed)
    shown = failing or gradients.noisy_runs(assessed)
    why = gradient_sentence(crit, a, row, curve.sigma_mu)
    if shown:
        why += f" Runs: {runs_text(shown, len(assessed))}."
    return CriterionResult(
        crit.id + suffix, crit.title, crit.measure_text() + " (smoothed curve)",
        crit.threshold_text(), crit.unit, a.margin_s_m + crit.threshold, str(row["run_id"]),
        not failing, _gradient_detail(assessed), crit.basis, len(assessed), why, shown,
        a.classification, gradients.assessment_record(a, row, curve))


def _worst_measured(crit: Criterion, runs: pd.DataFrame) -> str:
    """The run with the worst finite measure (largest for "max"), else the first run."""
    values = pd.to_numeric(runs[crit.column], errors="coerce").where(runs["status"] == "ok")
    if values.notna().any():
        pick = values.idxmax() if crit.bound == "max" else values.idxmin()
        return str(runs.loc[pick, "run_id"])
    return str(runs["run_id"].iloc[0]) if len(runs) else ""


def _probability_result(crit: Criterion, runs: pd.DataFrame) -> CriterionResult:
    """A probability criterion over every run of the material it applies to (failed and
    NaN runs count as outside the limit): signoff/probability.py."""
    found, outside = probability.evaluate_runs(runs, crit.column, crit.threshold, crit.bound,
                                               crit.p_max, crit.confidence)
    word = "exceed" if crit.bound == "max" else "fall below"
    unit = "" if crit.unit == "1" else f" {crit.unit}"
    detail = f"{found['x']} of {found['n']} runs {word} {crit.threshold:g}{unit}"
    if found["n_unmeasured"]:
        detail += f" ({found['n_unmeasured']} failed or not measurable, counted with them)"
    return CriterionResult(crit.id, crit.title, crit.measure_text(), crit.threshold_text(),
                           "1", found["upper_bound"], _worst_measured(crit, runs),
                           found["passed"], detail, crit.basis, found["n"],
                           probability_sentence(crit, found), outside, probability=found)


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
        conditions = _conditions_how(row)
        if beyond > 0.0 or not math.isfinite(beyond) or conditions:
            reached = float(row["slip_speed_max_m_s"])
            how = []
            if reached > v_max:
                how.append(f"{v_max:g}-{reached:.2f} m/s: mu held at mu({v_max:g}) (dmu/dv = 0)")
            if v_min > 0.0 and math.isfinite(float(row["lockup_time_s"])):
                how.append(f"0-{v_min:g} m/s: mu held at mu({v_min:g}) (dmu/dv = 0)")
            rows.append({"run_id": str(row["run_id"]), "slip_speed_max_m_s": reached,
                         "table_min_m_s": v_min, "table_max_m_s": v_max, "beyond_m_s": beyond,
                         "how": "; ".join(how + conditions) or "reached slip range unknown"})
    return rows


def _conditions_how(row: pd.Series) -> list[str]:
    """How mu was taken where a run's temperature or pressure left the table's range."""
    how = []
    for _crit_id, column, _unit, what, shown in CONDITION_AXES.values():
        beyond = float(row.get(column, 0.0))
        if beyond > 0.0:
            how.append(f"{what} {beyond:.3g} {shown} beyond the measured range: mu held at "
                       "the end node (dmu/d(condition) = 0)")
    return how


def _condition_results(runs: pd.DataFrame, results: pd.DataFrame,
                       valid_range: ValidRange) -> list[CriterionResult]:
    """One criterion per condition axis of the material's table: no run beyond it."""
    out = []
    for axis, (crit_id, column, unit, what, _shown) in CONDITION_AXES.items():
        if getattr(valid_range, axis) is None or column not in runs:
            continue
        crit = Criterion(crit_id, f"Reached {what} inside the measured mu table", column,
                         "max", 0.0, unit, CONDITION_BASIS.format(what=what))
        out.append(_result(crit, _measures(crit, runs, results), results=results))
    return out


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
                    table_range_m_s: tuple[float, float] | None = None,
                    curve: SmoothedCurve | None = None,
                    valid_range: ValidRange | None = None,
                    law=None) -> list[CriterionResult]:
    """Every criterion of ``policy`` on the runs of ``material_id`` in ``results``.

    ``results`` is a results table (archive columns); reference criteria look up the
    reference material's run with the same driver and variant in the same table. Each
    criterion reports the worst value over the (ok) runs it applies to and that run's id;
    ``per_driver`` criteria give one result per driver (id ``<id>[<driver>]``). With
    ``table_range_m_s`` (the mu-v table's first and last slip speed [m/s]) the
    extrapolation criterion is added. With ``curve`` (the material's smoothed curve),
    ``curve_gradient`` criteria are judged on it with its confidence band
    (signoff/gradients.py); with ``law`` a mu(v, T, p) law, at the temperatures and
    pressures each run visited. A ``kind = "probability"`` criterion is judged over every run
    of the material (signoff/probability.py). With ``valid_range`` (the friction law's
    measured ranges) each temperature or pressure axis it has adds its extrapolation
    criterion. Pure: reads nothing, writes nothing.
    """
    runs = results[results["material"] == material_id]
    ok = runs[runs["status"] == "ok"]
    out = [_completed(runs)]
    for crit in policy.criteria:
        if crit.is_probability:
            out.append(_probability_result(
                crit, runs if crit.drivers is None else runs[runs["driver"].isin(crit.drivers)]))
            continue
        scope = ok if crit.drivers is None else ok[ok["driver"].isin(crit.drivers)]
        if crit.curve_gradient and curve is not None:
            out.append(_gradient_result(crit, scope, curve, law))
            continue
        measures = _measures(crit, scope, results)
        if crit.per_driver:
            drivers = sorted(set(runs["driver"]) if crit.drivers is None else crit.drivers)
            out += [_result(crit, measures[measures["driver"] == d], f"[{d}]", results)
                    for d in drivers]
        else:
            out.append(_result(crit, measures, results=results))
    if table_range_m_s is not None:
        out.append(_extrapolation(ok, policy, table_range_m_s))
    if valid_range is not None:
        out += _condition_results(ok, results, valid_range)
    return out


def overall_verdict(criteria: list[CriterionResult]) -> str:
    """PASS when every criterion passes."""
    return PASS if criteria and all(c.passed for c in criteria) else FAIL
