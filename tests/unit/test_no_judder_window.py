"""A take-up that locks before a judder window: its envelope is not judged, its jolt is.

Found when the tyres got their grip (issue 19): a hasty release on dry asphalt spins the
wheels and locks within ~0.25 s of contact, shorter than the 0.3 s (1.5 periods at the
judder band's 5 Hz edge) any oscillation fit needs. Its envelope scores are NaN by
construction, and every lining, the positive-gradient one included, failed the sign-off on
"amplitude[hasty]: not measurable". NaN for want of a fit still fails.
"""

from __future__ import annotations

import math

import pandas as pd
import pytest

from clutch_judder.scoring.verdict import fail_reason, verdict, verdict_limits
from clutch_judder.scoring.window import MIN_JUDDER_WINDOW_S, no_judder_window
from clutch_judder.settings import Thresholds
from clutch_judder.signoff.evaluate import evaluate_policy
from clutch_judder.signoff.policy import Criterion, Policy, load_policy

LIMITS = Thresholds(max_amplitude_m_s2=0.3, min_damping_ratio=0.0)


def _scores(window_s: float, amplitude: float = math.nan, damping: float = 0.05) -> dict:
    return {"amplitude_m_s2": amplitude, "damping_ratio": damping,
            "peak_amplitude_m_s2": 0.24, "slip_window_s": window_s}


def test_the_shortest_judder_window_is_one_and_a_half_periods_at_5_hz():
    assert MIN_JUDDER_WINDOW_S == pytest.approx(0.3)


@pytest.mark.parametrize("window_s, expected", [(0.25, "pass"), (0.2999, "pass"),
                                                (0.3, "fail"), (0.8, "fail"),
                                                (math.nan, "fail")])
def test_a_nan_envelope_fails_unless_the_take_up_had_no_judder_window(window_s, expected):
    scores = _scores(window_s)
    assert verdict(scores, LIMITS) == expected
    assert no_judder_window(scores) == (expected == "pass")
    reason = fail_reason(scores, verdict_limits(LIMITS))
    assert (reason == "") == (expected == "pass")
    if expected == "fail":
        assert reason == "amplitude_m_s2 not scored (NaN)"


def test_the_other_limits_still_judge_a_take_up_without_a_judder_window():
    assert verdict(_scores(0.25, damping=-0.2), LIMITS) == "fail"
    peak = Thresholds(max_amplitude_m_s2=0.3, min_damping_ratio=0.0,
                      max_peak_amplitude_m_s2=0.15)
    assert verdict(_scores(0.25), peak) == "fail"    # the jolt: 0.24 > 0.15
    assert fail_reason(_scores(0.25), verdict_limits(peak)) == "peak_amplitude_m_s2 0.24 > 0.15"


def test_a_scored_envelope_is_judged_whatever_the_window():
    assert verdict(_scores(0.25, amplitude=0.4), LIMITS) == "fail"
    assert verdict(_scores(0.25, amplitude=0.1), LIMITS) == "pass"


def _results(windows: list[float], amplitudes: list[float]) -> pd.DataFrame:
    from clutch_judder.scoring.columns import RESULT_COLUMNS

    blank = {c.name: (math.nan if c.dtype == "float64" else 0 if c.dtype.startswith("int")
                      else "") for c in RESULT_COLUMNS}
    rows = [{**blank, "run_id": f"m__hasty__v{i}", "material": "m", "driver": "hasty",
             "variant": f"v{i}", "status": "ok", "amplitude_m_s2": a, "slip_window_s": w}
            for i, (w, a) in enumerate(zip(windows, amplitudes))]
    return pd.DataFrame(rows)


def _amplitude_policy() -> Policy:
    base = load_policy()
    crit = Criterion("amplitude", "Amplitude", "amplitude_m_s2", "max", 0.3, "m/s^2",
                     "test", per_driver=True)
    from dataclasses import replace

    return replace(base, criteria=(crit,))


def test_sign_off_leaves_runs_without_a_judder_window_out_of_an_envelope_criterion():
    policy = _amplitude_policy()
    none = {r.id: r for r in evaluate_policy(_results([0.25, 0.26], [math.nan] * 2), policy, "m")}
    assert none["amplitude[hasty]"].passed
    assert "not applicable" in none["amplitude[hasty]"].detail
    mixed = {r.id: r for r in evaluate_policy(_results([0.25, 0.6], [math.nan, 0.1]),
                                              policy, "m")}
    assert mixed["amplitude[hasty]"].passed and mixed["amplitude[hasty]"].measured == 0.1
    assert "1 without a judder window" in mixed["amplitude[hasty]"].detail
    unfit = {r.id: r for r in evaluate_policy(_results([0.6], [math.nan]), policy, "m")}
    assert not unfit["amplitude[hasty]"].passed           # NaN for want of a fit: fails


@pytest.mark.slow
def test_a_hasty_launch_on_dry_asphalt_has_no_judder_window_and_a_positive_lining_passes():
    from clutch_judder.simulation.engagement import SimulationSettings, simulate
    from clutch_judder.materials.toml_file import load_material
    from clutch_judder.model.driver import DriverProfile
    from clutch_judder.model.vehicle import load_vehicle
    from clutch_judder.scoring.record import score_take_up
    from clutch_judder.settings import ScoringSettings
    from tests.paths import MATERIALS

    vehicle = load_vehicle("reference")
    material = load_material(MATERIALS / "paper-mu043-p008.toml")
    driver = DriverProfile(shape="hasty", pedal_release_s=1.5, throttle=0.18,
                           throttle_ramp_s=1.0)
    eng = simulate(vehicle, material.curve(), driver, SimulationSettings(duration_s=4.0))
    record = score_take_up(eng, ScoringSettings(), LIMITS)
    assert record["slip_window_s"] < MIN_JUDDER_WINDOW_S
    assert math.isnan(record["amplitude_m_s2"]) and record["damping_ratio"] > 0.0
    assert record["verdict"] == "pass" and record["fail_reason"] == ""
