"""Linear analysis: the paper's 1-DOF model (eqs. 6-20) and the multi-DOF judder mode.

The slipping driveline, linearised about a take-up operating point, is the 7-DOF system of
``driveline.mass_stiffness_damping`` plus the friction damping of eq. 5,
``dM_f/d omega = n F_n R^2 dmu/dv``, acting between the engine side and the disc. Its judder
mode is the first elastic mode of the slipping system; its damping ratio falls as dmu/dv
becomes negative, and the **critical gradient** is the dmu/dv at which that ratio is zero.
"""

from __future__ import annotations

import cmath
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from clutch_judder.physics.driveline import Driveline, mass_stiffness_damping
from clutch_judder.physics.friction import friction_damping_nms

# Search interval for the critical gradient [s/m]; far beyond any lining's gradient.
CRITICAL_SEARCH_S_M = (-1.0, 1.0)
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
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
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
    c_f = friction_damping_nms(dmu_dv_s_m, clamp_load_n, dl.radius_m, dl.faces)
    C = C.copy()
    C[0, 0] += c_f
    C[1, 1] += c_f
    C[0, 1] -= c_f
    C[1, 0] -= c_f
    return M, K, C


def judder_mode(dl: Driveline, damper_stiffness: float, clamp_load_n: float,
                dmu_dv_s_m: float) -> Mode:
    """The first elastic mode of the slipping driveline (the judder mode)."""
    found = modes(*slipping_matrices(dl, damper_stiffness, clamp_load_n, dmu_dv_s_m))
    if not found:
        raise ValueError("the slipping driveline has no oscillatory mode")
    return found[0]


def critical_gradient(dl: Driveline, damper_stiffness: float, clamp_load_n: float) -> float:
    """dmu/dv [s/m] at which the judder mode's damping ratio crosses zero (NaN if none)."""
    if clamp_load_n <= 0.0:
        return float("nan")

    def zeta(g):
        return judder_mode(dl, damper_stiffness, clamp_load_n, g).damping_ratio

    lo, hi = CRITICAL_SEARCH_S_M
    if zeta(lo) * zeta(hi) > 0:
        return float("nan")
    return brentq(zeta, lo, hi, xtol=1e-9)
