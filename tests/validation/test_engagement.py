"""Whole engagements: energy balance, exact stick-slip, and the reference vehicle's facts."""

from __future__ import annotations

import math

import pytest

from clutch_judder.model import driveline as dv
from clutch_judder.model.driveline import build_driveline, mass_stiffness_damping
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.linear import assess_judder, undamped_frequencies_hz
from clutch_judder.simulation.engagement import SimulationSettings, simulate

NORMAL = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
SETTINGS = SimulationSettings(duration_s=6.0)
# Release in 1.5 s, hold, then press the pedal back to the bite region at 2.5-2.7 s: the clamp
# load falls under the torque the locked driveline needs, so the clutch must break away (0.46:
# with the tyres' grip bounding what the locked driveline needs, 0.42 no longer breaks it).
RE_PRESS = DriverProfile(shape="table", throttle=0.18, throttle_ramp_s=0.5,
                         table_time_s=(0.0, 1.5, 2.5, 2.7, 4.0),
                         table_travel=(1.0, 0.0, 0.0, 0.46, 0.46))


@pytest.fixture(scope="module")
def normal_flat(vehicle):
    return simulate(vehicle, FrictionCurve.linear(0.43, 0.0), NORMAL, SETTINGS)


@pytest.fixture(scope="module")
def re_pressed(vehicle):
    return simulate(vehicle, FrictionCurve.linear(0.43, 0.0), RE_PRESS,
                    SimulationSettings(duration_s=4.0))


# mu = 0.43 - 0.016 v pivoted at 0, held at 0.05 beyond 23.75 m/s as the materials tool does:
# a violently self-excited take-up with many stick-slip switches.
STEEP = FrictionCurve((0.0, 23.75), (0.43, 0.05))


@pytest.mark.parametrize("curve", [FrictionCurve.linear(0.43, 0.0), STEEP], ids=["flat", "steep"])
def test_energy_balance_over_an_engagement(vehicle, curve):
    """Engine work = change of kinetic and spring energy + clutch friction + viscous and
    hysteresis losses + road-load work, within 0.5 %."""
    eng = simulate(vehicle, curve, NORMAL, SETTINGS)
    e = eng.energy_j
    assert abs(e["relative_residual"]) < 0.005
    assert e["engine_work_j"] > 1e3
    for sink in ("clutch_friction_j", "viscous_loss_j", "damper_hysteresis_j", "road_load_j"):
        assert e[sink] >= 0.0
    if curve is STEEP:   # locks, breaks away and locks again (the tyres' grip bounds the catch)
        assert eng.solver_stats.n_break >= 1 and eng.solver_stats.n_lock >= 2
    assert e["tyre_slip_loss_j"] >= 0.0 and e["brake_loss_j"] == 0.0   # level road: no hold


def test_after_lockup_slip_is_exactly_zero_below_capacity(vehicle, normal_flat):
    ts = normal_flat.timeseries
    stuck = ts["stuck"] == 1
    assert stuck.any() and math.isfinite(normal_flat.final_lock_s)
    after = ts["time_s"] >= normal_flat.final_lock_s
    assert stuck[after].all()                          # it stays locked to the end
    assert (ts.loc[stuck, "slip_speed_m_s"] == 0.0).all()
    assert (ts.loc[stuck, "engine_speed_rpm"] == ts.loc[stuck, "disc_speed_rpm"]).all()
    dl = build_driveline(vehicle.parameters)
    capacity = dl.faces * 0.43 * ts.loc[stuck, "clamp_load_n"] * dl.radius_m
    assert (ts.loc[stuck, "friction_torque_nm"].abs() <= capacity).all()
    # and the slip before lock-up came down to zero continuously (no jump at the event)
    before = ts[(ts["time_s"] < normal_flat.final_lock_s)]
    assert before["slip_speed_m_s"].iloc[-1] < 0.05


def test_breakaway_when_clamp_load_falls_below_the_needed_torque(vehicle, re_pressed):
    kinds = [k for _, k in re_pressed.switches]
    assert "lock" in kinds and "break" in kinds
    t_lock = next(t for t, k in re_pressed.switches if k == "lock")
    t_break = next(t for t, k in re_pressed.switches if k == "break")
    assert t_lock < 2.5 < t_break < 2.7 + 0.5         # locked while held, broke on re-press
    ts = re_pressed.timeseries
    dl = build_driveline(vehicle.parameters)
    held = ts[(ts["time_s"] > t_lock) & (ts["time_s"] < t_break)]
    assert (held["stuck"] == 1).all()
    # just before the break the needed torque is at the capacity (event located, not sampled)
    last = held.iloc[-1]
    capacity = dl.faces * 0.43 * last["clamp_load_n"] * dl.radius_m
    assert abs(last["friction_torque_nm"]) == pytest.approx(capacity, rel=0.02)
    after = ts[ts["time_s"] > t_break + 0.01]
    assert (after["slip_speed_m_s"].abs() > 0).any()


