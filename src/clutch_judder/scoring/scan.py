"""The oscillation fit's variable projection: the window's checks, the trend basis and the
(f, sigma) grid scan (``fit``'s module docstring describes the method).

For each (f, sigma) the model is linear in the trend coefficients and the sin/cos amplitudes,
so the residual reduction of the sinusoid after projecting out the trend is a closed form of a
few matrix products over the samples (``projected_rss`` at one node, ``best_node`` over the
grid). Amplitudes are in the fitted signal's unit, times in s, frequencies in Hz, rates in 1/s.
"""

from __future__ import annotations

import math

import numpy as np

from clutch_judder.scoring import oscillation_kernel


# Numerical settings of the fit (dimensionless; no physics here).
MIN_CYCLES_AT_BAND_LOW = 1.5   # shortest window, in periods of the band's low edge
MIN_SAMPLES = 20               # fewest samples a window may have
MIN_SAMPLES_PER_PERIOD = 2.5   # sample rate must exceed 2.5x the band's top frequency
MIN_HINGE_SAMPLES = 3          # fewest post-lock-up samples that carry a hinge
FREQ_STEPS_PER_RESOLUTION = 6  # grid step in f is 1 / (6 T)
MIN_TREND_DEGREE = 3
MAX_TREND_DEGREE = 8
SIGMA_GRID_POINTS = 13


def check_window(t: np.ndarray, y: np.ndarray, band_hz) -> str:
    """Why a window (times ``t`` [s], samples ``y``, ``band_hz`` (low, high) [Hz]) cannot be
    fitted, or '' if it can."""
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
    band's low edge [Hz], clipped to MIN_TREND_DEGREE..MAX_TREND_DEGREE (``fit``'s module
    docstring)."""
    n_cycles = duration_s * band_low_hz
    degree = math.floor(2.0 * n_cycles) - 1 if math.isfinite(n_cycles) else MIN_TREND_DEGREE
    return int(min(MAX_TREND_DEGREE, max(MIN_TREND_DEGREE, degree)))


def trend_basis(t: np.ndarray, lockup_time_s, trend_degree: int | None, band_low_hz: float):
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


def window_basis(t: np.ndarray, lockup_time_s, trend_degree: int | None, band_low_hz: float):
    """(kept-sample mask, trend design matrix, its orthonormal basis ``np.linalg.qr`` q) of
    ``trend_basis``, kept (read-only) for the next call on the same window: a take-up's two
    fits and its contact transient share them. The window is compared exactly."""
    key = (lockup_time_s, trend_degree, band_low_hz)
    cached = _SCAN_CACHE.get("basis")
    if cached is not None and cached[1] == key and np.array_equal(cached[0], t):
        return cached[2]
    keep, trend = trend_basis(t, lockup_time_s, trend_degree, band_low_hz)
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
# trend basis (``window_basis``, key "basis"); a take-up's two signals share them.
_SCAN_CACHE: dict = {}

# Lead [relative to the best node's reduction] by which the best node of the scan with the
# recurrence trig must beat every other node for its index to be taken as the exact scan's:
# the two scans' values differ by at most 1.0e-14 of the best (measured over the 80 fits of
# 40 big-campaign runs; tests/unit/test_scoring_scan.py bounds it at 1e-12), so 1e-9 leaves
# five orders. The smallest lead measured there was 7.7e-5: the exact scan is rarely needed.
SCAN_LEAD = 1e-9


def best_node(u, q, y_perp, freqs_hz, sigmas_1_s) -> tuple[int, int]:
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


def sinusoid_columns(u: np.ndarray, f_hz: float, sigma_1_s: float) -> np.ndarray:
    """(exp(sigma u) cos(2 pi f u), exp(sigma u) sin(2 pi f u)) as the columns of one C-order
    array: the products written in place, the values and layout ``np.column_stack`` gives."""
    env = np.exp(sigma_1_s * u)
    phase = 2.0 * np.pi * f_hz * u
    cols = np.empty((u.size, 2))
    np.multiply(env, np.cos(phase), out=cols[:, 0])
    np.multiply(env, np.sin(phase), out=cols[:, 1])
    return cols


def projected_rss(u, q, y_perp, f_hz, sigma_1_s, yy=None) -> float:
    """Residual sum of squares with the trend and the sinusoid at (f, sigma) fitted.

    ``yy`` is ``y_perp @ y_perp`` if the caller has it (a refine evaluates many nodes)."""
    yy = float(y_perp @ y_perp) if yy is None else yy
    cols = sinusoid_columns(u, f_hz, sigma_1_s)
    cols = cols - q @ (q.T @ cols)
    gram = cols.T @ cols
    b = cols.T @ y_perp
    det = gram[0, 0] * gram[1, 1] - gram[0, 1] ** 2
    if not det > 0.0:
        return yy
    reduction = (gram[1, 1] * b[0] ** 2 - 2.0 * gram[0, 1] * b[0] * b[1]
                 + gram[0, 0] * b[1] ** 2) / det
    return float(yy - reduction)
