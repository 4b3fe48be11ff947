"""Smoothing measured mu-v points: the estimator against independent fits, its bands'
coverage over seeded replicates, the scatter from repeats and residuals, exact tables."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from clutch_judder.inputs.rigcsv import read_rig_csv
from clutch_judder.materials.smoothing import (DEFAULT_SPAN, METHOD_EXACT, SPAN_CV, choose_span,
                                               curve_slope_weights, equivalent_kernels,
                                               kernel_halfwidths, loo_cv_score, repeat_scatter,
                                               simultaneous_critical_value, smooth_curve,
                                               t_quantile)
from clutch_judder.materials.toml_file import load_material
from clutch_judder.model.friction import FrictionCurve

REPO = Path(__file__).resolve().parents[2]
RIG_SPEEDS = np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0,
                       8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0])
REPLICATES = 200
COVERAGE = 0.9
# 3 binomial standard deviations of a coverage estimated from 200 replicates.
MARGIN = 3.0 * math.sqrt(COVERAGE * (1 - COVERAGE) / REPLICATES)


def gentle(v):
    """A smooth rising lining [-] and its slope [s/m]: 0.38 + 0.03 (1 - exp(-v / 8 m/s))."""
    return 0.38 + 0.03 * (1.0 - np.exp(-v / 8.0)), 0.03 / 8.0 * np.exp(-v / 8.0)


def test_kernels_equal_an_independent_weighted_quadratic_fit():
    rng = np.random.default_rng(1)
    speed = np.sort(rng.uniform(0.0, 10.0, 30))
    mu = 0.4 + 0.01 * np.sin(speed) + rng.normal(0, 0.002, speed.size)
    at = np.array([0.0, 2.5, 7.1, 10.0])
    h = kernel_halfwidths(np.unique(speed), at, 0.4)
    l0, l1 = equivalent_kernels(speed, at, h)
    for row, (v0, h0) in enumerate(zip(at, h)):
        w = np.clip(1 - np.abs((speed - v0) / h0) ** 3, 0, None) ** 3
        coef = np.polyfit(speed - v0, mu, 2, w=np.sqrt(w))   # numpy weights multiply residuals
        assert l0[row] @ mu == pytest.approx(coef[2], abs=1e-12)
        assert l1[row] @ mu == pytest.approx(coef[1], abs=1e-10)


@pytest.mark.parametrize("span", [0.3, DEFAULT_SPAN, 1.0, 3.0])
def test_a_quadratic_is_reproduced_exactly(span):
    speed = np.repeat(np.linspace(0.0, 20.0, 11), 2)
    mu = 0.40 + 0.002 * speed - 0.0001 * speed ** 2
    curve = smooth_curve(speed, mu, bandwidth=span)
    grid = np.array(curve.speed_m_s)
    assert np.allclose(curve.mu, 0.40 + 0.002 * grid - 0.0001 * grid ** 2, atol=1e-12)
    assert np.allclose(curve.dmu_dv_s_m, 0.002 - 0.0002 * grid, atol=1e-11)


def test_the_leave_one_out_shortcut_equals_refitting_without_the_point():
    rng = np.random.default_rng(2)
    speed = RIG_SPEEDS
    mu = gentle(speed)[0] + rng.normal(0, 0.002, speed.size)
    h = kernel_halfwidths(np.unique(speed), speed, DEFAULT_SPAN)
    squared = []
    for i in range(speed.size):
        keep = np.arange(speed.size) != i
        l0, _ = equivalent_kernels(speed[keep], speed[i:i + 1], h[i:i + 1])
        squared.append((mu[i] - l0[0] @ mu[keep]) ** 2)
    assert loo_cv_score(speed, mu, DEFAULT_SPAN) == pytest.approx(np.mean(squared), rel=1e-9)


def _coverage(speed: np.ndarray, speeds_checked) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fraction of replicates whose 90 % pointwise bands hold the true mu and slope."""
    hits_mu, hits_slope = [], []
    for seed in range(REPLICATES):
        noisy = gentle(speed)[0] + np.random.default_rng(seed).normal(0, 0.002, speed.size)
        curve = smooth_curve(speed, noisy)
        band = curve.pointwise_band(COVERAGE)
        grid = np.array(curve.speed_m_s)
        true_mu, true_slope = gentle(grid)
        hits_mu.append((band["mu_lo"] <= true_mu) & (true_mu <= band["mu_hi"]))
        hits_slope.append((band["slope_lo"] <= true_slope) & (true_slope <= band["slope_hi"]))
    where = [int(np.argmin(np.abs(grid - v))) for v in speeds_checked]
    return np.mean(hits_mu, axis=0), np.mean(hits_slope, axis=0), np.array(where)


