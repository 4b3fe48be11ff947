"""Linear sub-cases: free vibration of the simulated driveline against its eigenvalues.

The right-hand side of model/driveline.py (what the solver integrates) and the matrices of
driveline.mass_stiffness_damping (what the linear analysis uses) are written separately. A
free vibration started in one eigenvector of the matrices must oscillate in the simulation
at that eigenvector's natural frequency, within 1 %, for the clutch slipping (disc free of
the engine) and locked (disc one body with the engine). Damping, engine torque and road load
are switched off through vehicle overrides so that the undamped frequencies are exact.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.linear import undamped_frequencies_hz
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.simulation.engagement import initial_state

CONSERVATIVE = {
    "damping.modal_damping_ratio": 0.0, "damper.hysteresis_torque": 0.0,
    "vehicle.rolling_resistance_coefficient": 0.0, "vehicle.drag_area": 0.0,
    "engine.full_load_torque": [0.0] * 11, "engine.friction_torque_idle": 0.0,
    "engine.friction_torque_slope": 0.0,
}
HELD_PRESSED = DriverProfile(start_s=1e3, pedal_release_s=1.0)      # clamp load 0
HELD_RELEASED = DriverProfile(shape="table", table_time_s=(0.0, 1e3), table_travel=(0.0, 0.0))
TWIST_RAD = 0.01        # keeps the disc-hub damper inside its first stage (knee 3 deg)


def _model():
    return dv.build_model(load_vehicle(overrides=CONSERVATIVE), FrictionCurve.linear(0.43, 0.0))


def _modes(dl, locked: bool):
    """Undamped frequencies [Hz] and mode shapes over the 7 torsional DOFs."""
    M, K, _ = dv.mass_stiffness_damping(dl, dl.damper.k1_pos, locked=locked)
    w2, vecs = np.linalg.eig(np.linalg.solve(M, K))
    order = np.argsort(w2.real)
    freqs = np.sqrt(np.clip(w2.real[order], 0, None)) / (2 * np.pi)
    shapes = vecs[:, order].real
    if locked:  # expand (engine+disc, hub, ...) to the 7 slots
        shapes = np.vstack([shapes[0], shapes])
    # each shape is a mode of the matrices (K v = w^2 M v), and the rigid-body count is the
    # number of unconnected bodies: the engine and the rest while slipping, one when locked
    w2_sorted = (2 * np.pi * freqs) ** 2
    vecs = vecs[:, order].real
    residual = K @ vecs - M @ vecs * w2_sorted
    assert np.abs(residual).max() <= 1e-9 * np.abs(K).max()
    assert int(np.sum(freqs < 1e-3)) == (1 if locked else 2)
    return freqs, shapes


@pytest.mark.parametrize("n", [2, 3, 7])
def test_undamped_frequencies_of_a_uniform_free_chain_are_the_closed_form(n):
    """n equal inertias J joined by n - 1 equal springs k, both ends free:
    w_j = 2 sqrt(k/J) sin(j pi / (2 n)), j = 0..n-1 (the discrete string)."""
    j_kgm2, k_nm_rad = 0.35, 820.0
    M = np.eye(n) * j_kgm2
    K = np.zeros((n, n))
    for i in range(n - 1):
        K[i:i + 2, i:i + 2] += k_nm_rad * np.array([[1.0, -1.0], [-1.0, 1.0]])
    expected_hz = [2 * np.sqrt(k_nm_rad / j_kgm2) * np.sin(j * np.pi / (2 * n)) / (2 * np.pi)
                   for j in range(n)]
    assert undamped_frequencies_hz(M, K) == pytest.approx(expected_hz, abs=1e-9)


def test_undamped_frequencies_of_two_unequal_inertias_and_a_grounded_pair():
    """Two inertias on one spring: 0 and sqrt(k (J1 + J2) / (J1 J2)); the same pair with
    the first grounded through k as well: the roots of J1 J2 w^4 - k (2 J2 + J1) w^2 + k^2."""
    j1, j2, k = 0.2, 1.7, 5000.0
    M = np.diag([j1, j2])
    free = undamped_frequencies_hz(M, k * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    assert free == pytest.approx([0.0, np.sqrt(k * (j1 + j2) / (j1 * j2)) / (2 * np.pi)],
                                 abs=1e-9)
    b, c = k * (2 * j2 + j1) / (j1 * j2), k * k / (j1 * j2)
    w2 = [(b - np.sqrt(b * b - 4 * c)) / 2, (b + np.sqrt(b * b - 4 * c)) / 2]
    grounded = undamped_frequencies_hz(M, k * np.array([[2.0, -1.0], [-1.0, 1.0]]))
    assert grounded == pytest.approx(np.sqrt(w2) / (2 * np.pi), rel=1e-12)


def _zero_crossing_frequency_hz(t, x) -> float:
    """Mean frequency [Hz] from linearly interpolated upward zero crossings."""
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return (len(tc) - 1) / (tc[-1] - tc[0])


def _free_vibration(model, driver, mode: int, shape, duration_s: float):
    """Integrate the model's RHS from the static state plus ``shape`` as angles."""
    y0 = initial_state(model, driver)
    y0[dv.W] = 0.0                       # engine at rest: no slip-speed dependence matters
    y0[dv.UF] = 0.0
    scale = TWIST_RAD / np.max(np.abs(np.diff(shape[1:])))  # largest relative twist
    y0[dv.TH:dv.TH + 7] = scale * shape
    y0[dv.TYRE] = y0[dv.TH + 5] - y0[dv.TH + 6]   # the tyres' tread carries their twist
    offset = y0[dv.TH + 1] - y0[dv.TH]
    t = np.linspace(0.0, duration_s, int(duration_s * 4000) + 1)
    sol = solve_ivp(dv.rhs, (0.0, duration_s), y0, method="DOP853", t_eval=t,
                    rtol=1e-10, atol=1e-12, args=(model, driver, mode, offset, 1.0))
    assert sol.success, sol.message
    return sol.t, sol.y


