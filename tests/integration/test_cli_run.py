"""``clutch-judder run`` and ``report`` end to end: files, columns, exit codes, no stray output."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from clutch_judder.archive.schema import result_fields
from clutch_judder.simulation.engagement import COLUMNS

from tests.integration.cli_support import FAILING, QUICK, QUICK_RUN_IDS, archive_dir_of, invoke


def test_dry_run_prints_the_matrix_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    result = invoke("run", QUICK, "--dry-run", "--out", out)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split()[:3] == ["run_id", "material", "driver"]
    assert [line.split()[0] for line in lines[1:4]] == QUICK_RUN_IDS
    assert "3 runs" in lines[4]
    assert not out.exists()


def test_run_writes_a_complete_archive(reference_run):
    result, archive_dir = reference_run
    for name in ("results.parquet", "materials.parquet", "report.html"):
        assert (archive_dir / name).is_file(), name
    assert (archive_dir / "timeseries").is_dir()  # one file per run, each history once
    assert f"report: {archive_dir / 'report.html'}" in result.stdout
    results = pd.read_parquet(archive_dir / "results.parquet")
    assert list(results.columns) == list(result_fields())
    assert list(results["run_id"]) == QUICK_RUN_IDS
    assert (results["status"] == "ok").all() and (results["error"] == "").all()
    frequency_hz = results["dominant_frequency_hz"].to_numpy()
    assert np.isfinite(frequency_hz).all() and ((frequency_hz >= 5) & (frequency_hz <= 20)).all()
    assert set(results["verdict"]) <= {"pass", "fail"}
    # the summary table has one line per run with its verdict and its fail reason
    for run_id, verdict, reason in zip(results["run_id"], results["verdict"],
                                       results["fail_reason"]):
        line = next(line for line in result.stdout.splitlines() if line.startswith(run_id))
        cells = line.split(None, 4)  # id, frequency, amplitude, damping ratio, the rest
        assert cells[4].split(None, 1) == [verdict, reason] if reason else [verdict]
        assert (verdict == "fail") == bool(reason)
    # one "[k/n] id ok" progress line per run on stderr (not a terminal here)
    assert sorted(result.stderr.splitlines()) == sorted(
        f"[{k}/3] {rid} ok" for k, rid in zip((1, 2, 3), QUICK_RUN_IDS))


def test_time_series_and_materials_read_back_with_pyarrow(reference_archive):
    table = pq.read_table(reference_archive / "timeseries")  # the dataset directory
    assert table.column_names == ["run_id", *COLUMNS]
    frame = table.to_pandas()
    assert sorted(frame["run_id"].unique()) == sorted(QUICK_RUN_IDS)
    per_run = frame.groupby("run_id").size()
    assert (per_run == 601).all()  # 1.2 s at 500 Hz, both ends included
    assert b"clutch_judder" in pq.read_schema(reference_archive / "results.parquet").metadata
    materials = pd.read_parquet(reference_archive / "materials.parquet")
    assert set(materials["material"]) == {rid.split("__")[0] for rid in QUICK_RUN_IDS}


def test_report_re_renders_from_the_archive(reference_archive, tmp_path):
    target = tmp_path / "again.html"
    result = invoke("report", reference_archive, "--out", target)
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(target)
    html = target.read_text(encoding="utf-8")
    assert html == (reference_archive / "report.html").read_text(encoding="utf-8")
    assert all(run_id in html for run_id in QUICK_RUN_IDS)


def test_report_of_a_folder_that_is_no_archive_is_bad_input(tmp_path):
    result = invoke("report", tmp_path)
    assert result.exit_code == 2
    assert result.stderr.startswith("error: ") and len(result.stderr.splitlines()) == 1
    assert not (tmp_path / "report.html").exists()


BAD_CAMPAIGN = QUICK.read_text().replace('drivers = ["quick"]', 'drivers = ["quik"]')


@pytest.mark.parametrize("extra", [[], ["--jobs", "2"]])
def test_bad_campaign_is_one_line_exit_2_and_nothing_written(tmp_path, extra):
    campaign = tmp_path / "bad.toml"
    campaign.write_text(BAD_CAMPAIGN.replace("../../materials", str(QUICK.parents[2] /
                                                                    "materials")))
    out = tmp_path / "out"
    result = invoke("run", campaign, "--out", out, *extra)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {campaign}:"), result.stderr
    assert "quik" in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def test_unknown_backend_is_bad_input_before_anything_is_written(tmp_path):
    result = invoke("run", QUICK, "--backend", "threads", "--out", tmp_path / "out")
    assert result.exit_code == 2 and "--backend" in result.stderr
    assert not (tmp_path / "out").exists()


def test_resume_with_another_campaign_file_is_refused(reference_archive, tmp_path):
    result = invoke("run", FAILING, "--resume", reference_archive, "--out", tmp_path)
    assert result.exit_code == 2
    assert "different campaign" in result.stderr and len(result.stderr.splitlines()) == 1


def test_exit_code_0_when_every_run_is_ok(reference_run):
    assert reference_run[0].exit_code == 0


def test_exit_code_1_and_a_failed_row_when_a_run_fails_in_its_worker(tmp_path):
    result = invoke("run", FAILING, "--jobs", "1", "--out", tmp_path)
    assert result.exit_code == 1, result.output
    results = pd.read_parquet(archive_dir_of(result.stdout) / "results.parquet")
    by_id = results.set_index("run_id")
    assert by_id.loc["paper-mu043-flat__quick__base", "status"] == "ok"
    failed = by_id.loc["paper-mu043-flat__quick__overtravel"]
    assert failed["status"] == "failed" and failed["error"].startswith("SimulationError")
    assert math.isnan(failed["dominant_frequency_hz"]) and failed["verdict"] == ""
    summary = next(line for line in result.stdout.splitlines()
                   if line.startswith("paper-mu043-flat__quick__overtravel"))
    assert re.search(r"ERROR\s+SimulationError", summary)
    verdict = by_id.loc["paper-mu043-flat__quick__base", "verdict"]
    assert f"2 runs: 1 completed ({int(verdict == 'pass')} pass, {int(verdict == 'fail')} " \
           "fail), 1 error" in result.stdout
    assert "1 of 2 runs ended in an error (no scores)" in result.stderr


def test_report_run_renders_one_runs_page_and_refuses_an_unknown_run(reference_archive):
    run_id = QUICK_RUN_IDS[0]
    result = invoke("report", str(reference_archive), "--run", run_id)
    assert result.exit_code == 0, result.output
    page = reference_archive / f"report-{run_id}.html"
    assert result.stdout.strip() == str(page)
    html = page.read_text(encoding="utf-8")
    assert html.count("<img ") == 2 and run_id in html
    bad = invoke("report", str(reference_archive), "--run", "no-such-run")
    assert bad.exit_code == 2 and "--run: no run 'no-such-run'" in bad.output


@pytest.mark.parametrize("args", [["run", "no-such-campaign.toml"],
                                  ["run", str(QUICK), "--resume", "no-such-archive"],
                                  ["report", "no-such-archive"]])
def test_missing_paths_are_one_error_line_not_a_usage_box(tmp_path, args):
    result = invoke(*args, *(["--out", tmp_path / "out"] if args[0] == "run" else []))
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "no-such" in lines[0], lines
    assert not (tmp_path / "out").exists()
