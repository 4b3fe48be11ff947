"""The two-stage torsional damper (eq. 23 as intended): continuity, slopes, energy, inverse."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from clutch_judder.physics.damper import DamperCurve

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


def test_torque_at_the_knees_is_the_first_stage_value():
    assert DAMPER.torque(DAMPER.knee_pos) == pytest.approx(DAMPER.k1_pos * DAMPER.knee_pos)
    assert DAMPER.torque(-DAMPER.knee_neg) == pytest.approx(-DAMPER.k1_neg * DAMPER.knee_neg)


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