# (clutch locked?, mode index, the twist that moves in that mode): slipping has two rigid-body
# modes (engine alone, driveline alone), locked has one.
CASES = [(False, 2, "tyres"), (False, 3, "gearbox"), (True, 1, "tyres"), (True, 2, "gearbox")]
TWIST_DOFS = {"tyres": (5, 6), "gearbox": (2, 3)}


@pytest.mark.parametrize("locked, mode_index, twist", CASES)
def test_free_vibration_matches_eigenfrequency(locked, mode_index, twist):
    model = _model()
    freqs, shapes = _modes(model.driveline, locked=locked)
    driver, mode = (HELD_RELEASED, dv.STUCK) if locked else (HELD_PRESSED, dv.SLIP)
    t, y = _free_vibration(model, driver, mode, shapes[:, mode_index],
                           duration_s=40.0 / freqs[mode_index])
    a, b = TWIST_DOFS[twist]
    angle = y[dv.TH + a] - y[dv.TH + b]
    measured = _zero_crossing_frequency_hz(t, angle - angle.mean())
    assert measured == pytest.approx(freqs[mode_index], rel=0.01)


def test_locked_clamp_holds_the_disc_with_the_engine():
    """With the pedal released the locked free vibration never needs more than capacity."""
    model = _model()
    freqs, shapes = _modes(model.driveline, locked=True)
    t, y = _free_vibration(model, HELD_RELEASED, dv.STUCK, shapes[:, 1], 5.0 / freqs[1])
    offset = y[dv.TH + 1, 0] - y[dv.TH, 0]
    dl = model.driveline
    for k in range(0, t.size, 50):
        _, sig = dv.evaluate(t[k], y[:, k], model, HELD_RELEASED, dv.STUCK, offset, 1.0)
        assert abs(sig[1]) < dl.faces * model.mu_static * sig[3] * dl.radius_m
