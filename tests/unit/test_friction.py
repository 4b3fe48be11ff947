"""Friction laws (eqs. 1, 2, 5) and the tabulated mu(v) curve, against independent oracles.

Eq. 2 is checked against a direct numerical integral over the annulus, the curve against
closed forms of the data it was built from and against finite differences of itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import dblquad

from clutch_judder.model.friction import FrictionCurve, friction_damping_nms, mean_friction_radius

# A decreasing, convex-then-concave curve of the kind a lining supplier measures.
MONOTONE_V = (0.0, 0.5, 1.0, 2.0, 4.0, 7.0, 12.0, 20.0)
MONOTONE_MU = (0.46, 0.455, 0.44, 0.43, 0.428, 0.40, 0.36, 0.355)


def _uniform_pressure_radius(r_outer_m: float, r_inner_m: float) -> float:
    """Torque-equivalent radius: int r dF / int dF with dF = p r dr dphi, p uniform."""
    moment = dblquad(lambda r, phi: r * r, 0.0, 2 * math.pi, r_inner_m, r_outer_m)[0]
    force = dblquad(lambda r, phi: r, 0.0, 2 * math.pi, r_inner_m, r_outer_m)[0]
    return moment / force


# --- eq. 2 ----------------------------------------------------------------------------------

@pytest.mark.parametrize("r_outer_m, r_inner_m",
                         [(0.14, 0.095), (0.14, 0.0), (0.1, 0.0999), (1.0, 0.5), (0.02, 0.001)])
def test_mean_radius_is_the_uniform_pressure_integral(r_outer_m, r_inner_m):
    assert mean_friction_radius(r_outer_m, r_inner_m) == pytest.approx(
        _uniform_pressure_radius(r_outer_m, r_inner_m), rel=1e-9)


@pytest.mark.parametrize("r_outer_m, r_inner_m", [(0.14, 0.095), (0.2, 0.0), (0.1, 0.09)])
def test_mean_radius_lies_between_the_arithmetic_mean_and_the_outer_radius(r_outer_m, r_inner_m):
    radius = mean_friction_radius(r_outer_m, r_inner_m)
    assert 0.5 * (r_outer_m + r_inner_m) < radius < r_outer_m


def test_mean_radius_of_a_thin_ring_is_its_radius():
    assert mean_friction_radius(0.1 + 1e-7, 0.1) == pytest.approx(0.1, rel=1e-6)


def test_mean_radius_of_a_full_disc_is_two_thirds_of_its_radius():
    assert mean_friction_radius(0.15, 0.0) == pytest.approx(0.1, rel=1e-15)


@pytest.mark.parametrize("r_outer_m, r_inner_m",
                         [(0.1, 0.1), (0.1, 0.12), (0.1, -0.01), (0.0, 0.0), (-0.1, -0.2),
                          (math.nan, 0.05), (0.1, math.nan)])
def test_mean_radius_rejects_impossible_radii(r_outer_m, r_inner_m):
    with pytest.raises(ValueError, match="radius"):
        mean_friction_radius(r_outer_m, r_inner_m)


# --- eqs. 1 and 5 ---------------------------------------------------------------------------

def test_friction_damping_is_the_derivative_of_the_torque_with_respect_to_omega():
    # M_f(omega) = n mu(R omega) F R with mu linear: dM/domega = n F R^2 dmu/dv (eq. 5)
    mu0, g, clamp_n, radius_m = 0.43, -0.004, 3000.0, 0.12
    def torque(omega):  # eq. 1, two faces: M_f = 2 mu(R omega) F_n R
        return 2 * (mu0 + g * radius_m * omega) * clamp_n * radius_m
    h = 1.0
    finite_difference = (torque(50.0 + h) - torque(50.0 - h)) / (2 * h)
    assert friction_damping_nms(g, clamp_n, radius_m) == pytest.approx(finite_difference,
                                                                       rel=1e-9)
    assert friction_damping_nms(g, clamp_n, radius_m, n_faces=1) == pytest.approx(
        0.5 * finite_difference, rel=1e-9)


def test_friction_damping_has_the_sign_of_the_gradient():
    assert friction_damping_nms(-0.01, 1000.0, 0.1) < 0.0 < friction_damping_nms(0.01, 1000.0, 0.1)


# --- FrictionCurve: values ------------------------------------------------------------------

@pytest.mark.parametrize("mu0, gradient, pivot", [(0.43, -0.004, 0.0), (0.4, 0.002, 10.0),
                                                  (0.35, 0.0, 0.0), (0.43, -0.01, 5.0)])
def test_linear_law_is_exact_inside_the_table(mu0, gradient, pivot):
    curve = FrictionCurve.linear(mu0, gradient, v_max_m_s=40.0, pivot_m_s=pivot)
    v = np.linspace(0.0, 40.0, 97)
    np.testing.assert_allclose(curve.mu_at(v), mu0 + gradient * (v - pivot), rtol=0, atol=1e-15)
    np.testing.assert_allclose(curve.dmu_dv_at(v[1:-1]), gradient, rtol=0, atol=1e-14)
    assert curve.mean_gradient(3.0, 17.0) == pytest.approx(gradient, abs=1e-14)


def test_pchip_reproduces_a_linear_law_tabulated_at_uneven_points():
    v = np.array([0.0, 0.3, 1.0, 4.0, 4.5, 11.0, 30.0])
    curve = FrictionCurve(tuple(v), tuple(0.45 - 0.003 * v))
    vq = np.linspace(0.0, 30.0, 301)
    np.testing.assert_allclose(curve.mu_at(vq), 0.45 - 0.003 * vq, rtol=0, atol=1e-14)
    np.testing.assert_allclose(curve.dmu_dv_at(vq[1:-1]), -0.003, rtol=0, atol=1e-12)


def test_curve_passes_through_its_points():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    np.testing.assert_allclose(curve.mu_at(np.array(MONOTONE_V)), MONOTONE_MU, rtol=0,
                               atol=1e-15)


@pytest.mark.parametrize("v_beyond", [20.0 + 1e-9, 21.0, 100.0, 1e6])
def test_curve_is_flat_beyond_the_table(v_beyond):
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    assert curve.mu_at(v_beyond) == pytest.approx(MONOTONE_MU[-1], abs=1e-15)
    assert curve.mu_at(v_beyond) == curve.mu_at(curve.v_max_m_s)
    assert curve.dmu_dv_at(v_beyond) == 0.0
    assert curve.dmu_dv_at(-v_beyond) == 0.0


def test_curve_is_flat_below_a_table_that_starts_above_zero():
    curve = FrictionCurve((1.0, 2.0, 5.0), (0.44, 0.42, 0.40))
    for v in (0.0, 0.5, 1.0 - 1e-9, -0.5):
        assert curve.mu_at(v) == pytest.approx(0.44, abs=1e-15)
    assert curve.dmu_dv_at(0.5) == 0.0
    assert curve.static_mu == pytest.approx(0.44, abs=1e-15)


def test_mu_and_gradient_depend_on_the_magnitude_of_the_slip():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    v = np.linspace(0.0, 25.0, 251)
    np.testing.assert_array_equal(curve.mu_at(-v), curve.mu_at(v))
    np.testing.assert_array_equal(curve.dmu_dv_at(-v), curve.dmu_dv_at(v))


def test_scalar_in_scalar_out_and_array_in_array_out():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    assert isinstance(curve.mu_at(3.0), float)
    assert isinstance(curve.dmu_dv_at(3.0), float)
    assert isinstance(curve.dmu_dv_at(50.0), float)
    assert curve.mu_at(np.array([1.0, 2.0, 3.0])).shape == (3,)
    assert curve.dmu_dv_at(np.array([[1.0, 30.0]])).shape == (1, 2)


def test_pchip_does_not_overshoot_monotone_data():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    for (v0, m0), (v1, m1) in zip(zip(MONOTONE_V, MONOTONE_MU),
                                  zip(MONOTONE_V[1:], MONOTONE_MU[1:])):
        vq = np.linspace(v0, v1, 201)
        mu = curve.mu_at(vq)
        assert np.all(mu <= m0 + 1e-15) and np.all(mu >= m1 - 1e-15)
        assert np.all(np.diff(mu) <= 1e-15)          # non-increasing between the points
        assert np.all(curve.dmu_dv_at(vq) <= 1e-15)  # no spurious positive gradient


def test_pchip_keeps_a_flat_segment_flat():
    curve = FrictionCurve((0.0, 1.0, 2.0, 3.0, 4.0), (0.45, 0.42, 0.42, 0.42, 0.40))
    vq = np.linspace(1.0, 3.0, 51)
    np.testing.assert_allclose(curve.mu_at(vq), 0.42, rtol=0, atol=1e-15)
    np.testing.assert_allclose(curve.dmu_dv_at(vq[1:-1]), 0.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("v", [0.2, 0.75, 1.3, 2.9, 5.5, 9.0, 15.0, 19.5])
def test_gradient_is_the_derivative_of_mu(v):
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    h = 1e-6
    finite_difference = (curve.mu_at(v + h) - curve.mu_at(v - h)) / (2 * h)
    assert curve.dmu_dv_at(v) == pytest.approx(finite_difference, rel=1e-6, abs=1e-9)


def test_gradient_is_continuous_across_a_data_point():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    for v in MONOTONE_V[1:-1]:
        assert curve.dmu_dv_at(v - 1e-9) == pytest.approx(curve.dmu_dv_at(v + 1e-9), abs=1e-7)


# --- FrictionCurve: mean gradient and static mu ------------------------------------------

def test_mean_gradient_is_the_secant_of_the_data():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    # between two data points the secant is the data's own
    assert curve.mean_gradient(2.0, 12.0) == pytest.approx((0.36 - 0.43) / 10.0, rel=1e-12)
    assert curve.mean_gradient(0.0, 20.0) == pytest.approx((0.355 - 0.46) / 20.0, rel=1e-12)


def test_mean_gradient_beyond_the_table_sees_the_flat_extension():
    curve = FrictionCurve.linear(0.43, -0.004, v_max_m_s=10.0)
    # mu falls by 0.004 * (10 - 6) up to the table end, then stays flat up to 16 m/s
    assert curve.mean_gradient(6.0, 16.0) == pytest.approx(-0.004 * 4.0 / 10.0, rel=1e-12)
    assert curve.mean_gradient(12.0, 30.0) == 0.0


def test_mean_gradient_over_an_empty_range_is_the_local_gradient():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU)
    assert curve.mean_gradient(5.0, 5.0) == curve.dmu_dv_at(5.0)
    assert curve.mean_gradient(5.0, 3.0) == curve.dmu_dv_at(5.0)


def test_static_mu_defaults_to_the_curve_at_zero_slip():
    assert FrictionCurve(MONOTONE_V, MONOTONE_MU).static_mu == pytest.approx(MONOTONE_MU[0],
                                                                        abs=1e-15)
    assert FrictionCurve.linear(0.43, -0.004, pivot_m_s=10.0).static_mu == pytest.approx(
        0.43 + 0.004 * 10.0, abs=1e-15)


def test_explicit_static_mu_is_kept():
    curve = FrictionCurve(MONOTONE_V, MONOTONE_MU, mu_static=0.5)
    assert curve.static_mu == 0.5
    assert isinstance(curve.static_mu, float)
    # the kinetic curve is unchanged
    assert curve.mu_at(0.0) == pytest.approx(MONOTONE_MU[0], abs=1e-15)


# --- FrictionCurve: errors ----------------------------------------------------------------

@pytest.mark.parametrize("speeds, mu", [
    ((0.0, 2.0, 1.0), (0.4, 0.4, 0.4)),           # unsorted
    ((0.0, 1.0, 1.0), (0.4, 0.4, 0.4)),           # repeated speed
    ((-1.0, 1.0, 2.0), (0.4, 0.4, 0.4)),          # negative speed
    ((0.0, math.nan, 2.0), (0.4, 0.4, 0.4)),      # NaN speed
    ((0.0, 1.0, 2.0), (0.4, math.nan, 0.4)),      # NaN mu
    ((0.0, 1.0, math.inf), (0.4, 0.4, 0.4)),      # infinite speed
    ((0.0,), (0.4,)),                             # one point
    ((), ()),                                     # no point
    ((0.0, 1.0, 2.0), (0.4, 0.4)),                # lengths differ
])
def test_bad_tables_are_rejected(speeds, mu):
    with pytest.raises(ValueError):
        FrictionCurve(speeds, mu)
