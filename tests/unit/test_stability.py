"""Stability along the take-up (issue 18): the judder mode at each instant, how long it was
self-excited, the consistency contract's labels and the stability sentence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clutch_judder.model import driveline as dv
from clutch_judder.model import linear as lin
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.scoring import stability as st

DRIVE_TORQUE_NM = 100.0


@pytest.fixture(scope="module")
def driveline(vehicle):
    return dv.build_driveline(vehicle.parameters)


def test_local_stability_equals_the_direct_analysis_at_each_clamp_load(driveline):
    """The shared modes (built once at the largest load, eq. 5's F_n dmu/dv product) give
    what a separate analysis at each instant's own clamp load gives."""
    clamp = np.array([300.0, 1200.0, 2500.0, 4000.0])
    gradient = np.array([0.004, -0.003, -0.0005, -0.006])
    torque = np.array([20.0, 80.0, 150.0, 300.0])      # spans the damper's stages
    local = lin.local_stability(driveline, gradient, clamp, torque)
    for i in range(clamp.size):
        k = driveline.damper.stiffness(driveline.damper.angle_at(torque[i]))
        mode = lin.judder_mode(driveline, k, clamp[i], gradient[i])
        critical = lin.critical_gradient(driveline, k, clamp[i])
        assert local.damping_ratio[i] == pytest.approx(mode.damping_ratio, rel=1e-9, abs=1e-12)
        assert local.frequency_hz[i] == pytest.approx(mode.frequency_hz, rel=1e-9)
        assert local.growth_rate_1_s[i] == pytest.approx(mode.eigenvalue.real, rel=1e-9,
                                                         abs=1e-9)
        assert local.critical_dmu_dv_s_m[i] == pytest.approx(critical, rel=1e-6)
        assert local.margin_s_m[i] == pytest.approx(gradient[i] - critical, rel=1e-6, abs=1e-12)
        # the margin's sign is the damping ratio's: the critical gradient is where it is zero
        assert (local.margin_s_m[i] < 0.0) == (local.damping_ratio[i] < 0.0)


def test_local_stability_is_nan_without_contact(driveline):
    local = lin.local_stability(driveline, np.array([-0.01, -0.01]), np.array([0.0, -5.0]),
                                np.array([10.0, 10.0]))
    assert np.isnan(local.damping_ratio).all() and np.isnan(local.margin_s_m).all()


def test_instants_follow_the_slip_where_it_falls_fast():
    """Evenly along the (time, slip) path: a slip that falls 16 -> 0 m/s in the last 0.3 s
    of a 2 s window gets about half the instants there (a time grid would give 15 %)."""
    t = np.linspace(0.0, 2.0, 2001)
    slip = np.where(t < 1.7, 16.0, 16.0 * (2.0 - t) / 0.3)
    got = st.sample_times_s(t, slip, 0.0, 2.0, 48)
    assert got[0] == 0.0 and got[-1] == 2.0 and np.all(np.diff(got) > 0)
    assert 0.4 < np.mean(got > 1.7) < 0.7
    assert st.sample_times_s(t, slip, 0.0, math.nan).size == 0


def test_negative_duration_locates_each_sign_change():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert st.negative_duration_s(t, np.array([-1.0, 1.0, 1.0, 1.0])) == pytest.approx(0.5)
    assert st.negative_duration_s(t, np.array([1.0, -1.0, -3.0, 1.0])) == pytest.approx(
        0.5 + 1.0 + 0.75)
    assert st.negative_duration_s(t, np.array([1.0, 2.0, 3.0, 0.0])) == 0.0
    # a NaN sample (no contact) reads as a zero margin: neither side of it
    assert st.negative_duration_s(t, np.array([-1.0, np.nan, 1.0, 1.0])) == pytest.approx(1.0)


def test_largest_buildup_is_the_best_stretch_of_growth():
    t = np.linspace(0.0, 4.0, 401)
    rate = np.where((t > 1.0) & (t < 2.0), 3.0, -5.0)     # grows 3 1/s for 1 s only
    assert st.largest_buildup_np(t, rate) == pytest.approx(3.0, rel=0.02)
    assert st.largest_buildup_np(t, -np.ones_like(t)) == 0.0
    assert st.largest_buildup_np(t, np.full_like(t, 0.5)) == pytest.approx(2.0)


def test_local_gradients_read_a_curve_at_each_slip_speed():
    curve = FrictionCurve((0.0, 2.0, 12.0, 17.0), (0.30, 0.40, 0.34, 0.419))
    v = np.array([5.0, 8.0])
    got = st.local_gradients_s_m(curve, v, np.array([20.0, 90.0]), np.array([0.1, 0.3]))
    np.testing.assert_array_equal(got, curve.dmu_dv_at(v))
    assert (got < 0).all() and curve.mean_gradient(0.0, 17.0) > 0


@pytest.mark.parametrize("zeta, growth, buildup, cycles, forced, expected", [
    (-0.1, 3.0, 2.0, 10, False, st.AGREE),        # self-excited and grows
    (0.05, -2.0, 0.0, 10, False, st.AGREE),       # damped and decays
    (0.05, 0.8, 0.0, 10, False, st.AGREE),        # damped, growth below the contract's rate
    (0.05, 2.0, 0.0, 10, False, st.DISAGREE),     # the contract broken
    (0.05, 2.0, 0.0, 10, True, st.FORCED),        # forcing can grow an envelope
    (-0.1, -2.0, 0.3, 10, False, st.BRIEF),       # unstable too briefly to build up
    (-0.1, -2.0, 2.5, 10, False, st.PARTIAL),     # builds up, then the rest decays
    (-0.1, 3.0, 2.0, 2, False, st.WINDOW_SHORT),  # two periods show nothing
    (-0.1, math.nan, 2.0, 10, False, st.WINDOW_SHORT),
    (math.nan, 3.0, 2.0, 10, False, ""),
])
def test_stability_agreement(zeta, growth, buildup, cycles, forced, expected):
    assert st.stability_agreement(zeta, growth, buildup, cycles, forced) == expected


def test_a_grown_envelope_with_positive_damping_is_never_agreement():
    """The contract's first half as a property of the labels: growth beyond 1 1/s on a damped
    mode is never 'agree', whatever else the run shows."""
    for growth in (1.01, 2.0, 10.0):
        for buildup in (0.0, 5.0):
            for cycles in (3.0, 30.0):
                assert st.stability_agreement(0.02, growth, buildup, cycles, False) == \
                    st.DISAGREE


RECORD = {"damping_ratio": -0.12, "growth_rate_1_s": 5.7, "least_stable_dmu_dv_s_m": -0.006,
          "least_stable_critical_dmu_dv_s_m": -0.0015, "self_excited_slip_min_m_s": 2.04,
          "self_excited_slip_max_m_s": 11.8, "self_excited_s": 0.61,
          "least_stable_slip_speed_m_s": 6.0, "linear_buildup_np": 2.3,
          "stability_agreement": "agree"}


def test_explanation_of_a_growing_self_excited_run():
    assert st.stability_explanation(RECORD) == (
        "grows at +5.7 1/s between 2 and 12 m/s, where dmu/dv = -0.006 s/m, past the "
        "critical -0.0015 s/m (damping ratio -0.120, linear build-up 2.3 Np)")


def test_explanation_of_a_damped_run_and_of_a_disagreement():
    record = {**RECORD, "damping_ratio": 0.05, "least_stable_dmu_dv_s_m": 0.004,
              "least_stable_critical_dmu_dv_s_m": -0.048, "least_stable_slip_speed_m_s": 16.2,
              "growth_rate_1_s": 2.0, "stability_agreement": "disagree"}
    text = st.stability_explanation(record)
    assert text.startswith("damped along the whole take-up: least stable at 16 m/s, where "
                           "dmu/dv = 0.004 s/m, above the critical -0.048 s/m")
    assert "grows at +2.0 1/s" in text and "[disagree:" in text


def test_explanation_of_a_brief_instability_names_its_duration():
    record = {**RECORD, "growth_rate_1_s": -2.0, "self_excited_s": 0.027,
              "self_excited_slip_min_m_s": 0.0, "self_excited_slip_max_m_s": 0.0,
              "stability_agreement": "brief"}
    text = st.stability_explanation(record)
    assert text.startswith("self-excited for 0.027 s at 0 m/s")
    assert "decays at -2.0 1/s" in text and "[brief:" in text
    # a growth the brief instability cannot explain is not attributed to it
    text = st.stability_explanation({**record, "growth_rate_1_s": 3.1})
    assert text.startswith("self-excited for 0.027 s at 0 m/s")
    assert "the simulated envelope grows at +3.1 1/s" in text
    assert "not the mode's self-excitation" in text


def test_explanation_is_empty_when_not_analysed():
    assert st.stability_explanation({**RECORD, "damping_ratio": math.nan}) == ""


@pytest.mark.parametrize("curve", [
    FrictionCurve((0.0, 2.0, 12.0, 17.0), (0.30, 0.40, 0.34, 0.419)),   # a dip mid-slip
    FrictionCurve.linear(0.43, 0.008, 40.0),                            # rising throughout
    FrictionCurve.linear(0.43, -0.008, 40.0),                           # falling throughout
    FrictionCurve((0.0, 1.0, 17.0), (0.50, 0.35, 0.414)),                # falls near lock-up
])
def test_the_modes_computed_find_what_computing_every_mode_finds(driveline, curve):
    """``modes_needed`` computes a few eigenproblems, not one per instant: the least stable
    instant, its damping ratio and the build-up are those of the full computation."""
    n = st.STABILITY_POINTS
    slip = np.linspace(17.0, 0.0, n)
    clamp = 4000.0 * np.linspace(0.0, 1.0, n) ** 1.5
    torque = 2 * 0.4 * clamp * driveline.radius_m          # carries n mu F_n R
    gradient = curve.dmu_dv_at(slip)
    t = np.linspace(0.0, 2.0, n)
    shared = lin.TakeUpModes(driveline, clamp.max())
    every = lin.local_stability(driveline, gradient, clamp, torque, None, shared)
    margins = lin.local_stability(driveline, gradient, clamp, torque, np.zeros(n, bool), shared)
    wanted = st.modes_needed(margins.margin_s_m, gradient * clamp,
                             [shared.damper_stiffness(q) for q in torque])
    few = lin.local_stability(driveline, gradient, clamp, torque, wanted, shared)
    assert wanted.sum() < n or (every.margin_s_m[1:] < 0).all()
    np.testing.assert_array_equal(few.margin_s_m, every.margin_s_m)
    assert np.nanargmin(few.damping_ratio) == np.nanargmin(every.damping_ratio)
    assert np.nanmin(few.damping_ratio) == np.nanmin(every.damping_ratio)
    assert st.largest_buildup_np(t, few.growth_rate_1_s) == pytest.approx(
        st.largest_buildup_np(t, every.growth_rate_1_s), rel=1e-12, abs=1e-12)
