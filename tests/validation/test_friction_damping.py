"""Friction-induced damping: the paper's 1-DOF solution and the multi-DOF judder mode.

1. The analytic model of eqs. 6-20: a mass on a spring and damper, dragged by friction
   F_n mu(v_belt - x') from a moving belt, decays or grows at -(c + F_n dmu/dv) / 2m (eq. 14).
   The simulated oscillator uses the product's FrictionCurve; the rate is read off the peaks.
2. The full driveline held in steady slip (engine side made very heavy so its speed stays put,
   road grade balancing the clutch torque so the vehicle does not accelerate): the simulated
   oscillation grows or decays at the real part of the linear judder-mode eigenvalue
   (model/linear.py), for a positive and a negative gradient. This checks the linear
   analysis behind the damping ratio and critical gradient against the simulation.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from clutch_judder.model import driveline as dv
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.linear import (judder_mode, one_dof_critical_gradient, one_dof_is_stable,
                                        one_dof_roots)
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.scoring.fit import fit_oscillation
from clutch_judder.simulation.engagement import initial_state
from clutch_judder.solve.reference import integrate
from tests.steady import held_pedal_for_clamp

# A 1-DOF oscillator near the judder frequency: 10 kg, 20 kN/m (7.1 Hz), 20 N s/m.
MASS_KG, STIFFNESS_N_M, DAMPING_N_S_M = 10.0, 2.0e4, 20.0
CLAMP_N, BELT_M_S = 1000.0, 5.0


def _peak_growth_rate(t, x) -> float:
    """Slope of log|peak| against time [1/s] over the local maxima of x."""
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    return np.polyfit(t[i], np.log(x[i]), 1)[0]


@pytest.mark.parametrize("gradient_s_m", [0.008, -0.04])   # decays; grows (F_n g < -c)
def test_one_dof_friction_oscillator_matches_eq_14(gradient_s_m):
    curve = FrictionCurve.linear(0.43, gradient_s_m, v_max_m_s=2 * BELT_M_S, pivot_m_s=BELT_M_S)
    x_static = CLAMP_N * curve.mu_at(BELT_M_S) / STIFFNESS_N_M

    def rhs(t, y):
        x, v = y
        friction = CLAMP_N * curve.mu_at(BELT_M_S - v)
        return [v, (friction - DAMPING_N_S_M * v - STIFFNESS_N_M * x) / MASS_KG]

    t = np.linspace(0.0, 3.0, 30001)
    sol = solve_ivp(rhs, (0, 3.0), [x_static + 1e-4, 0.0], t_eval=t, rtol=1e-10, atol=1e-14)
    measured = _peak_growth_rate(sol.t, sol.y[0] - x_static)
    expected = one_dof_roots(MASS_KG, DAMPING_N_S_M, STIFFNESS_N_M, CLAMP_N, gradient_s_m)[0].real
    assert expected == pytest.approx(-(DAMPING_N_S_M + CLAMP_N * gradient_s_m) / (2 * MASS_KG))
    assert measured == pytest.approx(expected, rel=0.02)
    assert (measured > 0) == (not one_dof_is_stable(DAMPING_N_S_M, CLAMP_N, gradient_s_m))


def test_one_dof_criterion_eqs_19_20():
    critical = one_dof_critical_gradient(DAMPING_N_S_M, CLAMP_N)
    assert critical == pytest.approx(-0.02)
    assert one_dof_is_stable(DAMPING_N_S_M, CLAMP_N, critical)
    assert not one_dof_is_stable(DAMPING_N_S_M, CLAMP_N, critical - 1e-6)
    # eqs. 17-18 with their 2m: real roots only when ((c + F_n g) / 2m)^2 >= k/m
    s1, s2 = one_dof_roots(MASS_KG, 2 * math.sqrt(STIFFNESS_N_M * MASS_KG) + 1.0,
                           STIFFNESS_N_M, CLAMP_N, 0.0)
    assert s1.imag == 0 and s2.imag == 0


# --- the full driveline in steady slip -----------------------------------------------------

STEADY_SLIP_M_S = 10.0
STEADY_CLAMP_N = 2000.0
# Small enough that the damper's hysteresis (tanh of the disc-hub speed, width 0.5 rad/s)
# stays linear while the mode grows for WINDOW_S; long enough for ~4 cycles at 7 Hz.
PERTURBATION_RAD = 1e-6
WINDOW_S = 0.6
STEADY = {
    "inertia.crankshaft": 1000.0,        # engine speed effectively prescribed
    "actuation.strap_angle": 0.0,        # no torque-to-clamp path: F_n constant as in eq. 5
    "vehicle.rolling_resistance_coefficient": 0.0, "vehicle.drag_area": 0.0,
    "engine.full_load_torque": [0.0] * 11, "engine.friction_torque_idle": 0.0,
    "engine.friction_torque_slope": 0.0,
    # the grade that balances the slip torque (~54 %) is beyond a real road's grip: the
    # tyres stay on their linear spring here (a rig with the vehicle's inertia on a spring)
    "road.friction_coefficient": 10.0,
}


def _steady_slip_case(gradient_s_m: float):
    """Model, driver and initial state of a driveline slipping steadily at constant F_n."""
    curve = FrictionCurve.linear(0.43, gradient_s_m, pivot_m_s=8.0)
    probe = dv.build_model(load_vehicle(overrides=STEADY), curve)
    driver = replace(held_pedal_for_clamp(probe, STEADY_CLAMP_N), hill_hold="off")
    dl = probe.driveline
    torque = dl.faces * curve.mu_at(STEADY_SLIP_M_S) * STEADY_CLAMP_N * dl.radius_m
    grade_force = torque / dl.wheel_over_ratio_m
    grade = math.tan(math.asin(grade_force / (dl.mass_kg * 9.81)))
    model = dv.build_model(load_vehicle(overrides={**STEADY, "vehicle.grade": grade}), curve)
    dl = model.driveline
    y0 = initial_state(model, driver)
    y0[dv.W] = STEADY_SLIP_M_S / dl.radius_m
    twists = [dl.damper.angle_at(torque)] + [torque / k for k in dl.shaft_k]
    y0[dv.TH + 1:dv.TH + 6] = np.cumsum(twists[::-1])[::-1]      # vehicle angle 0
    y0[dv.TYRE] = twists[-1]                                       # the tyres' tread
    k_damper = dl.damper.stiffness(twists[0])
    mode = judder_mode(dl, k_damper, STEADY_CLAMP_N, gradient_s_m)
    shape = mode.shape.real / np.max(np.abs(mode.shape.real))
    y0[dv.TH:dv.TH + 7] += PERTURBATION_RAD * shape
    y0[dv.TYRE] += PERTURBATION_RAD * (shape[5] - shape[6])
    return model, driver, y0, mode


@pytest.mark.parametrize("gradient_s_m", [0.004, -0.004])
def test_steady_slip_growth_rate_matches_linear_judder_mode(gradient_s_m):
    model, driver, y0, mode = _steady_slip_case(gradient_s_m)
    t_out = np.arange(0.0, WINDOW_S + 1e-9, 1.0 / 4000.0)
    traj = integrate(model, driver, y0, WINDOW_S, t_out, rtol=1e-8, atol=1e-12)
    assert traj.stats.n_events == 0                  # it never stopped slipping
    disc = traj.y[:, dv.W + 1]
    fit = fit_oscillation(traj.t, disc, (5.0, 20.0))
    assert fit.ok
    # a decaying or growing signal oscillates at the damped frequency Im(lambda) / 2 pi
    assert fit.frequency_hz == pytest.approx(mode.eigenvalue.imag / (2 * math.pi), abs=0.05)
    assert fit.growth_rate_1_s == pytest.approx(mode.eigenvalue.real, rel=0.03)
    assert (fit.growth_rate_1_s > 0) == (gradient_s_m < 0)
