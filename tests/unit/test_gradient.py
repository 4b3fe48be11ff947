"""Gradient judgement under scatter (issue 11's acceptance cases): a rising lining with one
noisy pair is not failed, a falling one is, and the false-alarm rate is the stated one."""

from __future__ import annotations

import functools
import math
import runpy
from pathlib import Path

import numpy as np
import pytest

from clutch_judder.inputs.rigcsv import read_rig_csv
from clutch_judder.materials.gradient import (HOLDS, NEGATIVE_BEYOND_NOISE, WITHIN_NOISE,
                                              gradient_assessment, mean_gradient_assessment,
                                              range_indices)
from clutch_judder.materials.smoothing import METHOD_EXACT, mean_slope, smooth_curve
from clutch_judder.model.friction import FrictionCurve

REPO = Path(__file__).resolve().parents[2]
RIG = REPO / "tests" / "data" / "rig"
REACHED_M_S = (0.0, 17.0)       # the slip range a take-up reaches (policy: ~17 m/s)
# Limits judged: the mean-gradient criterion's 0, and a critical gradient -c/F_n of the order
# issue 11 quotes for the reference vehicle (-0.0015 s/m at 1,900 N).
LIMITS_S_M = (0.0, -0.0015)


@functools.cache
def _generator() -> dict:
    """The namespace of tools/make_rig_csvs.py (run as a script module, not imported)."""
    return runpy.run_path(str(REPO / "tools" / "make_rig_csvs.py"))


