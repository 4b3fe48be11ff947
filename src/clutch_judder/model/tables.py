"""Scalar evaluation of monotone cubic (PCHIP) tables, fast enough for a right-hand side.

scipy's ``PchipInterpolator`` builds the piecewise cubic; evaluating it costs ~10 us per call
from Python, which dominates an ODE right-hand side called 10^5 times. ``Table`` keeps the
same coefficients and evaluates one point with a bisection and a Horner step (~1 us).
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np
from scipy.interpolate import PchipInterpolator


class Table:
    """y(x) through (x, y) by PCHIP; held flat outside [x0, xn] (zero slope there)."""

    __slots__ = ("x", "c", "x0", "xn", "y0", "yn")

    def __init__(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        pp = PchipInterpolator(x, y)
        self.x = [float(v) for v in x]
        self.c = [tuple(float(pp.c[k, i]) for k in range(4)) for i in range(x.size - 1)]
        self.x0, self.xn = self.x[0], self.x[-1]
        self.y0, self.yn = float(y[0]), float(y[-1])

    def value(self, xq: float) -> float:
        if xq <= self.x0:
            return self.y0
        if xq >= self.xn:
            return self.yn
        i = bisect_right(self.x, xq) - 1
        a, b, c, d = self.c[i]
        h = xq - self.x[i]
        return ((a * h + b) * h + c) * h + d

    def slope(self, xq: float) -> float:
        if xq <= self.x0 or xq >= self.xn:
            return 0.0
        i = bisect_right(self.x, xq) - 1
        a, b, c, _ = self.c[i]
        h = xq - self.x[i]
        return (3.0 * a * h + 2.0 * b) * h + c
