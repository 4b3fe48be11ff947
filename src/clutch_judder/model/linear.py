"""Linear analysis: the paper's 1-DOF model (eqs. 6-20) and the multi-DOF judder mode.

The slipping driveline, linearised about a take-up operating point, is the 7-DOF system of
``driveline.mass_stiffness_damping`` plus the friction damping of eq. 5,
``dM_f/d omega = n F_n R^2 dmu/dv``, acting between the engine side and the disc. Its judder
mode is the first elastic mode of the slipping system; its damping ratio falls as dmu/dv
becomes negative, and the **critical gradient** is the dmu/dv at which that ratio is zero.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from clutch_judder.model.driveline import Driveline, mass_stiffness_damping
from clutch_judder.model.friction import friction_damping_nms

# Search interval for the critical gradient [s/m]; far beyond any lining's gradient.
CRITICAL_SEARCH_S_M = (-1.0, 1.0)
# First step of the outward search (doubling): well below any critical gradient seen (~1e-3).
CRITICAL_FIRST_STEP_S_M = 1e-6
# Eigenvalues below this magnitude [rad/s] are rigid-body modes, not vibration modes.
RIGID_BODY_RAD_S = 1e-3


@dataclass(frozen=True)
class Mode:
    """A damped mode: frequency [Hz], damping ratio [-], eigenvalue [1/s], shape."""

    frequency_hz: float
    damping_ratio: float
    eigenvalue: complex
    shape: np.ndarray


# --- the paper's analytic 1-DOF model ----------------------------------------------------

def one_dof_roots(mass: float, damping: float, stiffness: float, clamp_load_n: float,
                  dmu_dv_s_m: float) -> tuple[complex, complex]:
    """Roots s of m s^2 + (c + F_n dmu/dv) s + k = 0 (eq. 14; eqs. 17-18 with their 2m).

    Units: mass [kg], damping [N s/m], stiffness [N/m], clamp load [N], gradient [s/m];
    roots [1/s]. The real part -(c + F_n dmu/dv) / 2m is the growth (> 0) or decay rate.
    """
    a = (damping + clamp_load_n * dmu_dv_s_m) / (2.0 * mass)
    root = cmath.sqrt(a * a - stiffness / mass)
    return -a + root, -a - root


def one_dof_critical_gradient(damping: float, clamp_load_n: float) -> float:
    """Gradient below which the 1-DOF model self-excites: -c / F_n [s/m] (eqs. 19-20)."""
    return -damping / clamp_load_n


def one_dof_is_stable(damping: float, clamp_load_n: float, dmu_dv_s_m: float) -> bool:
    """Eq. 19: stable when dmu/dv >= -c / F_n."""
    return dmu_dv_s_m >= one_dof_critical_gradient(damping, clamp_load_n)


# --- the multi-DOF slipping driveline ------------------------------------------------------

def modes(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> list[Mode]:
    """Oscillatory modes of M x'' + C x' + K x = 0, sorted by undamped frequency."""
    minv = np.linalg.inv(M)
    return _modes_of(-minv @ K, -minv @ C)


def _modes_of(neg_minv_k: np.ndarray, neg_minv_c: np.ndarray) -> list[Mode]:
    """``modes`` from -M^-1 K and -M^-1 C: the state matrix [[0, I], [-M^-1 K, -M^-1 C]]
    assembled in place (the values ``np.block`` gives, without its cost)."""
    n = neg_minv_k.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[np.arange(n), n + np.arange(n)] = 1.0
    A[n:, :n] = neg_minv_k
    A[n:, n:] = neg_minv_c
    lam, vec = np.linalg.eig(A)
    out = []
    for i in np.flatnonzero((lam.imag > 0.0) & (np.abs(lam) > RIGID_BODY_RAD_S)):
        wn = abs(lam[i])
        out.append(Mode(wn / (2 * np.pi), -lam[i].real / wn, complex(lam[i]), vec[:n, i]))
    return sorted(out, key=lambda m: abs(m.eigenvalue))


