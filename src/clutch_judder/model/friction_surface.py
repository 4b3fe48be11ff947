"""Friction tabulated against slip speed, interface temperature and contact pressure.

A :class:`FrictionSurface` is a grid ``mu[i][j][k]`` at temperatures ``T_i`` [degC],
pressures ``p_j`` [MPa] and slip speeds ``v_k`` [m/s] (either the temperature or the pressure
axis may be absent: mu does not depend on it). It is a friction law with the interface of
``model.friction`` (``mu_at``, ``dmu_dv_at``, ``dmu_dT_at``, ``dmu_dp_at``,
``static_mu_at``, ``valid_range``, ``at``).

Interpolation (stated in every schema-2 material file as ``INTERPOLATION``):

- in v, PCHIP along each (T_i, p_j) node, as a mu(v) curve is (C1, no overshoot, no
  smoothing parameter), held flat beyond the speed table;
- in T and p, linear between the two neighbouring nodes (bilinear in (T, p)). Rig data are
  sparse in temperature (often 4-8 temperatures): a cubic across them would overshoot
  between points and could invent a rise of mu between two measured falls; linear blending
  is monotone between nodes, never leaves the nodes' range, and is exact on data linear in
  T or p. Its dmu/dT is piecewise constant (the derivative jumps at a node; nothing in the
  model integrates it).
- outside the measured T and p range the surface is held flat at the end node (dmu/dT =
  dmu/dp = 0 there); the scores say how far a run went beyond (``temperature_beyond_data_c``,
  ``pressure_beyond_data_mpa``) and the sign-off flags it.

``SurfaceTable`` is the same surface as PCHIP ``Table`` nodes, evaluated one point at a time
for the right-hand side; ``solve/compiled_model.surface_value`` is its numba twin.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from clutch_judder.model.friction import FrictionCurve, ValidRange
from clutch_judder.model.tables import Table

INTERPOLATION = "pchip in slip speed along each (temperature, pressure) node; linear in " \
                "temperature and pressure; held flat outside the measured range"


def axis_weight(nodes, x: float) -> tuple[int, float]:
    """(i, w) with x = nodes[i] + w (nodes[i+1] - nodes[i]), 0 <= w < 1; held at the ends.

    A single node (an absent axis), or x at or beyond an end, gives that node with w = 0.
    """
    n = len(nodes)
    if n == 1 or x <= nodes[0]:
        return 0, 0.0
    if x >= nodes[n - 1]:
        return n - 1, 0.0
    i = bisect_right(nodes, x) - 1
    return i, (x - nodes[i]) / (nodes[i + 1] - nodes[i])


def blend(node, i: int, wt: float, j: int, wp: float):
    """Bilinear blend of ``node(i, j)`` values, as ``a + w (b - a)`` so that equal nodes give
    their value exactly and w = 0 never reads the next node (which may not exist)."""
    a = node(i, j)
    if wp != 0.0:
        a = a + wp * (node(i, j + 1) - a)
    if wt != 0.0:
        b = node(i + 1, j)
        if wp != 0.0:
            b = b + wp * (node(i + 1, j + 1) - b)
        a = a + wt * (b - a)
    return a


@dataclass(frozen=True)
class FrictionSurface:
    """mu(v, T, p) on a grid; PCHIP in v, linear in T and p, flat outside (module docstring).

    Attributes:
        speed_m_s: slip speeds, strictly increasing, >= 0 [m/s].
        temperature_c: interface temperatures, strictly increasing [degC]; () if absent.
        pressure_mpa: contact pressures, strictly increasing, >= 0 [MPa]; () if absent.
        mu: kinetic mu, nested as ``mu[T][p][v]`` (an absent axis is left out) [-].
        mu_static: static coefficient [-], or None: mu at v = 0 at that T and p.
    """

    speed_m_s: tuple[float, ...]
    temperature_c: tuple[float, ...]
    pressure_mpa: tuple[float, ...]
    mu: tuple
    mu_static: float | None = None

    def __post_init__(self) -> None:
        for name in ("temperature_c", "pressure_mpa"):
            axis = np.asarray(getattr(self, name), dtype=float)
            if axis.size == 1 or (axis.size and (not np.all(np.isfinite(axis))
                                                 or np.any(np.diff(axis) <= 0))):
                raise ValueError(f"{name}: an axis needs two or more strictly increasing "
                                 "finite values (or none)")
        if not (self.temperature_c or self.pressure_mpa):
            raise ValueError("a friction surface needs a temperature or a pressure axis")
        grid = np.asarray(self.mu, dtype=float).reshape(self.shape)
        nodes = tuple(tuple(FrictionCurve(self.speed_m_s, tuple(grid[i, j]))
                            for j in range(grid.shape[1])) for i in range(grid.shape[0]))
        object.__setattr__(self, "_nodes", nodes)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(temperatures, pressures, speeds), an absent axis counted as one node."""
        return (max(len(self.temperature_c), 1), max(len(self.pressure_mpa), 1),
                len(self.speed_m_s))

    def node_mu(self, i: int, j: int) -> tuple[float, ...]:
        """The mu(v) table of node (T_i, p_j) [-]."""
        return self._nodes[i][j].mu

    def _weights(self, temperature_c: float, pressure_mpa: float):
        i, wt = axis_weight(self.temperature_c or (0.0,), float(temperature_c))
        j, wp = axis_weight(self.pressure_mpa or (0.0,), float(pressure_mpa))
        return i, wt, j, wp

    def mu_at(self, v_m_s, temperature_c: float, pressure_mpa: float):
        """Kinetic mu [-] at |v| [m/s] (scalar or array), T [degC], p [MPa] (scalars)."""
        i, wt, j, wp = self._weights(temperature_c, pressure_mpa)
        return blend(lambda a, b: self._nodes[a][b].mu_at(v_m_s), i, wt, j, wp)

    def dmu_dv_at(self, v_m_s, temperature_c: float, pressure_mpa: float):
        """dmu/dv [s/m] at |v|, T, p; zero beyond the speed table."""
        i, wt, j, wp = self._weights(temperature_c, pressure_mpa)
        return blend(lambda a, b: self._nodes[a][b].dmu_dv_at(v_m_s), i, wt, j, wp)

    def dmu_dv_along(self, v_m_s, temperature_c, pressure_mpa) -> np.ndarray:
        """dmu/dv [s/m] at a sequence of points (equal-length arrays of |v| [m/s], T [degC],
        p [MPa]): ``dmu_dv_at`` of each point, each node's PCHIP evaluated once over all the
        speeds (a take-up's instants, ``scoring/stability.py``)."""
        v = np.asarray(v_m_s, dtype=float)
        slopes: dict[tuple[int, int], np.ndarray] = {}

        def node(a: int, b: int) -> np.ndarray:
            if (a, b) not in slopes:
                slopes[(a, b)] = np.asarray(self._nodes[a][b].dmu_dv_at(v), dtype=float)
            return slopes[(a, b)]

        out = np.empty(v.shape)
        for k, (t, p) in enumerate(zip(np.asarray(temperature_c, dtype=float),
                                       np.asarray(pressure_mpa, dtype=float))):
            i, wt, j, wp = self._weights(t, p)
            out[k] = blend(lambda a, b: node(a, b)[k], i, wt, j, wp)
        return out

    def _axis_slope(self, v_m_s, temperature_c, pressure_mpa, axis: int):
        """d mu / d(axis) between the two nodes around the point; 0 outside or at an end."""
        nodes = (self.temperature_c, self.pressure_mpa)[axis]
        x = (temperature_c, pressure_mpa)[axis]
        if not nodes or not nodes[0] <= x < nodes[-1]:
            return 0.0 * np.asarray(self.mu_at(v_m_s, temperature_c, pressure_mpa))
        k = bisect_right(nodes, x) - 1
        lo, hi = [list((temperature_c, pressure_mpa)) for _ in range(2)]
        lo[axis], hi[axis] = nodes[k], nodes[k + 1]
        return (self.mu_at(v_m_s, *hi) - self.mu_at(v_m_s, *lo)) / (nodes[k + 1] - nodes[k])

    def dmu_dT_at(self, v_m_s, temperature_c: float, pressure_mpa: float):
        """dmu/dT [1/degC]: the slope between the neighbouring temperature nodes."""
        return self._axis_slope(v_m_s, temperature_c, pressure_mpa, 0)

    def dmu_dp_at(self, v_m_s, temperature_c: float, pressure_mpa: float):
        """dmu/dp [1/MPa]: the slope between the neighbouring pressure nodes."""
        return self._axis_slope(v_m_s, temperature_c, pressure_mpa, 1)

    def static_mu_at(self, temperature_c: float, pressure_mpa: float) -> float:
        """Static coefficient [-]: ``mu_static``, or mu at v = 0 at that T and p."""
        if self.mu_static is not None:
            return float(self.mu_static)
        return float(self.mu_at(0.0, temperature_c, pressure_mpa))

    @property
    def valid_range(self) -> ValidRange:
        """The measured ranges of v [m/s], T [degC] and p [MPa] (None: axis absent)."""
        span = lambda axis: (axis[0], axis[-1]) if axis else None  # noqa: E731
        return ValidRange((self.speed_m_s[0], self.speed_m_s[-1]), span(self.temperature_c),
                          span(self.pressure_mpa))

    @property
    def depends_on_conditions(self) -> bool:
        """Whether mu changes with temperature or pressure (always, for a surface)."""
        return True

    def at(self, temperature_c: float, pressure_mpa: float) -> "SurfaceSlice":
        """The mu(v) slice at fixed T [degC] and p [MPa]."""
        return SurfaceSlice(self, float(temperature_c), float(pressure_mpa))

    def scaled(self, factor: float) -> "FrictionSurface":
        """Every mu (and mu_static) times ``factor`` (material scatter)."""
        grid = (np.asarray(self.mu, dtype=float) * factor).tolist()
        return FrictionSurface(self.speed_m_s, self.temperature_c, self.pressure_mpa,
                               _tuples(grid),
                               None if self.mu_static is None else self.mu_static * factor)


