"""The compiled objective of ``scoring.fit_oscillation``'s refine (numba, compiled to disk).

``projected_rss`` is the residual sum of squares of ``scoring._projected_rss`` (the trend and
the sinusoid ``exp(sigma u) (a cos(2 pi f u) + b sin(2 pi f u))`` fitted by least squares,
the trend through its orthonormal basis ``q``) in one pass over the samples: the exp, cos and
sin of each sample (libm's, the same bits as numpy's on x86-64 Linux, where numpy's float64
exp/cos/sin call libm; ``tests/unit/test_oscillation_kernel.py`` checks it), the sums
``c.c``, ``c.s``, ``s.s``, ``c.y``, ``s.y`` and the trend products ``q^T c``, ``q^T s``, and
then the projected 2x2 normal equations

    G = C^T C - (q^T C)^T (q^T C),   b = C^T y - (q^T C)^T (q^T y)

(the same matrices as projecting the columns first, ``C - q q^T C``, for orthonormal q).
The sums run in sample order, not in BLAS's order, so the value differs from the numpy
objective's in the last bits (measured: at most 1.4e-14 of ``y.y`` over 5,634 evaluations of
40 big-campaign runs). ``scoring._nelder_mead`` therefore uses it only to decide comparisons
whose margin is far larger than that, and the numpy objective for the rest, so that the
search takes scipy's path on the numpy objective bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def projected_rss(u, q, y_perp, q_y, f_hz, sigma_1_s, yy):
    """Residual sum of squares [signal unit^2] with the trend and the sinusoid at
    (``f_hz`` [Hz], ``sigma_1_s`` [1/s]) fitted, over samples at ``u`` [s] from the window's
    middle; ``q`` (n, k) the trend's orthonormal basis, ``y_perp`` the signal with the trend
    projected out, ``q_y = q^T y_perp`` (about 0), ``yy = y_perp . y_perp``. Returns ``yy``
    when the projected Gram matrix is not positive definite (as ``scoring._projected_rss``).
    """
    n, k = q.shape
    omega = 2.0 * np.pi * f_hz          # the numpy objective's phase: (2 pi f) u, same bits
    q_c = np.zeros(k)
    q_s = np.zeros(k)
    cc = 0.0
    cs = 0.0
    ss = 0.0
    cy = 0.0
    sy = 0.0
    for i in range(n):
        envelope = math.exp(sigma_1_s * u[i])
        phase = omega * u[i]
        c = envelope * math.cos(phase)
        s = envelope * math.sin(phase)
        cc += c * c
        cs += c * s
        ss += s * s
        cy += c * y_perp[i]
        sy += s * y_perp[i]
        for j in range(k):
            q_c[j] += q[i, j] * c
            q_s[j] += q[i, j] * s
    return _reduced_rss(cc, cs, ss, cy, sy, q_c, q_s, q_y, yy)


@njit(cache=True, error_model="numpy")
def _reduced_rss(cc, cs, ss, cy, sy, q_c, q_s, q_y, yy):
    """``yy`` less the sinusoid's residual reduction ``b^T G^-1 b`` (module docstring)."""
    g11, g12, g22, b1, b2 = cc, cs, ss, cy, sy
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
