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

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from clutch_judder.scoring import oscillation_kernel
from clutch_judder.settings import ScoringSettings, Thresholds  # noqa: F401  (re-exported)


# Numerical settings of the fit (dimensionless; no physics here).
MIN_CYCLES_AT_BAND_LOW = 1.5   # shortest window, in periods of the band's low edge
MIN_SAMPLES = 20               # fewest samples a window may have
MIN_SAMPLES_PER_PERIOD = 2.5   # sample rate must exceed 2.5x the band's top frequency
MIN_HINGE_SAMPLES = 3          # fewest post-lock-up samples that carry a hinge
FREQ_STEPS_PER_RESOLUTION = 6  # grid step in f is 1 / (6 T)
MIN_TREND_DEGREE = 3
MAX_TREND_DEGREE = 8
SIGMA_GRID_POINTS = 13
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


@dataclass(frozen=True)
class BandSpectrum:
    """Amplitude spectrum of a detrended, Hann-windowed window (for plots, not for scoring).

    Attributes:
        frequency_hz: frequencies from 0 to min(Nyquist, 2 x band top) [Hz].
        amplitude: amplitude spectrum, scaled so a steady sine of amplitude A peaks near A.
        peak_frequency_hz, peak_amplitude: the largest in-band value (NaN if none).
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    peak_frequency_hz: float
    peak_amplitude: float


def _failed(reason: str) -> OscillationFit:
    nan = math.nan
    return OscillationFit(nan, nan, nan, nan, nan, nan, nan, nan, False, reason)


def takeup_window(time_s, friction_torque_nm, stuck, torque_threshold_nm: float = 1.0,
                  lockup_hold_s: float = 0.05) -> tuple[float, float, bool]:
    """Slip window of a take-up: (start_s, end_s, locked).

    start_s is the first time |friction torque| exceeds ``torque_threshold_nm`` [N m] (1 N m by
    default: far below any launch torque, above solver noise on an open clutch). end_s is the
    first time at or after start_s that ``stuck`` becomes 1 and stays 1 for at least
    ``lockup_hold_s`` [s] (50 ms: longer than a momentary stick inside stick-slip, shorter than
    any real lock-up), measured to the next unstuck sample or the end of the record. If the
    clutch never locks, end_s is the last sample and locked is False. If torque never exceeds
    the threshold, returns (NaN, NaN, False).
    """
    t = np.asarray(time_s, dtype=float)
    torque = np.asarray(friction_torque_nm, dtype=float)
    is_stuck = np.asarray(stuck, dtype=float) > 0.5
    if not (t.ndim == 1 and t.shape == torque.shape == is_stuck.shape) or t.size == 0:
        raise ValueError("time_s, friction_torque_nm and stuck must be 1-D of equal length")
    above = np.flatnonzero(np.abs(torque) > torque_threshold_nm)
    if above.size == 0:
        return math.nan, math.nan, False
    i0 = int(above[0])
    tail = is_stuck[i0:].astype(np.int8)
    edges = np.diff(np.concatenate(([0], tail, [0])))
    run_starts = np.flatnonzero(edges == 1) + i0
    run_ends = np.flatnonzero(edges == -1) + i0   # first unstuck index after each run
    for j_start, j_end in zip(run_starts, run_ends):
        released_s = t[j_end] if j_end < t.size else t[-1]
        if released_s - t[j_start] >= lockup_hold_s:
            return float(t[i0]), float(t[j_start]), True
    return float(t[i0]), float(t[-1]), False


def _check_window(t: np.ndarray, y: np.ndarray, band_hz) -> str:
    """Why a window cannot be fitted, or '' if it can."""
    low_hz, high_hz = float(band_hz[0]), float(band_hz[1])
    if not 0.0 < low_hz < high_hz:
        return f"band {band_hz} is not 0 < low < high"
    if t.ndim != 1 or t.shape != y.shape:
        return "time and signal are not 1-D of equal length"
    if t.size < MIN_SAMPLES:
        return f"{t.size} samples, need at least {MIN_SAMPLES}"
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        return "non-finite samples"
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        return "time is not strictly increasing"
    duration_s = t[-1] - t[0]
    if duration_s * low_hz < MIN_CYCLES_AT_BAND_LOW:
        return (f"window {duration_s:.3g} s is {duration_s * low_hz:.2f} cycles of {low_hz:g} Hz,"
                f" need {MIN_CYCLES_AT_BAND_LOW:g}")
    if 1.0 / np.median(dt) < MIN_SAMPLES_PER_PERIOD * high_hz:
        return f"sample rate {1.0 / np.median(dt):.3g} Hz too low for a band up to {high_hz:g} Hz"
    return ""


def auto_trend_degree(duration_s: float, band_low_hz: float) -> int:
    """Trend degree for a window of ``duration_s`` [s]: floor(2 n) - 1 for n cycles of the
    band's low edge [Hz], clipped to MIN_TREND_DEGREE..MAX_TREND_DEGREE (module docstring)."""
    n_cycles = duration_s * band_low_hz
    degree = math.floor(2.0 * n_cycles) - 1 if math.isfinite(n_cycles) else MIN_TREND_DEGREE
    return int(min(MAX_TREND_DEGREE, max(MIN_TREND_DEGREE, degree)))


