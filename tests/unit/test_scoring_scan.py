"""The grid scan of the oscillation fit against its definition, node by node.

``scan._scan`` folds each sum over the samples onto half the window when the sampling is
symmetric about the middle (cos even, sin odd). Oracle: the residual reduction of each node
computed directly, by projecting the two sinusoid columns off the trend and solving the 2x2
normal equations (``projected_rss``), which shares no code with the scan.
"""

from __future__ import annotations

import numpy as np
import pytest

from clutch_judder.scoring import oscillation_kernel, scan
from clutch_judder.scoring.scan import _scan, _symmetric, best_node, projected_rss, trend_basis


def _window(n_samples: int, uniform: bool):
    rng = np.random.default_rng(n_samples)
    if uniform:
        t = 2.0 + np.arange(n_samples) * 1e-3
    else:
        t = 2.0 + np.sort(rng.uniform(0.0, n_samples * 1e-3, n_samples))
    lockup_s = t[int(0.9 * n_samples)]
    keep, trend = trend_basis(t, lockup_s, None, 5.0)
    t = t[keep]
    u = t - 0.5 * (t[0] + t[-1])
    y = (0.3 * u**2 + np.where(t > lockup_s, t - lockup_s, 0.0)
         + 0.1 * np.exp(1.5 * u) * np.sin(2 * np.pi * 7.3 * t + 0.4)
         + 0.01 * rng.standard_normal(t.size))
    q, _ = np.linalg.qr(trend)
    return u, q, y - q @ (q.T @ y)


@pytest.mark.parametrize("n_samples, uniform", [(800, True), (801, True), (700, False)])
def test_scan_equals_the_direct_residual_reduction_at_every_node(n_samples, uniform):
    u, q, y_perp = _window(n_samples, uniform)
    assert _symmetric(u) == uniform           # both code paths are exercised
    freqs_hz = np.linspace(5.0, 20.0, 23)
    sigmas_1_s = np.linspace(-6.0, 6.0, 5)
    reduction = _scan(u, q, y_perp, freqs_hz, sigmas_1_s)
    yy = float(y_perp @ y_perp)
    direct = np.array([[yy - projected_rss(u, q, y_perp, f, s) for f in freqs_hz]
                       for s in sigmas_1_s])
    np.testing.assert_allclose(reduction, direct, rtol=1e-9, atol=1e-12 * yy)
    i_sigma, i_f = np.unravel_index(np.argmax(reduction), reduction.shape)
    assert (i_sigma, i_f) == np.unravel_index(np.argmax(direct), direct.shape)


def test_scan_of_a_second_signal_on_the_same_window_equals_a_fresh_scan():
    u, q, y_perp = _window(900, True)
    other = np.cos(40.0 * u) * np.exp(-u)
    other = other - q @ (q.T @ other)
    freqs_hz, sigmas_1_s = np.linspace(5.0, 20.0, 17), np.linspace(-4.0, 4.0, 5)
    scan._SCAN_CACHE.clear()
    fresh = _scan(u, q, other, freqs_hz, sigmas_1_s)
    _scan(u, q, y_perp, freqs_hz, sigmas_1_s)                  # the window is now cached
    assert np.array_equal(_scan(u, q, other, freqs_hz, sigmas_1_s), fresh)
    u2, q2, y2 = _window(901, True)                             # another window is recomputed
    scan._SCAN_CACHE.clear()
    fresh2 = _scan(u2, q2, y2, freqs_hz, sigmas_1_s)
    _scan(u, q, other, freqs_hz, sigmas_1_s)
    assert np.array_equal(_scan(u2, q2, y2, freqs_hz, sigmas_1_s), fresh2)


@pytest.mark.parametrize("n_samples, uniform", [(800, True), (801, True), (700, False)])
def test_scan_with_the_recurrence_trig_is_the_exact_scan_to_rounding(n_samples, uniform):
    u, q, y_perp = _window(n_samples, uniform)
    freqs_hz = np.arange(5.0, 20.0 + 1e-12, 1.0 / (6 * (u[-1] - u[0])))
    sigmas_1_s = np.linspace(-6.0, 6.0, 13)
    scan._SCAN_CACHE.clear()
    exact = _scan(u, q, y_perp, freqs_hz, sigmas_1_s, exact_trig=True)
    fast = _scan(u, q, y_perp, freqs_hz, sigmas_1_s, exact_trig=False)
    assert np.array_equal(np.isfinite(fast), np.isfinite(exact))
    finite = np.isfinite(exact)
    deviation = np.max(np.abs(fast[finite] - exact[finite])) / np.max(exact)
    assert deviation < 1e-3 * scan.SCAN_LEAD         # the lead's margin holds 1000x over
    assert (deviation > 0.0) == uniform      # non-uniform windows keep libm's trig
    best = best_node(u, q, y_perp, freqs_hz, sigmas_1_s)
    assert best == np.unravel_index(np.argmax(exact), exact.shape)


def test_trig_table_follows_libm_on_a_jittered_grid():
    rng = np.random.default_rng(3)
    u = (np.arange(1001) - 500) * 1e-3 + rng.uniform(-1.0, 1.0, 1001) * 2e-15
    freqs_hz = np.linspace(5.0, 20.0, 37)
    step_s = oscillation_kernel.recurrence_step_s(u, 2.0 * np.pi * 20.0)
    assert step_s > 0.0
    cos_t, sin_t = oscillation_kernel.trig_table(freqs_hz, u, step_s)
    phase = 2.0 * np.pi * freqs_hz[:, None] * u[None, :]
    assert np.max(np.abs(cos_t - np.cos(phase))) < 1e-13
    assert np.max(np.abs(sin_t - np.sin(phase))) < 1e-13


def test_best_node_falls_back_to_the_exact_scan_on_a_close_lead(monkeypatch):
    u, q, y_perp = _window(800, True)
    freqs_hz, sigmas_1_s = np.linspace(5.0, 20.0, 41), np.linspace(-6.0, 6.0, 7)
    calls = []

    def spy(*args, exact_trig=True):
        calls.append(exact_trig)
        return _scan(*args, exact_trig=exact_trig)

    monkeypatch.setattr(scan, "_scan", spy)
    monkeypatch.setattr(scan, "SCAN_LEAD", np.inf)       # every lead is too close
    best = best_node(u, q, y_perp, freqs_hz, sigmas_1_s)
    assert calls == [False, True]
    exact = _scan(u, q, y_perp, freqs_hz, sigmas_1_s)
    assert best == np.unravel_index(np.argmax(exact), exact.shape)
