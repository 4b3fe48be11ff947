"""Clamp-load forcing (model/forcing.py): the displacement, its rate, how it enters the
clamp load, the frozen lock-up angle, and the vehicle keys that set it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from clutch_judder.errors import InputError
from clutch_judder.model import driveline as dv
from clutch_judder.model import forcing as fc
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.vehicle import load_vehicle, load_vehicle_text, read_vehicle_text

F = fc.ClampForcing(runout_m=5e-5, runout_phase_rad=0.4, orders=(1.0, 2.0),
                    order_m=(2e-5, 1e-5), order_phase_rad=(-0.3, 1.1))
CURVE = FrictionCurve.linear(0.43, 0.0)


def test_displacement_is_the_sum_of_the_cosines():
    slip, engine = 1.7, 12.3
    delta, _ = fc.face_displacement(F, slip, 0.0, engine, 0.0)
    expected = (5e-5 * math.cos(slip + 0.4) + 2e-5 * math.cos(engine - 0.3)
                + 1e-5 * math.cos(2.0 * engine + 1.1))
    assert delta == pytest.approx(expected, rel=1e-14)


def test_displacement_rate_is_its_time_derivative():
    """d delta/dt along theta_s = w_s t, theta_e = w_e t, by a central difference."""
    w_s, w_e, t, h = 40.0, 140.0, 0.37, 1e-6

    def delta(time):
        return fc.face_displacement(F, w_s * time, w_s, w_e * time, w_e)[0]

    _, rate = fc.face_displacement(F, w_s * t, w_s, w_e * t, w_e)
    assert rate == pytest.approx((delta(t + h) - delta(t - h)) / (2 * h), rel=1e-7)


def test_no_forcing_passes_the_plate_state_through_unchanged():
    assert not fc.NO_FORCING.active
    x_p, v_p = -3.1e-4, 0.0123
    out = fc.cushion_arguments(fc.NO_FORCING, x_p, v_p, 1.0, 2.0, 3.0, 4.0)
    assert out[0] is x_p and out[1] is v_p
    model = dv.build_model(load_vehicle(), CURVE)
    assert model.forcing == fc.ClampForcing(0.0, 0.0, (1.0, 2.0), (0.0, 0.0), (0.0, 0.0))
    assert not model.forcing.active


def test_held_plate_clamp_load_changes_by_the_cushion_stiffness_times_the_runout():
    """dF_n = k_cushion delta at a fixed plate, to first order (the modelling choice)."""
    chain = dv.build_model(load_vehicle(), CURVE).chain
    x_p = -0.45e-3                                       # on the cushion curve
    f = fc.ClampForcing(runout_m=1e-7)
    _, k_cushion = chain.cushion_force(x_p)
    for slip_angle in (0.0, 1.0, 2.5):
        x_eff, v_eff = fc.cushion_arguments(f, x_p, 0.0, slip_angle, 0.0, 0.0, 0.0)
        change = chain.clamp_load(x_eff, v_eff) - chain.clamp_load(x_p, 0.0)
        assert change == pytest.approx(k_cushion * 1e-7 * math.cos(slip_angle), rel=1e-3,
                                       abs=1e-9)


def _forced_model(**overrides):
    return dv.build_model(load_vehicle(overrides=overrides), CURVE)


def test_modulation_follows_the_slip_angle_and_freezes_while_stuck():
    model = _forced_model(**{"forcing.runout_tir": 0.1})
    assert model.forcing.runout_m == pytest.approx(5e-5)          # TIR / 2
    driver = DriverProfile()
    y = np.zeros(dv.N_STATES)
    y[dv.XP] = -0.45e-3
    y[dv.W], y[dv.W + 1] = 80.0, 30.0

    def clamp(mode, th_e, th_d, offset=0.0):
        y[dv.TH], y[dv.TH + 1] = th_e, th_d
        return dv.evaluate(0.0, y, model, driver, mode, offset, 1.0)[1].clamp_load_n

    slipping = [clamp(dv.SLIP, th, 0.0) for th in np.linspace(0.0, 2 * np.pi, 9)]
    assert max(slipping) - min(slipping) > 100.0                  # once per slip revolution
    assert slipping[0] == pytest.approx(slipping[-1], rel=1e-12)
    # stuck at offset -1.0: the slip angle is held at 1.0 whatever the engine angle does
    stuck = [clamp(dv.STUCK, th, 0.0, offset=-1.0) for th in (0.0, 2.0, 17.0, 300.0)]
    assert np.ptp(stuck) < 1e-9 * stuck[0]
    y[dv.W + 1] = y[dv.W]             # no slip rate: the same load as slipping at that angle
    assert stuck[0] == pytest.approx(clamp(dv.SLIP, 1.0, 0.0), rel=1e-12)


def test_engine_orders_follow_the_crank_angle_even_while_stuck():
    model = _forced_model(**{"forcing.engine_order_tir": [0.0, 0.05]})
    assert model.forcing.active_orders == (2.0,)
    driver = DriverProfile()
    y = np.zeros(dv.N_STATES)
    y[dv.XP] = -0.45e-3
    loads = []
    for th_e in (0.0, 0.5 * math.pi, math.pi):                   # order 2: period pi
        y[dv.TH] = th_e
        loads.append(dv.evaluate(0.0, y, model, driver, dv.STUCK, 0.0, 1.0)[1].clamp_load_n)
    assert loads[0] == pytest.approx(loads[2], rel=1e-12)
    assert loads[0] - loads[1] > 100.0


def test_a_vehicle_file_without_the_forcing_table_loads_with_forcing_off():
    text = read_vehicle_text("reference")
    without = text[:text.index("[forcing]")]
    vehicle = load_vehicle_text(without, "reference")
    assert vehicle.parameters.forcing.runout_tir == 0.0
    assert vehicle.parameters.forcing.engine_order_tir == (0.0, 0.0)
    assert vehicle.parameters == load_vehicle().parameters


@pytest.mark.parametrize("overrides, field, words", [
    ({"forcing.runout_tir": -0.1}, "forcing.runout_tir", "negative"),
    ({"forcing.engine_order_tir": [0.1, 0.1, 0.1]}, "forcing.engine_order_tir", "points"),
    ({"forcing.engine_orders": [0.0, 2.0]}, "forcing.engine_orders", "positive"),
    ({"forcing.engine_order_tir": [0.1, -0.1]}, "forcing.engine_order_tir", "negative"),
])
def test_bad_forcing_values_are_one_line_errors_naming_the_key(overrides, field, words):
    with pytest.raises(InputError) as err:
        load_vehicle(overrides=overrides)
    assert field in str(err.value) and words in str(err.value)
    assert "\n" not in str(err.value)


def test_jacobian_pattern_gains_the_angles_only_when_forced():
    plain, forced = dv.jacobian_sparsity(), dv.jacobian_sparsity(forced=True)
    assert (forced | plain).sum() == forced.sum()                 # a superset
    assert not plain[dv.W + 1, dv.TH] and forced[dv.W + 1, dv.TH]
    assert forced[dv.VP, dv.TH + 1]


def test_the_shipped_runout_campaign_turns_the_forcing_on_per_variant():
    from clutch_judder.campaign.expand import load_campaign
    from tests.paths import CAMPAIGNS

    campaign = load_campaign(CAMPAIGNS / "runout.toml")
    assert len(campaign.runs) == 12
    tir = {}
    for spec in campaign.runs:
        vehicle = load_vehicle_text(spec.vehicle_text, spec.vehicle_source,
                                    dict(spec.vehicle_overrides))
        tir[spec.variant] = vehicle.parameters.forcing.runout_tir
    assert tir == {"base": 0.0, "runout-005": pytest.approx(5e-5), "runout-010": pytest.approx(1e-4)}
    assert campaign.thresholds.judder_floor_m_s2 == 0.05
    assert campaign.thresholds.max_peak_amplitude_m_s2 == 0.15      # forced judder judged


@pytest.mark.parametrize("value, match", [("0.0", "must be positive"),
                                          ('"high"', "must be a number")])
def test_a_bad_peak_amplitude_limit_is_a_campaign_error(tmp_path, value, match):
    from clutch_judder.campaign.expand import load_campaign
    from tests.paths import CAMPAIGNS

    text = (CAMPAIGNS / "runout.toml").read_text().replace(
        "max_peak_amplitude_m_s2 = 0.15", f"max_peak_amplitude_m_s2 = {value}")
    path = tmp_path / "runout.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=f"thresholds.max_peak_amplitude_m_s2.*{match}"):
        load_campaign(path, CAMPAIGNS.parent / "materials")


def test_the_counterfactual_is_the_same_take_up_without_the_forcing():
    """``Engagement.unforced_accel_m_s2`` of a forced run is, bit for bit, the vehicle
    acceleration of the same run with the runout at 0 (``forcing.without_forcing``)."""
    from clutch_judder.simulation.engagement import simulate
    from clutch_judder.model.driver import DriverProfile
    from clutch_judder.model.forcing import without_forcing
    from clutch_judder.model.friction import FrictionCurve
    from clutch_judder.settings import SimulationSettings

    curve = FrictionCurve.linear(0.43, 0.008)
    driver = DriverProfile(shape="hasty", pedal_release_s=1.5, throttle=0.18,
                           throttle_ramp_s=1.0)
    settings = SimulationSettings(duration_s=2.5)
    forced_vehicle = load_vehicle(overrides={"forcing.runout_tir": 0.1,
                                             "forcing.engine_order_tir": [0.0, 0.02]})
    plain = without_forcing(forced_vehicle)
    off = plain.parameters.forcing
    assert off.runout_tir == 0.0 and off.engine_order_tir == (0.0, 0.0)
    # every other parameter is the forced vehicle's (the two amplitudes put back: equal)
    assert dataclasses.replace(plain.parameters, forcing=forced_vehicle.parameters.forcing) \
        == forced_vehicle.parameters
    forced = simulate(forced_vehicle, curve, driver, settings)
    perfect = simulate(load_vehicle(), curve, driver, settings)
    assert perfect.unforced_accel_m_s2 is None
    assert np.array_equal(forced.unforced_accel_m_s2, perfect.signals["vehicle_accel_m_s2"])
    assert not np.array_equal(forced.signals["vehicle_accel_m_s2"],
                              perfect.signals["vehicle_accel_m_s2"])


def test_a_negative_judder_floor_is_a_campaign_error(tmp_path):
    from clutch_judder.campaign.expand import load_campaign
    from tests.paths import CAMPAIGNS

    text = (CAMPAIGNS / "runout.toml").read_text().replace(
        "judder_floor_m_s2 = 0.05", "judder_floor_m_s2 = -0.05")
    path = tmp_path / "runout.toml"
    path.write_text(text)
    with pytest.raises(InputError, match="thresholds.judder_floor_m_s2.*negative"):
        load_campaign(path, CAMPAIGNS.parent / "materials")
