"""The torsional driveline: referral (eqs. 21-22), linear matrices, right-hand side, road load."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve, mean_friction_radius
from clutch_judder.model.vehicle import load_vehicle

CURVE = FrictionCurve.linear(0.43, -0.004)
DRIVER = DriverProfile(pedal_release_s=5.0)
RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def model(vehicle):
    return dv.build_model(vehicle, CURVE)


def _state(model, lift_m: float) -> np.ndarray:
    """A driveline in motion (engine faster than disc), the plate held at ``lift_m``."""
    y = np.zeros(dv.N_STATES)
    y[dv.TH:dv.TH + 7] = [0.3, 0.28, 0.25, 0.249, 0.24, 0.23, 0.229]
    y[dv.W:dv.W + 7] = [85.0, 60.0, 59.0, 58.5, 58.0, 57.7, 57.6]
    y[dv.XP] = lift_m
    y[dv.UF] = 0.2
    return y


# --- referral -----------------------------------------------------------------------------

def test_inertias_are_referred_to_the_input_shaft(vehicle, model):
    p, dl = vehicle.parameters, model.driveline
    i_g = p.driveline.gear_ratio
    i_all = i_g * p.driveline.final_drive_ratio
    expected = [
        p.inertia.crankshaft + p.inertia.flywheel + p.inertia.cover + p.inertia.pressure_plate,
        p.inertia.friction_disc,
        p.inertia.hub + p.inertia.input_shaft,
        p.inertia.gearbox,
        p.inertia.differential / i_g**2,          # eq. 21
        p.inertia.wheels / i_all**2,              # eq. 22
        p.vehicle.mass * p.wheel_radius_m**2 / i_all**2,
    ]
    np.testing.assert_allclose(dl.inertia, expected, rtol=1e-12)
    assert dl.overall_ratio == pytest.approx(i_all)


def test_stiffnesses_are_referred_to_the_input_shaft(vehicle, model):
    p, dl = vehicle.parameters, model.driveline
    i_g = p.driveline.gear_ratio
    i_all = i_g * p.driveline.final_drive_ratio
    kappa = p.calibration.post_gearbox_stiffness_factor
    per_deg = 180.0 / math.pi
    # the file's N m/deg, converted here independently of the loader
    assert p.stiffness.gearbox == pytest.approx(150.0 * per_deg)
    expected = [
        p.stiffness.gearbox,
        kappa * p.stiffness.driveshaft / i_g**2,
        kappa * p.stiffness.half_shafts / i_all**2,
        kappa * p.stiffness.tyres / i_all**2,
    ]
    np.testing.assert_allclose(dl.shaft_k, expected, rtol=1e-12)
    beta = p.damping.modal_damping_ratio / (math.pi * p.damping.reference_frequency)
    np.testing.assert_allclose(dl.shaft_c, [beta * k for k in expected], rtol=1e-12)


def test_friction_and_road_parameters(vehicle, model):
    p, dl = vehicle.parameters, model.driveline
    assert dl.radius_m == pytest.approx(
        mean_friction_radius(p.lining.outer_radius, p.lining.inner_radius))
    assert dl.faces == 2
    assert dl.wheel_over_ratio_m == pytest.approx(
        math.sqrt(p.inertia.vehicle / p.vehicle.mass) / p.overall_ratio)
    assert dl.grade_n == 0.0
    assert dl.rolling_n == pytest.approx(
        p.vehicle.mass * p.vehicle.gravity * p.vehicle.rolling_resistance_coefficient)


# --- linear matrices ----------------------------------------------------------------------

@pytest.mark.parametrize("locked", [False, True])
def test_matrices_are_symmetric_with_a_rigid_body_null_vector(model, locked):
    dl = model.driveline
    M, K, C = dv.mass_stiffness_damping(dl, dl.damper.k2_pos, locked=locked)
    n = 6 if locked else 7
    for mat in (M, K, C):
        assert mat.shape == (n, n)
        np.testing.assert_array_equal(mat, mat.T)
    ones = np.ones(n)
    scale = max(dl.shaft_k)
    np.testing.assert_allclose(K @ ones, 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(C @ ones, 0.0, atol=1e-12 * scale)
    assert np.all(np.linalg.eigvalsh(K) > -1e-9 * scale)       # positive semi-definite
    assert np.all(np.linalg.eigvalsh(M) > 0.0)


def test_slipping_engine_has_no_spring(model):
    dl = model.driveline
    _, K, C = dv.mass_stiffness_damping(dl, dl.damper.k1_pos, locked=False)
    assert np.all(K[0] == 0.0) and np.all(C[0] == 0.0)
    # the damper joins disc (1) and hub (2)
    assert K[1, 2] == -dl.damper.k1_pos
    assert C[1, 2] == pytest.approx(-dl.hysteresis_nm / dl.hysteresis_w)
    # a slipping K has two rigid-body modes: engine alone, and the rest
    assert np.linalg.matrix_rank(K) == 5


def test_locked_reduction_merges_engine_and_disc(model):
    dl = model.driveline
    k_d = dl.damper.k2_pos
    M7, K7, _ = dv.mass_stiffness_damping(dl, k_d, locked=False)
    M6, K6, _ = dv.mass_stiffness_damping(dl, k_d, locked=True)
    assert M6[0, 0] == pytest.approx(dl.inertia[0] + dl.inertia[1])
    np.testing.assert_array_equal(np.diag(M6)[1:], dl.inertia[2:])
    np.testing.assert_array_equal(K6[1:, 1:], K7[2:, 2:])      # hub onwards unchanged
    assert K6[0, 1] == K7[1, 2] == -k_d and K6[0, 0] == k_d
    assert np.linalg.matrix_rank(K6) == 5


# --- right-hand side ------------------------------------------------------------------------

def test_stuck_mode_moves_engine_and_disc_together(model):
    y = _state(model, -0.4e-3)
    offset = -0.02
    dydt, (t_eng, t_clutch, t_dmp, clamp, *_rest) = dv.evaluate(0.5, y, model, DRIVER,
                                                                dv.STUCK, offset, 1.0)
    j_e, j_d = model.driveline.inertia[:2]
    assert clamp > 0.0
    assert dydt[dv.TH + 1] == 0.0 and dydt[dv.W + 1] == 0.0     # frozen disc slots
    a_engine = dydt[dv.W]
    assert (t_eng - t_clutch) / j_e == pytest.approx(a_engine, rel=1e-12)
    assert (t_clutch - t_dmp) / j_d == pytest.approx(a_engine, rel=1e-9)
    # the damper sees the disc at engine angle + offset
    th_rel = y[dv.TH] + offset - y[dv.TH + 2]
    w_rel = y[dv.W] - y[dv.W + 2]
    dl = model.driveline
    assert t_dmp == pytest.approx(dl.damper.torque(th_rel)
                                  + dl.hysteresis_nm * math.tanh(w_rel / dl.hysteresis_w))


def test_stuck_mode_ignores_the_frozen_disc_slots(model):
    y = _state(model, -0.4e-3)
    base = dv.rhs(0.5, y, model, DRIVER, dv.STUCK, -0.02, 1.0)
    y2 = y.copy()
    y2[dv.TH + 1] += 1.7
    y2[dv.W + 1] -= 30.0
    np.testing.assert_array_equal(dv.rhs(0.5, y2, model, DRIVER, dv.STUCK, -0.02, 1.0), base)


def test_open_clutch_decouples_engine_and_disc(model):
    y = _state(model, 1.0e-3)     # plate lifted off the cushion: no clamp load
    dydt, (t_eng, t_clutch, t_dmp, clamp, *_rest) = dv.evaluate(0.5, y, model, DRIVER,
                                                                dv.SLIP, 0.0, 1.0)
    j_e, j_d = model.driveline.inertia[:2]
    assert clamp == 0.0 and t_clutch == 0.0
    assert t_eng == model.engine.torque(y[dv.W], y[dv.UF], y[dv.TH])
    assert dydt[dv.W] == pytest.approx(t_eng / j_e, rel=1e-12)
    assert dydt[dv.W + 1] == pytest.approx(-t_dmp / j_d, rel=1e-12)
    # moving the disc does not move the engine, and the other way round
    y_disc = y.copy()
    y_disc[dv.TH + 1] += 0.05
    y_disc[dv.W + 1] += 10.0
    assert dv.rhs(0.5, y_disc, model, DRIVER, dv.SLIP, 0.0, 1.0)[dv.W] == dydt[dv.W]
    y_eng = y.copy()
    y_eng[dv.W] += 10.0
    assert dv.rhs(0.5, y_eng, model, DRIVER, dv.SLIP, 0.0, 1.0)[dv.W + 1] == dydt[dv.W + 1]


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_slipping_clutch_transmits_n_mu_fn_r(model, direction):
    y = _state(model, -0.5e-3)
    if direction < 0:
        y[dv.W], y[dv.W + 1] = y[dv.W + 1], y[dv.W]
    dydt, (t_eng, t_clutch, _t_dmp, clamp, *_rest) = dv.evaluate(0.5, y, model, DRIVER,
                                                                 dv.SLIP, 0.0, direction)
    dl = model.driveline
    v_slip = dl.radius_m * abs(y[dv.W] - y[dv.W + 1])
    expected = direction * 2 * CURVE.mu_at(v_slip) * clamp * dl.radius_m
    assert clamp > 0.0
    assert t_clutch == pytest.approx(expected, rel=1e-12)
    assert dydt[dv.W] == pytest.approx((t_eng - t_clutch) / dl.inertia[0], rel=1e-12)
    assert dydt[dv.E_FRIC] > 0.0     # friction dissipates whichever way it slips


# --- road load and the stuck torque --------------------------------------------------------

def test_road_load_is_zero_at_rest_and_odd_in_speed(model):
    dl = model.driveline
    assert dv.road_load_nm(dl, 0.0) == 0.0
    for w in (0.01, 0.5, 3.0, 40.0, 150.0):
        assert dv.road_load_nm(dl, -w) == -dv.road_load_nm(dl, w)
        assert dv.road_load_nm(dl, w) > 0.0


def test_road_load_closed_form(vehicle, model):
    dl, p = model.driveline, vehicle.parameters
    r_over_i = p.wheel_radius_m / p.overall_ratio
    for w in (0.3, 10.0, 120.0):
        v = w * r_over_i
        force = p.vehicle.mass * p.vehicle.gravity * p.vehicle.rolling_resistance_coefficient \
            * math.tanh(v / p.vehicle.rolling_resistance_speed) \
            + 0.5 * p.vehicle.air_density * p.vehicle.drag_area * v * v
        assert dv.road_load_nm(dl, w) == pytest.approx(force * r_over_i, rel=1e-12)


def test_grade_adds_a_constant_load():
    p = load_vehicle(overrides={"vehicle.grade": 0.1}).parameters
    dl = dv.build_driveline(p)
    r_over_i = p.wheel_radius_m / p.overall_ratio
    grade_nm = p.vehicle.mass * p.vehicle.gravity * math.sin(math.atan(0.1)) * r_over_i
    assert dv.road_load_nm(dl, 0.0) == pytest.approx(grade_nm, rel=1e-12)


@pytest.mark.parametrize("t_eng, t_dmp", [(120.0, 40.0), (-30.0, 80.0), (0.0, 0.0),
                                          (15.0, -200.0)])
def test_stuck_clutch_torque_equalises_the_accelerations(model, t_eng, t_dmp):
    dl = model.driveline
    j_e, j_d = dl.inertia[:2]
    t_c = dv.stuck_clutch_torque(dl, t_eng, t_dmp)
    assert (t_eng - t_c) / j_e == pytest.approx((t_c - t_dmp) / j_d, rel=1e-12, abs=1e-12)
    assert (t_eng - t_c) / j_e == pytest.approx((t_eng - t_dmp) / (j_e + j_d), rel=1e-12,
                                                abs=1e-12)


def test_mechanical_energy_closed_form(model):
    dl = model.driveline
    y = _state(model, 0.0)
    y[dv.TYRE] = 0.01   # tread deflection [rad] in the slip curve's linear range: k phi^2 / 2
    th, w = y[dv.TH:dv.TH + 7], y[dv.W:dv.W + 7]
    expected = 0.5 * np.dot(dl.inertia, w**2) + dl.damper.energy(th[1] - th[2]) \
        + 0.5 * sum(k * (th[i] - th[i + 1]) ** 2 for i, k in zip(range(2, 5), dl.shaft_k)) \
        + 0.5 * dl.shaft_k[3] * y[dv.TYRE] ** 2
    assert dv.mechanical_energy(y, dl, dv.SLIP, 0.0) == pytest.approx(expected, rel=1e-12)
    # stuck: the disc slots are replaced by the engine's plus the offset
    stuck = y.copy()
    stuck[dv.TH + 1], stuck[dv.W + 1] = 99.0, -99.0
    y_equiv = y.copy()
    y_equiv[dv.TH + 1], y_equiv[dv.W + 1] = y[dv.TH] - 0.01, y[dv.W]
    assert dv.mechanical_energy(stuck, dl, dv.STUCK, -0.01) == pytest.approx(
        dv.mechanical_energy(y_equiv, dl, dv.SLIP, 0.0), rel=1e-12)
