"""Linear analysis: modes against closed forms, the 1-DOF model (eqs. 14-20), and the
judder mode, damping and critical gradient of the reference driveline."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from scipy.linalg import eigh

from clutch_judder.model import driveline as dv
from clutch_judder.model import linear as lin
from clutch_judder.model.vehicle import load_vehicle

JUDDER_HZ = 7.0            # the paper's judder frequency (Section 5)
DRIVE_TORQUE_NM = 100.0    # a take-up's transmitted torque: the damper's drive stage
CLAMP_N = 2500.0


@pytest.fixture(scope="module")
def driveline(vehicle):
    return dv.build_driveline(vehicle.parameters)


@pytest.fixture(scope="module")
def k_drive(driveline):
    return driveline.damper.stiffness(driveline.damper.angle_at(DRIVE_TORQUE_NM))


# --- modes of small systems ---------------------------------------------------------------

def _two_masses(m=2.0, k=800.0, k_c=300.0, alpha=0.6, beta=2e-3):
    """Two equal masses grounded by k and joined by k_c, Rayleigh damping alpha M + beta K."""
    M = np.diag([m, m])
    K = np.array([[k + k_c, -k_c], [-k_c, k + k_c]])
    return M, K, alpha * M + beta * K


def test_two_dof_modes_have_the_closed_form_frequencies_and_damping():
    m, k, k_c, alpha, beta = 2.0, 800.0, 300.0, 0.6, 2e-3
    M, K, C = _two_masses(m, k, k_c, alpha, beta)
    found = lin.modes(M, K, C)
    omegas = [math.sqrt(k / m), math.sqrt((k + 2 * k_c) / m)]   # in phase, out of phase
    assert len(found) == 2
    for mode, w in zip(found, omegas):
        assert mode.frequency_hz == pytest.approx(w / (2 * math.pi), rel=1e-10)
        assert mode.damping_ratio == pytest.approx(alpha / (2 * w) + beta * w / 2, rel=1e-10)
        zeta = alpha / (2 * w) + beta * w / 2
        assert mode.eigenvalue == pytest.approx(complex(-zeta * w, w * math.sqrt(1 - zeta**2)),
                                                rel=1e-10)
    in_phase, out_of_phase = found[0].shape, found[1].shape
    assert abs(in_phase[0] - in_phase[1]) < 1e-10 * abs(in_phase[0])
    assert abs(out_of_phase[0] + out_of_phase[1]) < 1e-10 * abs(out_of_phase[0])
    np.testing.assert_allclose(lin.undamped_frequencies_hz(M, K),
                               np.array(omegas) / (2 * math.pi), rtol=1e-12)


def test_free_free_pair_has_one_vibration_mode():
    m1, m2, k = 1.5, 0.5, 2000.0
    M, K = np.diag([m1, m2]), np.array([[k, -k], [-k, k]])
    found = lin.modes(M, K, 1e-3 * K)
    w = math.sqrt(k * (m1 + m2) / (m1 * m2))
    assert len(found) == 1                                  # the rigid-body pair is dropped
    assert found[0].frequency_hz == pytest.approx(w / (2 * math.pi), rel=1e-10)
    assert found[0].damping_ratio == pytest.approx(1e-3 * w / 2, rel=1e-8)
    freqs = lin.undamped_frequencies_hz(M, K)
    assert freqs[0] == pytest.approx(0.0, abs=1e-6) and freqs[1] == pytest.approx(
        w / (2 * math.pi), rel=1e-10)


def test_non_proportional_damping_eigenpairs_solve_the_quadratic_problem():
    M = np.diag([3.0, 1.0, 0.2])
    K = np.array([[900.0, -400.0, 0.0], [-400.0, 700.0, -300.0], [0.0, -300.0, 300.0]])
    C = np.array([[5.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.4]])
    found = lin.modes(M, K, C)
    assert len(found) == 3
    for mode in found:
        s = mode.eigenvalue
        residual = (s * s * M + s * C + K) @ mode.shape
        assert np.linalg.norm(residual) < 1e-9 * np.linalg.norm(K) * np.linalg.norm(mode.shape)
        assert mode.frequency_hz == pytest.approx(abs(s) / (2 * math.pi))
        assert mode.damping_ratio == pytest.approx(-s.real / abs(s))
    assert [m.frequency_hz for m in found] == sorted(m.frequency_hz for m in found)


# --- the 1-DOF model ------------------------------------------------------------------------

@pytest.mark.parametrize("mass, c, k, clamp, g", [
    (0.05, 2.0, 1e5, 4000.0, -0.004), (0.05, 2.0, 1e5, 4000.0, 0.004),
    (1.0, 100.0, 10.0, 1000.0, 0.0), (2.0, 0.0, 500.0, 3000.0, -0.001)])
def test_one_dof_roots_solve_the_characteristic_equation(mass, c, k, clamp, g):
    roots = lin.one_dof_roots(mass, c, k, clamp, g)
    for s in roots:
        assert abs(mass * s * s + (c + clamp * g) * s + k) < 1e-9 * max(k, 1.0)
    assert roots[0] * roots[1] == pytest.approx(k / mass, rel=1e-12)           # Vieta
    assert roots[0] + roots[1] == pytest.approx(-(c + clamp * g) / mass, rel=1e-12, abs=1e-12)


def test_one_dof_critical_gradient_gives_undamped_oscillation():
    mass, c, k, clamp = 0.05, 2.0, 1e5, 4000.0
    g_crit = lin.one_dof_critical_gradient(c, clamp)
    assert g_crit == pytest.approx(-c / clamp)
    for s in lin.one_dof_roots(mass, c, k, clamp, g_crit):
        assert s.real == pytest.approx(0.0, abs=1e-12)
        assert abs(s.imag) == pytest.approx(math.sqrt(k / mass), rel=1e-12)
    assert lin.one_dof_is_stable(c, clamp, g_crit)
    assert lin.one_dof_is_stable(c, clamp, g_crit + 1e-6)
    assert not lin.one_dof_is_stable(c, clamp, g_crit - 1e-6)
    growing = lin.one_dof_roots(mass, c, k, clamp, g_crit - 1e-3)
    assert all(s.real > 0.0 for s in growing)


# --- the judder mode of the reference driveline ------------------------------------------

@pytest.mark.parametrize("torque_nm", [DRIVE_TORQUE_NM, 0.0])
def test_reference_judder_frequency_is_the_papers(driveline, torque_nm):
    result = lin.assess_judder(driveline, 0.0, CLAMP_N, torque_nm)
    assert result.frequency_hz == pytest.approx(JUDDER_HZ, abs=0.5)


def test_judder_mode_is_the_first_elastic_slipping_mode(driveline, k_drive):
    M, K, C = dv.mass_stiffness_damping(driveline, k_drive, locked=False)
    w2, shapes = eigh(K, M)
    elastic = np.flatnonzero(w2 > 1e-6)
    w1, phi = math.sqrt(w2[elastic[0]]), shapes[:, elastic[0]]
    mode = lin.judder_mode(driveline, k_drive, CLAMP_N, 0.0)
    # light, non-proportional damping: frequency as undamped, ratio by first-order perturbation
    assert mode.frequency_hz == pytest.approx(w1 / (2 * math.pi), rel=2e-3)
    zeta_perturbation = phi @ C @ phi / (2 * w1 * (phi @ M @ phi))
    assert mode.damping_ratio == pytest.approx(zeta_perturbation, rel=0.03)


def test_reference_damping_ratio_is_the_modal_ratio_plus_a_little_hysteresis(vehicle,
                                                                             driveline):
    modal = vehicle.parameters.damping.modal_damping_ratio
    with_hysteresis = lin.assess_judder(driveline, 0.0, CLAMP_N, DRIVE_TORQUE_NM).damping_ratio
    dl_no_hyst = dv.build_driveline(
        load_vehicle(overrides={"damper.hysteresis_torque": 0.0}).parameters)
    without = lin.assess_judder(dl_no_hyst, 0.0, CLAMP_N, DRIVE_TORQUE_NM).damping_ratio
    # Rayleigh damping sits in the shafts only: the damper's share of the strain energy is
    # undamped without its hysteresis, so the ratio is at most the modal one
    assert 0.9 * modal < without <= modal
    assert without < with_hysteresis < 1.25 * modal


def test_more_negative_gradient_means_less_damping(driveline, k_drive):
    gradients = np.linspace(0.004, -0.01, 57)
    zeta = [lin.judder_mode(driveline, k_drive, CLAMP_N, float(g)).damping_ratio
            for g in gradients]
    assert np.all(np.diff(zeta) < 0.0)
    assert zeta[0] > 0.0 > zeta[-1]


@pytest.mark.parametrize("clamp_n", [500.0, 1000.0, 2500.0, 3000.0, 5000.0])
def test_critical_gradient_is_a_zero_of_the_damping_ratio(driveline, k_drive, clamp_n):
    g_crit = lin.critical_gradient(driveline, k_drive, clamp_n)
    assert g_crit < 0.0
    def zeta(g):
        return lin.judder_mode(driveline, k_drive, clamp_n, g).damping_ratio
    assert abs(zeta(g_crit)) < 1e-6
    step = 1e-3 * abs(g_crit)
    assert zeta(g_crit - step) < 0.0 < zeta(g_crit + step)
    # and it is the first sign change from zero: stable all the way from dmu/dv = 0
    assert all(zeta(g) > 0.0 for g in np.linspace(0.0, g_crit + step, 12))


@pytest.mark.parametrize("clamp_n", [500.0, 1000.0, 2500.0, 3000.0, 5000.0])
def test_critical_gradient_scales_as_one_over_the_clamp_load(driveline, k_drive, clamp_n):
    # the friction damping of eq. 5 is n F_n R^2 dmu/dv: only the product F_n dmu/dv enters,
    # the multi-DOF analogue of eq. 19's -c / F_n
    reference = lin.critical_gradient(driveline, k_drive, 1000.0) * 1000.0
    assert lin.critical_gradient(driveline, k_drive, clamp_n) * clamp_n == pytest.approx(
        reference, rel=1e-6)


def test_assessment_margin_and_its_sign(driveline):
    stable = lin.assess_judder(driveline, 0.0, CLAMP_N, DRIVE_TORQUE_NM)
    assert stable.margin_s_m == pytest.approx(0.0 - stable.critical_dmu_dv_s_m)
    unstable = lin.assess_judder(driveline, 2.0 * stable.critical_dmu_dv_s_m, CLAMP_N,
                                 DRIVE_TORQUE_NM)
    assert unstable.margin_s_m < 0.0 and unstable.damping_ratio < 0.0
    assert unstable.critical_dmu_dv_s_m == pytest.approx(stable.critical_dmu_dv_s_m)


@pytest.mark.parametrize("clamp_n", [0.0, -10.0, math.nan])
def test_no_clamp_load_gives_no_assessment(driveline, clamp_n):
    result = lin.assess_judder(driveline, -0.004, clamp_n, DRIVE_TORQUE_NM)
    assert math.isnan(result.frequency_hz) and math.isnan(result.damping_ratio)
    assert math.isnan(result.critical_dmu_dv_s_m) and math.isnan(result.margin_s_m)
    if not clamp_n > 0.0 and not math.isnan(clamp_n):
        assert math.isnan(lin.critical_gradient(driveline, 1000.0, clamp_n))


@pytest.mark.parametrize("gradient", [-0.5, -0.02, -0.004, 0.0, 0.008, 0.3])
def test_the_judder_mode_is_the_general_modes_best_mac_to_the_bit(driveline, k_drive,
                                                                  gradient):
    # judder_mode's shortcut (one state matrix filled once, no Mode per candidate) must pick
    # and give exactly what modes() and the MAC against the first elastic mode give.
    M, K, C = lin.slipping_matrices(driveline, k_drive, CLAMP_N, gradient)
    w2, vecs = np.linalg.eig(np.linalg.solve(M, K))
    elastic = [i for i in np.argsort(w2.real) if w2[i].real > lin.RIGID_BODY_RAD_S**2]
    reference = vecs[:, elastic[0]].real
    expected = max(lin.modes(M, K, C), key=lambda m: lin._mac(reference, m.shape))
    got = lin.judder_mode(driveline, k_drive, CLAMP_N, gradient)
    assert (got.frequency_hz, got.damping_ratio, got.eigenvalue) \
        == (expected.frequency_hz, expected.damping_ratio, expected.eigenvalue)
    assert got.shape.tobytes() == expected.shape.tobytes()


def test_the_critical_gradient_search_evaluates_each_gradient_once(driveline, k_drive,
                                                                   monkeypatch):
    seen = []
    at = lin._JudderModes.at
    monkeypatch.setattr(lin._JudderModes, "at", lambda self, g: seen.append(g) or at(self, g))
    critical = lin.critical_gradient(driveline, k_drive, CLAMP_N)
    assert len(seen) == len(set(seen)) > 2
    assert lin.judder_mode(driveline, k_drive, CLAMP_N, critical).damping_ratio \
        == pytest.approx(0.0, abs=1e-9)
