"""The robustness answer first (issue 20 item 3): probability, interval, what was counted
(series of launches, not rows), the stated requirement and whether it holds."""

from __future__ import annotations

import pytest

from clutch_judder.campaign import robustness
from clutch_judder.report.robustness import answer, answer_lines, robustness_context
from tests.unit.test_report_series import N_LAUNCHES, N_SAMPLES, VARIANTS, _samples, \
    _series_results

CONTENT = {"metric": "peak_amplitude_m_s2", "threshold": 0.15, "confidence": 0.9,
           "p_exceed": 21 / 48, "ci_low": 0.315, "ci_high": 0.566, "n": 48, "x": 21,
           "drivers": []}


def test_the_answer_counts_series_and_says_nothing_failed_when_nothing_did():
    found = answer(CONTENT, per_series=True, n_units=48)
    text = found["probability"]
    assert text.startswith("P(peak_amplitude_m_s2 > 0.15 m/s^2) = 43.75 %, 90 % interval "
                           "[31.50 %, 56.60 %]")
    assert "21 of 48 series of launches exceed (a series by its worst launch)" in text
    assert "failed" not in text and "unscored" not in text   # 480 launches are 48 series
    assert found["requirement"] == "no requirement stated ([robustness] p_max)"
    assert found["met"] is None
    assert "2 runs failed or unscored" in answer(CONTENT, per_series=False,
                                                 n_units=50)["probability"]


@pytest.mark.parametrize("x, n, p_max, met", [(0, 230, 0.01, True), (0, 200, 0.01, False),
                                              (21, 48, 0.05, False)])
def test_the_stated_requirement_is_the_one_sided_clopper_pearson_bound(x, n, p_max, met):
    """0 of 230 meets P < 1 % at 90 % (1 - 0.99^230 > 0.9) and 0 of 200 does not: the
    closed-form zero-failure bound 1 - (1 - c)^(1/n) against p_max."""
    requirement = robustness.probability_requirement(x, n, p_max, 0.9)
    found = answer({**CONTENT, "x": x, "n": n, "p_exceed": x / n,
                    "requirement": requirement}, per_series=False, n_units=n)
    assert found["met"] is met
    assert found["requirement"].endswith(("met" if met else "not met")
                                         + f" (upper bound {100 * requirement['upper_bound']:.2f} %)")
    if x == 0:
        assert requirement["upper_bound"] == pytest.approx(1 - 0.1 ** (1 / n))


def test_the_campaign_parses_p_max_and_the_summary_writes_the_requirement(tmp_path):
    frame = _series_results()
    samples = _samples(frame)
    settings = robustness.RobustnessSettings(5, 1, "sobol", 0.9, "amplitude_m_s2", 0.235,
                                             (), p_max=0.05)
    worst = frame.sort_values("amplitude_m_s2").groupby("series_id").tail(1).assign(
        run_id=lambda f: f["series_id"])
    content = robustness.summary(settings, samples.drop(columns="sample").set_index("run_id"),
                                 worst)
    assert content["x"] == 11 and content["n"] == len(VARIANTS) * N_SAMPLES
    assert content["requirement"]["passed"] is False and content["requirement"]["p_max"] == 0.05
    robustness.write_outputs(tmp_path, settings, samples, worst)  # the same content, on disk
    lines = answer_lines(tmp_path, frame)
    assert len(lines) == 2 and "11 of 15 series of launches exceed" in lines[0]
    assert "requirement P < 5 % at 90 % confidence: not met" in lines[1]
    context = robustness_context(tmp_path, frame)
    assert (context["n_units"], context["n_failed"]) == (15, 0)  # not 60 rows - 15
    assert len(frame) == len(VARIANTS) * N_SAMPLES * N_LAUNCHES


def test_parameter_units_come_from_the_vehicle_file():
    text = '[forcing]\nrunout_tir = { value = 0.0, unit = "mm", source = "x" }\n'
    assert robustness.parameter_units(
        ["vehicle.forcing.runout_tir", "driver.pedal_release_s", "driver.throttle",
         "material.mu_scale", "vehicle.nowhere.x"], text) == {
        "vehicle.forcing.runout_tir": "mm", "driver.pedal_release_s": "s",
        "driver.throttle": "1", "material.mu_scale": "1", "vehicle.nowhere.x": ""}


def test_the_top_drivers_onset_is_stated_where_exceedances_start():
    import numpy as np

    from clutch_judder.report.robustness import onset_text

    runout = np.array([0.01, 0.02, 0.04, 0.05, 0.07, 0.09])
    peak = np.array([0.05, 0.06, 0.12, 0.16, 0.2, 0.25])
    text = onset_text(runout, peak, 0.15, "vehicle.forcing.runout_tir", "mm")
    assert text == ("; exceedances from about vehicle.forcing.runout_tir = 0.05 mm (none "
                    "exceeds below it; the largest quiet value is 0.04)")
    assert onset_text(runout, peak, 0.3, "p", "mm") == ""
    assert "up to about p = 0.04" in onset_text(runout, peak[::-1], 0.15, "p", "1")
