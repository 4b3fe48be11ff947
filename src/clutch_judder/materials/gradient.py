"""Judging the friction gradient dmu/dv of a smoothed curve against a limit, under scatter.

A sign-off gradient criterion asks whether dmu/dv stays at or above a limit (0 for the mean
gradient, the critical gradient -c/F_n of eq. 20 for the local one) over the slip range a
take-up reaches. On a measured curve the slope is an estimate with a standard error, so the
answer has three outcomes:

* ``"negative beyond noise"``: somewhere in the range even the upper confidence bound of the
  slope is below the limit - the curve is shown to fall too steeply;
* ``"within noise"``: the estimate is below the limit somewhere, but no upper bound is - the
  scatter cannot tell this lining from one that holds;
* ``"holds"``: the estimate is at or above the limit everywhere in the range.

The bound is simultaneous over the range (materials/smoothing.py: tube formula on the slope
weights), so ``confidence`` is the probability that a lining whose slope is at the limit
everywhere is not called "negative beyond noise", however many grid speeds are looked at.
An exact table has no scatter: its bound is its slope, and "within noise" cannot occur.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clutch_judder.materials.smoothing import (SmoothedCurve, mean_slope,
                                               simultaneous_critical_value, t_quantile)

NEGATIVE_BEYOND_NOISE = "negative beyond noise"
WITHIN_NOISE = "within noise"
HOLDS = "holds"


@dataclass(frozen=True)
class GradientAssessment:
    """The worst slope of a curve over a speed range, its bound, and what would pass.

    Attributes:
        classification: NEGATIVE_BEYOND_NOISE, WITHIN_NOISE or HOLDS (module docstring).
        worst_slope_s_m: smallest estimated dmu/dv in the range [s/m].
        worst_speed_m_s: where it is [m/s].
        interval_m_s: (lo, hi) around it: where the estimate is below the limit, or, if it
            holds, the data window that sets the worst slope [m/s].
        slope_bound_s_m: smallest one-sided upper confidence bound of dmu/dv in the range,
            simultaneous over the range [s/m]; bound_speed_m_s: where it is [m/s].
        critical_value: the multiplier of the standard error in the bound [-].
        confidence: the confidence level [-]; limit_s_m: the limit judged against [s/m].
        range_m_s: the part of the requested range the curve covers [m/s].
        margin_s_m: worst_slope_s_m - limit_s_m; negative: short of the limit [s/m].
        needed_slope_s_m: the slope the interval needs for the criterion to hold [s/m].
        needed_slope_confident_s_m: the slope that, with the same scatter, would also put the
            lower bound at the limit (holds beyond noise) [s/m].
        mu_rise_needed: extra rise of mu across the interval for its mean slope to reach
            the limit [-] (0 when it holds).
        temperature_c, pressure_mpa: the condition of a mu(v, T, p) law the curve was read
            at [degC], [MPa]; NaN for a mu(v) curve.
    """

    classification: str
    worst_slope_s_m: float
    worst_speed_m_s: float
    interval_m_s: tuple[float, float]
    slope_bound_s_m: float
    bound_speed_m_s: float
    critical_value: float
    confidence: float
    limit_s_m: float
    range_m_s: tuple[float, float]
    margin_s_m: float
    needed_slope_s_m: float
    needed_slope_confident_s_m: float
    mu_rise_needed: float
    temperature_c: float = float("nan")
    pressure_mpa: float = float("nan")


def range_indices(speed_m_s: np.ndarray, v_lo_m_s: float, v_hi_m_s: float) -> np.ndarray:
    """Indices of the grid speeds in [v_lo, v_hi]; the nearest one if none is inside."""
    if not v_lo_m_s <= v_hi_m_s:
        raise ValueError(f"empty speed range [{v_lo_m_s}, {v_hi_m_s}] m/s")
    inside = np.flatnonzero((speed_m_s >= v_lo_m_s) & (speed_m_s <= v_hi_m_s))
    if inside.size:
        return inside
    middle = 0.5 * (v_lo_m_s + v_hi_m_s)
    return np.array([int(np.argmin(np.abs(speed_m_s - middle)))])


def covered_range(speed: np.ndarray, v_lo_m_s: float, v_hi_m_s: float) -> tuple[float, float]:
    """The part of [v_lo, v_hi] the grid covers [m/s] (a point if it lies beside the grid)."""
    lo = min(max(v_lo_m_s, float(speed[0])), float(speed[-1]))
    return lo, max(lo, min(v_hi_m_s, float(speed[-1])))


def worst_interval(speed: np.ndarray, slope: np.ndarray, window: np.ndarray, chosen: np.ndarray,
                   worst: int, limit_s_m: float,
                   bounds: tuple[float, float]) -> tuple[float, float]:
    """(lo, hi) [m/s] within ``bounds``: the run of chosen grid speeds around ``worst`` with
    slope below the limit (to the bound when the run reaches the last chosen speed), or, when
    the slope holds there, the data window of the worst grid speed."""
    if slope[worst] >= limit_s_m:
        return (max(bounds[0], float(speed[worst] - window[worst])),
                min(bounds[1], float(speed[worst] + window[worst])))
    below = slope[chosen] < limit_s_m
    position = int(np.searchsorted(chosen, worst))
    start, stop = position, position
    while start > 0 and below[start - 1]:
        start -= 1
    while stop < chosen.size - 1 and below[stop + 1]:
        stop += 1
    lo = bounds[0] if start == 0 else float(speed[chosen[start]])
    hi = bounds[1] if stop == chosen.size - 1 else float(speed[chosen[stop]])
    return min(lo, float(speed[worst])), max(hi, float(speed[worst]))


def _check_confidence(confidence: float) -> None:
    if not 0.5 <= confidence < 1.0:
        raise ValueError(f"confidence must be in [0.5, 1), got {confidence}")


def _classify(worst_slope: float, bound: float, limit_s_m: float) -> str:
    if bound < limit_s_m:
        return NEGATIVE_BEYOND_NOISE
    if worst_slope < limit_s_m:
        return WITHIN_NOISE
    return HOLDS


def _mu_rise_needed(curve: SmoothedCurve, interval: tuple[float, float],
                    limit_s_m: float) -> float:
    """limit x width - (mu(hi) - mu(lo)) over the interval, at least 0 [-]."""
    lo, hi = interval
    mu_lo, mu_hi = np.interp([lo, hi], curve.speed_m_s, curve.mu)
    return float(max(0.0, limit_s_m * (hi - lo) - (mu_hi - mu_lo)))


def gradient_assessment(curve: SmoothedCurve, v_lo_m_s: float, v_hi_m_s: float,
                        limit_s_m: float, confidence: float = 0.9) -> GradientAssessment:
    """Judge dmu/dv of ``curve`` over [v_lo, v_hi] m/s against ``limit_s_m`` [s/m].

    The worst slope is the smallest estimate on the grid in the range; the bound is
    ``min(slope + c se)`` over the range with ``c`` the simultaneous one-sided critical value
    at ``confidence`` (``kappa0`` = length of the curve's slope-weight path over the range).
    """
    _check_confidence(confidence)
    speed = np.asarray(curve.speed_m_s)
    slope, se = np.asarray(curve.dmu_dv_s_m), np.asarray(curve.dmu_dv_se_s_m)
    chosen = range_indices(speed, v_lo_m_s, v_hi_m_s)
    path = np.asarray(curve.slope_path)
    c = simultaneous_critical_value(float(path[chosen[-1]] - path[chosen[0]]),
                                    curve.sigma_dof, confidence)
    worst = int(chosen[np.argmin(slope[chosen])])
    upper = slope[chosen] + c * se[chosen]
    bound_at = int(chosen[np.argmin(upper)])
    bounds = covered_range(speed, v_lo_m_s, v_hi_m_s)
    interval = worst_interval(speed, slope, np.asarray(curve.window_m_s), chosen, worst,
                              limit_s_m, bounds)
    return GradientAssessment(
        classification=_classify(float(slope[worst]), float(upper.min()), limit_s_m),
        worst_slope_s_m=float(slope[worst]), worst_speed_m_s=float(speed[worst]),
        interval_m_s=interval, slope_bound_s_m=float(upper.min()),
        bound_speed_m_s=float(speed[bound_at]), critical_value=c, confidence=confidence,
        limit_s_m=float(limit_s_m),
        range_m_s=bounds,
        margin_s_m=float(slope[worst] - limit_s_m), needed_slope_s_m=float(limit_s_m),
        needed_slope_confident_s_m=float(limit_s_m + c * se[worst]),
        mu_rise_needed=_mu_rise_needed(curve, interval, limit_s_m))


def mean_gradient_assessment(curve: SmoothedCurve, v_lo_m_s: float, v_hi_m_s: float,
                             limit_s_m: float, confidence: float = 0.9) -> GradientAssessment:
    """Judge the mean gradient (mu(v_hi) - mu(v_lo)) / (v_hi - v_lo) [s/m] against a limit.

    One statistic, so the bound is the pointwise one-sided Student-t bound; the interval is
    the whole covered range (clipped to the data, as the model holds mu flat beyond it).
    """
    _check_confidence(confidence)
    lo, hi = covered_range(np.asarray(curve.speed_m_s), v_lo_m_s, v_hi_m_s)
    estimate, se = mean_slope(curve, lo, hi)
    c = t_quantile(confidence, curve.sigma_dof)
    return GradientAssessment(
        classification=_classify(estimate, estimate + c * se, limit_s_m),
        worst_slope_s_m=estimate, worst_speed_m_s=0.5 * (lo + hi), interval_m_s=(lo, hi),
        slope_bound_s_m=estimate + c * se, bound_speed_m_s=0.5 * (lo + hi), critical_value=c,
        confidence=confidence, limit_s_m=float(limit_s_m), range_m_s=(lo, hi),
        margin_s_m=estimate - limit_s_m, needed_slope_s_m=float(limit_s_m),
        needed_slope_confident_s_m=float(limit_s_m + c * se),
        mu_rise_needed=float(max(0.0, (limit_s_m - estimate) * (hi - lo))))
