"""Friction at the clutch interface: the friction-law interface, mu-v curves, mean radius,
friction damping (eqs. 1-5).

The torque itself, ``M_f = n mu F_n R`` (eq. 1), is evaluated in ``model/driveline.py``.

A **friction law** gives mu(v, T, p) at slip speed ``v`` [m/s], interface temperature ``T``
[degC] and contact pressure ``p`` [MPa]: ``mu_at(v, T, p)``, its partial derivatives
``dmu_dv_at``, ``dmu_dT_at``, ``dmu_dp_at`` (same arguments), the static coefficient
``static_mu_at(T, p)``, the measured range
``valid_range`` (a :class:`ValidRange`) and ``at(T, p)``, its mu(v) slice at fixed conditions
(what the reached-gradient scores and the linear analysis read). :class:`FrictionCurve`, the
tabulated mu(v), is one law (it ignores T and p); ``model/friction_surface.py`` holds the
mu(v, T, p) tables.

Slip speed ``v`` [m/s] is the relative sliding speed at the mean friction radius ``R``:
``v = R * (omega_engine - omega_disc)``. A curve is defined for ``v >= 0``; torque for
negative slip follows from odd symmetry (friction opposes the slip).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator


def mean_friction_radius(r_outer_m: float, r_inner_m: float) -> float:
    """Mean friction radius R [m] of an annular lining under uniform pressure (eq. 2).

    ``R = 2/3 (Re^3 - Ri^3) / (Re^2 - Ri^2)``. The OCR prints R_o for R_e in the denominator.
    """
    if not 0.0 <= r_inner_m < r_outer_m:
        raise ValueError("need 0 <= inner radius < outer radius")
    return 2.0 / 3.0 * (r_outer_m**3 - r_inner_m**3) / (r_outer_m**2 - r_inner_m**2)


def friction_damping_nms(dmu_dv_s_m: float, clamp_load_n: float, mean_radius_m: float,
                         n_faces: int = 2) -> float:
    """Friction-induced damping dM_f/d omega = n F_n R^2 dmu/dv [N m s/rad] (eq. 5)."""
    return n_faces * clamp_load_n * mean_radius_m**2 * dmu_dv_s_m


@dataclass(frozen=True)
class ValidRange:
    """Where a law's data lie: (lowest, highest) of slip speed [m/s], temperature [degC] and
    pressure [MPa]; ``None`` for an axis the law does not depend on (nothing to leave)."""

    speed_m_s: tuple[float, float]
    temperature_c: tuple[float, float] | None = None
    pressure_mpa: tuple[float, float] | None = None

    def beyond(self, speed_m_s: float | None = None, temperature_c: float | None = None,
               pressure_mpa: float | None = None) -> tuple[float, float, float]:
        """How far a point lies outside the data on each axis: (dv [m/s], dT [degC],
        dp [MPa]), each >= 0 (0 inside, or for an axis given as None or not in the law)."""
        return (_distance(speed_m_s, self.speed_m_s),
                _distance(temperature_c, self.temperature_c),
                _distance(pressure_mpa, self.pressure_mpa))


def _distance(value: float | None, span: tuple[float, float] | None) -> float:
    """Distance of ``value`` outside the closed interval ``span`` (0 inside or when None)."""
    if value is None or span is None:
        return 0.0
    return max(span[0] - value, value - span[1], 0.0)


@dataclass(frozen=True)
class FrictionCurve:
    """A tabulated mu(v) curve, interpolated by a monotone cubic (PCHIP).

    PCHIP is C1 (the gradient dmu/dv that drives judder is continuous), never overshoots the
    data (no spurious negative-gradient wiggles between points of a monotone curve), and needs
    no smoothing parameter. Outside the table the curve is held flat at its end values: the
    gradient there is zero, and the sign-off report states how far a run went beyond the data.

    Attributes:
        speed_m_s: slip speeds, strictly increasing, >= 0 [m/s].
        mu: kinetic friction coefficient at each speed [-].
        mu_static: static coefficient at v = 0 [-]; defaults to the curve's value at v = 0.
    """

    speed_m_s: tuple[float, ...]
    mu: tuple[float, ...]
    mu_static: float | None = None

    def __post_init__(self) -> None:
        v = np.asarray(self.speed_m_s, dtype=float)
        m = np.asarray(self.mu, dtype=float)
        if v.ndim != 1 or v.size < 2 or v.size != m.size:
            raise ValueError("a friction curve needs at least two (speed, mu) points")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(m))):
            raise ValueError("friction curve values must be finite")
        if v[0] < 0 or np.any(np.diff(v) <= 0):
            raise ValueError("slip speeds must be non-negative and strictly increasing")
        if np.any(m < 0) or (self.mu_static is not None and self.mu_static < 0):
            raise ValueError("friction coefficients must not be negative")
        object.__setattr__(self, "_interp", PchipInterpolator(v, m, extrapolate=False))
        object.__setattr__(self, "_deriv", self._interp.derivative())

    @classmethod
    def linear(cls, mu0: float, gradient_s_m: float, v_max_m_s: float = 40.0,
               pivot_m_s: float = 0.0) -> "FrictionCurve":
        """Straight line mu = mu0 + g (v - pivot) over [0, v_max] (the paper's laws, eq. 24)."""
        v = np.array([0.0, v_max_m_s])
        return cls(tuple(v), tuple(mu0 + gradient_s_m * (v - pivot_m_s)))

    @property
    def v_min_m_s(self) -> float:
        return float(self.speed_m_s[0])

    @property
    def v_max_m_s(self) -> float:
        return float(self.speed_m_s[-1])

    @property
    def static_mu(self) -> float:
        """Static friction coefficient [-] used for the stick capacity."""
        return float(self.mu_static) if self.mu_static is not None else float(self.mu_at(0.0))

    def mu_at(self, v_m_s, temperature_c=None, pressure_mpa=None):
        """Kinetic mu at slip speed |v| [m/s]; flat beyond the table (T, p ignored)."""
        v = np.clip(np.abs(np.asarray(v_m_s, dtype=float)), self.v_min_m_s, self.v_max_m_s)
        out = self._interp(v)
        return float(out) if np.ndim(out) == 0 else out

    def dmu_dv_at(self, v_m_s, temperature_c=None, pressure_mpa=None):
        """Gradient dmu/dv [s/m] at slip speed |v|; zero beyond the table (T, p ignored)."""
        v = np.abs(np.asarray(v_m_s, dtype=float))
        inside = (v >= self.v_min_m_s) & (v <= self.v_max_m_s)
        d = np.where(inside, self._deriv(np.clip(v, self.v_min_m_s, self.v_max_m_s)), 0.0)
        return float(d) if np.ndim(d) == 0 else d

    def mean_gradient(self, v_lo_m_s: float, v_hi_m_s: float) -> float:
        """Mean gradient (mu(v_hi) - mu(v_lo)) / (v_hi - v_lo) [s/m] over a slip range."""
        if v_hi_m_s <= v_lo_m_s:
            return float(self.dmu_dv_at(v_lo_m_s))
        return float((self.mu_at(v_hi_m_s) - self.mu_at(v_lo_m_s)) / (v_hi_m_s - v_lo_m_s))

    # ---- the friction-law interface: mu(v) is independent of temperature and pressure

    def dmu_dT_at(self, v_m_s, temperature_c=None, pressure_mpa=None):
        """dmu/dT [1/degC]: zero (a mu(v) curve does not depend on temperature)."""
        return np.zeros(np.shape(v_m_s)) if np.ndim(v_m_s) else 0.0

    def dmu_dp_at(self, v_m_s, temperature_c=None, pressure_mpa=None):
        """dmu/dp [1/MPa]: zero (a mu(v) curve does not depend on pressure)."""
        return self.dmu_dT_at(v_m_s)

    def static_mu_at(self, temperature_c=None, pressure_mpa=None) -> float:
        """Static coefficient [-] (``static_mu``; T and p ignored)."""
        return self.static_mu

    @property
    def valid_range(self) -> ValidRange:
        """The measured slip-speed range; no temperature or pressure axis."""
        return ValidRange((self.v_min_m_s, self.v_max_m_s))

    @property
    def depends_on_conditions(self) -> bool:
        """Whether mu changes with temperature or pressure (never, for a mu(v) curve)."""
        return False

    def at(self, temperature_c=None, pressure_mpa=None) -> "FrictionCurve":
        """The mu(v) slice at fixed conditions: the curve itself."""
        return self