def _tuples(nested):
    return tuple(_tuples(x) for x in nested) if isinstance(nested, list) else float(nested)


@dataclass(frozen=True)
class SurfaceSlice:
    """A surface at fixed T [degC] and p [MPa]: the mu(v) interface of ``FrictionCurve``
    (``mu_at``, ``dmu_dv_at``, ``mean_gradient``, ``v_min_m_s``, ``v_max_m_s``,
    ``static_mu``), evaluated on the surface itself (no new table is fitted)."""

    surface: FrictionSurface
    temperature_c: float
    pressure_mpa: float

    @property
    def speed_m_s(self) -> tuple[float, ...]:
        return self.surface.speed_m_s

    @property
    def v_min_m_s(self) -> float:
        return float(self.surface.speed_m_s[0])

    @property
    def v_max_m_s(self) -> float:
        return float(self.surface.speed_m_s[-1])

    @property
    def static_mu(self) -> float:
        return self.surface.static_mu_at(self.temperature_c, self.pressure_mpa)

    def mu_at(self, v_m_s):
        return self.surface.mu_at(v_m_s, self.temperature_c, self.pressure_mpa)

    def dmu_dv_at(self, v_m_s):
        return self.surface.dmu_dv_at(v_m_s, self.temperature_c, self.pressure_mpa)

    def mean_gradient(self, v_lo_m_s: float, v_hi_m_s: float) -> float:
        """Mean gradient [s/m] over a slip range (``FrictionCurve.mean_gradient``)."""
        if v_hi_m_s <= v_lo_m_s:
            return float(self.dmu_dv_at(v_lo_m_s))
        return float((self.mu_at(v_hi_m_s) - self.mu_at(v_lo_m_s)) / (v_hi_m_s - v_lo_m_s))