def undamped_frequencies_hz(M: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Natural frequencies [Hz] of M x'' + K x = 0, rigid-body (zero) modes included."""
    w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    return np.sort(np.sqrt(np.clip(w2, 0.0, None))) / (2 * np.pi)


def slipping_matrices(dl: Driveline, damper_stiffness: float, clamp_load_n: float,
                      dmu_dv_s_m: float):
    """M, K, C of the slipping driveline including the friction damping of eq. 5."""
    M, K, C = mass_stiffness_damping(dl, damper_stiffness, locked=False)
    return M, K, _with_friction_damping(C, dl, clamp_load_n, dmu_dv_s_m)


def _with_friction_damping(C: np.ndarray, dl: Driveline, clamp_load_n: float,
                           dmu_dv_s_m: float) -> np.ndarray:
    """A copy of ``C`` with eq. 5's friction damping between engine side and disc."""
    c_f = friction_damping_nms(dmu_dv_s_m, clamp_load_n, dl.radius_m, dl.faces)
    C = C.copy()
    C[0, 0] += c_f
    C[1, 1] += c_f
    C[0, 1] -= c_f
    C[1, 0] -= c_f
    return C


def judder_mode(dl: Driveline, damper_stiffness: float, clamp_load_n: float,
                dmu_dv_s_m: float) -> Mode:
    """The judder mode: the damped mode most like the first elastic slipping mode.

    Strong friction damping (either sign) moves and reshapes the eigenvalues, so the mode is
    tracked by shape, with the modal assurance criterion against the undamped first elastic
    mode of the slipping driveline, rather than by frequency order.
    """
    return _JudderModes(dl, damper_stiffness, clamp_load_n).at(dmu_dv_s_m)


class _JudderModes:
    """``judder_mode`` at one operating point for any gradient: what does not depend on the
    gradient (M, K, C without friction, M^-1 products, the reference shape) is computed once,
    with the same operations as per call, so every mode is the same to the bit. A critical
    gradient search evaluates ~20 gradients."""

    def __init__(self, dl: Driveline, damper_stiffness: float, clamp_load_n: float):
        M, K, self._c0 = mass_stiffness_damping(dl, damper_stiffness, locked=False)
        self._dl, self._clamp_load_n = dl, clamp_load_n
        self._neg_minv = -np.linalg.inv(M)
        n = M.shape[0]
        # the state matrix of _modes_of without its damping block, filled in once
        self._state = np.zeros((2 * n, 2 * n))
        self._state[np.arange(n), n + np.arange(n)] = 1.0
        self._state[n:, :n] = self._neg_minv @ K
        w2, vecs = np.linalg.eig(np.linalg.solve(M, K))
        order = np.argsort(w2.real)
        elastic = [i for i in order if w2[i].real > RIGID_BODY_RAD_S**2]
        self._reference = vecs[:, elastic[0]].real if elastic else None
        if self._reference is not None:
            self._reference_norm = np.vdot(self._reference, self._reference).real

    def at(self, dmu_dv_s_m: float) -> Mode:
        """The judder mode with the friction damping of ``dmu_dv_s_m`` [s/m].

        ``_modes_of`` and the MAC choice of ``judder_mode`` with the same operations on the
        same values, without building a ``Mode`` for each candidate: the mode most like the
        reference shape, the first of the candidates in order of |eigenvalue| on a tie.
        """
        n = self._state.shape[0] // 2
        A = self._state.copy()
        A[n:, n:] = self._neg_minv @ _with_friction_damping(self._c0, self._dl,
                                                            self._clamp_load_n, dmu_dv_s_m)
        lam, vec = np.linalg.eig(A)
        found = np.flatnonzero((lam.imag > 0.0) & (np.abs(lam) > RIGID_BODY_RAD_S))
        if not found.size:
            raise ValueError("the slipping driveline has no oscillatory mode")
        if self._reference is None:
            raise IndexError("the slipping driveline has no elastic mode")
        ordered = sorted(found, key=lambda i: abs(complex(lam[i])))
        best = max(ordered, key=lambda i: self._mac(vec[:n, i]))
        wn = abs(lam[best])
        return Mode(wn / (2 * np.pi), -lam[best].real / wn, complex(lam[best]), vec[:n, best])

    def _mac(self, shape: np.ndarray) -> float:
        """``_mac(reference, shape)``, the reference's own product computed once."""
        return float(abs(np.vdot(self._reference, shape)) ** 2
                     / (self._reference_norm * np.vdot(shape, shape).real))


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2) of two mode shapes."""
    return float(abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def critical_gradient(dl: Driveline, damper_stiffness: float, clamp_load_n: float) -> float:
    """The gradient dmu/dv [s/m] nearest zero at which the judder mode's damping ratio is 0.

    Far from zero the friction damping makes the mode overdamped or a real divergence and the
    damping ratio is no longer monotone in the gradient, so a bracket over a wide interval can
    hold several roots. The search therefore walks out from dmu/dv = 0 (where the driveline's
    own damping makes the mode stable) in doubling steps towards negative gradients and refines
    the first sign change: the smallest falling gradient that makes the mode self-excited.
    NaN when the clamp load is not positive or no sign change lies within
    ``CRITICAL_SEARCH_S_M``.
    """
    if clamp_load_n <= 0.0:
        return float("nan")
    return _critical_gradient(_JudderModes(dl, damper_stiffness, clamp_load_n))


def _critical_gradient(judder: _JudderModes) -> float:
    """``critical_gradient`` on the judder modes of one operating point."""
    ratios: dict[str, float] = {}

    def zeta(g):
        # brentq evaluates the bracket's ends again, which the walk has just evaluated
        key = float(g).hex()
        if key not in ratios:
            ratios[key] = judder.at(g).damping_ratio
        return ratios[key]

    z0 = zeta(0.0)
    limit = CRITICAL_SEARCH_S_M[0] if z0 > 0 else CRITICAL_SEARCH_S_M[1]
    step = math.copysign(CRITICAL_FIRST_STEP_S_M, limit)
    g_prev, g = 0.0, step
    while abs(g) <= abs(limit):
        if zeta(g) * z0 <= 0.0:
            return brentq(zeta, min(g_prev, g), max(g_prev, g), xtol=1e-12)
        g_prev, g = g, 2.0 * g
    return float("nan")


@dataclass(frozen=True)
class JudderAssessment:
    """Linear judder-mode figures of one take-up.

    Attributes:
        frequency_hz: judder-mode frequency with the friction damping included [Hz].
        damping_ratio: its damping ratio [-]; negative means self-excited.
        critical_dmu_dv_s_m: gradient at which the damping ratio is zero [s/m].
        margin_s_m: ``dmu_dv_s_m - critical_dmu_dv_s_m`` [s/m]; negative means unstable.
        dmu_dv_s_m: the gradient assessed [s/m]; clamp_load_n: the clamp load assessed [N].
    """

    frequency_hz: float
    damping_ratio: float
    critical_dmu_dv_s_m: float
    margin_s_m: float
    dmu_dv_s_m: float
    clamp_load_n: float


def assess_judder(dl: Driveline, dmu_dv_s_m: float, clamp_load_n: float,
                  transmitted_torque_nm: float) -> JudderAssessment:
    """Judder-mode frequency, damping ratio and critical gradient at an operating point.

    The damper is linearised at the angle that carries ``transmitted_torque_nm`` (the drive
    stage during a take-up); the friction damping is eq. 5 at ``clamp_load_n``.
    """
    k_damper = dl.damper.stiffness(dl.damper.angle_at(transmitted_torque_nm))
    nan = float("nan")
    if not clamp_load_n > 0.0:
        return JudderAssessment(nan, nan, nan, nan, dmu_dv_s_m, clamp_load_n)
    judder = _JudderModes(dl, k_damper, clamp_load_n)
    mode = judder.at(dmu_dv_s_m)
    critical = _critical_gradient(judder)
    return JudderAssessment(mode.frequency_hz, mode.damping_ratio, critical,
                            dmu_dv_s_m - critical, dmu_dv_s_m, clamp_load_n)


# --- forced response of the slipping driveline (issue 12, "Forced judder") ----------------

def clutch_torque_per_clamp_load_m(dl: Driveline, mu: float) -> float:
    """dM_f / dF_n = n mu R [N m per N] (eq. 1 at fixed mu): a clamp-load modulation's torque."""
    return dl.faces * mu * dl.radius_m


