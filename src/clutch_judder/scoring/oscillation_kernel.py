"""Compiled twins of the oscillation fit's inner loops (numba, compiled to disk).

``projected_rss`` is the residual sum of squares of ``scan.projected_rss`` (the trend and
the sinusoid ``exp(sigma u) (a cos(2 pi f u) + b sin(2 pi f u))`` fitted by least squares,
the trend through its orthonormal basis ``q``) in one pass over the samples: each sample's
exp, cos and sin (by a rotation recurrence on uniform windows, libm's otherwise), the sums
``c.c``, ``c.s``, ``s.s``, ``c.y``, ``s.y`` and the trend products ``q^T c``, ``q^T s``, and
then the projected 2x2 normal equations

    G = C^T C - (q^T C)^T (q^T C),   b = C^T y - (q^T C)^T (q^T y)

(the same matrices as projecting the columns first, ``C - q q^T C``, for orthonormal q).
The sums run in sample order, not in BLAS's order, and the trig is not libm's bit for bit,
so the value differs from the numpy objective's in the last bits (measured: at most 1.4e-14
of ``y.y`` over 5,634 evaluations of 40 big-campaign runs). ``optimize.nelder_mead``
therefore uses it only to decide comparisons whose margin is far larger than that, and the
numpy objective for the rest, so that the search takes scipy's path on the numpy objective
bit for bit. ``trig_table`` is the grid scan's cos/sin table by the same recurrence; the
scan's best node is taken from it only with a clear lead (``scan.best_node``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


# Samples per block of the trig recurrence: exp, cos and sin are evaluated at each block's
# first sample and carried to the next samples by the one-step rotation and growth; the
# recurrence's rounding grows with the block (~1e-16 per step), so 32 steps stay far below
# the ~1e-14 the sums' order already moves the objective by (measured: no larger).
BLOCK = 32
# Largest |omega d| (and |sigma d|), d a sample's offset from the uniform grid within its
# block, that the first-order correction of the recurrence may carry: its second-order
# term (omega d)^2 / 2 is then below 1e-16.
MAX_GRID_OFFSET_RAD = 1e-8


def recurrence_step_s(u: np.ndarray, max_rate_1_s: float) -> float:
    """The uniform step [s] the trig recurrence of ``projected_rss`` may use on samples ``u``
    [s], or 0.0 (evaluate each sample's exp, cos and sin) when the samples stray too far from
    it: by more than ``MAX_GRID_OFFSET_RAD`` over a block at the largest rate
    ``max_rate_1_s`` [rad/s] (2 pi f_max + sigma_max) the search may visit."""
    if u.size < 2:
        return 0.0
    step_s = float(u[-1] - u[0]) / (u.size - 1)
    drift_s = BLOCK * float(np.max(np.abs(np.diff(u) - step_s)))
    return step_s if drift_s * max_rate_1_s <= MAX_GRID_OFFSET_RAD else 0.0


@njit(cache=True, error_model="numpy")
def projected_rss(u, q, y_perp, q_y, f_hz, sigma_1_s, yy, step_s):
    """Residual sum of squares [signal unit^2] with the trend and the sinusoid at
    (``f_hz`` [Hz], ``sigma_1_s`` [1/s]) fitted, over samples at ``u`` [s] from the window's
    middle; ``q`` (n, k) the trend's orthonormal basis, ``y_perp`` the signal with the trend
    projected out, ``q_y = q^T y_perp`` (about 0), ``yy = y_perp . y_perp``, ``step_s`` from
    ``recurrence_step_s`` (0: exp, cos, sin at every sample). Returns ``yy`` when the
    projected Gram matrix is not positive definite (as ``scan.projected_rss``).
    """
    n, k = q.shape
    omega = 2.0 * np.pi * f_hz          # the numpy objective's phase: (2 pi f) u
    block = BLOCK if step_s > 0.0 else 1
    rot_c, rot_s = math.cos(omega * step_s), math.sin(omega * step_s)
    growth = math.exp(sigma_1_s * step_s)
    q_c, q_s, sums = np.zeros(k), np.zeros(k), np.zeros(5)     # sums: cc, cs, ss, cy, sy
    for i0 in range(0, n, block):
        envelope = math.exp(sigma_1_s * u[i0])
        co, si = math.cos(omega * u[i0]), math.sin(omega * u[i0])
        for i in range(i0, min(i0 + block, n)):
            offset_s = (u[i] - u[i0]) - (i - i0) * step_s     # 0 at a block's first sample
            c_grid, s_grid = envelope * co, envelope * si
            c = c_grid + (sigma_1_s * offset_s) * c_grid - (omega * offset_s) * s_grid
            s = s_grid + (sigma_1_s * offset_s) * s_grid + (omega * offset_s) * c_grid
            co, si = co * rot_c - si * rot_s, si * rot_c + co * rot_s
            envelope *= growth
            _accumulate(sums, q_c, q_s, q, i, c, s, y_perp[i])
    return _reduced_rss(sums, q_c, q_s, q_y, yy)


@njit(cache=True, error_model="numpy", inline="always")
def _accumulate(sums, q_c, q_s, q, i, c, s, y):
    """Add sample i's products (c c, c s, s s, c y, s y, q_i c, q_i s) to the sums."""
    sums[0] += c * c
    sums[1] += c * s
    sums[2] += s * s
    sums[3] += c * y
    sums[4] += s * y
    for j in range(q_c.size):
        q_c[j] += q[i, j] * c
        q_s[j] += q[i, j] * s


@njit(cache=True, error_model="numpy")
def _reduced_rss(sums, q_c, q_s, q_y, yy):
    """``yy`` less the sinusoid's residual reduction ``b^T G^-1 b`` (module docstring);
    ``sums`` = (c.c, c.s, s.s, c.y, s.y)."""
    g11, g12, g22, b1, b2 = sums[0], sums[1], sums[2], sums[3], sums[4]
    for j in range(q_c.size):
        g11 -= q_c[j] * q_c[j]
        g12 -= q_c[j] * q_s[j]
        g22 -= q_s[j] * q_s[j]
        b1 -= q_c[j] * q_y[j]
        b2 -= q_s[j] * q_y[j]
    det = g11 * g22 - g12 * g12
    if not det > 0.0:
        return yy
    return yy - (g22 * b1 * b1 - 2.0 * g12 * b1 * b2 + g11 * b2 * b2) / det


@njit(cache=True, error_model="numpy")
def trig_table(freqs_hz, u, step_s):
    """(cos, sin) of ``2 pi f u``, one row per frequency [Hz], one column per sample time u
    [s] (``scan._trig``'s table), each row by the block recurrence of ``projected_rss``
    (``step_s`` > 0 from ``recurrence_step_s``): within ~1e-15 of libm's values, not the same
    bits, which is why ``scan.best_node`` checks the lead of the grid's best node."""
    n_f, n = freqs_hz.size, u.size
    cos_t, sin_t = np.empty((n_f, n)), np.empty((n_f, n))
    for m in range(n_f):
        omega = 2.0 * np.pi * freqs_hz[m]
        rot_c, rot_s = math.cos(omega * step_s), math.sin(omega * step_s)
        for i0 in range(0, n, BLOCK):
            co, si = math.cos(omega * u[i0]), math.sin(omega * u[i0])
            for i in range(i0, min(i0 + BLOCK, n)):
                turn = omega * ((u[i] - u[i0]) - (i - i0) * step_s)   # grid offset [rad]
                cos_t[m, i] = co - turn * si
                sin_t[m, i] = si + turn * co
                co, si = co * rot_c - si * rot_s, si * rot_c + co * rot_s
    return cos_t, sin_t
