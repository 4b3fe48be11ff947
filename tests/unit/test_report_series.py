"""Campaign report sections for launch series, temperature, judder kind and per-condition
robustness (report/series.py, report/robustness.py), on synthetic results frames built here:
the columns launch / series_id / interface_temperature_max_c / judder_kind come from other
parts of issue 12, so each section must appear with them and be omitted without them."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from clutch_judder.archive.reader import read_archive
from clutch_judder.campaign import robustness
from clutch_judder.report import render
from clutch_judder.report.robustness import condition_rows, robustness_context, sample_key
from clutch_judder.report.series import (ALL_RUNS, BAND, condition_labels, kind_counts,
                                         launch_statistics, series_context)
from tests.fixtures_archive import write_synthetic_archive

VARIANTS = ("cold", "warm", "hot")
N_SAMPLES, N_LAUNCHES = 5, 4


def _series_results(kinds: bool = True) -> pd.DataFrame:
    """3 variants x 5 samples x 4 launches of one material and driver: the temperature
    rises 15 degC per launch from a variant's start, the amplitude 0.05 m/s^2 per launch."""
    rng = np.random.default_rng(3)
    rows = []
    for v, variant in enumerate(VARIANTS):
        for s in range(1, N_SAMPLES + 1):
            series = f"m__normal__{variant}__s{s:04d}"
            for launch in range(1, N_LAUNCHES + 1):
                rows.append({"run_id": f"{series}__l{launch:02d}", "series_id": series,
                             "launch": launch, "material": "m", "driver": "normal",
                             "variant": variant, "status": "ok", "error": "",
                             "interface_temperature_max_c": 20.0 + 40.0 * v + 15.0 * launch
                             + rng.normal(0.0, 2.0),
                             "amplitude_m_s2": 0.05 * launch + 0.02 * v + 0.01 * s,
                             "judder_kind": ("self-excited", "forced", "none")[launch % 3]})
    frame = pd.DataFrame(rows)
    return frame if kinds else frame.drop(columns="judder_kind")


def test_condition_is_what_varies_besides_the_samples():
    frame = _series_results()
    assert set(condition_labels(frame)) == set(VARIANTS)
    two = frame.assign(driver=np.where(frame.index % 2, "slow", "normal"))
    assert "cold / normal" not in set(condition_labels(two))
    assert "normal / cold" in set(condition_labels(two))  # driver before variant
    one = frame[frame["variant"] == "cold"]
    assert set(condition_labels(one)) == {ALL_RUNS}


def test_launch_statistics_are_the_median_and_band_quantiles_over_the_samples():
    frame = _series_results()
    frame.loc[3, "status"] = "error"  # a failed launch is not drawn
    stats = launch_statistics(frame, "interface_temperature_max_c")
    assert len(stats) == len(VARIANTS) * N_LAUNCHES
    for _, row in stats.iterrows():
        pick = frame[(frame["variant"] == row["condition"]) & (frame["launch"] == row["launch"])
                     & (frame["status"] == "ok")]["interface_temperature_max_c"].to_numpy()
        assert row["n"] == pick.size
        assert row["median"] == pytest.approx(np.median(pick))
        assert (row["low"], row["high"]) == pytest.approx(tuple(np.quantile(pick, BAND)))
    warm = stats[stats["condition"] == "warm"]["median"].to_numpy()
    assert np.all(np.diff(warm) > 10.0)  # the series heats launch by launch


def test_sections_appear_with_their_columns_and_are_omitted_without():
    frame = _series_results()
    context = series_context(frame, 0.3)
    assert context["temperature"]["png"] and context["amplitude"]["png"]
    assert (context["n_series"], context["n_launches"]) == (15, 4)
    assert "10-90 % quantiles" in context["temperature"]["caption"]
    assert "the verdict limit max_amplitude_m_s2" in context["amplitude"]["caption"]
    assert series_context(frame.drop(columns=["launch", "series_id", "judder_kind"]), 0.3) is None
    no_temperature = series_context(frame.drop(columns="interface_temperature_max_c"), 0.3)
    assert no_temperature["temperature"] is None and no_temperature["amplitude"]
    single = frame[frame["launch"] == 1]  # no series: only the kinds remain
    only_kinds = series_context(single, 0.3)
    assert only_kinds["temperature"] is None and only_kinds["amplitude"] is None
    assert only_kinds["kinds"]["rows"]


def test_judder_kinds_are_counted_per_condition():
    frame = _series_results()
    frame.loc[0, "judder_kind"] = ""
    frame.loc[1, "status"] = "error"
    counts = kind_counts(frame)
    assert counts["headers"] == ["self-excited", "forced", "both", "transient", "none",
                                 "not classified"]
    by = {r["condition"]: r for r in counts["rows"]}
    # launches 1..4 -> forced, none, self-excited, forced; 5 samples per variant
    assert by["warm"]["counts"] == [5, 10, 0, 0, 5, 0] and by["warm"]["n"] == 20
    # cold: one forced launch unclassified, one "none" launch failed (not counted)
    assert by["cold"]["counts"] == [5, 9, 0, 0, 4, 1] and by["cold"]["n"] == 19


def _samples(frame: pd.DataFrame) -> pd.DataFrame:
    series = sorted(set(frame["series_id"]))
    rng = np.random.default_rng(5)
    return pd.DataFrame({"run_id": series, "sample": [s.rsplit("__", 1)[-1] for s in series],
                         "driver.throttle": rng.uniform(0.1, 0.2, len(series)),
                         "material.mu_scale": rng.normal(1.0, 0.03, len(series))})


CONTENT = {"metric": "amplitude_m_s2", "threshold": 0.235, "confidence": 0.9}