def _trend_basis(t: np.ndarray, lockup_time_s, trend_degree: int | None, band_low_hz: float):
    """(kept-sample mask, trend design matrix on kept samples).

    Legendre polynomials in normalised time (degree ``trend_degree``, or automatic if None),
    plus a step and a ramp hinge at lock-up when at least MIN_HINGE_SAMPLES samples follow it;
    fewer post-lock-up samples are dropped.
    """
    keep = np.ones(t.size, dtype=bool)
    after = np.zeros(t.size, dtype=bool)
    if lockup_time_s is not None and np.isfinite(lockup_time_s):
        after = t > lockup_time_s
        if np.count_nonzero(after) < MIN_HINGE_SAMPLES:
            keep = ~after
            after = np.zeros(t.size, dtype=bool)
    tk = t[keep]
    half_width_s = 0.5 * (tk[-1] - tk[0])
    tau = (tk - 0.5 * (tk[-1] + tk[0])) / half_width_s
    if trend_degree is None:
        trend_degree = auto_trend_degree(2.0 * half_width_s, band_low_hz)
    columns = [np.polynomial.legendre.legvander(tau, trend_degree)]
    if np.any(after) and not np.all(after):
        a = after[keep]
        columns.append(np.column_stack([a.astype(float),
                                        np.where(a, (tk - lockup_time_s) / half_width_s, 0.0)]))
    return keep, np.hstack(columns)


def _window_basis(t: np.ndarray, lockup_time_s, trend_degree: int | None, band_low_hz: float):
    """(kept-sample mask, trend design matrix, its orthonormal basis ``np.linalg.qr`` q) of
    ``_trend_basis``, kept (read-only) for the next call on the same window: a take-up's two
    fits and its contact transient share them. The window is compared exactly."""
    key = (lockup_time_s, trend_degree, band_low_hz)
    cached = _SCAN_CACHE.get("basis")
    if cached is not None and cached[1] == key and np.array_equal(cached[0], t):
        return cached[2]
    keep, trend = _trend_basis(t, lockup_time_s, trend_degree, band_low_hz)
    q, _ = np.linalg.qr(trend)
    for array in (keep, trend, q):
        array.setflags(write=False)
    _SCAN_CACHE["basis"] = (np.array(t), key, (keep, trend, q))
    return keep, trend, q


def _scan(u: np.ndarray, q: np.ndarray, y_perp: np.ndarray, freqs_hz: np.ndarray,
          sigmas_1_s: np.ndarray, exact_trig: bool = True) -> np.ndarray:
    """Residual-sum-of-squares reduction of the sinusoid on a (sigma, f) grid.

    ``q`` is an orthonormal basis of the trend, ``y_perp`` the signal with the trend projected
    out, ``u`` time from the window middle [s]. All grid nodes by a few matrix products. On a
    window symmetric about its middle (uniform sampling) each sum over the samples is folded
    onto one half, cos being even and sin odd in u: half the products and the trig. Everything
    but the products with ``y_perp`` depends on the window alone and is kept for the next call
    on the same window (the second signal of a take-up). ``exact_trig`` False takes the trig
    table from ``oscillation_kernel.trig_table`` (values within ~1e-15, other last bits).
    """
    key = (u, q, freqs_hz, sigmas_1_s)
    cached = _SCAN_CACHE.get(exact_trig)
    if cached is None or not all(np.array_equal(a, b) for a, b in zip(cached[0], key)):
        cached = (tuple(np.array(a) for a in key), _scan_window(*key, exact_trig))
        _SCAN_CACHE[exact_trig] = cached
    g11, g12, g22, env, cos_t, sin_t, fold = cached[1]
    ey_even, ey_odd = _fold(env * y_perp[None, :], fold)
    b1, b2 = ey_even @ cos_t.T, ey_odd @ sin_t.T
    det = g11 * g22 - g12 * g12
    with np.errstate(divide="ignore", invalid="ignore"):
        reduction = (g22 * b1 * b1 - 2.0 * g12 * b1 * b2 + g11 * b2 * b2) / det
    return np.where(det > 0.0, reduction, -np.inf)


# The last window's signal-independent parts: of ``_scan`` (per ``exact_trig``) and its
# trend basis (``_window_basis``, key "basis"); a take-up's two signals share them.
_SCAN_CACHE: dict = {}

# Lead [relative to the best node's reduction] by which the best node of the scan with the
# recurrence trig must beat every other node for its index to be taken as the exact scan's:
# the two scans' values differ by at most 1.0e-14 of the best (measured over the 80 fits of
# 40 big-campaign runs; tests/unit/test_scoring_scan.py bounds it at 1e-12), so 1e-9 leaves
# five orders. The smallest lead measured there was 7.7e-5: the exact scan is rarely needed.
SCAN_LEAD = 1e-9


