"""The two-stage torsional damper (eq. 23 as intended): continuity, slopes, energy, inverse."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from clutch_judder.model.damper import DamperCurve

# Deliberately asymmetric, with distinct values everywhere, so a swapped field shows.
DAMPER = DamperCurve(k1_pos=115.0, k2_pos=1260.0, knee_pos=0.052,
                     k1_neg=90.0, k2_neg=860.0, knee_neg=0.035)
ANGLES = (-0.2, -0.06, -0.035, -0.02, -1e-4, 0.0, 1e-4, 0.03, 0.052, 0.08, 0.3)


def _slope_fd(theta: float, h: float = 1e-7) -> float:
    return (DAMPER.torque(theta + h) - DAMPER.torque(theta - h)) / (2 * h)


@pytest.mark.parametrize("knee", [DAMPER.knee_pos, -DAMPER.knee_neg])
def test_torque_is_continuous_at_the_knees(knee):
    eps = 1e-12
    assert DAMPER.torque(knee - eps) == pytest.approx(DAMPER.torque(knee + eps), abs=1e-8)


def test_torque_is_continuous_at_zero():
    assert DAMPER.torque(-1e-15) == pytest.approx(0.0, abs=1e-12)
    assert DAMPER.torque(0.0) == 0.0


@pytest.mark.parametrize("theta, torque_nm, energy_j", [
    # by hand from the intended eq. 23 (module doc) with DAMPER's numbers:
    (0.052, 115 * 0.052, 0.5 * 115 * 0.052 ** 2),                # 5.98 N m at the + knee
    (0.08, 5.98 + 1260 * 0.028, 0.15548 + 5.98 * 0.028 + 0.5 * 1260 * 0.028 ** 2),  # 41.26
    (-0.035, -3.15, 0.5 * 90 * 0.035 ** 2),                       # -3.15 N m at the - knee
    (-0.06, -3.15 - 860 * 0.025, 0.055125 + 3.15 * 0.025 + 0.5 * 860 * 0.025 ** 2),  # -24.65
])
def test_torque_and_energy_at_hand_computed_points(theta, torque_nm, energy_j):
    assert DAMPER.torque(theta) == pytest.approx(torque_nm, rel=1e-12)
    assert DAMPER.energy(theta) == pytest.approx(energy_j, rel=1e-12)


def test_the_spring_is_conservative_over_a_closed_two_stage_loop():
    """Round a loop through both second stages: the work the spring does sums to zero,
    and the work to the far point is the stored energy there (trapezoid rule, by hand)."""
    out = np.linspace(0.0, 0.3, 30001)
    loop = np.concatenate([out, np.linspace(0.3, -0.2, 50001)[1:], np.linspace(-0.2, 0, 20001)[1:]])
    torque = np.array([DAMPER.torque(float(t)) for t in loop])
    work = np.sum(0.5 * (torque[1:] + torque[:-1]) * np.diff(loop))
    assert abs(work) < 1e-9 * DAMPER.energy(0.3)
    half = np.sum(0.5 * (torque[1:30001] + torque[:30000]) * np.diff(out))
    assert half == pytest.approx(DAMPER.energy(0.3), rel=1e-6)


def test_hysteresis_loop_area_is_four_times_friction_times_amplitude():
    """The damper as the driveline applies it (spring + hysteresis friction M_h tanh(w/w_h),
    model/driveline.py): driven round theta = A sin(phi) at a twist rate far above w_h,
    the torque-angle loop encloses 4 M_h A (Coulomb friction's closed form) and no more:
    the spring adds nothing over a cycle."""
    from clutch_judder.simulation.engagement import initial_state
    from clutch_judder.model import driveline as dv
    from clutch_judder.model.driver import DriverProfile
    from clutch_judder.model.friction import FrictionCurve
    from clutch_judder.model.vehicle import load_vehicle

    model = dv.build_model(load_vehicle(), FrictionCurve.linear(0.43, 0.0))
    driver = DriverProfile(start_s=1e3)                    # pedal held: clamp load 0
    y = initial_state(model, driver)
    m_h = model.driveline.hysteresis_nm
    amplitude, rate = 0.1, 1000.0 * model.driveline.hysteresis_w  # rad, rad/s peak twist rate
    phi = np.linspace(0.0, 2 * np.pi, 20001)
    theta, w = amplitude * np.sin(phi), rate * np.cos(phi)
    torque = []
    for th, om in zip(theta, w):
        y[dv.TH + 1], y[dv.TH + 2] = th, 0.0
        y[dv.W + 1], y[dv.W + 2] = om, 0.0
        torque.append(dv.evaluate(0.0, y, model, driver, dv.SLIP, 0.0, 1.0)[1].damper_torque_nm)
    torque = np.array(torque)
    area = np.sum(0.5 * (torque[1:] + torque[:-1]) * np.diff(theta))
    assert m_h > 0.0
    assert area == pytest.approx(4.0 * m_h * amplitude, rel=2e-3)


@pytest.mark.parametrize("theta, expected", [
    (0.01, "k1_pos"), (0.05, "k1_pos"), (0.06, "k2_pos"), (0.5, "k2_pos"),
    (-0.01, "k1_neg"), (-0.034, "k1_neg"), (-0.04, "k2_neg"), (-0.5, "k2_neg")])
def test_slope_of_each_stage(theta, expected):
    k = getattr(DAMPER, expected)
    assert _slope_fd(theta) == pytest.approx(k, rel=1e-6)
    assert DAMPER.stiffness(theta) == k


def test_torque_is_monotone_increasing():
    theta = np.linspace(-0.3, 0.3, 2001)
    torque = np.array([DAMPER.torque(float(t)) for t in theta])
    assert np.all(np.diff(torque) > 0.0)


@pytest.mark.parametrize("theta", ANGLES)
def test_energy_is_the_integral_of_torque(theta):
    breakpoints = [DAMPER.knee_pos, -DAMPER.knee_neg]
    inside = [b for b in breakpoints if min(0.0, theta) < b < max(0.0, theta)]
    integral, _ = quad(DAMPER.torque, 0.0, theta, points=inside or None, epsabs=1e-14,
                       epsrel=1e-12)
    assert DAMPER.energy(theta) == pytest.approx(integral, rel=1e-10, abs=1e-15)


def test_energy_is_non_negative_and_zero_only_at_zero():
    assert DAMPER.energy(0.0) == 0.0
    for theta in ANGLES:
        if theta != 0.0:
            assert DAMPER.energy(theta) > 0.0


@pytest.mark.parametrize("theta", ANGLES)
def test_angle_at_inverts_torque(theta):
    assert DAMPER.angle_at(DAMPER.torque(theta)) == pytest.approx(theta, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("torque_nm", [-500.0, -3.15, -1.0, 0.0, 2.0, 5.98, 6.0, 100.0, 400.0])
def test_torque_inverts_angle_at(torque_nm):
    assert DAMPER.torque(DAMPER.angle_at(torque_nm)) == pytest.approx(torque_nm, rel=1e-12,
                                                                      abs=1e-12)
