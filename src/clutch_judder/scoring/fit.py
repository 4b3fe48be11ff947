"""Scoring of one take-up: oscillation in the judder band, its growth, and the verdict.

What is measured, and why not with an FFT
-----------------------------------------
The slip window of a take-up (first transmitted torque to lock-up) is short: 0.3-1.5 s, a few
cycles of the ~7 Hz judder mode. The vehicle acceleration in it is a steep engagement ramp,
often ending in a sharp corner at lock-up, plus the judder oscillation, which may grow
(self-excited, negative friction gradient) or decay (the transient excited at contact). A
spectrum of that window peaks at the bottom of the band from the ramp and the corner, not at the
mode, and its resolution (~1/T) is poor for a few cycles. So the oscillation is *fitted*:

    y(t) = trend(t) + A exp(sigma (t - t_mid)) sin(2 pi f t + phi) + noise

by least squares over the whole window (variable projection):

* ``trend`` is a Legendre polynomial in the window's normalised time. Its degree grows with
  the window: ``d = floor(2 n) - 1`` for a window of n cycles of the band's low edge, clipped
  to 3..8. A sine over n cycles has 2n extrema and a degree-d polynomial at most d - 1, so from
  2 cycles on no more than about half of a low-edge sine (worst phase) lies in the trend's
  span, while the higher degree follows curved engagement ramps (exponential, square-root,
  S-shaped) that a cubic leaves as a slow residual which leaks into the sinusoid. Below 2
  cycles the cubic is kept although it overlaps a 5 Hz sine more (0.9 at 1.5 cycles): a lower
  degree misfits real ramps by more than it gains. The trend and sinusoid are estimated
  jointly, so overlap widens the uncertainty; it biases the amplitude only through trend
  misfit. A spline with knots closer than one period of the *low* edge would absorb a 5 Hz
  oscillation, which is why a polynomial was chosen. Known limit: an S-shaped ramp that rises
  within a window of under ~2.5 low-edge cycles cannot be told from a partial 5 Hz wave; such
  fits usually end on the band's low edge and say so in ``reason``.
* Lock-up corner: when the lock-up time is known and lies inside the window, the trend gets a
  *hinge* there, a step and a slope change ``H(t - t_lock)`` and ``(t - t_lock)_+``. The
  post-lock-up samples then take their own straight line, so a corner (or a step-corner) is
  modelled exactly instead of leaking into the sinusoid; this is preferred to trimming a guard
  interval because it keeps every sample before lock-up. Fewer than ``MIN_HINGE_SAMPLES``
  samples after lock-up cannot carry a hinge and are dropped (they are the corner itself). A
  window that ends exactly at lock-up (as ``takeup_window`` gives) has no corner inside.
* For each (f, sigma) the model is linear in the trend coefficients and the sin/cos amplitudes.
  The residual reduction of the sinusoid after projecting out the trend is evaluated on a grid
  (f over the band in steps of 1/(6T), sigma over +-``max_log_envelope_change``/T) with a handful
  of matrix products, and the best node is refined by a bounded Nelder-Mead search (scipy's,
  transcribed). Both take their cheap compiled twin (``oscillation_kernel``: trig by a rotation
  recurrence, sums in sample order) wherever its last-bit differences cannot change the
  outcome, and the numpy computation where they could: the grid's best node and every
  comparison of the search are the numpy computation's, bit for bit. A 1 s window at 1 kHz
  takes ~5 ms with single-threaded BLAS (multi-threaded OpenBLAS on a busy machine can be
  several times slower: set OPENBLAS_NUM_THREADS=1 in worker processes).

Definitions of the reported quantities
--------------------------------------
* ``amplitude``: the true oscillation amplitude A (half peak-to-peak of the fitted sinusoid) at
  the window's middle ``t_mid``, in the signal's unit. ``amplitude_rms = A / sqrt(2)`` is the RMS
  of a steady sine of that amplitude.
* ``amplitude_start`` / ``amplitude_end``: the fitted envelope ``A exp(sigma (t - t_mid))`` at the
  window's first and last sample.
* ``growth_rate_1_s``: sigma [1/s]; > 0 growing (self-excited), < 0 decaying. For a linear mode
  ``sigma = -zeta omega_n``.
* ``phase_rad``: phi of ``sin(2 pi f t + phi)`` with t on the caller's time axis.
* ``n_cycles``: window duration times the fitted frequency.
* ``contact_transient_amplitude``: the mean oscillation envelope over the first period of the
  window, from a refit whose envelope is a sum of exponentials (the fit's rate and, from 3
  cycles on, rates spanning the growth-rate bounds). It does not assume one exponential, so a
  large contact transient followed by late self-excited growth shows up as a large start
  amplitude beside a positive growth rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clutch_judder.scoring import oscillation_kernel
from clutch_judder.scoring.optimize import GuardedObjective, nelder_mead
from clutch_judder.scoring.scan import (FREQ_STEPS_PER_RESOLUTION, SIGMA_GRID_POINTS, best_node,
                                        check_window, projected_rss, sinusoid_columns,
                                        window_basis)

ENVELOPE_BASIS_MIN_CYCLES = 3.0  # contact transient: richer envelope from 3 cycles on


@dataclass(frozen=True)
class OscillationFit:
    """A fitted exponentially modulated sinusoid (definitions in the module docstring).

    Amplitudes are in the fitted signal's unit; NaN when ``ok`` is False.
    ``reason`` is empty for a clean fit, says why when ``ok`` is False, and notes a fit that
    ended on the band edge or the growth-rate bound (``ok`` stays True then).
    ``amplitude_rms`` is amplitude / sqrt(2); ``n_trend_terms`` counts the trend's columns
    (polynomial degree + 1, plus 2 with a lock-up hinge).
    """

    frequency_hz: float
    amplitude: float
    growth_rate_1_s: float
    phase_rad: float
    amplitude_start: float
    amplitude_end: float
    residual_rms: float
    n_cycles: float
    ok: bool
    reason: str
    amplitude_rms: float = math.nan
    n_trend_terms: int = 0


def _failed(reason: str) -> OscillationFit:
    nan = math.nan
    return OscillationFit(nan, nan, nan, nan, nan, nan, nan, nan, False, reason)


def _refine(u, q, y_perp, f0_hz, sigma0_1_s, band_hz, sigma_max_1_s, duration_s):
    """Bounded Nelder-Mead on (f, sigma), both scaled by the window duration.

    The search's comparisons are those of the numpy objective ``projected_rss`` (scipy's
    path bit for bit); most are decided by the compiled objective ``oscillation_kernel``
    (``GuardedObjective``)."""
    scale = float(y_perp @ y_perp)
    q = np.ascontiguousarray(q)
    q_y = q.T @ y_perp
    sample_step_s = oscillation_kernel.recurrence_step_s(
        u, 2.0 * np.pi * band_hz[1] + sigma_max_1_s)

    def exact(x):
        return projected_rss(u, q, y_perp, x[0] / duration_s, x[1] / duration_s,
                             scale) / scale

    def fast(x):
        return oscillation_kernel.projected_rss(u, q, y_perp, q_y, x[0] / duration_s,
                                                x[1] / duration_s, scale, sample_step_s) / scale

    simplex, lower, upper = refine_start(f0_hz, sigma0_1_s, band_hz, sigma_max_1_s,
                                         duration_s)
    best = nelder_mead(GuardedObjective(fast, exact, GUARD_MARGIN), simplex,
                       np.array(lower), np.array(upper), xatol=1e-5, fatol=1e-11, maxiter=400)
    return float(best[0] / duration_s), float(best[1] / duration_s)


def refine_start(f0_hz, sigma0_1_s, band_hz, sigma_max_1_s, duration_s):
    """The refine's start simplex and bounds in scaled units (f T, sigma T; T the window's
    duration [s]): (3 x 2 simplex, lower, upper), the grid node (``f0_hz`` [Hz],
    ``sigma0_1_s`` [1/s]) and one grid step along each axis, kept inside the bounds."""
    bounds = [(band_hz[0] * duration_s, band_hz[1] * duration_s),
              (-sigma_max_1_s * duration_s, sigma_max_1_s * duration_s)]
    lower, upper = [b[0] for b in bounds], [b[1] for b in bounds]
    x0 = np.clip([f0_hz * duration_s, sigma0_1_s * duration_s], lower, upper)
    step_f = 1.0 / FREQ_STEPS_PER_RESOLUTION
    step_s = 2.0 * sigma_max_1_s * duration_s / (SIGMA_GRID_POINTS - 1)
    simplex = np.clip([x0, x0 + [step_f, 0.0], x0 + [0.0, step_s]], lower, upper)
    if simplex[1, 0] == simplex[0, 0]:
        simplex[1, 0] -= step_f
    if simplex[2, 1] == simplex[0, 1]:
        simplex[2, 1] -= step_s
    return simplex, lower, upper


# Margin [objective units: RSS / y_perp.y_perp, at most 1] beyond which a difference of two
# compiled objective values decides a comparison of the refine. The compiled and the numpy
# objective differ by at most 1.4e-14 (measured over 5,634 evaluations of 40 big-campaign
# runs; tests/unit/test_oscillation_kernel.py bounds it at 1e-13 on its windows), so a
# difference of fast values beyond 1e-12 has the sign the numpy values' has: 35x the worst
# measured sum of both errors. Closer comparisons go to the numpy objective.
GUARD_MARGIN = 1e-12


def _linear_fit(u, trend, f_hz, sigma_1_s, y):
    """Full linear solve at fixed (f, sigma): (trend coefficients, (a_cos, a_sin), residual)."""
    design = np.hstack([trend, sinusoid_columns(u, f_hz, sigma_1_s)])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    return coef[:-2], coef[-2:], y - design @ coef


def fit_oscillation(time_s, signal, band_hz=(5.0, 20.0), lockup_time_s=None,
                    trend_degree: int | None = None, max_log_envelope_change: float = 6.0
                    ) -> OscillationFit:
    """Fit trend + ``A exp(sigma (t - t_mid)) sin(2 pi f t + phi)`` over one window.

    Args:
        time_s: sample times [s], strictly increasing (need not be uniform).
        signal: samples, any unit (the amplitudes come out in it).
        band_hz: (low, high) search range of f [Hz].
        lockup_time_s: known lock-up time [s]; inside the window it places the trend's hinge.
        trend_degree: degree of the polynomial trend; None chooses it from the window length
            (module docstring).
        max_log_envelope_change: bound on |sigma| T, the natural log of the envelope's change
            across a window of duration T (6: a factor of ~400).

    Returns an ``OscillationFit``; a window that is too short (< 1.5 cycles of the band's low
    edge), has too few samples, too low a sample rate or non-finite values gives NaNs with
    ``ok=False`` and the reason. Never raises for such windows.
    """
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(signal, dtype=float)
    problem = check_window(t, y, band_hz)
    if problem:
        return _failed(problem)
    keep, trend, q = window_basis(t, lockup_time_s, trend_degree, band_hz[0])
    t, y = t[keep], y[keep]
    problem = check_window(t, y, band_hz)
    if problem:
        return _failed(problem + " (after dropping the samples past lock-up)")
    duration_s = t[-1] - t[0]
    t_mid_s = 0.5 * (t[0] + t[-1])
    u = t - t_mid_s
    y_perp = y - q @ (q.T @ y)
    if float(y_perp @ y_perp) <= 1e-24 * max(float(y @ y), 1e-300):
        return _fit_result(0.0, 0.0, 0.0, math.nan, 0.0, duration_s, t_mid_s, u,
                           "no oscillation: the signal is its trend", trend.shape[1])
    sigma_max_1_s = max_log_envelope_change / duration_s
    freqs_hz = np.arange(band_hz[0], band_hz[1] + 1e-12,
                         1.0 / (FREQ_STEPS_PER_RESOLUTION * duration_s))
    sigmas_1_s = np.linspace(-sigma_max_1_s, sigma_max_1_s, SIGMA_GRID_POINTS)
    i_sigma, i_f = best_node(u, q, y_perp, freqs_hz, sigmas_1_s)
    f_hz, sigma_1_s = _refine(u, q, y_perp, freqs_hz[i_f], sigmas_1_s[i_sigma], band_hz,
                              sigma_max_1_s, duration_s)
    _, (a_cos, a_sin), residual = _linear_fit(u, trend, f_hz, sigma_1_s, y)
    notes = []
    if min(abs(f_hz - band_hz[0]), abs(f_hz - band_hz[1])) < 1e-3 / duration_s:
        notes.append("frequency at band edge")
    if abs(abs(sigma_1_s) - sigma_max_1_s) < 1e-3 / duration_s:
        notes.append("growth rate at search bound")
    phase_rad = math.atan2(a_cos, a_sin) - 2.0 * math.pi * f_hz * t_mid_s
    phase_rad = math.remainder(phase_rad, 2.0 * math.pi)
    return _fit_result(f_hz, math.hypot(a_cos, a_sin), sigma_1_s, phase_rad,
                       float(np.sqrt(np.mean(residual**2))), duration_s, t_mid_s, u,
                       "; ".join(notes), trend.shape[1])


def _fit_result(f_hz, amplitude, sigma_1_s, phase_rad, residual_rms, duration_s, t_mid_s, u,
                reason, n_trend_terms) -> OscillationFit:
    return OscillationFit(
        frequency_hz=f_hz if amplitude > 0.0 else math.nan,
        amplitude=amplitude,
        growth_rate_1_s=sigma_1_s,
        phase_rad=phase_rad,
        amplitude_start=amplitude * math.exp(sigma_1_s * u[0]),
        amplitude_end=amplitude * math.exp(sigma_1_s * u[-1]),
        residual_rms=residual_rms,
        n_cycles=float(duration_s * f_hz) if amplitude > 0.0 else math.nan,
        ok=True,
        reason=reason,
        amplitude_rms=amplitude / math.sqrt(2.0),
        n_trend_terms=int(n_trend_terms),
    )


def contact_transient_amplitude(time_s, signal, fit: OscillationFit, band_hz=(5.0, 20.0),
                                lockup_time_s=None, n_periods: float = 1.0,
                                trend_degree: int | None = None,
                                max_log_envelope_change: float = 6.0) -> float:
    """Mean oscillation envelope over the first ``n_periods`` periods of the window.

    The oscillation at the fit's frequency is refitted, jointly with the trend, with an envelope
    spanned by exponentials: the fit's own rate sigma plus, on windows of at least
    ``ENVELOPE_BASIS_MIN_CYCLES`` cycles, the rates -s, 0 and +s (s the fit's growth-rate
    bound). Such an envelope can follow a decaying contact transient followed by self-excited
    growth, which one exponential cannot; shorter windows keep the single exponential (four
    envelope terms over-fit them). Returns the envelope's mean over the first periods, in the
    signal's unit; NaN if the fit is not ok or has no frequency. Pass the ``band_hz``,
    ``lockup_time_s``, ``trend_degree`` and ``max_log_envelope_change`` the fit was made with.
    """
    if not fit.ok or not np.isfinite(fit.frequency_hz):
        return math.nan
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(signal, dtype=float)
    keep, trend, _ = window_basis(t, lockup_time_s, trend_degree, band_hz[0])
    t, y = t[keep], y[keep]
    duration_s = t[-1] - t[0]
    u = t - 0.5 * (t[0] + t[-1])
    rates_1_s = [fit.growth_rate_1_s]
    if duration_s * fit.frequency_hz >= ENVELOPE_BASIS_MIN_CYCLES:
        bound_1_s = max_log_envelope_change / duration_s
        rates_1_s += [-bound_1_s, 0.0, bound_1_s]
    envelopes = np.exp(np.outer(u, rates_1_s))
    phase = 2.0 * np.pi * fit.frequency_hz * u
    design = np.hstack([trend, envelopes * np.cos(phase)[:, None],
                        envelopes * np.sin(phase)[:, None]])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    n_trend, n_env = trend.shape[1], len(rates_1_s)
    envelope = np.hypot(envelopes @ coef[n_trend:n_trend + n_env],
                        envelopes @ coef[n_trend + n_env:])
    first = t <= t[0] + n_periods / fit.frequency_hz
    return float(np.mean(envelope[first]))


def score_signals(time_s, vehicle_accel_m_s2, gearbox_speed_rpm, window,
                  band_hz=(5.0, 20.0)) -> dict:
    """Score one take-up's slip window.

    Args:
        window: (start_s, end_s, locked) from ``window.takeup_window``; when locked, end_s is the
            lock-up time and places the trend's hinge.

    Returns a dict: ``dominant_frequency_hz``, ``amplitude_m_s2`` (the envelope's mean over the
    window: what a leak-free spectrum of the window shows at the dominant frequency; the true
    amplitude of a steady sine), ``amplitude_end_m_s2`` (the envelope at the window's end, where
    a self-excited oscillation is largest), ``growth_rate_1_s``, ``transient_amplitude_m_s2``
    (first period after contact) of the vehicle acceleration; ``gearbox_frequency_hz``,
    ``gearbox_amplitude_rpm`` of the gearbox input speed; ``n_cycles``; ``fit_ok`` (of the
    vehicle-acceleration fit, the headline).
    Values are NaN (and fit_ok False) when the window cannot be scored.
    """
    start_s, end_s, locked = window
    t = np.asarray(time_s, dtype=float)
    if np.isfinite(start_s) and np.isfinite(end_s):
        inside = (t >= start_s) & (t <= end_s)
    else:
        inside = np.zeros(t.size, dtype=bool)
    lockup_s = end_s if locked else None
    tw = t[inside]
    accel = np.asarray(vehicle_accel_m_s2, dtype=float)[inside]
    gearbox = np.asarray(gearbox_speed_rpm, dtype=float)[inside]
    accel_fit = fit_oscillation(tw, accel, band_hz, lockup_s)
    gearbox_fit = fit_oscillation(tw, gearbox, band_hz, lockup_s)
    return {
        "dominant_frequency_hz": accel_fit.frequency_hz,
        "amplitude_m_s2": mean_envelope(accel_fit, tw),
        "amplitude_end_m_s2": accel_fit.amplitude_end,
        "growth_rate_1_s": accel_fit.growth_rate_1_s,
        "transient_amplitude_m_s2": contact_transient_amplitude(tw, accel, accel_fit, band_hz,
                                                                lockup_s),
        "gearbox_frequency_hz": gearbox_fit.frequency_hz,
        "gearbox_amplitude_rpm": mean_envelope(gearbox_fit, tw),
        "n_cycles": accel_fit.n_cycles,
        "fit_ok": bool(accel_fit.ok),
    }


def mean_envelope(fit: OscillationFit, time_s) -> float:
    """Mean of the fitted envelope A exp(sigma (t - t_mid)) over the window [signal unit].

    ``A sinh(x) / x`` with ``x = sigma T / 2`` for a window of length T: equal to A for a
    steady oscillation, between the start and end amplitudes for a growing or decaying one.
    """
    if not fit.ok or len(time_s) < 2:
        return math.nan
    x = 0.5 * fit.growth_rate_1_s * (float(time_s[-1]) - float(time_s[0]))
    return fit.amplitude * (math.sinh(x) / x if abs(x) > 1e-12 else 1.0)