def test_per_condition_probability_counts_a_series_once_by_its_worst_launch():
    frame = _series_results()
    samples = _samples(frame)
    assert sample_key(frame, samples) == "series_id"
    rows = {r["condition"]: r for r in condition_rows(frame, samples, CONTENT)}
    # worst launch 4: 0.2 + 0.02 v + 0.01 s > 0.235  <=>  2 v + s > 3.5
    expected = {"cold": 2, "warm": 4, "hot": 5}
    for variant, x in expected.items():
        row = rows[variant]
        assert (row["x"], row["n"], row["n_unscored"]) == (x, N_SAMPLES, 0)
        low, high = robustness.clopper_pearson(x, N_SAMPLES, 0.9)
        assert row["p_exceed"] == f"{100 * x / N_SAMPLES:.2f} %"
        assert (row["ci_low"], row["ci_high"]) == (f"{100 * low:.2f} %", f"{100 * high:.2f} %")
    frame.loc[(frame["series_id"] == "m__normal__hot__s0001") & (frame["launch"] == 2),
              "status"] = "error"
    hot = {r["condition"]: r for r in condition_rows(frame, samples, CONTENT)}["hot"]
    assert (hot["n"], hot["n_unscored"]) == (N_SAMPLES - 1, 1)


def test_one_condition_gives_no_per_condition_rows():
    frame = _series_results()
    cold = frame[frame["variant"] == "cold"]
    assert condition_rows(cold, _samples(cold), CONTENT) == []


def _archive_with(tmp_path, frame_edit):
    directory = write_synthetic_archive(tmp_path / "arch", n_runs=6, with_failure=False)
    archive = read_archive(directory)
    results = frame_edit(archive.results.copy())
    return directory, dataclasses.replace(archive, results=results)


def test_the_campaign_report_shows_the_sections_escaped(tmp_path):
    def add_series(results):
        n = len(results)
        return results.assign(
            variant=["<b>hot</b>", "cold"] * (n // 2), launch=[1, 1, 2, 2, 3, 3][:n],
            series_id=["s-a", "s-b"] * (n // 2),
            interface_temperature_max_c=np.linspace(40.0, 160.0, n),
            judder_kind=["forced", "self-excited"] * (n // 2))
    directory, archive = _archive_with(tmp_path, add_series)
    html = render.render_html(render.build_context(archive, jobs=1))
    assert 'id="series-temperature"' in html and 'id="series-amplitude"' in html
    assert 'id="judder-kind-table"' in html
    assert "<b>hot</b>" not in html and "&lt;b&gt;hot&lt;/b&gt;" in html


def test_the_campaign_report_without_the_columns_has_no_series_section(tmp_path):
    # An archive written before the series and judder-kind columns existed.
    old_columns = ["launch", "series_id", "interface_temperature_max_c", "judder_kind",
                   "forced_amplitude_m_s2"]
    directory, archive = _archive_with(
        tmp_path, lambda r: r.drop(columns=old_columns, errors="ignore"))
    html = render.render_html(render.build_context(archive, jobs=1))
    assert 'id="series"' not in html and 'id="judder-kind-table"' not in html


def test_single_engagements_show_the_judder_kinds_but_no_launch_figures(tmp_path):
    def kinds_only(results):
        n = len(results)
        return results.drop(columns=["launch", "series_id"], errors="ignore").assign(
            judder_kind=["forced", "none"] * (n // 2))
    directory, archive = _archive_with(tmp_path, kinds_only)
    html = render.render_html(render.build_context(archive, jobs=1))
    assert 'id="judder-kind-table"' in html
    assert 'id="series-temperature"' not in html and 'id="series-amplitude"' not in html


def test_robustness_section_per_condition_from_an_archive(tmp_path):
    def three_variants(results):
        return results.assign(variant=["cold", "warm", "hot"] * 2, material="syn-m00",
                              driver="normal", amplitude_m_s2=[0.1, 0.5, 0.5, 0.1, 0.1, 0.5])
    directory, archive = _archive_with(tmp_path, three_variants)
    ids = list(archive.results["run_id"])
    samples = pd.DataFrame({"run_id": ids, "sample": [f"s{i:04d}" for i in range(6)],
                            "driver.throttle": np.linspace(0.1, 0.2, 6)})
    samples.to_parquet(directory / robustness.SAMPLES_NAME, index=False)
    content = {"p_exceed": 0.5, "ci_low": 0.1, "ci_high": 0.9, "confidence": 0.9, "n": 6,
               "threshold": 0.3, "metric": "amplitude_m_s2", "drivers": [
                   {"parameter": "driver.throttle", "spearman_rho": 0.2, "p_value": 0.7}]}
    (directory / robustness.JSON_NAME).write_text(json.dumps(content), encoding="utf-8")
    context = robustness_context(directory, archive.results)
    table = context["conditions"]
    by = dict(zip(table["conditions"], {n: c for n, c, _ in table["rows"]}["runs exceeding"]))
    assert by == {"cold": "0 of 2", "hot": "2 of 2", "warm": "1 of 2"}
    html = render.render_html(render.build_context(archive, jobs=1))
    assert 'id="robustness-side-by-side"' in html and "computed by the report" in html


def test_a_robustness_metric_other_than_the_amplitude_gets_its_own_launch_figure():
    frame = _series_results()
    plain = series_context(frame, 0.3)
    assert plain["metric"] is None
    frame = frame.assign(peak_amplitude_m_s2=frame["amplitude_m_s2"] * 2.0)
    study = series_context(frame, 0.3, ("peak_amplitude_m_s2", 0.15))
    assert study["metric"]["png"] and study["metric_name"] == "peak_amplitude_m_s2"
    assert "dashed: the study's threshold ([robustness] threshold)" in study["metric"]["caption"]
    assert series_context(frame, 0.3, ("amplitude_m_s2", 0.3))["metric"] is None