def forced_response(dl: Driveline, damper_stiffness: float, clamp_load_n: float,
                    dmu_dv_s_m: float, frequency_hz: float) -> complex:
    """Vehicle acceleration [m/s^2] per N m of clutch-torque modulation at ``frequency_hz``.

    The slipping driveline of ``slipping_matrices`` (the eq. 5 friction damping
    ``n F_n R^2 dmu/dv`` between engine and disc included) driven by a torque modulation
    ``dM(t) = Re(M e^(i w t))`` that the clutch applies to the disc and takes from the engine
    side (a clamp-load modulation dF_n gives ``M = n mu R dF_n``,
    ``clutch_torque_per_clamp_load_m``): ``(K - w^2 M + i w C) X = b M`` with ``b`` = -1 on
    the engine, +1 on the disc. Returns the complex receptance of the vehicle's fore-aft
    acceleration, ``-w^2 X_vehicle`` times wheel radius / overall ratio (the referred
    rotation's m per rad): ``a(t) = Re(H M e^(i w t))``. Valid for w > 0 (the slipping
    system has a rigid-body mode).
    """
    if not frequency_hz > 0.0:
        raise ValueError(f"frequency must be positive, got {frequency_hz!r} Hz")
    M, K, C = slipping_matrices(dl, damper_stiffness, clamp_load_n, dmu_dv_s_m)
    w = 2.0 * math.pi * frequency_hz
    b = np.zeros(M.shape[0])
    b[0], b[1] = -1.0, 1.0
    x = np.linalg.solve(K - w * w * M + 1j * w * C, b)
    return complex(-w * w * x[-1] * dl.wheel_over_ratio_m)


# --- the judder mode along a take-up (issue 18: stability where the judder builds) --------

