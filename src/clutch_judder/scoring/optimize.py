"""The refine's bounded Nelder-Mead (scipy's, transcribed) and the guarded objective that lets
a cheap compiled objective decide the search's comparisons only where it cannot change them.

Generic: nothing here knows the oscillation fit (``fit.refine`` builds the objective).
Objective values are dimensionless (what the caller's objective returns).
"""

from __future__ import annotations

import functools

import numpy as np


class GuardedObjective:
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


def nelder_mead(objective: GuardedObjective, simplex, lower, upper, xatol, fatol, maxiter):
    """scipy's bounded Nelder-Mead (``minimize(method="Nelder-Mead", bounds=...,
    initial_simplex=...)``, non-adaptive, scipy 1.17) transcribed without its per-call
    wrappers: the same operations in the same order, so the same path and the same optimum
    bit for bit (bench/bench_scoring.py compares). Returns the best vertex.

    The vertices are lists of Python floats: each of scipy's array operations on them is
    the same IEEE operation per coordinate, without numpy's per-call cost on 2-element
    arrays (~1 ms per fit); the ordering stays ``np.argsort`` (its tie order included).
    Every comparison of objective values goes through ``objective`` (``GuardedObjective``)."""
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