def _best_node(u, q, y_perp, freqs_hz, sigmas_1_s) -> tuple[int, int]:
    """(i_sigma, i_f) of the exact scan's largest reduction (``np.argmax``, first of ties),
    found on the scan with the recurrence trig when its best node leads the next by more
    than ``SCAN_LEAD``, else on the exact scan."""
    reduction = _scan(u, q, y_perp, freqs_hz, sigmas_1_s, exact_trig=False)
    i = int(np.argmax(reduction))
    best = float(reduction.flat[i])
    others = np.delete(reduction.ravel(), i)
    if not (math.isfinite(best) and (others.size == 0
                                     or best - float(np.max(others)) > SCAN_LEAD * abs(best))):
        reduction = _scan(u, q, y_perp, freqs_hz, sigmas_1_s, exact_trig=True)
        i = int(np.argmax(reduction))
    i_sigma, i_f = np.unravel_index(i, reduction.shape)
    return int(i_sigma), int(i_f)


def _scan_window(u, q, freqs_hz, sigmas_1_s, exact_trig: bool = True):
    """The part of ``_scan`` that depends on the window only: the projected Gram entries
    (g11, g12, g22) of every grid node, the envelopes, the (folded) trig and the fold."""
    fold = u.size - u.size // 2 if _symmetric(u) else None
    cos_t, sin_t = _trig(freqs_hz, u if fold is None else u[:fold], exact_trig)
    env = np.exp(sigmas_1_s[:, None] * u[None, :])
    env2_even, env2_odd = _fold(env * env, fold)
    g11 = env2_even @ (cos_t * cos_t).T
    g12 = env2_odd @ (cos_t * sin_t).T
    g22 = env2_even @ (sin_t * sin_t).T
    q_rows = np.ascontiguousarray(q.T)     # the same products, without strided reads
    qe_even, qe_odd = _fold((q_rows[:, None, :] * env[None, :, :]).reshape(-1, u.size), fold)
    pc = (qe_even @ cos_t.T).reshape(q.shape[1], sigmas_1_s.size, freqs_hz.size)
    ps = (qe_odd @ sin_t.T).reshape(q.shape[1], sigmas_1_s.size, freqs_hz.size)
    g11 = g11 - np.einsum("kij,kij->ij", pc, pc)
    g12 = g12 - np.einsum("kij,kij->ij", pc, ps)
    g22 = g22 - np.einsum("kij,kij->ij", ps, ps)
    return g11, g12, g22, env, cos_t, sin_t, fold


def _symmetric(u: np.ndarray) -> bool:
    """Whether the sample times [s] are symmetric about 0 to 1e-12 of the window's length."""
    return bool(np.max(np.abs(u + u[::-1])) <= 1e-12 * (u[-1] - u[0]))


def _trig(freqs_hz: np.ndarray, u: np.ndarray, exact: bool = True):
    """(cos, sin) of 2 pi f u, one row per frequency [Hz], one column per time [s]; by the
    block recurrence (``oscillation_kernel.trig_table``) unless ``exact`` or the samples are
    not uniform enough for it."""
    step_s = 0.0 if exact else oscillation_kernel.recurrence_step_s(
        u, 2.0 * np.pi * float(np.max(np.abs(freqs_hz))))
    if step_s > 0.0:
        return oscillation_kernel.trig_table(np.ascontiguousarray(freqs_hz, dtype=float),
                                             np.ascontiguousarray(u), step_s)
    phase = 2.0 * np.pi * freqs_hz[:, None] * u[None, :]
    return np.cos(phase), np.sin(phase)


def _fold(rows: np.ndarray, half: int | None):
    """Rows of sample weights folded about the window's middle: (even, odd) parts on the first
    ``half`` samples, so that ``rows @ g`` is ``even @ g[:half]`` for an even g and
    ``odd @ g[:half]`` for an odd one; ``half`` None leaves the rows whole (both parts)."""
    if half is None:
        return rows, rows
    first, mirrored = rows[:, :half], rows[:, ::-1][:, :half]
    even, odd = first + mirrored, first - mirrored
    if 2 * half > rows.shape[1]:      # odd count: the middle sample was added to itself
        even[:, -1] *= 0.5
    return even, odd


def _sinusoid_columns(u: np.ndarray, f_hz: float, sigma_1_s: float) -> np.ndarray:
    """(exp(sigma u) cos(2 pi f u), exp(sigma u) sin(2 pi f u)) as the columns of one C-order
    array: the products written in place, the values and layout ``np.column_stack`` gives."""
    env = np.exp(sigma_1_s * u)
    phase = 2.0 * np.pi * f_hz * u
    cols = np.empty((u.size, 2))
    np.multiply(env, np.cos(phase), out=cols[:, 0])
    np.multiply(env, np.sin(phase), out=cols[:, 1])
    return cols