@dataclass(frozen=True)
class LocalStability:
    """The judder mode at each of a take-up's instants (arrays of one length; NaN where the
    clamp load is not positive).

    Attributes:
        frequency_hz: judder-mode frequency with the local friction damping [Hz].
        damping_ratio: its damping ratio [-]; negative means self-excited at that instant.
        growth_rate_1_s: Re(eigenvalue) [1/s], the envelope's growth (> 0) or decay rate.
        critical_dmu_dv_s_m: gradient at which the mode is undamped at that clamp load [s/m].
        margin_s_m: local dmu/dv minus the critical gradient [s/m]; negative: self-excited.
    """

    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    growth_rate_1_s: np.ndarray
    critical_dmu_dv_s_m: np.ndarray
    margin_s_m: np.ndarray


class TakeUpModes:
    """The judder modes of one take-up's operating points, sharing what they can.

    Eq. 5's friction damping ``n F_n R^2 dmu/dv`` is the only place clamp load and gradient
    enter the linearised system, and only through their product, so one set of judder modes
    per damper stiffness serves every instant: built at ``reference_clamp_n`` F_ref, the mode
    at (F, g) is the mode at (F_ref, g F / F_ref), and the critical gradient at F is the one
    at F_ref times F_ref / F (eq. 20's -c / F_n scaling, exact for the multi-DOF mode too):
    one critical search per damper stage. At F = F_ref the figures are ``assess_judder``'s to
    the bit.
    """

    def __init__(self, dl: Driveline, reference_clamp_n: float):
        self.driveline, self.reference_clamp_n = dl, float(reference_clamp_n)  # [N]
        self._stages: dict[float, tuple[_JudderModes, float]] = {}

    def damper_stiffness(self, transmitted_torque_nm: float) -> float:
        """The damper's stiffness [N m/rad] at the angle that carries the torque [N m]."""
        damper = self.driveline.damper
        return damper.stiffness(damper.angle_at(float(transmitted_torque_nm)))

    def _stage(self, k_damper: float) -> tuple[_JudderModes, float]:
        if k_damper not in self._stages:
            judder = _JudderModes(self.driveline, k_damper, self.reference_clamp_n)
            self._stages[k_damper] = (judder, _critical_gradient(judder))
        return self._stages[k_damper]

    def critical_gradient(self, clamp_load_n: float, transmitted_torque_nm: float) -> float:
        """The critical gradient [s/m] at a clamp load [N] and damper torque [N m]."""
        critical_ref = self._stage(self.damper_stiffness(transmitted_torque_nm))[1]
        if clamp_load_n == self.reference_clamp_n:
            return critical_ref
        return critical_ref * self.reference_clamp_n / float(clamp_load_n)

    def mode(self, dmu_dv_s_m: float, clamp_load_n: float, transmitted_torque_nm: float
             ) -> Mode:
        """The judder mode at a gradient [s/m], clamp load [N] and damper torque [N m]."""
        judder = self._stage(self.damper_stiffness(transmitted_torque_nm))[0]
        if clamp_load_n == self.reference_clamp_n:
            return judder.at(dmu_dv_s_m)
        return judder.at(float(dmu_dv_s_m) * float(clamp_load_n) / self.reference_clamp_n)


def local_stability(dl: Driveline, dmu_dv_s_m, clamp_load_n, transmitted_torque_nm,
                    modes_at=None, shared: TakeUpModes | None = None) -> LocalStability:
    """The judder mode of the slipping driveline linearised at each instant of a take-up.

    Each instant i is an operating point: its local gradient dmu/dv [s/m] (of the friction law
    at that slip speed, interface temperature and contact pressure), its clamp load [N] and
    the torque [N m] its damper carries (the damper's stage stiffness), shared through
    ``shared`` (default: a ``TakeUpModes`` at the largest clamp load). The critical
    gradient and margin of every loaded instant cost no eigenproblem; the mode (frequency,
    damping ratio, growth rate) is computed where ``modes_at`` (a boolean mask, default all)
    asks, one 14 x 14 eigenproblem each, NaN elsewhere.
    """
    g = np.asarray(dmu_dv_s_m, dtype=float)
    f_n = np.asarray(clamp_load_n, dtype=float)
    torque = np.asarray(transmitted_torque_nm, dtype=float)
    out = np.full((5, g.size), np.nan)
    loaded = np.isfinite(g) & np.isfinite(f_n) & (f_n > 0.0) & np.isfinite(torque)
    if not loaded.any():
        return LocalStability(*out)
    if shared is None:
        shared = TakeUpModes(dl, float(f_n[loaded].max()))
    wanted = loaded if modes_at is None else loaded & np.asarray(modes_at, dtype=bool)
    for i in np.flatnonzero(loaded):
        out[3, i] = shared.critical_gradient(f_n[i], torque[i])
        out[4, i] = g[i] - out[3, i]
        if wanted[i]:
            mode = shared.mode(g[i], f_n[i], torque[i])
            out[:3, i] = mode.frequency_hz, mode.damping_ratio, mode.eigenvalue.real
    return LocalStability(*out)
