"""The compiled objective of the fit's refine, and the refine's guarded comparisons.

Oracles: the numpy objective ``scan.projected_rss`` (BLAS projection, shares no code with
the kernel) for the kernel's values, and scipy's own bounded Nelder-Mead
(``scipy.optimize.minimize``) on the numpy objective for the refine's end point, which must be
the same bit for bit: the compiled objective may only decide comparisons, never move the path.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from clutch_judder.scoring import fit, oscillation_kernel
from clutch_judder.scoring.fit import GUARD_MARGIN, _refine, refine_start
from clutch_judder.scoring.optimize import GuardedObjective
from clutch_judder.scoring.scan import projected_rss, trend_basis


def _window(n_samples: int, uniform: bool, hinge: bool, seed: int, dt_s: float = 1e-3):
    """(u [s], q, y_perp, duration [s]) of a synthetic take-up window: a curved ramp, a
    growing 7.3 Hz oscillation and noise; a lock-up corner inside it when ``hinge``."""
    rng = np.random.default_rng(seed)
    if uniform:
        t = 2.0 + np.arange(n_samples) * dt_s
    else:
        t = 2.0 + np.sort(rng.uniform(0.0, n_samples * dt_s, n_samples))
    lockup_s = t[int(0.9 * n_samples)] if hinge else None
    keep, trend = trend_basis(t, lockup_s, None, 5.0)
    t = t[keep]
    u = t - 0.5 * (t[0] + t[-1])
    corner = np.where(t > lockup_s, t - lockup_s, 0.0) if hinge else 0.0
    y = (0.3 * u**2 + corner + 0.1 * np.exp(1.5 * u) * np.sin(2 * np.pi * 7.3 * t + 0.4)
         + 0.01 * rng.standard_normal(t.size))
    q, _ = np.linalg.qr(trend)
    q = np.ascontiguousarray(q)
    return u, q, y - q @ (q.T @ y), float(t[-1] - t[0])


WINDOWS = [(330, True, False, 1), (1100, True, False, 2), (2100, True, True, 3),
           (700, False, True, 4), (5000, True, False, 5)]


@pytest.mark.parametrize("n_samples, uniform, hinge, seed", WINDOWS)
def test_kernel_equals_the_numpy_objective_far_inside_the_guard_margin(n_samples, uniform,
                                                                       hinge, seed):
    u, q, y_perp, _ = _window(n_samples, uniform, hinge, seed)
    yy = float(y_perp @ y_perp)
    q_y = q.T @ y_perp
    step_s = oscillation_kernel.recurrence_step_s(u, 2.0 * np.pi * 20.0 + 8.0)
    assert (step_s > 0.0) == uniform          # the recurrence on uniform samples only
    worst = {step_s: 0.0, 0.0: 0.0}
    for f_hz in np.linspace(5.0, 20.0, 31):
        for sigma_1_s in np.linspace(-8.0, 8.0, 9):
            exact = projected_rss(u, q, y_perp, f_hz, sigma_1_s, yy)
            for step in worst:
                fast = oscillation_kernel.projected_rss(u, q, y_perp, q_y, f_hz, sigma_1_s, yy,
                                                        step)
                worst[step] = max(worst[step], abs(fast - exact) / yy)
    assert max(worst.values()) < 0.1 * GUARD_MARGIN   # 10x margin over both errors' sum
    assert min(worst.values()) > 0.0          # another summation order: not the same bits


def test_recurrence_follows_a_grid_with_rounding_offsets():
    # Samples a last-bits jitter off the uniform grid (as times like 2.0 + i * 1e-3 are):
    # the recurrence's first-order correction keeps the objective on the direct evaluation.
    rng = np.random.default_rng(7)
    u, q, y_perp, _ = _window(1500, True, False, 7)
    u = u + rng.uniform(-1.0, 1.0, u.size) * 4e-15
    yy, q_y = float(y_perp @ y_perp), q.T @ y_perp
    step_s = oscillation_kernel.recurrence_step_s(u, 2.0 * np.pi * 20.0 + 8.0)
    assert step_s > 0.0
    for f_hz, sigma_1_s in [(5.0, -8.0), (12.3, 0.0), (20.0, 8.0)]:
        direct = oscillation_kernel.projected_rss(u, q, y_perp, q_y, f_hz, sigma_1_s, yy, 0.0)
        rotated = oscillation_kernel.projected_rss(u, q, y_perp, q_y, f_hz, sigma_1_s, yy,
                                                   step_s)
        assert abs(rotated - direct) < 0.1 * GUARD_MARGIN * yy


def _scipy_refine(u, q, y_perp, f0_hz, sigma0_1_s, band_hz, sigma_max_1_s, duration_s):
    """The refine as it was before the transcription: scipy's minimize on the numpy
    objective, same bounds, start simplex and tolerances (bench/bench_scoring.py's copy)."""
    scale = float(y_perp @ y_perp)

    def objective(x):
        return projected_rss(u, q, y_perp, x[0] / duration_s, x[1] / duration_s) / scale

    simplex, lower, upper = refine_start(f0_hz, sigma0_1_s, band_hz, sigma_max_1_s,
                                         duration_s)
    x0 = simplex[0]
    bounds = list(zip(lower, upper))
    result = minimize(objective, x0, method="Nelder-Mead", bounds=bounds,
                      options={"initial_simplex": simplex, "xatol": 1e-5, "fatol": 1e-11,
                               "maxiter": 400})
    return float(result.x[0] / duration_s), float(result.x[1] / duration_s)


@pytest.mark.parametrize("n_samples, uniform, hinge, seed", WINDOWS)
@pytest.mark.parametrize("f0_hz, sigma0_1_s", [(7.0, 0.5), (5.0, -6.0), (19.5, 3.0)])
def test_refine_ends_where_scipy_nelder_mead_ends_bit_for_bit(n_samples, uniform, hinge, seed,
                                                              f0_hz, sigma0_1_s):
    u, q, y_perp, duration_s = _window(n_samples, uniform, hinge, seed)
    sigma_max_1_s = 6.0 / duration_s
    args = (u, q, y_perp, f0_hz, sigma0_1_s * sigma_max_1_s / 6.0, (5.0, 20.0),
            sigma_max_1_s, duration_s)
    assert _refine(*args) == _scipy_refine(*args)


def test_guard_decides_close_comparisons_by_the_exact_objective():
    # A fast objective off by up to half the margin, in the direction that flips close calls.
    exact_values = {(0.0,): 1.0, (1.0,): 1.0 + 0.4 * GUARD_MARGIN, (2.0,): 1.0 + 5 * GUARD_MARGIN}
    calls = []

    def exact(x):
        calls.append(tuple(x))
        return exact_values[tuple(x)]

    def fast(x):
        return exact_values[tuple(x)] - (0.45 * GUARD_MARGIN if x[0] == 1.0 else 0.0)

    g = GuardedObjective(fast, exact, GUARD_MARGIN)
    a, b, c = [0.0], [1.0], [2.0]
    assert fast(b) < fast(a) and g.less(a, g(a), b, g(b))       # exact: 1.0 < 1.0 + 0.4 m
    assert g.less(a, g(a), c, g(c)) and calls.count((2.0,)) == 0  # far apart: fast decides
    assert g.order([b, a, c], [g(b), g(a), g(c)]) == [1, 0, 2]
    assert g.within(a, g(a), b, g(b), 0.0) is False
    assert calls.count((1.0,)) == 1                              # each exact value once


def test_fit_results_do_not_depend_on_the_guard(monkeypatch):
    # With the margin at infinity every comparison goes to the numpy objective.
    t = np.arange(0.0, 1.2, 1e-3)
    y = 0.5 * t**2 + 0.05 * np.exp(0.8 * t) * np.sin(2 * np.pi * 8.1 * t + 0.3)
    guarded = fit.fit_oscillation(t, y)
    monkeypatch.setattr(fit, "GUARD_MARGIN", np.inf)
    assert fit.fit_oscillation(t, y) == guarded
