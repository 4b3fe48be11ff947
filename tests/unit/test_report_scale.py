"""The report at scale: what leads, bounded detail, one run on demand, pool = serial bytes."""

from __future__ import annotations

import re

import pytest

from clutch_judder.archive.reader import read_archive
from clutch_judder.errors import InputError
from clutch_judder.report import render, verdicts
from clutch_judder.report.render import (counts_text, outcome_counts, render_campaign_report,
                                         render_run_report)
from clutch_judder.scoring.verdict import broken_limits
from tests.fixtures_archive import write_synthetic_archive
from tests.unit.test_report import EVIL, FIGURES_PER_RUN, OVERVIEW_FIGURES, _parse


def _html(path) -> str:
    return path.read_text(encoding="utf-8")


def test_counts_say_completed_pass_fail_and_errors_apart(tmp_path):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=5, with_failure=True)
    results = read_archive(directory).results
    counts = outcome_counts(results)
    # amplitudes 0.1, 0.2, 0.3(+eps), 0.4: the last two scored 'fail'; run 5 is an error
    assert counts == {"runs": 5, "completed": 4, "pass": 2, "fail": 2, "errors": 1}
    assert counts_text(counts) == "4 completed (2 pass, 2 fail), 1 error"
    html = _html(render_campaign_report(directory, jobs=1))
    assert "5 runs: 4 completed (2 pass, 2 fail), 1 error." in html
    assert "failed run" not in html.lower()


def test_limits_are_shown_with_their_source():
    stated = verdicts.limits({"campaign_toml": "[thresholds]\nmax_amplitude_m_s2 = 0.5\n"})
    by_name = {limit.name: limit for limit in stated}
    assert (by_name["max_amplitude_m_s2"].value, by_name["max_amplitude_m_s2"].source) == (
        0.5, verdicts.SOURCE_CAMPAIGN)
    assert by_name["min_damping_ratio"].source == verdicts.SOURCE_DEFAULT
    assert {limit.source for limit in verdicts.limits({})} == {verdicts.SOURCE_DEFAULT}
    # the optional peak limit is listed (and judged) only where a campaign sets it
    assert "max_peak_amplitude_m_s2" not in by_name
    peak = verdicts.limits({"campaign_toml": "[thresholds]\nmax_peak_amplitude_m_s2 = 0.15\n"})
    assert [(lim.column, lim.kind, lim.value, lim.source) for lim in peak
            if lim.name == "max_peak_amplitude_m_s2"] == [
        ("peak_amplitude_m_s2", "max", 0.15, verdicts.SOURCE_CAMPAIGN)]
    assert broken_limits({"amplitude_m_s2": 0.1, "damping_ratio": 0.1,
                                     "peak_amplitude_m_s2": 0.2}, peak)[0].column == \
        "peak_amplitude_m_s2"


def test_each_failing_run_names_the_criterion_it_broke(tmp_path):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=5, with_failure=True)
    parsed = _parse(_html(render_campaign_report(directory, jobs=1)))
    text = parsed.table_text["failing-table"]
    assert parsed.body_rows["failing-table"] == 2
    assert "amplitude_m_s2 0.4 > 0.3" in text   # the fail_reason text (scoring.verdict.fail_reason)
    assert "amplitude_m_s2 0.4 > 0.3; damping_ratio -0.01 < 0" in text  # run 4 breaks both
    assert parsed.table_text["limits"].count("default (settings.Thresholds)") == 2


def test_detail_is_bounded_to_the_worst_and_linked_from_the_table(tmp_path, monkeypatch):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=30, with_failure=True)
    monkeypatch.setattr(render, "DETAIL_WORST_N", 4)
    html = _html(render_campaign_report(directory, jobs=1))
    parsed = _parse(html)
    assert len(parsed.images) == OVERVIEW_FIGURES + FIGURES_PER_RUN * 4
    assert parsed.body_rows["summary-table"] == 30
    # the four worst (largest amplitude: the last completed runs) have a section and a link
    worst = list(read_archive(directory).results["run_id"])[25:29]
    for run_id in worst:
        assert f'id="run-{run_id}"' in html and f'href="#run-{run_id}"' in html
    assert len(re.findall(r'<details open id="run-', html)) == 4


def test_named_runs_get_a_detail_section_too(tmp_path, monkeypatch):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=6, with_failure=False)
    monkeypatch.setattr(render, "DETAIL_WORST_N", 1)
    first = read_archive(directory).results["run_id"].iloc[0]
    html = _html(render_campaign_report(directory, runs=(first,), jobs=1))
    assert len(re.findall(r'<details open id="run-', html)) == 2 and f'id="run-{first}"' in html
    with pytest.raises(InputError, match="--run: no run 'nope'"):
        render_campaign_report(directory, runs=("nope",), jobs=1)


def test_the_pool_draws_the_same_bytes_as_one_process(tmp_path):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=5, with_failure=False)
    serial = render_campaign_report(directory, tmp_path / "serial.html", jobs=1).read_bytes()
    pooled = render_campaign_report(directory, tmp_path / "pool.html", jobs=2).read_bytes()
    assert serial == pooled


def test_a_schema_1_archive_renders_like_a_schema_2_one(tmp_path):
    old = write_synthetic_archive(tmp_path / "old", n_runs=3, layout=1)
    new = write_synthetic_archive(tmp_path / "new", n_runs=3, layout=2)
    for directory in (old, new):
        parsed = _parse(_html(render_campaign_report(directory, jobs=1)))
        assert len(parsed.images) == OVERVIEW_FIGURES + FIGURES_PER_RUN * 2
        assert parsed.body_rows["summary-table"] == 3


def test_one_run_page_on_demand_is_escaped_and_self_contained(tmp_path):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=3, with_failure=True,
                                        material_name=EVIL, failure_reason=f"died {EVIL}")
    ok_id, error_id = list(read_archive(directory).results["run_id"])[1:3]
    page = render_run_report(directory, ok_id)
    assert page == directory / f"report-{ok_id}.html"
    html = _html(page)
    parsed = _parse(html)
    assert len(parsed.images) == FIGURES_PER_RUN
    assert EVIL not in html and "&lt;script&gt;" in html
    assert not {"script", "link", "iframe"} & set(parsed.tags)
    assert "0.200" in parsed.table_text["run-scores"]
    no_history = _html(render_run_report(directory, error_id))
    assert "No time histories stored for this run" in no_history and EVIL not in no_history
    with pytest.raises(InputError):
        render_run_report(directory, "not-a-run")
