"""Launches on a grade and on a slippery road (issue 19): the hill-hold brake holds the
vehicle until the clutch carries it, the tyres bound the traction by the road's grip, the
energy balance closes with the brake's and the tyres' losses, and the fast solver agrees
with the reference on a hill start.

Figures are checked against what the physics bounds, not against recorded runs: a hill
start rolls back no more than a few centimetres (the brake's creep, closed form below); the
clutch slip never exceeds what the engine's own speed can make (the disc does not turn
backwards); the vehicle's acceleration never exceeds mu_road g times the driven axle's share.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from clutch_judder.materials.toml_file import load_material
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.simulation.engagement import SimulationSettings, simulate
from tests.paths import MATERIALS

HILL = DriverProfile(name="hill", pedal_release_s=5.0, throttle=0.25, throttle_ramp_s=1.0)
HASTY = DriverProfile(name="hasty", shape="hasty", pedal_release_s=1.5, throttle=0.3,
                      throttle_ramp_s=1.0)
ROLLBACK_M = 0.03            # "a few centimetres"
ENERGY_REL = 1e-3


@pytest.fixture(scope="module")
def law():
    return load_material(MATERIALS / "paper-mu043-n008.toml").law()


def _launch(law, overrides, driver, duration_s=7.0, solver="fast"):
    vehicle = load_vehicle(overrides=overrides)
    return vehicle, simulate(vehicle, law, driver,
                             SimulationSettings(duration_s=duration_s, solver=solver))


def _travel_m(eng) -> np.ndarray:
    """Vehicle position [m] from the sampled speed (trapezoids on the 1 kHz grid)."""
    v, t = eng.signals["vehicle_speed_m_s"], eng.signals["time_s"]
    return np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))


def _grip_accel_m_s2(vehicle) -> float:
    p = vehicle.parameters
    grade = math.atan(p.vehicle.grade)
    return p.road.friction_coefficient * p.vehicle.gravity * math.cos(grade) \
        * p.tyre.driven_axle_load_share


@pytest.fixture(scope="module")
def hill12(law):
    return _launch(law, {"vehicle.grade": 0.12}, HILL)


@pytest.mark.parametrize("grade, driver", [(0.12, HILL), (0.20, HASTY), (0.12, HASTY)],
                         ids=["12%-normal", "20%-hasty", "12%-hasty"])
def test_a_hill_start_does_not_roll_back_and_slips_within_the_engines_reach(law, grade, driver):
    vehicle, eng = _launch(law, {"vehicle.grade": grade}, driver)
    s = eng.signals
    assert _travel_m(eng).min() > -ROLLBACK_M
    assert s["vehicle_speed_m_s"][-1] > 0.5                 # and it does pull away
    assert math.isfinite(eng.final_lock_s)
    # slip at most the engine's own lining speed (the disc never turns backwards beyond the
    # held wheels' creep, a fraction of a mm/s at the wheel, 1 cm/s of slip at most)
    engine_m_s = s["engine_speed_rpm"] * math.pi / 30.0 * eng_radius_m(vehicle)
    assert np.all(s["slip_speed_m_s"] <= engine_m_s + 0.01)
    assert s["disc_speed_rpm"].min() > -1.0
    assert np.abs(s["vehicle_accel_m_s2"]).max() < _grip_accel_m_s2(vehicle)
    assert [k for _, k in eng.switches].count("break") == 0    # one catch, no stick-slip chain
    e = eng.energy_j
    assert abs(e["relative_residual"]) < ENERGY_REL and e["brake_loss_j"] > 0.0


def eng_radius_m(vehicle) -> float:
    """The lining's mean friction radius R [m] (eq. 2)."""
    from clutch_judder.model.friction import mean_friction_radius
    lining = vehicle.parameters.lining
    return mean_friction_radius(lining.outer_radius, lining.inner_radius)