def test_flywheel_speed_falls_during_takeup_as_in_fig_5a(normal_flat):
    ts = normal_flat.timeseries
    t0, t1 = normal_flat.takeup_start_s, normal_flat.final_lock_s
    slip = ts[(ts["time_s"] >= t0) & (ts["time_s"] <= t1)]
    assert slip["engine_speed_rpm"].iloc[-1] < slip["engine_speed_rpm"].iloc[0] - 50
    assert slip["disc_speed_rpm"].iloc[0] < 1.0                     # disc starts at rest
    assert slip["disc_speed_rpm"].iloc[-1] == pytest.approx(slip["engine_speed_rpm"].iloc[-1],
                                                            abs=5.0)


def test_torque_is_transmitted_only_in_the_last_0_7_mm_of_plate_travel(normal_flat):
    ts = normal_flat.timeseries
    final_lift_mm = ts["plate_lift_mm"].iloc[-1]
    transmitting = ts["clamp_load_n"] > 0
    assert (ts.loc[transmitting, "plate_lift_mm"] - final_lift_mm).max() <= 0.7 + 1e-6
    travel_mm = ts["plate_lift_mm"].iloc[0] - final_lift_mm
    assert travel_mm == pytest.approx(4.5, abs=0.05)


@pytest.mark.calibration
def test_calibration_reference_vehicle_judder_mode_is_7_hz(vehicle):
    """Calibration check: ``post_gearbox_stiffness_factor`` was fitted to this 7 Hz."""
    dl = build_driveline(vehicle.parameters)
    M, K, _ = mass_stiffness_damping(dl, dl.damper.k2_pos, locked=False)
    elastic = undamped_frequencies_hz(M, K)
    elastic = elastic[elastic > 0.05]
    assert elastic[0] == pytest.approx(7.0, abs=0.5)
    for clamp_n, gradient in ((2000.0, 0.0), (2000.0, -0.0075), (5000.0, 0.004)):
        mode = assess_judder(dl, gradient, clamp_n, 150.0)
        assert mode.frequency_hz == pytest.approx(7.0, abs=0.5)


@pytest.mark.calibration
def test_calibration_judder_mode_in_the_simulation_is_7_hz(normal_flat):
    """Calibration check: the simulated take-up oscillates at the calibrated 7 Hz mode."""
    from clutch_judder.scoring.fit import score_signals
    from clutch_judder.scoring.window import takeup_window
    ts = normal_flat.timeseries
    t = ts["time_s"].to_numpy()
    window = takeup_window(t, ts["friction_torque_nm"].to_numpy(), ts["stuck"].to_numpy())
    scores = score_signals(t, ts["vehicle_accel_m_s2"].to_numpy(),
                           ts["gearbox_speed_rpm"].to_numpy(), window)
    assert scores["dominant_frequency_hz"] == pytest.approx(7.0, abs=0.5)
    assert scores["gearbox_frequency_hz"] == pytest.approx(7.0, abs=0.5)


def test_lockup_is_where_the_sampled_slip_reaches_zero(normal_flat):
    """The solver's lock-up instant is located, not sampled: it is where the slip of the
    output samples before it, extrapolated linearly, reaches zero (within a tenth of a
    sample), and the locked driveline then needs less torque than the clamp can hold."""
    ts = normal_flat.timeseries
    t_lock = normal_flat.final_lock_s
    slipping = ts[ts["time_s"] < t_lock].iloc[-2:]
    (t0, t1), (s0, s1) = slipping["time_s"].to_numpy(), slipping["slip_speed_m_s"].to_numpy()
    assert 0.0 < s1 < s0                                  # closing, not yet closed
    t_zero = t1 - s1 * (t1 - t0) / (s1 - s0)
    dt = t1 - t0
    assert t_zero == pytest.approx(t_lock, abs=0.1 * dt)
    # on a flat mu-v curve the slip closes once, from one side, and stays closed
    before = ts[(ts["time_s"] >= normal_flat.takeup_start_s) & (ts["time_s"] < t_lock)]
    assert (before["slip_speed_m_s"] > 0.0).all()
    assert [k for _, k in normal_flat.switches] == ["lock"]


def test_solver_counts_agree_with_the_switches_it_reports(normal_flat, re_pressed, vehicle):
    for eng in (normal_flat, re_pressed):
        kinds = [k for _, k in eng.switches]
        stats = eng.solver_stats
        assert (stats.n_lock, stats.n_break, stats.n_reverse) == \
            (kinds.count("lock"), kinds.count("break"), kinds.count("reverse"))
        assert stats.n_events == len(kinds)
        times = [t for t, _ in eng.switches]
        assert times == sorted(times) and 0.0 < times[0] and times[-1] < eng.signals["time_s"][-1]
    # the wall time is the integration's, inside the wall time of the whole call
    import time
    start = time.perf_counter()
    short = simulate(vehicle, FrictionCurve.linear(0.43, 0.0),
                     DriverProfile(pedal_release_s=0.3, throttle=0.3, throttle_ramp_s=0.1),
                     SimulationSettings(duration_s=0.5))
    assert 0.0 < short.wall_time_s <= time.perf_counter() - start