def _synthetic(mu0: float, slope: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The generator's supplier curve for another seed (its noisy pair included)."""
    gen = _generator()
    lines = gen["supplier_csv"](mu0, slope, seed).splitlines()[3:]
    points = np.array([[float(c) for c in line.split(",")] for line in lines])
    return points[:, 0], points[:, 1]


def _curve_of(name: str):
    rig = read_rig_csv(RIG / name)
    return smooth_curve(rig.speed_m_s, rig.mu)


def _assess_file(name: str, limit: float):
    return gradient_assessment(_curve_of(name), *REACHED_M_S, limit)


def test_the_supplier_files_have_the_noisy_pair_that_fails_a_raw_table_today():
    rig = read_rig_csv(RIG / "good-lining.csv")
    raw = FrictionCurve(rig.speed_m_s, rig.mu)
    v = np.linspace(0.0, 17.0, 3401)
    assert np.min(raw.dmu_dv_at(v)) < -0.05          # the pair alone: about -0.1 s/m
    assert raw.mean_gradient(0.0, 17.0) > 0.0


@pytest.mark.parametrize("limit", LIMITS_S_M)
def test_good_lining_with_scatter_is_not_negative_beyond_noise(limit):
    result = _assess_file("good-lining.csv", limit)
    assert result.classification != NEGATIVE_BEYOND_NOISE
    assert result.slope_bound_s_m >= limit


@pytest.mark.parametrize("limit", LIMITS_S_M)
def test_negative_lining_under_the_same_scatter_is_negative_beyond_noise(limit):
    result = _assess_file("negative-lining.csv", limit)
    assert result.classification == NEGATIVE_BEYOND_NOISE
    assert result.slope_bound_s_m < limit
    rig = read_rig_csv(RIG / "negative-lining.csv")
    curve = smooth_curve(rig.speed_m_s, rig.mu)
    at = curve.speed_m_s.index(10.0)
    assert abs(curve.dmu_dv_s_m[at] + 0.004) <= 3 * curve.dmu_dv_se_s_m[at]


@pytest.mark.parametrize("limit", LIMITS_S_M)
def test_over_50_seeds_good_never_and_negative_always_beyond_noise(limit):
    good = [gradient_assessment(smooth_curve(*_synthetic(0.40, 0.0025, s)), *REACHED_M_S,
                                limit).classification for s in range(50)]
    bad = [gradient_assessment(smooth_curve(*_synthetic(0.47, -0.004, s)), *REACHED_M_S,
                               limit).classification for s in range(50)]
    assert NEGATIVE_BEYOND_NOISE not in good
    assert set(bad) == {NEGATIVE_BEYOND_NOISE}


def test_a_lining_exactly_at_the_limit_is_called_negative_at_most_at_the_stated_rate():
    speed = np.array(_generator()["RIG_SPEEDS_M_S"])
    replicates = 300
    calls = sum(gradient_assessment(
        smooth_curve(speed, 0.40 + np.random.default_rng(seed).normal(0, 0.002, speed.size)),
        0.0, 20.0, 0.0, confidence=0.9).classification == NEGATIVE_BEYOND_NOISE
        for seed in range(replicates))
    assert calls / replicates <= 0.1 + 3 * math.sqrt(0.09 / replicates)


def test_within_noise_when_the_estimate_dips_but_the_bound_does_not():
    speed = np.linspace(0.0, 20.0, 21)
    mu = 0.40 - 0.0003 * speed + np.random.default_rng(6).normal(0, 0.01, speed.size)
    result = gradient_assessment(smooth_curve(speed, mu), 0.0, 20.0, 0.0)
    assert result.worst_slope_s_m < 0.0 <= result.slope_bound_s_m
    assert result.classification == WITHIN_NOISE
    assert result.needed_slope_confident_s_m > result.needed_slope_s_m == 0.0


def test_exact_linear_laws_are_judged_on_their_slope_with_no_noise():
    falling = FrictionCurve.linear(0.43, -0.004)
    curve = smooth_curve(falling.speed_m_s, falling.mu, method=METHOD_EXACT)
    result = gradient_assessment(curve, 0.0, 17.0, -0.0015)
    assert result.classification == NEGATIVE_BEYOND_NOISE
    assert result.worst_slope_s_m == pytest.approx(-0.004, rel=1e-9)
    assert result.slope_bound_s_m == result.worst_slope_s_m
    assert result.interval_m_s == pytest.approx((0.0, 17.0))
    # what would pass: mu must rise (-0.0015 + 0.004) x 17 m/s = 0.0425 more over the interval
    assert result.margin_s_m == pytest.approx(-0.0025, rel=1e-9)
    assert result.mu_rise_needed == pytest.approx(0.0425, rel=1e-9)
    rising = FrictionCurve.linear(0.43, 0.004)
    held = gradient_assessment(smooth_curve(rising.speed_m_s, rising.mu, method=METHOD_EXACT),
                               0.0, 17.0, 0.0)
    assert held.classification == HOLDS and held.mu_rise_needed == 0.0


def test_the_interval_is_where_the_slope_is_below_the_limit():
    speed = (0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 10.0)
    mu = (0.40, 0.41, 0.40, 0.39, 0.40, 0.41, 0.42)        # falls between 1 and 3 m/s
    curve = smooth_curve(speed, mu, method=METHOD_EXACT)
    result = gradient_assessment(curve, 0.0, 10.0, 0.0)
    assert result.classification == NEGATIVE_BEYOND_NOISE
    fine = np.linspace(0.0, 10.0, 100001)                    # the model's PCHIP, densely
    assert result.worst_slope_s_m == pytest.approx(
        np.min(FrictionCurve(speed, mu).dmu_dv_at(fine)), rel=0.005)
    lo, hi = result.interval_m_s
    assert 1.0 < lo <= 1.0 + 1.0 / 8 and 3.0 - 1.0 / 8 <= hi < 3.0
    slope = np.array(curve.dmu_dv_s_m)
    grid = np.array(curve.speed_m_s)
    assert np.all(slope[(grid >= lo) & (grid <= hi)] < 0.0)


def test_the_range_is_clipped_to_the_data_and_the_worst_is_inside_it():
    rig = read_rig_csv(RIG / "good-lining.csv")
    curve = smooth_curve(rig.speed_m_s, rig.mu)
    result = gradient_assessment(curve, 2.0, 50.0, 0.0)
    assert result.range_m_s == (2.0, 20.0)
    assert 2.0 <= result.worst_speed_m_s <= 20.0
    assert result.interval_m_s[0] >= 2.0 and result.interval_m_s[1] <= 20.0
    narrow = gradient_assessment(curve, 2.0, 2.0, 0.0)
    wide = gradient_assessment(curve, 0.0, 20.0, 0.0)
    assert narrow.critical_value < wide.critical_value     # fewer speeds looked at


def test_range_and_confidence_errors():
    grid = np.array([0.0, 1.0, 2.0])
    assert list(range_indices(grid, 0.5, 2.0)) == [1, 2]
    assert list(range_indices(grid, 1.3, 1.45)) == [1]      # none inside: the nearest
    with pytest.raises(ValueError, match="empty speed range"):
        range_indices(grid, 2.0, 1.0)
    curve = smooth_curve((0.0, 1.0), (0.4, 0.4), method=METHOD_EXACT)
    with pytest.raises(ValueError, match="confidence"):
        gradient_assessment(curve, 0.0, 1.0, 0.0, confidence=1.0)


def test_mean_gradient_of_an_exact_law_is_its_slope_with_no_error():
    law = FrictionCurve.linear(0.43, -0.004)
    curve = smooth_curve(law.speed_m_s, law.mu, method=METHOD_EXACT)
    assert mean_slope(curve, 0.0, 17.0) == (pytest.approx(-0.004, rel=1e-12), 0.0)
    result = mean_gradient_assessment(curve, 0.0, 17.0, 0.0)
    assert result.classification == NEGATIVE_BEYOND_NOISE
    assert result.mu_rise_needed == pytest.approx(0.004 * 17.0, rel=1e-9)


def test_mean_slope_is_the_secant_and_its_error_the_spread_over_replicates():
    speed = np.array(_generator()["RIG_SPEEDS_M_S"])
    clean = 0.40 + 0.002 * speed - 0.00005 * speed ** 2        # reproduced exactly
    exact_secant = 0.002 - 0.00005 * 17.0                      # (mu(17) - mu(0)) / 17
    assert mean_slope(smooth_curve(speed, clean), 0.0, 17.0)[0] == pytest.approx(
        exact_secant, abs=1e-12)
    pairs = [mean_slope(smooth_curve(speed, clean + np.random.default_rng(s).normal(
        0, 0.002, speed.size)), 0.0, 17.0) for s in range(300)]
    estimates, errors = np.array(pairs).T
    assert np.mean(estimates) == pytest.approx(exact_secant, abs=3 * np.std(estimates) / 17)
    assert np.mean(errors) == pytest.approx(np.std(estimates, ddof=1), rel=0.12)
    point = smooth_curve(speed, clean + 0.001 * np.sin(speed))
    at = point.speed_m_s.index(5.0)
    # a 1e-4 m/s secant against the grid's second-order differences (0.1 m/s steps)
    assert mean_slope(point, 5.0, 5.0) == pytest.approx(
        (point.dmu_dv_s_m[at], point.dmu_dv_se_s_m[at]), rel=0.03)


def test_mean_gradient_judgement_of_issue_11s_linings():
    good = mean_gradient_assessment(_curve_of("good-lining.csv"), 0.0, 17.0, 0.0)
    bad = mean_gradient_assessment(_curve_of("negative-lining.csv"), 0.0, 17.0, 0.0)
    assert good.classification == HOLDS and good.worst_slope_s_m == pytest.approx(0.0025,
                                                                                  abs=0.0005)
    assert bad.classification == NEGATIVE_BEYOND_NOISE
    assert bad.slope_bound_s_m < 0.0 and bad.interval_m_s == (0.0, 17.0)


def test_mean_gradient_false_alarms_at_the_limit_are_the_stated_rate():
    speed = np.array(_generator()["RIG_SPEEDS_M_S"])
    replicates = 400
    calls = sum(mean_gradient_assessment(
        smooth_curve(speed, 0.40 + np.random.default_rng(seed).normal(0, 0.002, speed.size)),
        0.0, 17.0, 0.0).classification == NEGATIVE_BEYOND_NOISE for seed in range(replicates))
    assert abs(calls / replicates - 0.1) <= 3 * math.sqrt(0.09 / replicates)