@pytest.mark.parametrize("design", ["up-down sweep (repeats)", "41 speeds (residuals)"])
def test_bands_cover_the_true_curve_and_slope_at_the_stated_rate(design):
    if design.startswith("up-down"):
        speed = np.concatenate([np.linspace(0, 20, 21), np.linspace(20, 0, 21)])
    else:
        speed = np.linspace(0, 20, 41)
    mu_cover, slope_cover, where = _coverage(speed, (2.0, 5.0, 10.0, 15.0))
    assert abs(mu_cover.mean() - COVERAGE) <= MARGIN
    assert abs(slope_cover.mean() - COVERAGE) <= MARGIN
    assert np.all(np.abs(mu_cover[where] - COVERAGE) <= MARGIN), mu_cover[where]
    assert np.all(np.abs(slope_cover[where] - COVERAGE) <= MARGIN), slope_cover[where]


def test_sigma_from_repeats_within_15_percent():
    speed = np.repeat(RIG_SPEEDS, 5)                  # 5 passes: 84 degrees of freedom
    estimates = []
    for seed in range(REPLICATES):
        noisy = gentle(speed)[0] + np.random.default_rng(seed).normal(0, 0.002, speed.size)
        curve = smooth_curve(speed, noisy)
        assert (curve.sigma_source, curve.sigma_dof) == ("repeats", 84.0)
        estimates.append(curve.sigma_mu)
    ratio = np.array(estimates) / 0.002
    assert abs(np.mean(ratio) - 1.0) < 0.03
    # chi-square with 84 dof: P(|s/sigma - 1| > 0.15) is about 0.05
    assert np.mean(np.abs(ratio - 1.0) <= 0.15) >= 0.88


def test_repeat_scatter_is_the_pooled_within_speed_deviation():
    speed = np.array([1.0, 1.0, 2.0, 2.0, 2.0, 3.0])
    mu = np.array([0.40, 0.42, 0.41, 0.44, 0.47, 0.5])
    sigma, dof = repeat_scatter(speed, mu)
    # (0.01^2 + 0.01^2 + 0.03^2 + 0 + 0.03^2) / (6 - 3)
    assert dof == 3 and sigma == pytest.approx(math.sqrt(0.0020 / 3), rel=1e-12)
    assert math.isnan(repeat_scatter(np.array([1.0, 2.0]), np.array([0.4, 0.4]))[0])


def test_sigma_from_residuals_without_repeats():
    speed = np.linspace(0, 20, 41)
    estimates = [smooth_curve(speed, gentle(speed)[0] + np.random.default_rng(s).normal(
        0, 0.002, speed.size)).sigma_mu for s in range(REPLICATES)]
    assert abs(np.mean(estimates) / 0.002 - 1.0) < 0.05


def test_smoothing_is_deterministic_and_does_not_depend_on_point_order():
    rng = np.random.default_rng(3)
    mu = gentle(RIG_SPEEDS)[0] + rng.normal(0, 0.002, RIG_SPEEDS.size)
    first, again = smooth_curve(RIG_SPEEDS, mu), smooth_curve(RIG_SPEEDS, mu)
    assert first == again
    order = rng.permutation(RIG_SPEEDS.size)
    shuffled = smooth_curve(RIG_SPEEDS[order], mu[order])
    assert np.allclose(shuffled.mu, first.mu, atol=1e-14)
    assert np.allclose(shuffled.dmu_dv_se_s_m, first.dmu_dv_se_s_m, atol=1e-14)


def test_the_grid_spans_the_data_and_holds_every_measured_speed():
    curve = smooth_curve(RIG_SPEEDS[::-1], gentle(RIG_SPEEDS[::-1])[0])
    assert set(RIG_SPEEDS) <= set(curve.speed_m_s)
    assert np.all(np.diff(curve.speed_m_s) > 0)
    assert curve.raw_speed_m_s == tuple(RIG_SPEEDS[::-1])
    assert curve.friction_curve().speed_m_s == curve.speed_m_s


@pytest.mark.parametrize("name", ["good-lining.csv", "negative-lining.csv"])
def test_the_model_sees_the_slope_that_is_judged(name):
    """The PCHIP the model builds through the grid has the smoother's slope, at the grid
    speeds and between them, to a small fraction of its standard error."""
    rig = read_rig_csv(REPO / "tests" / "data" / "rig" / name)
    curve = smooth_curve(rig.speed_m_s, rig.mu)
    grid = np.array(curve.speed_m_s)
    assert np.all(np.diff(grid) >= 1e-6)                   # a valid material table
    fine = np.linspace(grid[0], grid[-1], 40001)
    model = curve.friction_curve().dmu_dv_at(fine)
    judged = np.interp(fine, grid, curve.dmu_dv_s_m)
    se = np.interp(fine, grid, curve.dmu_dv_se_s_m)
    assert np.max(np.abs(model - judged) / se) < 0.5
    assert np.allclose(curve.friction_curve().mu_at(grid), curve.mu, rtol=0, atol=1e-15)


