"""Gradient criteria judged on the material's smoothed curve, with its confidence band.

A criterion with ``curve_gradient = "local"`` or ``"mean"`` (policy file) is not judged on
the results column alone (the slope of the model's curve, which on a measured curve follows
its scatter) but on the material's :class:`~clutch_judder.materials.smoothing.SmoothedCurve`:
for every run, over the slip range that run reached, against that run's limit
(``threshold`` plus the ``subtract`` column of the run, e.g. the critical gradient -c/F_n of
eq. 20 at the run's clamp load). A mu(v, T, p) lining is read at the conditions each run
visited (``visited_conditions``: its window's temperatures and contact pressures), the
worst of them kept and named. ``materials/gradient.py`` classifies each run's slope as
"negative beyond noise" (fails), "within noise" (passes, reported with its margin) or
"holds". An exact table has no scatter, so its judgement is that of its own slope.
Pure: reads nothing, writes nothing.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import pandas as pd

from clutch_judder.materials.gradient import (HOLDS, NEGATIVE_BEYOND_NOISE, WITHIN_NOISE,
                                              GradientAssessment, gradient_assessment,
                                              mean_gradient_assessment)
from clutch_judder.materials.smoothing import SmoothedCurve, slice_curve
from clutch_judder.signoff.policy import Criterion

SEVERITY = {HOLDS: 0, WITHIN_NOISE: 1, NEGATIVE_BEYOND_NOISE: 2}


def run_limit_s_m(crit: Criterion, row: pd.Series) -> float:
    """The slope limit of one run [s/m]: threshold + the run's ``subtract`` column."""
    offset = float(row[crit.subtract]) if crit.subtract else 0.0
    return crit.threshold + offset


def reached_range_m_s(row: pd.Series) -> tuple[float, float]:
    """Slip range [m/s] a run's take-up reached: 0 (it slips down to lock-up) to its largest.

    A run that never locks is judged from 0 too (its smallest slip is not archived), which
    can only add speeds to the range, never hide one.
    """
    return 0.0, float(row["slip_speed_max_m_s"])


def _between(nodes, lo: float, hi: float) -> list[float]:
    """``lo``, ``hi`` and every node strictly between them (once each, in order)."""
    return sorted({lo, hi, *(float(n) for n in nodes or () if lo < n < hi)})


def visited_conditions(row: pd.Series, law) -> list[tuple[float, float]]:
    """The (temperature [degC], pressure [MPa]) points at which a mu(v, T, p) law is read for
    one run: every corner of the window's interface-temperature range (its coldest and
    hottest) x its contact-pressure range (at its smallest and its peak clamp load), and
    every node of the law inside. mu is linear in T and p between nodes, so its slope at
    any speed is extreme over the box at one of these points: the worst of them is the
    worst condition the run visited. ValueError if the run lacks them (an older archive).
    """
    t_lo, t_hi = (float(row[c]) for c in ("interface_temperature_min_c",
                                          "interface_temperature_max_c"))
    p_hi = float(row["contact_pressure_max_mpa"])
    p_lo = p_hi * max(float(row["min_clamp_load_n"]), 0.0) / float(row["peak_clamp_load_n"])
    if not all(math.isfinite(x) for x in (t_lo, t_hi, p_lo, p_hi)):
        raise ValueError("the run's interface temperatures or contact pressures are not "
                         "archived (NaN)")
    return [(t, p) for t in _between(law.temperature_c, min(t_lo, t_hi), t_hi)
            for p in _between(law.pressure_mpa, min(p_lo, p_hi), p_hi)]


def assess_run(crit: Criterion, curve: SmoothedCurve, row: pd.Series,
               law=None) -> GradientAssessment:
    """The criterion's gradient assessment of one run (ValueError if it cannot be made).

    With ``law`` a mu(v, T, p) law (``depends_on_conditions``), the run is judged on the
    law's table at each of its ``visited_conditions`` and the worst is kept, with its
    condition (``temperature_c``, ``pressure_mpa``); else on ``curve``.
    """
    lo, hi = reached_range_m_s(row)
    limit = run_limit_s_m(crit, row)
    if not (math.isfinite(hi) and math.isfinite(limit)):
        raise ValueError("the run's reached slip speed or limit is not measurable (NaN)")
    judge = gradient_assessment if crit.curve_gradient == "local" else mean_gradient_assessment
    if law is None or not law.depends_on_conditions:
        return judge(curve, lo, hi, limit, confidence=crit.confidence)
    assessed = [replace(judge(slice_curve(law, t, p), lo, hi, limit, confidence=crit.confidence),
                        temperature_c=t, pressure_mpa=p)
                for t, p in visited_conditions(row, law)]
    return min(assessed, key=lambda a: (-SEVERITY[a.classification], a.margin_s_m))


def assess_runs(crit: Criterion, curve: SmoothedCurve, runs: pd.DataFrame, law=None
                ) -> list[tuple[pd.Series, GradientAssessment | None]]:
    """Each run with its assessment (None where the run gives no range or limit)."""
    out = []
    for _, row in runs.iterrows():
        try:
            out.append((row, assess_run(crit, curve, row, law)))
        except ValueError:
            out.append((row, None))
    return out


def worst_assessment(assessed: list) -> tuple[pd.Series, GradientAssessment] | None:
    """The run that is worst: most severe class, then smallest margin to its limit."""
    scored = [(row, a) for row, a in assessed if a is not None]
    if not scored:
        return None
    return min(scored, key=lambda item: (-SEVERITY[item[1].classification],
                                         item[1].margin_s_m))


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def assessment_record(assessment: GradientAssessment, row: pd.Series,
                      curve: SmoothedCurve) -> dict:
    """The assessment as plain JSON-able values, with the run and the curve's scatter."""
    record = {key: (tuple(_number(v) for v in value) if isinstance(value, tuple)
                    else _number(value) if isinstance(value, float) else value)
              for key, value in asdict(assessment).items()}
    record.update(run_id=str(row["run_id"]), peak_clamp_load_n=_number(
        float(row["peak_clamp_load_n"])), sigma_mu=_number(curve.sigma_mu),
        sigma_source=curve.sigma_source, method=curve.method)
    return record


def classification_counts(assessed: list) -> dict[str, int]:
    """How many runs fall in each class (and how many could not be judged)."""
    counts = {NEGATIVE_BEYOND_NOISE: 0, WITHIN_NOISE: 0, HOLDS: 0, "not judged": 0}
    for _, a in assessed:
        counts[a.classification if a is not None else "not judged"] += 1
    return counts


def failing_runs(assessed: list) -> tuple[str, ...]:
    """Runs whose slope is shown to fall below their limit, or that could not be judged."""
    return tuple(str(row["run_id"]) for row, a in assessed
                 if a is None or a.classification == NEGATIVE_BEYOND_NOISE)


def noisy_runs(assessed: list) -> tuple[str, ...]:
    """Runs whose slope is below the limit only within the measurement noise."""
    return tuple(str(row["run_id"]) for row, a in assessed
                 if a is not None and a.classification == WITHIN_NOISE)