def _projected_rss(u, q, y_perp, f_hz, sigma_1_s, yy=None) -> float:
    """Residual sum of squares with the trend and the sinusoid at (f, sigma) fitted.

    ``yy`` is ``y_perp @ y_perp`` if the caller has it (a refine evaluates many nodes)."""
    yy = float(y_perp @ y_perp) if yy is None else yy
    cols = _sinusoid_columns(u, f_hz, sigma_1_s)
    cols = cols - q @ (q.T @ cols)
    gram = cols.T @ cols
    b = cols.T @ y_perp
    det = gram[0, 0] * gram[1, 1] - gram[0, 1] ** 2
    if not det > 0.0:
        return yy
    reduction = (gram[1, 1] * b[0] ** 2 - 2.0 * gram[0, 1] * b[0] * b[1]
                 + gram[0, 0] * b[1] ** 2) / det
    return float(yy - reduction)


def _refine(u, q, y_perp, f0_hz, sigma0_1_s, band_hz, sigma_max_1_s, duration_s):
    """Bounded Nelder-Mead on (f, sigma), both scaled by the window duration.

    The search's comparisons are those of the numpy objective ``_projected_rss`` (scipy's
    path bit for bit); most are decided by the compiled objective ``oscillation_kernel``
    (``_GuardedObjective``)."""
    scale = float(y_perp @ y_perp)
    q = np.ascontiguousarray(q)
    q_y = q.T @ y_perp
    sample_step_s = oscillation_kernel.recurrence_step_s(
        u, 2.0 * np.pi * band_hz[1] + sigma_max_1_s)

    def exact(x):
        return _projected_rss(u, q, y_perp, x[0] / duration_s, x[1] / duration_s,
                              scale) / scale

    def fast(x):
        return oscillation_kernel.projected_rss(u, q, y_perp, q_y, x[0] / duration_s,
                                                x[1] / duration_s, scale, sample_step_s) / scale

    simplex, lower, upper = refine_start(f0_hz, sigma0_1_s, band_hz, sigma_max_1_s,
                                         duration_s)
    best = _nelder_mead(_GuardedObjective(fast, exact, GUARD_MARGIN), simplex,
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


class _GuardedObjective:
    """An objective whose values come from ``fast`` and whose comparisons are decided as
    ``exact``'s values would decide them: by the fast values when they differ by more than
    ``margin`` (more than both objectives' disagreement), else by ``exact`` (each point's
    exact value computed once). Points are the search's coordinate lists."""

    def __init__(self, fast, exact, margin: float):
        self.fast, self._exact_of, self.margin = fast, exact, margin
        self._exact: dict[tuple, float] = {}

    def __call__(self, x) -> float:
        return self.fast(x)

    def exact(self, x) -> float:
        """The exact objective at ``x`` (cached)."""
        key = tuple(x)
        if key not in self._exact:
            self._exact[key] = self._exact_of(x)
        return self._exact[key]

    def less(self, x, fx: float, y, fy: float, or_equal: bool = False) -> bool:
        """``f(x) < f(y)`` (``<=`` with ``or_equal``) of the exact objective; fx, fy fast."""
        if not abs(fx - fy) > self.margin:
            fx, fy = self.exact(x), self.exact(y)
        return fx <= fy if or_equal else fx < fy

    def within(self, x, fx: float, y, fy: float, tol: float) -> bool:
        """``abs(f(x) - f(y)) <= tol`` of the exact objective; fx, fy fast."""
        if abs(abs(fx - fy) - tol) > self.margin:
            return abs(fx - fy) <= tol
        return abs(self.exact(x) - self.exact(y)) <= tol

    def order(self, points: list, values: list) -> list[int]:
        """``np.argsort`` of the exact values (its tie order included). A pair of fast values
        within the margin is ordered by its exact values, any other pair by its fast values
        (the exact values' order too); a tie of exact values leaves the order to
        ``np.argsort`` of all exact values."""
        n, margin = len(values), self.margin
        close = [(i, j) for i in range(n) for j in range(i + 1, n)
                 if not abs(values[i] - values[j]) > margin]
        if not close:
            return sorted(range(n), key=values.__getitem__)
        keys = list(values)
        for i in {k for pair in close for k in pair}:
            keys[i] = self.exact(points[i])
        if any(not keys[i] != keys[j] for i, j in close):
            return np.argsort([self.exact(x) for x in points]).tolist()
        exact_pairs = set(close)

        def before(i: int, j: int) -> int:
            a, b = (keys[i], keys[j]) if (min(i, j), max(i, j)) in exact_pairs \
                else (values[i], values[j])
            return -1 if a < b else 1

        return sorted(range(n), key=functools.cmp_to_key(before))


def _nelder_mead(objective: _GuardedObjective, simplex, lower, upper, xatol, fatol, maxiter):
    """scipy's bounded Nelder-Mead (``minimize(method="Nelder-Mead", bounds=...,
    initial_simplex=...)``, non-adaptive, scipy 1.17) transcribed without its per-call
    wrappers: the same operations in the same order, so the same path and the same optimum
    bit for bit (bench/bench_scoring.py compares). Returns the best vertex.

    The vertices are lists of Python floats: each of scipy's array operations on them is
    the same IEEE operation per coordinate, without numpy's per-call cost on 2-element
    arrays (~1 ms per fit); the ordering stays ``np.argsort`` (its tie order included).
    Every comparison of objective values goes through ``objective`` (``_GuardedObjective``)."""
    sim = np.asarray(simplex, dtype=float).copy()
    sim = np.minimum(np.maximum(np.where(sim > upper, 2 * upper - sim, sim), lower), upper)
    bounds = list(zip(np.asarray(lower, dtype=float).tolist(),
                      np.asarray(upper, dtype=float).tolist()))
    vertices = sim.tolist()
    values = [objective(x) for x in vertices]
    vertices, values = _sorted_simplex(objective, vertices, values)
    for _ in range(1, maxiter):
        best, best_value = vertices[0], values[0]
        if (max(abs(x[j] - best[j]) for x in vertices[1:] for j in range(len(best))) <= xatol
                and all(objective.within(best, best_value, x, v, fatol)
                        for x, v in zip(vertices[1:], values[1:]))):
            break
        _nelder_mead_step(objective, bounds, vertices, values)
        vertices, values = _sorted_simplex(objective, vertices, values)
    return np.array(vertices[0])


def _sorted_simplex(objective, vertices: list, values: list) -> tuple[list, list]:
    """The simplex in ``np.argsort`` order of its exact values (as scipy sorts it)."""
    order = objective.order(vertices, values)
    return [vertices[i] for i in order], [values[i] for i in order]


def _clip(x: list, bounds: list) -> list:
    """``np.minimum(np.maximum(x, lower), upper)`` per coordinate."""
    return [min(max(v, lo), hi) for v, (lo, hi) in zip(x, bounds)]


def _nelder_mead_step(objective, bounds, sim, fsim):
    """One reflect / expand / contract / shrink step (rho 1, chi 2, psi 0.5, sigma 0.5) of
    scipy's Nelder-Mead on the sorted simplex ``sim`` (in place, with its values ``fsim``);
    each expression is scipy's, coordinate by coordinate, each comparison ``objective.less``."""
    n, less = len(sim[0]), objective.less
    xbar = [_column_sum(sim[:-1], j) / n for j in range(n)]
    worst = sim[-1]
    xr = _clip([(1 + 1) * xb - 1 * w for xb, w in zip(xbar, worst)], bounds)
    fxr = objective(xr)
    if less(xr, fxr, sim[0], fsim[0]):
        xe = _clip([(1 + 1 * 2) * xb - 1 * 2 * w for xb, w in zip(xbar, worst)], bounds)
        fxe = objective(xe)
        sim[-1], fsim[-1] = (xe, fxe) if less(xe, fxe, xr, fxr) else (xr, fxr)
        return
    if less(xr, fxr, sim[-2], fsim[-2]):
        sim[-1], fsim[-1] = xr, fxr
        return
    if less(xr, fxr, sim[-1], fsim[-1]):
        xc = _clip([(1 + 0.5 * 1) * xb - 0.5 * 1 * w for xb, w in zip(xbar, worst)], bounds)
        fxc = objective(xc)
        if less(xc, fxc, xr, fxr, or_equal=True):
            sim[-1], fsim[-1] = xc, fxc
            return
    else:
        xcc = _clip([(1 - 0.5) * xb + 0.5 * w for xb, w in zip(xbar, worst)], bounds)
        fxcc = objective(xcc)
        if less(xcc, fxcc, sim[-1], fsim[-1]):
            sim[-1], fsim[-1] = xcc, fxcc
            return
    for j in range(1, len(sim)):
        sim[j] = _clip([b + 0.5 * (v - b) for v, b in zip(sim[j], sim[0])], bounds)
        fsim[j] = objective(sim[j])


def _column_sum(rows: list, j: int) -> float:
    """Column j of ``np.add.reduce(rows, 0)``: over the rows in order, one addition each."""
    total = rows[0][j]
    for row in rows[1:]:
        total = total + row[j]
    return total


def _linear_fit(u, trend, f_hz, sigma_1_s, y):
    """Full linear solve at fixed (f, sigma): (trend coefficients, (a_cos, a_sin), residual)."""
    design = np.hstack([trend, _sinusoid_columns(u, f_hz, sigma_1_s)])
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
    problem = _check_window(t, y, band_hz)
    if problem:
        return _failed(problem)
    keep, trend, q = _window_basis(t, lockup_time_s, trend_degree, band_hz[0])
    t, y = t[keep], y[keep]
    problem = _check_window(t, y, band_hz)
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
    i_sigma, i_f = _best_node(u, q, y_perp, freqs_hz, sigmas_1_s)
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
    keep, trend, _ = _window_basis(t, lockup_time_s, trend_degree, band_hz[0])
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


def band_spectrum(time_s, signal, band_hz=(5.0, 20.0), lockup_time_s=None,
                  resolution_hz: float = 0.05, trend_degree: int | None = None) -> BandSpectrum:
    """Amplitude spectrum of the detrended, Hann-windowed window, zero-padded to
    ``resolution_hz`` [Hz] bin spacing (interpolated display, not true resolution, ~1/T).

    Detrending uses the fit's trend (polynomial + lock-up hinge). Non-uniform samples are
    linearly resampled to the median step. For the report's plot; the score is the fit.
    """
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(signal, dtype=float)
    problem = _check_window(t, y, band_hz)
    if problem:
        empty = np.array([])
        return BandSpectrum(empty, empty, math.nan, math.nan)
    keep, trend = _trend_basis(t, lockup_time_s, trend_degree, band_hz[0])
    t, y = t[keep], y[keep]
    coef, *_ = np.linalg.lstsq(trend, y, rcond=None)
    detrended = y - trend @ coef
    dt_s = float(np.median(np.diff(t)))
    uniform_t = np.arange(t[0], t[-1] + 0.5 * dt_s, dt_s)
    x = np.interp(uniform_t, t, detrended) * np.hanning(uniform_t.size)
    n_fft = max(uniform_t.size, int(2 ** math.ceil(math.log2(1.0 / (dt_s * resolution_hz)))))
    freqs_hz = np.fft.rfftfreq(n_fft, dt_s)
    amplitude = 2.0 * np.abs(np.fft.rfft(x, n_fft)) / np.sum(np.hanning(uniform_t.size))
    shown = freqs_hz <= 2.0 * band_hz[1]
    freqs_hz, amplitude = freqs_hz[shown], amplitude[shown]
    in_band = (freqs_hz >= band_hz[0]) & (freqs_hz <= band_hz[1])
    if not np.any(in_band):
        return BandSpectrum(freqs_hz, amplitude, math.nan, math.nan)
    i_peak = np.flatnonzero(in_band)[int(np.argmax(amplitude[in_band]))]
    return BandSpectrum(freqs_hz, amplitude, float(freqs_hz[i_peak]), float(amplitude[i_peak]))


def score_signals(time_s, vehicle_accel_m_s2, gearbox_speed_rpm, window,
                  band_hz=(5.0, 20.0)) -> dict:
    """Score one take-up's slip window.

    Args:
        window: (start_s, end_s, locked) from ``takeup_window``; when locked, end_s is the
            lock-up time and places the trend's hinge.

    Returns a dict: ``dominant_frequency_hz``, ``amplitude_m_s2`` (the envelope's mean over the
    window: what a leak-free spectrum of the window shows at the dominant frequency; the true
    amplitude of a steady sine), ``amplitude_end_m_s2`` (the envelope at the window's end, where
    a self-excited oscillation is largest), ``growth_rate_1_s``, ``transient_amplitude_m_s2``
    (first period after contact) of the vehicle acceleration; ``gearbox_frequency_hz``, ``gearbox_amplitude_rpm`` of the gearbox
    input speed; ``n_cycles``; ``fit_ok`` (of the vehicle-acceleration fit, the headline).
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


def verdict(scores, thresholds: Thresholds) -> str:
    """"pass" if the run's scores keep every verdict limit that ``thresholds`` sets.

    ``scores``: the run's results columns by name (at least the column of every set limit,
    ``Thresholds.limits``: ``amplitude_m_s2`` <= ``max_amplitude_m_s2``, ``damping_ratio`` >=
    ``min_damping_ratio``, and, when set, ``peak_amplitude_m_s2`` <=
    ``max_peak_amplitude_m_s2``). A NaN score gives "fail": a sign-off passes on evidence,
    and a NaN means the take-up could not be scored or the mode could not be analysed, so
    compliance is not shown - except an envelope score of a take-up that locked before a
    judder window (``no_judder_window``): there is no oscillation to judge, and its jolt is
    the peak limit's to judge (``limit_broken``).
    """
    return "fail" if broken_limits(scores, verdict_limits(thresholds)) else "pass"


# The shortest slip phase that can hold judder: the envelope fit's shortest window
# (MIN_CYCLES_AT_BAND_LOW periods) at 5 Hz, the lower edge of the judder band the paper
# defines (5-20 Hz fore-aft, Section 1). A take-up that locks sooner (a hasty release on a
# gripping road locks within ~0.25 s) has no judder window: its envelope scores are NaN by
# construction, not for want of a fit.
MIN_JUDDER_WINDOW_S = MIN_CYCLES_AT_BAND_LOW / 5.0
ENVELOPE_COLUMNS = ("amplitude_m_s2", "amplitude_end_m_s2", "growth_rate_1_s",
                    "dominant_frequency_hz", "transient_amplitude_m_s2")


def no_judder_window(scores) -> bool:
    """True when the take-up locked before a judder window (``slip_window_s`` shorter than
    ``MIN_JUDDER_WINDOW_S``); False when it did not, or the column is absent or NaN."""
    try:
        window_s = float(scores["slip_window_s"])
    except (KeyError, TypeError, ValueError):
        return False
    return math.isfinite(window_s) and window_s < MIN_JUDDER_WINDOW_S


def not_applicable(scores, column: str) -> bool:
    """True when ``column`` is an envelope score left NaN because the take-up had no judder
    window (``no_judder_window``): a limit on it is not judged, not broken."""
    if column not in ENVELOPE_COLUMNS or not no_judder_window(scores):
        return False
    try:
        return not math.isfinite(float(scores[column]))
    except (KeyError, TypeError, ValueError):
        return True


# --------------------------------------------------------------------------- limits and reasons

@dataclass(frozen=True)
class Limit:
    """One verdict limit: results ``column`` must be <= (kind 'max') or >= (kind 'min')
    ``value``; ``source`` says where the value came from (for the report)."""

    name: str
    column: str
    kind: str
    value: float
    source: str = ""


def verdict_limits(thresholds: Thresholds, source: str = "") -> list[Limit]:
    """The verdict limits ``thresholds`` sets (``Thresholds.limits``: every field named
    ``max_<column>`` or ``min_<column>`` that is not None, the ones ``verdict`` judges), so a
    limit added to ``settings.Thresholds`` under that naming is included without change."""
    return [Limit(name, column, kind, value, source)
            for name, kind, column, value in thresholds.limits()]


def limit_broken(scores, limit: Limit) -> bool:
    """True if the run's ``scores`` (a mapping by column) break ``limit``; a missing or NaN
    score breaks it (compliance is not shown, as in ``verdict``) unless it is an envelope
    score of a take-up without a judder window (``not_applicable``)."""
    if not_applicable(scores, limit.column):
        return False
    try:
        value = float(scores[limit.column])
    except (KeyError, TypeError, ValueError):
        return True
    if not math.isfinite(value):
        return True
    return value > limit.value if limit.kind == "max" else value < limit.value


def broken_limits(scores, limits: list[Limit]) -> list[Limit]:
    """The limits of ``limits`` that ``scores`` break, in the order given."""
    return [limit for limit in limits if limit_broken(scores, limit)]


def limit_text(scores, limit: Limit) -> str:
    """One broken limit with the run's value, e.g. ``damping_ratio -0.18 < 0``
    (4 significant digits; ``<column> not scored (NaN)`` for a missing score)."""
    try:
        value = float(scores[limit.column])
    except (KeyError, TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        return f"{limit.column} not scored (NaN)"
    sign = ">" if limit.kind == "max" else "<"
    return f"{limit.column} {value:.4g} {sign} {limit.value:g}"


def fail_reason(scores, limits: list[Limit]) -> str:
    """The ``fail_reason`` column: every limit ``scores`` break, with values, joined by
    ``; `` ('' when none is broken)."""
    return "; ".join(limit_text(scores, limit) for limit in broken_limits(scores, limits))


# --------------------------------------------------------------------------- band-passed peak

BAND_PASS_ORDER = 4   # Butterworth order of each band edge (24 dB/octave outside the band)


def band_peak_amplitude(time_s, signal, window, band_hz=(5.0, 20.0),
                        order: int = BAND_PASS_ORDER) -> float:
    """Half peak-to-peak of ``signal`` band-passed to ``band_hz`` over the take-up window.

    The amplitude "a driver feels" in the judder band, the second way of measuring it beside
    the fit's envelope mean: the whole record is filtered forward and backward (zero phase,
    so the peaks are not shifted in time) with a Butterworth band-pass of ``order`` per edge,
    and ``(max - min) / 2`` is taken over ``window`` = (start_s, end_s, locked) from
    ``takeup_window``. Filtering the whole record keeps the filter's start-up transient away
    from the take-up. Units are those of ``signal`` (m/s^2 for the vehicle acceleration);
    NaN when the window is empty or the sampling cannot resolve the band.
    """
    passed = band_passed(time_s, signal, window, band_hz, order)
    if passed is None:
        return math.nan
    filtered = passed[0][passed[1]]
    return float(0.5 * (filtered.max() - filtered.min()))


def band_passed(time_s, signal, window, band_hz=(5.0, 20.0), order: int = BAND_PASS_ORDER):
    """(the whole record band-passed, zero phase; the mask of ``window``'s samples), or None
    when the window is empty or the sampling cannot resolve the band
    (``band_peak_amplitude``)."""
    start_s, end_s = window[0], window[1]
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(signal, dtype=float)
    if not (np.isfinite(start_s) and np.isfinite(end_s)) or t.size < 16:
        return None
    rate_hz = 1.0 / float(np.median(np.diff(t)))
    if not band_hz[1] < 0.5 * rate_hz:
        return None
    sos, zi = _band_pass_design(order, float(band_hz[0]), float(band_hz[1]), rate_hz)
    inside = (t >= start_s) & (t <= end_s)
    if inside.sum() < 2 or x.size <= 3 * (2 * sos.shape[0] + 1):
        return None
    return _sosfiltfilt(sos, zi, x), inside


@functools.lru_cache(maxsize=16)
def _band_pass_design(order: int, low_hz: float, high_hz: float, rate_hz: float):
    """The Butterworth band-pass of ``band_passed`` as second-order sections and its
    step-response initial state ``sosfilt_zi``, designed once per (order, band [Hz], sample
    rate [Hz]): a campaign's runs share one output rate, and the design (~2 ms) and the
    initial state (~0.4 ms) cost more than the filtering. Not to be written to."""
    from scipy.signal import butter, sosfilt_zi

    sos = butter(order, (low_hz, high_hz), btype="bandpass", fs=rate_hz, output="sos")
    return sos, sosfilt_zi(sos)


def _sosfiltfilt(sos: np.ndarray, zi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, x)`` of a 1-D record (odd extension by 3 x the taps,
    forward then backward from the ends' steady states) with ``zi = sosfilt_zi(sos)`` given:
    scipy's operations in scipy's order, the same bits (tests/unit/test_scoring.py)."""
    from scipy.signal import sosfilt

    n_taps = 2 * sos.shape[0] + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    edge = 3 * n_taps
    ext = np.concatenate((2 * x[0:1] - x[edge:0:-1], x, 2 * x[-1:] - x[-2:-(edge + 2):-1]))
    y, _ = sosfilt(sos, ext, zi=zi * ext[0:1])
    y, _ = sosfilt(sos, y[::-1], zi=zi * y[-1:])
    return y[::-1][edge:-edge]


# --------------------------------------------------------------------------- judder kind

KINDS = ("self-excited", "forced", "both", "transient", "none")


@dataclass(frozen=True)
class ForcedSplit:
    """The judder-band vehicle acceleration of a forced take-up split into the part the
    forcing caused and the rest (``forced_split``); amplitudes in the signal's unit.

    Attributes:
        forced_amplitude: half peak-to-peak, over the take-up window, of the band-passed
            difference between the take-up and the same take-up without the forcing.
        unforced_amplitude: half peak-to-peak of the band-passed take-up without the
            forcing over the same window (its ``peak_amplitude_m_s2``).
    """

    forced_amplitude: float
    unforced_amplitude: float


def forced_split(time_s, signal, unforced_signal, window, band_hz=(5.0, 20.0)) -> ForcedSplit:
    """Split the band-passed ``signal`` over ``window`` into the part the forcing caused and
    the rest.

    ``unforced_signal`` is the same take-up simulated from the same state with the forcing's
    amplitudes set to zero (``engagement.Engagement.unforced_accel_m_s2``), on the same time
    grid ``time_s`` [s]. Both are band-passed as ``band_peak_amplitude`` does (zero phase,
    the whole record) and the difference is the forced part: what the forcing adds to the
    take-up, the response at the forcing's frequency and the mode ringing it excites. It is
    exactly 0 without forcing, and proportional to the forcing's amplitude as long as the
    driveline responds linearly to it (docs/forcing.md: why a fit of one record to the
    forcing's frequency track cannot be). NaN parts when the window cannot be band-passed.
    """
    passed = band_passed(time_s, signal, window, band_hz)
    unforced = band_passed(time_s, unforced_signal, window, band_hz)
    if passed is None or unforced is None:
        return ForcedSplit(math.nan, math.nan)
    filtered, inside = passed
    difference = (filtered - unforced[0])[inside]
    rest = unforced[0][inside]
    return ForcedSplit(float(0.5 * (difference.max() - difference.min())),
                       float(0.5 * (rest.max() - rest.min())))


def judder_kind(peak_amplitude: float, growth_rate_1_s: float,
                least_stable_damping_ratio: float, forced_amplitude: float,
                floor: float) -> str:
    """Which judder a take-up shows, from the evidence of its simulation (``KINDS``).

    * "none": the peak judder-band amplitude (``peak_amplitude``, ``peak_amplitude_m_s2``)
      is below ``floor`` (``Thresholds.judder_floor_m_s2``, the perception threshold) or not
      finite: nothing a driver feels.
    * "self-excited": the fitted envelope grows (``growth_rate_1_s`` > 0) while the judder
      mode is self-excited where the take-up is least stable
      (``least_stable_damping_ratio`` < 0, eq. 5's negative friction damping).
    * "forced": the part of the oscillation the clamp-load forcing caused
      (``forced_amplitude``, ``forced_split``; NaN without forcing) is itself at least the
      floor: the forcing alone makes a perceptible judder.
    * "both": both of the above hold.
    * "transient": above the floor and neither holds: the oscillation is what the
      engagement itself excites, the contact jolt decaying at a stable mode (or an envelope
      that decays although the mode is unstable: the growth has not shown in the window).
    """
    if not (math.isfinite(peak_amplitude) and peak_amplitude >= floor):
        return "none"
    self_excited = growth_rate_1_s > 0.0 and least_stable_damping_ratio < 0.0   # NaN: no
    forced = forced_amplitude >= floor                                          # NaN: no
    if self_excited and forced:
        return "both"
    if self_excited:
        return "self-excited"
    return "forced" if forced else "transient"