class SurfaceTable:
    """The model's friction table: PCHIP ``Table`` nodes on a (T, p) grid, one point at a
    time (a mu(v) curve is the one-node case and evaluates as its ``Table`` exactly)."""

    __slots__ = ("temperature_c", "pressure_mpa", "nodes")

    def __init__(self, temperature_c, pressure_mpa, nodes):
        self.temperature_c = [float(t) for t in temperature_c] or [0.0]
        self.pressure_mpa = [float(p) for p in pressure_mpa] or [0.0]
        self.nodes = nodes          # nodes[i][j]: the Table of (T_i, p_j)

    @classmethod
    def of(cls, law) -> "SurfaceTable":
        """The table of a law: a ``FrictionCurve`` (one node) or a ``FrictionSurface``.

        These are the law shapes both solvers integrate (the compiled one packs this table,
        ``solve/packed.pack_surface``); any other law raises TypeError rather than being
        read as one of them: tabulate it as a curve or a surface, or teach ``SurfaceTable``,
        ``pack_surface`` and ``compiled_model.surface_value`` its shape."""
        if not isinstance(law, (FrictionCurve, FrictionSurface)):
            raise TypeError(f"the solvers integrate a FrictionCurve or a FrictionSurface, got "
                            f"{type(law).__name__!r}: give the law as such a table")
        if isinstance(law, FrictionSurface):
            nt, n_p, _ = law.shape
            return cls(law.temperature_c, law.pressure_mpa,
                       [[Table(law.speed_m_s, law.node_mu(i, j)) for j in range(n_p)]
                        for i in range(nt)])
        return cls((), (), [[Table(law.speed_m_s, law.mu)]])

    def value(self, v_m_s: float, temperature_c: float, pressure_mpa: float) -> float:
        """mu [-] at v [m/s] (flat beyond the table), T [degC], p [MPa] (flat beyond)."""
        nodes = self.nodes
        if len(nodes) == 1 and len(nodes[0]) == 1:
            return nodes[0][0].value(v_m_s)
        i, wt = axis_weight(self.temperature_c, temperature_c)
        j, wp = axis_weight(self.pressure_mpa, pressure_mpa)
        return blend(lambda a, b: nodes[a][b].value(v_m_s), i, wt, j, wp)