def test_while_held_the_vehicle_creeps_as_the_regularised_brake_says(hill12):
    """Before the clutch bites the wheels hang on the brake: the regularised Coulomb law
    ``hold tanh(w / w_b)`` carries the grade torque at ``w = w_b atanh(load / hold)``."""
    vehicle, eng = hill12
    s = eng.signals
    held = (s["time_s"] > 0.3) & (s["clamp_load_n"] == 0.0)
    assert held.sum() > 500
    p = vehicle.parameters
    radius = math.sqrt(p.inertia.vehicle / p.vehicle.mass)
    grade = math.atan(p.vehicle.grade)
    load_nm = p.vehicle.mass * p.vehicle.gravity * math.sin(grade) * radius
    creep = -p.brake.hold_speed * math.atanh(load_nm / p.brake.hold_torque)
    assert np.median(s["vehicle_speed_m_s"][held]) == pytest.approx(creep, rel=0.02)


def test_without_the_hold_the_same_hill_start_rolls_back(law):
    """The limiting case that shows what holds the vehicle: the brake switched off."""
    _, eng = _launch(law, {"vehicle.grade": 0.12}, dataclasses.replace(HILL, hill_hold="off"))
    assert _travel_m(eng).min() < -1.0
    assert eng.energy_j["brake_loss_j"] == 0.0


def test_a_scheduled_release_holds_until_its_time(law):
    driver = dataclasses.replace(HILL, hill_hold="schedule", hill_hold_release_s=4.0)
    _, eng = _launch(law, {"vehicle.grade": 0.12}, driver)
    s = eng.signals
    before = s["time_s"] < 4.0
    assert np.abs(_travel_m(eng)[before]).max() < ROLLBACK_M
    assert s["vehicle_speed_m_s"][-1] > 0.5


@pytest.mark.parametrize("mu", [0.1, 0.2, 0.5])
def test_a_hasty_launch_on_a_slippery_road_spins_the_wheels_within_the_grip(law, mu):
    vehicle, eng = _launch(law, {"road.friction_coefficient": mu}, HASTY, duration_s=5.0)
    s = eng.signals
    radius = math.sqrt(vehicle.parameters.inertia.vehicle / vehicle.parameters.vehicle.mass)
    wheel_m_s = s["wheel_speed_rpm"] * math.pi / 30.0 * radius
    limit = _grip_accel_m_s2(vehicle)
    assert np.abs(s["vehicle_accel_m_s2"]).max() < limit
    if mu <= 0.2:   # the wheels spin: the tyres slide at well over 10 % slip
        spin = (wheel_m_s - s["vehicle_speed_m_s"]) / np.maximum(s["vehicle_speed_m_s"], 0.5)
        assert spin.max() > 0.3
        assert np.abs(s["vehicle_accel_m_s2"]).max() > 0.8 * limit    # at the grip
    e = eng.energy_j
    assert abs(e["relative_residual"]) < ENERGY_REL and e["tyre_slip_loss_j"] > 0.0


@pytest.mark.slow
def test_fast_solver_agrees_with_the_reference_on_a_hill_start(law, hill12):
    _, fast = hill12
    _, ref = _launch(law, {"vehicle.grade": 0.12}, HILL, solver="reference")
    assert [k for _, k in fast.switches] == [k for _, k in ref.switches]
    assert fast.final_lock_s == pytest.approx(ref.final_lock_s, abs=1e-3)
    for key in ("clutch_friction_j", "brake_loss_j", "tyre_slip_loss_j", "engine_work_j"):
        assert fast.energy_j[key] == pytest.approx(ref.energy_j[key], rel=2e-3)
    for column in ("clamp_load_n", "slip_speed_m_s", "vehicle_accel_m_s2", "vehicle_speed_m_s"):
        scale = np.abs(ref.signals[column]).max()
        assert np.abs(fast.signals[column] - ref.signals[column]).max() < 1e-3 * scale
