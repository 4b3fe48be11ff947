"""The ``fail_reason`` column: one generic rule over the verdict's limits (issue 20)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from clutch_judder.report import verdicts
from clutch_judder.scoring.verdict import fail_reason, verdict, verdict_limits
from clutch_judder.settings import Thresholds


def test_the_reason_names_each_broken_limit_with_its_value():
    limits = verdict_limits(Thresholds())
    scores = {"amplitude_m_s2": 0.521, "damping_ratio": -0.1833}
    assert fail_reason(scores, limits) == ("amplitude_m_s2 0.521 > 0.3; "
                                                   "damping_ratio -0.1833 < 0")
    assert fail_reason({"amplitude_m_s2": 0.3, "damping_ratio": 0.0}, limits) == ""
    assert fail_reason({"amplitude_m_s2": math.nan, "damping_ratio": 0.1}, limits) \
        == "amplitude_m_s2 not scored (NaN)"


@pytest.mark.parametrize("amplitude, damping", [(0.1, 0.1), (0.31, 0.1), (0.1, -0.01),
                                                (math.nan, 0.1), (0.1, math.nan),
                                                (0.5, -0.5), (0.3, 0.0)])
def test_a_reason_is_given_exactly_when_the_verdict_fails(amplitude, damping):
    """The verdict (``verdict.verdict``, its own comparisons) and the reason (the generic limits
    list) agree on every side of both limits, at the limits and for NaN."""
    thresholds = Thresholds()
    scores = {"amplitude_m_s2": amplitude, "damping_ratio": damping}
    reason = fail_reason(scores, verdict_limits(thresholds))
    assert (verdict(scores, thresholds) == "fail") == bool(reason)


def test_a_limit_added_to_the_thresholds_is_in_the_reason_without_other_change():
    """``max_peak_amplitude_m_s2`` (verdict-forced): not judged while None, and once set in
    the reason (and the report's limits table) from the field's name alone."""
    assert [lim.column for lim in verdict_limits(Thresholds())] == [
        "amplitude_m_s2", "damping_ratio"]
    limits = verdict_limits(dataclasses.replace(Thresholds(),
                                                        max_peak_amplitude_m_s2=0.15))
    assert [lim.column for lim in limits] == ["amplitude_m_s2", "damping_ratio",
                                              "peak_amplitude_m_s2"]
    scores = {"amplitude_m_s2": 0.1, "damping_ratio": 0.2, "peak_amplitude_m_s2": 0.182}
    assert fail_reason(scores, limits) == "peak_amplitude_m_s2 0.182 > 0.15"
    assert verdict(scores, dataclasses.replace(Thresholds(),
                                                       max_peak_amplitude_m_s2=0.15)) == "fail"
    assert "judder_floor" not in " ".join(lim.name for lim in limits)  # not a verdict limit


def test_the_report_uses_the_same_limits_with_the_campaigns_values():
    provenance = {"campaign_toml": "[thresholds]\nmax_amplitude_m_s2 = 0.2\n"}
    found = verdicts.limits(provenance)
    assert [(lim.name, lim.value, lim.source) for lim in found] == [
        ("max_amplitude_m_s2", 0.2, verdicts.SOURCE_CAMPAIGN),
        ("min_damping_ratio", 0.0, verdicts.SOURCE_DEFAULT)]
    row = {"status": "ok", "verdict": "fail", "amplitude_m_s2": 0.25, "damping_ratio": 0.1,
           "fail_reason": ""}  # an archive from before the column: recomputed
    assert verdicts.reason_of(row, found) == "amplitude_m_s2 0.25 > 0.2"
    assert verdicts.reason_of({**row, "fail_reason": "stored"}, found) == "stored"
    assert verdicts.reason_of({**row, "verdict": "pass"}, found) == ""


def test_the_material_summary_puts_the_worst_first_with_its_binding_limit():
    found = verdict_limits(Thresholds())
    rows = [{"material": "good", "driver": "d", "status": "ok", "verdict": "pass",
             "amplitude_m_s2": 0.2, "damping_ratio": 0.1},
            {"material": "bad", "driver": "d", "status": "ok", "verdict": "fail",
             "amplitude_m_s2": 0.05, "damping_ratio": -0.2},
            {"material": "bad", "driver": "e", "status": "ok", "verdict": "pass",
             "amplitude_m_s2": 0.05, "damping_ratio": 0.2}]
    summary = verdicts.material_summary(rows, found)
    assert [s["material"] for s in summary] == ["bad", "good"]
    assert (summary[0]["binding"], summary[0]["n_binding"]) == ("min_damping_ratio", 1)
    assert summary[0]["drivers"] == {"d": (1, 1), "e": (0, 1)}
    assert (summary[0]["pass"], summary[0]["fail"]) == (1, 1)
    assert summary[1]["binding"] == ""


def test_the_simulate_summary_and_figure_state_verdict_reason_frequency_and_amplitude():
    from clutch_judder.cli.simulate import verdict_line, verdict_text

    scores = {"verdict": "fail", "fail_reason": "damping_ratio -0.1833 < 0",
              "dominant_frequency_hz": 6.92, "amplitude_m_s2": 0.0992,
              "peak_amplitude_m_s2": 0.262}
    assert verdict_line(scores) == "fail (damping_ratio -0.1833 < 0)"
    first, second = verdict_text(scores).splitlines()
    assert first == "verdict: fail (damping_ratio -0.1833 < 0)"
    assert "6.92 Hz" in second and "0.099" in second and "(fitted envelope)" in second
    assert "0.262" in second and "(band-passed)" in second
    assert verdict_line({**scores, "verdict": "pass", "fail_reason": ""}) == "pass"
