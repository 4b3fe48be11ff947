"""The governed diesel: idle steady state, governor, friction torque and full-load table."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from clutch_judder.model.engine import build_engine
from clutch_judder.model.vehicle import load_vehicle


@pytest.fixture(scope="module")
def engine(vehicle):
    return build_engine(vehicle.parameters.engine)


def _full_load(vehicle):
    e = vehicle.parameters.engine
    return PchipInterpolator(e.full_load_speed, e.full_load_torque)


def test_compiled_engine_carries_the_vehicle_values(vehicle, engine):
    assert engine.w_idle == vehicle.parameters.engine.idle_speed
    assert engine.w_max == vehicle.parameters.engine.max_governed_speed
    assert engine.ripple_order == vehicle.parameters.engine.cylinders / 2.0   # four-stroke


def test_idle_state_is_a_steady_state(engine):
    w, fuel = engine.idle_state()
    assert engine.torque(w, fuel) == pytest.approx(0.0, abs=1e-9)
    assert fuel == engine.fuel_command(w, 0.0)      # the fuel lag has settled too
    assert 0.0 < fuel < 1.0


def test_idle_speed_is_the_governor_droop_below_the_set_speed(vehicle, engine):
    w, _ = engine.idle_state()
    # written out: K (w_i - w) / w_i * T_full(w) = (T_0 + c w) tanh(w / w_f)
    w_i, gain = vehicle.parameters.engine.idle_speed, vehicle.parameters.engine.governor_gain
    full = _full_load(vehicle)

    def net(x):
        friction = (vehicle.parameters.engine.friction_torque_idle
                    + vehicle.parameters.engine.friction_torque_slope * x) \
            * math.tanh(x / vehicle.parameters.engine.friction_speed)
        return gain * (w_i - x) / w_i * float(full(x)) - friction

    assert w == pytest.approx(brentq(net, 0.5 * w_i, w_i, xtol=1e-13), rel=1e-9)
    # full fuel is reached at an error of w_i / K: the droop is less than that
    assert w_i * (1.0 - 1.0 / gain) < w < w_i


def test_governed_speed_rises_from_idle_to_maximum(engine):
    a = np.linspace(0.0, 1.0, 21)
    w = np.array([engine.governed_speed(float(x)) for x in a])
    assert w[0] == engine.w_idle and w[-1] == pytest.approx(engine.w_max)
    assert np.all(np.diff(w) > 0.0)
    np.testing.assert_allclose(w, engine.w_idle + a * (engine.w_max - engine.w_idle))


@pytest.mark.parametrize("accelerator", [0.0, 0.3, 1.0])
def test_fuel_command_is_clipped_to_the_unit_interval(engine, accelerator):
    w_set = engine.governed_speed(accelerator)
    speeds = np.linspace(-0.5 * w_set, 2.0 * w_set, 301)
    fuel = np.array([engine.fuel_command(float(w), accelerator) for w in speeds])
    expected = np.clip(engine.gain * (w_set - speeds) / w_set, 0.0, 1.0)
    np.testing.assert_allclose(fuel, expected, rtol=0, atol=1e-15)
    assert fuel.min() == 0.0 and fuel.max() == 1.0
    assert engine.fuel_command(w_set, accelerator) == 0.0


def test_friction_torque_is_odd_and_fades_in_near_standstill(engine):
    w = np.linspace(0.0, 450.0, 91)
    for x in w:
        assert engine.friction_torque(-float(x)) == -engine.friction_torque(float(x))
    assert engine.friction_torque(0.0) == 0.0
    # slope at standstill is T_0 / w_f (tanh), far below the idle value's T_0 / (1 rad/s)
    h = 1e-6
    slope0 = (engine.friction_torque(h) - engine.friction_torque(-h)) / (2 * h)
    assert slope0 == pytest.approx(engine.fric_idle_nm / engine.fric_speed, rel=1e-6)
    # well above the fade-in speed the friction is the linear law
    w_hi = 20.0 * engine.fric_speed
    assert engine.friction_torque(w_hi) == pytest.approx(
        engine.fric_idle_nm + engine.fric_slope_nms * w_hi, rel=1e-12)


def test_full_load_torque_is_the_pchip_table(vehicle, engine):
    full = _full_load(vehicle)
    speeds = np.linspace(vehicle.parameters.engine.full_load_speed[0],
                         vehicle.parameters.engine.full_load_speed[-1], 157)
    for w in speeds:
        w = float(w)
        assert engine.torque(w, 1.0) + engine.friction_torque(w) == pytest.approx(
            float(full(w)), abs=1e-9)
    e = vehicle.parameters.engine
    for w, t in zip(e.full_load_speed, e.full_load_torque):
        assert engine.torque(w, 1.0) + engine.friction_torque(w) == pytest.approx(t, abs=1e-9)


def test_torque_scales_with_fuel_and_is_held_flat_beyond_the_table(vehicle, engine):
    w = 200.0
    t_full = engine.torque(w, 1.0) + engine.friction_torque(w)
    assert engine.torque(w, 0.25) + engine.friction_torque(w) == pytest.approx(0.25 * t_full)
    beyond = vehicle.parameters.engine.full_load_speed[-1] * 1.5
    assert engine.torque(beyond, 1.0) + engine.friction_torque(beyond) == pytest.approx(
        vehicle.parameters.engine.full_load_torque[-1], abs=1e-12)


def test_ripple_adds_the_firing_order_sine():
    v = load_vehicle(overrides={"engine.ripple_amplitude": 10.0})
    engine = build_engine(v.parameters.engine)
    w, fuel = 90.0, 0.3
    smooth = engine.torque(w, fuel, 0.0)
    for angle in (0.1, 0.7, 2.0):
        assert engine.torque(w, fuel, angle) - smooth == pytest.approx(
            10.0 * math.sin(engine.ripple_order * angle), rel=1e-12)
