"""The forced part and the judder-kind rule (scoring.kind.forced_split, scoring.kind.judder_kind): on
synthetic signals whose truth is known, against the linear forced response, and on simulated
take-ups (the cases of issue 18)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clutch_judder.materials.database import load_material_file
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.scoring.kind import KINDS, forced_split, judder_kind
from clutch_judder.scoring.record import score_take_up
from clutch_judder.settings import SimulationSettings, Thresholds
from clutch_judder.simulation.engagement import simulate
from tests.paths import MATERIALS

RATE_HZ = 1000.0
T = np.arange(0.0, 3.0, 1.0 / RATE_HZ)
WINDOW = (1.0, 2.2, True)                       # a 1.2 s slip window
FLOOR = Thresholds().judder_floor_m_s2


def _take_up_without_forcing() -> np.ndarray:
    """An engagement ramp with a decaying 7 Hz contact transient."""
    ramp = np.clip((T - WINDOW[0]) / (WINDOW[1] - WINDOW[0]), 0.0, 1.0) * 0.8
    after = np.clip(T - WINDOW[0], 0.0, None)
    return ramp + 0.2 * np.exp(-3.0 * after) * np.sin(2 * np.pi * 7.0 * after) * (T > WINDOW[0])


def test_the_forced_part_is_what_the_forcing_adds_and_nothing_else():
    unforced = _take_up_without_forcing()
    f_hz = np.interp(T, [0.0, WINDOW[0], WINDOW[1], 3.0], [14.0, 14.0, 1.0, 0.0])
    theta = np.concatenate(([0.0], np.cumsum(2 * np.pi * f_hz[1:] / RATE_HZ)))
    added = 0.1 * np.cos(theta) * np.exp(-(((T - 1.6) / 0.2) ** 2))   # a burst near 7.5 Hz
    split = forced_split(T, unforced + added, unforced, WINDOW)
    assert split.forced_amplitude == pytest.approx(0.1, rel=0.1)
    assert split.unforced_amplitude > 0.1                    # the contact transient is there
    assert forced_split(T, unforced, unforced, WINDOW).forced_amplitude == 0.0
    # the forced part scales with what was added: nothing of the rest is attributed to it
    tiny = forced_split(T, unforced + 1e-5 * added, unforced, WINDOW)
    assert tiny.forced_amplitude == pytest.approx(1e-5 * split.forced_amplitude, rel=1e-6)
    assert math.isnan(forced_split(T, unforced, unforced, (math.nan, math.nan, False))
                      .forced_amplitude)


@pytest.mark.parametrize("peak, growth, zeta, forced, expected", [
    (0.01, 5.0, -0.2, 0.3, "none"),                 # below the floor: nothing is felt
    (math.nan, 5.0, -0.2, math.nan, "none"),        # not scored
    (0.2, 5.0, -0.2, math.nan, "self-excited"),     # grows where the mode is unstable
    (0.2, -2.0, -0.06, math.nan, "transient"),      # unstable, but the envelope decays
    (0.2, 3.0, 0.1, math.nan, "transient"),         # grows at a stable mode: not self-excited
    (0.2, -3.0, 0.3, math.nan, "transient"),        # the contact jolt at a damped mode
    (0.2, -3.0, 0.3, 0.06, "forced"),               # the forcing alone is above the floor
    (0.2, -3.0, 0.3, 0.04, "transient"),            # a forced part below the floor
    (0.2, 5.0, -0.2, 0.1, "both"),
    (0.2, 5.0, math.nan, 0.1, "forced"),            # stability not shown: not self-excited
])
def test_judder_kind_rule(peak, growth, zeta, forced, expected):
    assert judder_kind(peak, growth, zeta, forced, FLOOR) == expected
    assert expected in KINDS


def test_the_report_counts_every_kind_the_scorer_gives():
    from clutch_judder.report import series

    assert series.KINDS == KINDS


NORMAL = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
HASTY = DriverProfile(shape="hasty", pedal_release_s=1.5, throttle=0.18, throttle_ramp_s=1.0)
HILL = DriverProfile(pedal_release_s=5.0, throttle=0.25, throttle_ramp_s=1.0)


def _scores(material: str, runout_tir_mm: float, driver: DriverProfile = NORMAL,
            overrides: dict | None = None, duration_s: float = 6.0,
            thresholds: Thresholds = Thresholds()) -> dict:
    law = load_material_file(MATERIALS / f"{material}.toml").law()
    vehicle = load_vehicle(overrides={**(overrides or {}), "forcing.runout_tir": runout_tir_mm})
    eng = simulate(vehicle, law, driver, SimulationSettings(duration_s=duration_s))
    return score_take_up(eng, thresholds=thresholds)


@pytest.mark.parametrize("material, runout_tir_mm, driver, expected", [
    ("paper-mu043-p008", 0.1, NORMAL, "forced"),         # damped lining, 0.1 mm TIR runout
    ("paper-mu043-n008", 0.0, NORMAL, "self-excited"),   # negative gradient, a perfect clutch
    ("paper-mu043-n008", 0.1, NORMAL, "both"),           # ... and 0.1 mm of runout
    ("paper-mu043-flat", 0.0, NORMAL, "none"),           # constant mu, a perfect clutch
    ("paper-mu043-flat", 0.1, NORMAL, "forced"),         # the mode rung by the sweep
    # zeta < 0 and a decaying envelope: transient on the torsional tyre (peak 0.059 m/s^2);
    # with the tyres' grip (issue 19) its peak is 0.036, below the floor: none (the rule's
    # transient branch is test_judder_kind_rule's)
    ("stribeck-organic", 0.0, NORMAL, "none"),
    ("paper-mu043-p008", 0.0, HASTY, "transient"),       # the contact jolt of a hasty release
])
def test_simulated_take_ups_get_the_kind_their_physics_gives(material, runout_tir_mm, driver,
                                                             expected):
    scores = _scores(material, runout_tir_mm, driver, duration_s=6.0 if driver is NORMAL
                     else 2.5)
    assert scores["judder_kind"] == expected
    if runout_tir_mm:
        assert scores["forced_amplitude_m_s2"] >= FLOOR
    else:
        assert math.isnan(scores["forced_amplitude_m_s2"])


@pytest.mark.parametrize("material, driver, overrides, duration_s", [
    ("paper-mu043-p008", NORMAL, {}, 6.0),
    ("organic-vtp", NORMAL, {}, 6.0),                         # level road
    ("organic-vtp", HILL, {"vehicle.grade": 0.12}, 8.0),      # hill start
])
def test_a_micrometre_of_runout_changes_neither_kind_nor_verdict(material, driver, overrides,
                                                                 duration_s):
    """1e-6 mm TIR: the kind and the verdict are those of the perfect clutch, and the forced
    part is more than 1000 x below the floor (issue 18: the old least-squares split gave
    0.006-0.023 m/s^2 here and turned the hill start 'forced'). What it shows is the
    proportional response, 1e-6 / 1e-3 of the part at 1e-3 mm, plus the solver's own
    difference between two runs that take different steps (measured 1.3e-6 to 1.6e-5
    m/s^2)."""
    limits = Thresholds(max_peak_amplitude_m_s2=0.15)
    perfect, micro = (_scores(material, tir, driver, overrides, duration_s, limits)
                      for tir in (0.0, 1e-6))
    assert micro["judder_kind"] == perfect["judder_kind"]
    assert micro["verdict"] == perfect["verdict"]
    assert 0.0 < micro["forced_amplitude_m_s2"] < 1e-3 * FLOOR


def test_the_forced_part_is_proportional_to_the_runout_at_small_runout():
    """Over a take-up (p008, normal driver) 0.001 -> 0.01 mm TIR scales the forced part by
    10 within 2 %: the driveline responds linearly to a small runout."""
    small, ten_times = (_scores("paper-mu043-p008", tir)["forced_amplitude_m_s2"]
                        for tir in (0.001, 0.01))
    assert ten_times == pytest.approx(10.0 * small, rel=0.02)


def test_a_peak_limit_of_0_15_fails_p008_with_0_15_mm_of_runout():
    """Issue 18: p008 with runout passed at a 0.17 m/s^2 band-passed peak; with
    [thresholds] max_peak_amplitude_m_s2 = 0.15 it fails, the perfect clutch still passes.
    (0.1 mm TIR gave 0.17 on the torsional tyre; with the tyres' grip, issue 19, 0.112, so
    the service limit 0.15 mm, 0.170 now, is the case.)"""
    limits = Thresholds(max_peak_amplitude_m_s2=0.15)
    forced = _scores("paper-mu043-p008", 0.15, thresholds=limits)
    assert forced["peak_amplitude_m_s2"] > 0.15 and forced["verdict"] == "fail"
    assert forced["amplitude_m_s2"] <= limits.max_amplitude_m_s2     # the envelope mean passes
    assert _scores("paper-mu043-p008", 0.0, thresholds=limits)["verdict"] == "pass"