def test_cross_validation_prefers_wide_windows_on_a_line_and_narrow_ones_on_a_dip():
    speed = np.linspace(0, 20, 41)
    noise = np.random.default_rng(4).normal(0, 0.002, speed.size)
    line = 0.40 + 0.0025 * speed + noise
    dip = 0.40 + 0.0025 * speed - 0.03 * np.exp(-((speed - 5.0) / 1.0) ** 2) + noise
    assert choose_span(speed, line) >= 1.0
    assert choose_span(speed, dip) < 0.5
    assert smooth_curve(speed, dip, bandwidth=SPAN_CV).span_rule == "leave-one-out CV"


def test_simultaneous_critical_value_limits():
    assert simultaneous_critical_value(0.0, 12.0, 0.9) == pytest.approx(t_quantile(0.9, 12.0))
    values = [simultaneous_critical_value(k, math.inf, 0.9) for k in (0.5, 2.0, 8.0, 32.0)]
    assert all(b > a for a, b in zip(values, values[1:]))
    assert values[0] > t_quantile(0.9, math.inf)


def test_tube_formula_against_monte_carlo_of_the_slope_process():
    """P(min_v z(v) < -c) for z = l e / ||l||, e ~ N(0, I) (l: slope weights): 10 %."""
    speed = RIG_SPEEDS
    curve = smooth_curve(speed, gentle(speed)[0] + 1e-4 * np.sin(7 * speed))
    grid = np.array(curve.speed_m_s)
    l0, _ = equivalent_kernels(speed, grid, np.array(curve.window_m_s))
    l1 = curve_slope_weights(l0, grid)
    assert np.allclose(l1 @ curve.raw_mu, curve.dmu_dv_s_m, atol=1e-14)
    unit = l1 / np.linalg.norm(l1, axis=1, keepdims=True)
    c = simultaneous_critical_value(curve.slope_path[-1], math.inf, 0.9)
    draws = np.random.default_rng(5).normal(size=(speed.size, 4000))
    exceed = np.mean((unit @ draws).min(axis=0) < -c)
    assert abs(exceed - 0.1) <= 3 * math.sqrt(0.09 / 4000) + 0.01    # + chord error of kappa0


def test_exact_tables_pass_through_unchanged():
    for path in sorted((REPO / "materials").glob("*.toml")):
        material = load_material(path)
        curve = smooth_curve(material.speed_m_s, material.mu, method=METHOD_EXACT)
        knots = [curve.speed_m_s.index(v) for v in material.speed_m_s]
        assert [curve.mu[i] for i in knots] == list(material.mu), path.name
        assert curve.friction_curve() == FrictionCurve(material.speed_m_s, material.mu)
        model = material.curve()
        assert np.allclose(curve.dmu_dv_s_m, model.dmu_dv_at(np.array(curve.speed_m_s)),
                           rtol=0, atol=0)
        assert set(curve.mu_se) == {0.0} and curve.sigma_source == "exact"


@pytest.mark.parametrize("args, kwargs, message", [
    (([0, 1, 2, 3], [0.4] * 4), {}, "at least 5 distinct speeds"),
    (([0, 1, 1, 2, 2, 3, 3], [0.4] * 7), {}, "at least 5 distinct speeds"),
    ((np.arange(2001.0) / 100, [0.4] * 2001), {}, "at most 2000 points"),
    ((RIG_SPEEDS, [0.4] * 21), {"bandwidth": 0.0}, "positive span"),
    ((RIG_SPEEDS, [0.4] * 21), {"bandwidth": "gcv"}, "positive span"),
    ((RIG_SPEEDS, [0.4] * 21), {"method": "spline"}, "unknown smoothing method"),
    ((RIG_SPEEDS, [0.4] * 20), {}, "same length"),
    ((RIG_SPEEDS, [math.nan] + [0.4] * 20), {}, "finite"),
    ((-RIG_SPEEDS[::-1], [0.4] * 21), {}, "negative"),
    (([0.0, 2.0, 1.0], [0.4] * 3), {"method": METHOD_EXACT}, "strictly increasing"),
])
def test_bad_points_are_refused(args, kwargs, message):
    with pytest.raises(ValueError, match=message):
        smooth_curve(*args, **kwargs)
