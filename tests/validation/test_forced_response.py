"""Forced judder: the simulated response to face runout against the linear forced response.

The full driveline is held in a long steady slip: a held pedal (constant clamp load), the
engine side made so heavy that its speed stays put over the run (the strongest form of a
governed engine: its speed falls by < 0.01 % here), and a road grade that balances the clutch
torque so the vehicle does not accelerate (the set-up of test_friction_damping.py). With face
runout on, the clamp load is modulated once per slip revolution; after the start transient
has decayed the vehicle acceleration is a steady sine at the slip frequency. Its amplitude and
phase, relative to the simulated clamp-load modulation (fitted at the same slip angle), must
equal the linear receptance ``linear.forced_response`` times ``n mu R``, at a slip frequency
on the judder mode and away from it on both sides.

Tolerance 1 % in amplitude and 0.05 rad in phase. Why this is fair: the slip is steady (not
slowly swept), the runout is small enough that the damper hysteresis (tanh, width 0.5 rad/s)
stays linear, and the start transient has decayed to < 0.3 % (zeta >= 0.04 over >= 3.5 s).
What remains is the linearisation itself; measured agreement is <= 0.03 % in amplitude on
and off the mode (on it the response is 13.5x the off-mode one); the phase on the mode is
sensitive to frequency (~3.4 rad/Hz at zeta 0.04), 0.025 rad measured.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.linear import clutch_torque_per_clamp_load_m, forced_response, judder_mode
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.simulation.engagement import initial_state
from clutch_judder.solve import fast, reference
from tests.steady import held_pedal_for_clamp

CLAMP_N = 2000.0
RUNOUT_TIR_MM = 0.002        # 1 um amplitude: ~1.2 N of clamp-load modulation, linear regime
DURATION_S, WINDOW_S = 5.0, 1.5
STEADY = {
    "inertia.crankshaft": 1.0e5,         # engine speed effectively prescribed
    "actuation.strap_angle": 0.0,        # no torque-to-clamp path: the modulation is runout's
    "vehicle.rolling_resistance_coefficient": 0.0, "vehicle.drag_area": 0.0,
    "engine.full_load_torque": [0.0] * 11, "engine.friction_torque_idle": 0.0,
    "engine.friction_torque_slope": 0.0,
    # the grade that balances the slip torque is beyond a real road's grip: the tyres stay
    # on their linear spring here (a rig, as in test_friction_damping.py)
    "road.friction_coefficient": 10.0,
}


def _steady_forced_slip(gradient_s_m: float, slip_hz: float, runout_tir_mm: float,
                        forcing: dict | None = None):
    """(model, driver, y0, curve, transmitted torque) of a steady slip at ``slip_hz``;
    ``forcing``: other ``forcing.*`` overrides (engine orders)."""
    probe = dv.build_model(load_vehicle(overrides=STEADY), FrictionCurve.linear(0.43, 0.0))
    dl = probe.driveline
    slip_m_s = 2.0 * math.pi * slip_hz * dl.radius_m
    curve = FrictionCurve.linear(0.43, gradient_s_m, pivot_m_s=slip_m_s)
    torque = dl.faces * curve.mu_at(slip_m_s) * CLAMP_N * dl.radius_m
    grade = math.tan(math.asin(torque / dl.wheel_over_ratio_m / (dl.mass_kg * 9.81)))
    model = dv.build_model(load_vehicle(overrides={
        **STEADY, "vehicle.grade": grade, "forcing.runout_tir": runout_tir_mm,
        **(forcing or {})}), curve)
    dl = model.driveline
    driver = replace(held_pedal_for_clamp(model, CLAMP_N), hill_hold="off")  # no brake
    y0 = initial_state(model, driver)
    y0[dv.W] = slip_m_s / dl.radius_m
    twists = [dl.damper.angle_at(torque)] + [torque / k for k in dl.shaft_k]
    y0[dv.TH + 1:dv.TH + 6] = np.cumsum(twists[::-1])[::-1]      # vehicle angle 0
    y0[dv.TYRE] = twists[-1]                                       # the tyres' tread
    return model, driver, y0, curve, torque


def _phasor(t, theta, x) -> complex:
    """X with x ~ Re(X e^(i theta)) + a + b t, by least squares."""
    design = np.column_stack([np.ones_like(t), t - t.mean(), np.cos(theta), np.sin(theta)])
    coef, *_ = np.linalg.lstsq(design, x, rcond=None)
    return complex(coef[2], -coef[3])


def _steady_response(model, traj, order: float | None = None):
    """(vehicle-acceleration phasor [m/s^2], clamp-load phasor [N], slip frequency [Hz]) at
    the slip angle, or at ``order`` x the engine angle."""
    late = traj.t >= traj.t[-1] - WINDOW_S
    t = traj.t[late]
    theta = traj.y[late, dv.TH] - traj.y[late, dv.TH + 1] if order is None \
        else order * traj.y[late, dv.TH]
    accel = traj.signals["vehicle_accel_rad_s2"][late] * model.driveline.wheel_over_ratio_m
    slip_hz = float(np.mean(traj.y[late, dv.W] - traj.y[late, dv.W + 1])) / (2 * math.pi)
    return (_phasor(t, theta, accel), _phasor(t, theta, traj.signals["clamp_load_n"][late]),
            slip_hz)


@pytest.mark.parametrize("gradient_s_m", [0.0, 0.004])
@pytest.mark.parametrize("slip_over_mode", [1.0, 1.5, 0.7])
def test_steady_runout_response_equals_the_linear_forced_response(gradient_s_m, slip_over_mode):
    probe, *_, torque = _steady_forced_slip(gradient_s_m, 7.0, RUNOUT_TIR_MM)
    k_damper = probe.driveline.damper.stiffness(probe.driveline.damper.angle_at(torque))
    mode_hz = judder_mode(probe.driveline, k_damper, CLAMP_N, gradient_s_m).frequency_hz
    model, driver, y0, curve, torque = _steady_forced_slip(gradient_s_m,
                                                           slip_over_mode * mode_hz,
                                                           RUNOUT_TIR_MM)
    t_out = np.arange(0.0, DURATION_S + 1e-9, 1.0 / 2000.0)
    traj = fast.integrate(model, driver, y0, DURATION_S, t_out)
    assert traj.stats.n_events == 0                              # it never stopped slipping
    accel, clamp, slip_hz = _steady_response(model, traj)
    assert slip_hz == pytest.approx(slip_over_mode * mode_hz, rel=5e-3)   # held, not swept
    dl = model.driveline
    mu = curve.mu_at(2.0 * math.pi * slip_hz * dl.radius_m)
    predicted = forced_response(dl, k_damper, CLAMP_N, gradient_s_m, slip_hz) \
        * clutch_torque_per_clamp_load_m(dl, mu) * clamp
    assert abs(clamp) > 0.5                                      # the runout modulates F_n
    assert abs(accel) == pytest.approx(abs(predicted), rel=0.01)
    assert abs(np.angle(accel / predicted)) < 0.05


def test_steady_engine_order_response_equals_the_linear_forced_response():
    """Flywheel wobble at engine order 2, with the engine side turning at half the mode
    frequency: the clamp load is modulated at 2 x the engine's rotation frequency, on the mode
    (the disc is held, so the engine speed is the slip speed here)."""
    probe, *_, torque = _steady_forced_slip(0.0, 7.0, 0.0)
    dl = probe.driveline
    k_damper = dl.damper.stiffness(dl.damper.angle_at(torque))
    mode_hz = judder_mode(dl, k_damper, CLAMP_N, 0.0).frequency_hz
    model, driver, y0, curve, torque = _steady_forced_slip(
        0.0, 0.5 * mode_hz, 0.0, {"forcing.engine_order_tir": [0.0, RUNOUT_TIR_MM]})
    t_out = np.arange(0.0, DURATION_S + 1e-9, 1.0 / 2000.0)
    traj = fast.integrate(model, driver, y0, DURATION_S, t_out)
    accel, clamp, slip_hz = _steady_response(model, traj, order=2.0)
    forcing_hz = 2.0 * slip_hz
    mu = curve.mu_at(2.0 * math.pi * slip_hz * dl.radius_m)
    predicted = forced_response(model.driveline, k_damper, CLAMP_N, 0.0, forcing_hz) \
        * clutch_torque_per_clamp_load_m(model.driveline, mu) * clamp
    assert forcing_hz == pytest.approx(mode_hz, rel=5e-3)
    assert abs(clamp) > 0.5
    assert abs(accel) == pytest.approx(abs(predicted), rel=0.01)
    assert abs(np.angle(accel / predicted)) < 0.05


def test_forced_response_peaks_at_the_judder_mode_and_its_width_is_the_damping():
    """The receptance's own closed-form checks: peak at the damped mode frequency and a
    half-power width of ~2 zeta f (a lightly damped mode dominates the response there)."""
    model, *_, torque = _steady_forced_slip(0.0, 7.0, 0.0)
    dl = model.driveline
    k_damper = dl.damper.stiffness(dl.damper.angle_at(torque))
    mode = judder_mode(dl, k_damper, CLAMP_N, 0.0)
    f = np.linspace(0.6 * mode.frequency_hz, 1.4 * mode.frequency_hz, 4001)
    h = np.array([abs(forced_response(dl, k_damper, CLAMP_N, 0.0, x)) for x in f])
    assert f[np.argmax(h)] == pytest.approx(mode.frequency_hz, rel=0.01)
    above = f[h >= h.max() / math.sqrt(2.0)]
    width_hz = above[-1] - above[0]
    assert width_hz == pytest.approx(2 * mode.damping_ratio * mode.frequency_hz, rel=0.15)
    with pytest.raises(ValueError):
        forced_response(dl, k_damper, CLAMP_N, 0.0, 0.0)


def test_fast_and_reference_solvers_agree_with_runout_on():
    model, driver, y0, *_ = _steady_forced_slip(0.0, 7.0, 0.02)
    t_out = np.arange(0.0, 0.6 + 1e-9, 1.0 / 1000.0)
    quick = fast.integrate(model, driver, y0, 0.6, t_out)
    oracle = reference.integrate(model, driver, y0, 0.6, t_out, 1e-8, 1e-10)
    w_disc_fast, w_disc_ref = quick.y[:, dv.W + 1], oracle.y[:, dv.W + 1]
    swing = np.ptp(w_disc_ref[t_out > 0.1])
    assert swing > 1e-3                                          # the forcing moved the disc
    assert np.max(np.abs(w_disc_fast - w_disc_ref)) < 1e-3 * swing + 1e-9


def test_fast_and_reference_take_ups_with_runout_score_alike():
    """A whole take-up with 0.1 mm TIR: the scores of both solvers, side by side (measured
    agreement ~5e-6 relative; the fast solver's targets are 1 % amplitude, 1 ms lock-up)."""
    from clutch_judder.simulation.engagement import simulate
    from clutch_judder.materials.database import load_material_file
    from clutch_judder.scoring.record import score_take_up
    from clutch_judder.settings import SimulationSettings
    from tests.paths import MATERIALS

    curve = load_material_file(MATERIALS / "paper-mu043-p008.toml").curve()
    vehicle = load_vehicle(overrides={"forcing.runout_tir": 0.1})
    driver = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
    fast_s, ref_s = (score_take_up(simulate(vehicle, curve, driver,
                                            SimulationSettings(solver=solver)))
                     for solver in ("fast", "reference"))
    for key in ("amplitude_m_s2", "peak_amplitude_m_s2", "forced_amplitude_m_s2"):
        assert fast_s[key] == pytest.approx(ref_s[key], rel=1e-3)
    assert fast_s["lockup_time_s"] == pytest.approx(ref_s["lockup_time_s"], abs=1e-3)
    assert fast_s["judder_kind"] == ref_s["judder_kind"] == "forced"


def test_the_scored_forced_part_of_a_steady_slip_is_the_linear_forced_response():
    """``scoring.kind.forced_split`` (the take-up against its counterfactual without runout) on
    the steady slip on the judder mode: the forced part equals ``forced_response x n mu R x
    the simulated clamp-load phasor``, times the zero-phase band-pass's gain |H(f)|^2 at the
    slip frequency (the score band-passes to 5-20 Hz), within 1 % (measured 0.05 %); and it
    is proportional to the runout (a tenth of the TIR, a tenth of the part, within 1 %; at
    10 x the TIR, -4 %: on the mode the response is no longer linear)."""
    from scipy.signal import butter, sosfreqz

    from clutch_judder.scoring.kind import forced_split
    from clutch_judder.scoring.spectrum import BAND_PASS_ORDER

    probe, *_, torque = _steady_forced_slip(0.0, 7.0, RUNOUT_TIR_MM)
    k_damper = probe.driveline.damper.stiffness(probe.driveline.damper.angle_at(torque))
    mode_hz = judder_mode(probe.driveline, k_damper, CLAMP_N, 0.0).frequency_hz
    t_out = np.arange(0.0, DURATION_S + 1e-9, 1.0 / 2000.0)
    # the scored window ends 0.5 s before the record does, as a take-up's ends at lock-up:
    # the zero-phase band-pass's end effects (its odd extension) stay out of it
    window = (DURATION_S - WINDOW_S - 0.5, DURATION_S - 0.5, False)
    runs = {}
    for tir in (0.0, RUNOUT_TIR_MM, 0.1 * RUNOUT_TIR_MM):
        model, driver, y0, curve, _ = _steady_forced_slip(0.0, mode_hz, tir)
        traj = fast.integrate(model, driver, y0, DURATION_S, t_out)
        runs[tir] = (model, curve, traj,
                     traj.signals["vehicle_accel_rad_s2"] * model.driveline.wheel_over_ratio_m)
    unforced = runs[0.0][3]
    model, curve, traj, accel = runs[RUNOUT_TIR_MM]
    split = forced_split(t_out, accel, unforced, window)
    _, clamp, slip_hz = _steady_response(model, traj)
    dl = model.driveline
    mu = curve.mu_at(2.0 * math.pi * slip_hz * dl.radius_m)
    predicted = abs(forced_response(dl, k_damper, CLAMP_N, 0.0, slip_hz)
                    * clutch_torque_per_clamp_load_m(dl, mu) * clamp)
    sos = butter(BAND_PASS_ORDER, (5.0, 20.0), btype="bandpass", fs=2000.0, output="sos")
    _, gain = sosfreqz(sos, worN=[slip_hz], fs=2000.0)
    assert split.forced_amplitude == pytest.approx(predicted * abs(gain[0]) ** 2, rel=0.01)
    tenth = forced_split(t_out, runs[0.1 * RUNOUT_TIR_MM][3], unforced, window)
    assert tenth.forced_amplitude == pytest.approx(0.1 * split.forced_amplitude, rel=0.01)
