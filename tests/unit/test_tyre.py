"""The tyre's slip curve and the hill-hold brake (model/tyre.py), checked by their
properties rather than their formulas: the energy is the integral of the torque, the curve
is continuous in value and slope and never reaches the grip, the inverse inverts, steady
rolling settles at the steady slip, the brake only dissipates and latches released."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from clutch_judder.model import driveline as dv
from clutch_judder.model import tyre
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import load_vehicle


@pytest.fixture(scope="module")
def driveline():
    return dv.build_driveline(load_vehicle().parameters)


def test_grip_is_the_road_friction_times_the_driven_axle_load(driveline):
    p = load_vehicle().parameters
    axle_n = p.vehicle.mass * p.vehicle.gravity * p.tyre.driven_axle_load_share
    assert driveline.grip.grip_nm == pytest.approx(
        p.road.friction_coefficient * axle_n * driveline.wheel_over_ratio_m, rel=1e-12)
    steep = dv.build_driveline(load_vehicle(overrides={"vehicle.grade": 0.2}).parameters)
    assert steep.grip.grip_nm == pytest.approx(driveline.grip.grip_nm / math.hypot(1.0, 0.2),
                                               rel=1e-12)   # the load normal to the road


def test_the_slip_curve_is_the_old_spring_below_half_the_grip_and_never_reaches_it(driveline):
    gr, k = driveline.grip, driveline.shaft_k[3]
    knee = 0.5 * gr.grip_nm / k
    for phi in np.linspace(-knee, knee, 41):
        assert tyre.tread_torque_nm(gr, k, phi) == (k * phi, 1.0)
    big = np.geomspace(knee, 1e4 * knee, 200)
    torque = np.array([tyre.tread_torque_nm(gr, k, phi)[0] for phi in big])
    assert np.all(np.diff(torque) > 0.0) and np.all(torque < gr.grip_nm)
    assert torque[-1] > 0.9999 * gr.grip_nm
    # continuous slope at the knee: the one-sided difference quotients agree
    h = 1e-7 * knee
    left = (tyre.tread_torque_nm(gr, k, knee)[0] - tyre.tread_torque_nm(gr, k, knee - h)[0]) / h
    right = (tyre.tread_torque_nm(gr, k, knee + h)[0] - tyre.tread_torque_nm(gr, k, knee)[0]) / h
    assert right == pytest.approx(left, rel=1e-5)
    # the reported slope fraction is the derivative of the torque over k
    for phi in (1.5 * knee, -3.0 * knee, 20.0 * knee):
        h = 1e-6 * abs(phi)
        slope = (tyre.tread_torque_nm(gr, k, phi + h)[0]
                 - tyre.tread_torque_nm(gr, k, phi - h)[0]) / (2.0 * h)
        assert tyre.tread_torque_nm(gr, k, phi)[1] == pytest.approx(slope / k, rel=1e-6)


def test_tread_energy_is_the_integral_of_its_torque(driveline):
    gr, k = driveline.grip, driveline.shaft_k[3]
    knee = 0.5 * gr.grip_nm / k
    for phi in (0.3 * knee, knee, 2.0 * knee, -7.0 * knee, 60.0 * knee):
        integral = quad(lambda x: tyre.tread_torque_nm(gr, k, x)[0], 0.0, phi,
                        points=[math.copysign(knee, phi)] if abs(phi) > knee else None,
                        epsabs=0.0, epsrel=1e-12, limit=200)[0]
        assert tyre.tyre_energy_j(gr, k, phi) == pytest.approx(integral, rel=1e-9)


def test_deflection_for_a_torque_inverts_the_curve(driveline):
    gr, k = driveline.grip, driveline.shaft_k[3]
    for share in (-0.99, -0.6, -0.2, 0.0, 0.3, 0.5, 0.8, 0.999):
        phi = tyre.deflection_for_rad(gr, k, share * gr.grip_nm)
        assert tyre.tread_torque_nm(gr, k, phi)[0] == pytest.approx(share * gr.grip_nm,
                                                                     rel=1e-12, abs=1e-12)
    assert tyre.deflection_for_rad(gr, k, 1.2 * gr.grip_nm) == 0.0   # beyond the grip


def test_steady_rolling_settles_at_the_steady_slip(driveline):
    """At constant wheel and vehicle speeds the transient slip a phi / sigma relaxes to the
    steady slip (w_wheel - w_vehicle) / |w_vehicle| (Pacejka's transient model), at the rate
    |V| / sigma: the deflection equation integrated, not its formula."""
    gr, k = driveline.grip, driveline.shaft_k[3]
    w_v, slip = 60.0, 0.004            # referred vehicle speed [rad/s], slip ratio [-]
    w_w = w_v * (1.0 + slip)
    rhs = lambda t, y: [tyre.tyre_torque_nm(gr, k, 0.0, y[0], w_w, w_v)[2]]  # noqa: E731
    sigma_m = driveline.wheel_over_ratio_m / gr.relax_per_rad
    lag_s = sigma_m / (w_v * driveline.wheel_over_ratio_m)     # sigma / V
    out = solve_ivp(rhs, (0.0, 30.0 * lag_s), [0.0], t_eval=[lag_s, 30.0 * lag_s],
                    rtol=1e-11, atol=1e-14)
    kappa = driveline.wheel_over_ratio_m * out.y[0] / sigma_m
    assert kappa[-1] == pytest.approx(slip, rel=1e-6)
    assert kappa[0] == pytest.approx(slip * (1.0 - math.exp(-1.0)), rel=1e-6)
    assert 0.1 < sigma_m < 1.0        # a tyre's relaxation length, not a numerical device


def _held(grade=0.12, **driver):
    dl = dv.build_driveline(load_vehicle(overrides={"vehicle.grade": grade}).parameters)
    return dl.grip, DriverProfile(**driver)


def test_hill_hold_is_on_by_default_only_where_the_grade_would_roll_the_vehicle_back():
    assert tyre.hold_mode(*_held(0.12)) == tyre.HOLD_TORQUE
    assert tyre.hold_mode(*_held(0.0)) == tyre.HOLD_OFF
    assert tyre.hold_mode(*_held(-0.05)) == tyre.HOLD_OFF
    assert tyre.hold_mode(*_held(0.12, hill_hold="off")) == tyre.HOLD_OFF
    assert tyre.hold_mode(*_held(0.0, hill_hold="torque")) == tyre.HOLD_TORQUE
    assert tyre.hold_mode(*_held(0.0, hill_hold="schedule")) == tyre.HOLD_SCHEDULE
    with pytest.raises(ValueError, match="hill_hold"):
        DriverProfile(hill_hold="handbrake")


def test_the_brake_only_dissipates_and_is_gone_once_released():
    gr, _ = _held()
    for w in (-50.0, -0.01, 0.0, 0.02, 80.0):
        for release in (0.0, 0.5, 0.99):
            assert tyre.brake_torque_nm(gr, tyre.HOLD_TORQUE, release, w) * w >= 0.0
        assert tyre.brake_torque_nm(gr, tyre.HOLD_TORQUE, 1.0, w) == 0.0
        assert tyre.brake_torque_nm(gr, tyre.HOLD_OFF, 0.0, w) == 0.0
    assert abs(tyre.brake_torque_nm(gr, tyre.HOLD_TORQUE, 0.0, 1e3)) == pytest.approx(gr.hold_nm)


def test_the_release_starts_when_the_clutch_carries_the_grade_and_never_reverses():
    gr, driver = _held()
    rate = lambda clutch: tyre.release_rate(gr, driver, tyre.HOLD_TORQUE, 1.0, 0.3, clutch)  # noqa: E731
    assert rate(0.0) == 0.0 and rate(0.999 * gr.hold_need_nm) == 0.0
    assert 0.0 < rate(1.05 * gr.hold_need_nm) < 1.0 / driver.hill_hold_ramp_s
    assert rate((1.0 + gr.release_band) * gr.hold_need_nm) == 1.0 / driver.hill_hold_ramp_s
    assert all(rate(c) >= 0.0 for c in np.linspace(-500.0, 500.0, 101))   # latches
    scheduled = dataclasses.replace(driver, hill_hold="schedule", hill_hold_release_s=2.0)
    assert tyre.release_rate(gr, scheduled, tyre.HOLD_SCHEDULE, 1.99, 0.0, 1e4) == 0.0
    assert tyre.release_rate(gr, scheduled, tyre.HOLD_SCHEDULE, 2.0, 0.0, 0.0) > 0.0
    assert 2.0 in scheduled.breakpoints_s()
