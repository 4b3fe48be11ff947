"""Repeated launches (issue 12): a driver with ``launches`` / ``rest_s`` is a series.

A series is one task: its launches run in order with the thermal nodes carried over and
cooled over each rest; one row per launch (``<series>__L01``.., ``series_id``, ``launch``);
a failed launch fails the ones after it; resume reruns a partial series whole; the archive
is the same bit for bit in a serial and a process pool run.
"""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from clutch_judder.archive.files import run_file, timeseries_file
from clutch_judder.archive.reader import read_archive
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.campaign.spec import LaunchSeries, launch_row_ids
from clutch_judder.errors import SimulationError
from clutch_judder.run import pipeline
from clutch_judder.run.pipeline import execute_task, run_campaign, series_worst
from tests.paths import DATA

SERIES = DATA / "series.toml"
NON_DETERMINISTIC = ["wall_time_s"]


@pytest.fixture(scope="module")
def campaign():
    return load_campaign(SERIES)


def _queue(campaign, material="paper-mu043-n008"):
    return next(r for r in campaign.runs if r.run_id == f"{material}__queue__base")


def _maxima(pairs):
    return [record["interface_temperature_max_c"] for record, _ in pairs]


def test_a_series_heats_launch_by_launch_and_has_one_row_per_launch(campaign):
    spec = _queue(campaign)
    pairs = execute_task(spec)
    ids = [record["run_id"] for record, _ in pairs]
    assert ids == [f"{spec.run_id}__L01", f"{spec.run_id}__L02", f"{spec.run_id}__L03"]
    assert ids == launch_row_ids(spec)
    assert [r["launch"] for r, _ in pairs] == [1, 2, 3]
    assert {r["series_id"] for r, _ in pairs} == {spec.run_id}
    assert all(r["status"] == "ok" for r, _ in pairs) and all(ts is not None for _, ts in pairs)
    maxima = _maxima(pairs)
    assert maxima[0] < maxima[1] < maxima[2], maxima
    # each launch starts where the last one, cooled over the rest, left the interface
    starts = [ts["interface_temperature_c"].iloc[0] for _, ts in pairs]
    ends = [ts["interface_temperature_c"].iloc[-1] for _, ts in pairs]
    assert starts[0] == pytest.approx(20.0) and starts[1] > starts[0]
    assert starts[1] < ends[0] and starts[2] < ends[1]          # cooled during the rest


def test_a_longer_rest_cools_more_between_launches(campaign):
    spec = _queue(campaign)
    short = execute_task(dataclasses.replace(spec, series=LaunchSeries(3, 1.0)))
    long = execute_task(dataclasses.replace(spec, series=LaunchSeries(3, 3000.0)))
    assert _maxima(short)[0] == _maxima(long)[0]                 # same first launch
    assert _maxima(long)[1] < _maxima(short)[1]
    assert _maxima(long)[2] < _maxima(short)[2]
    # after a rest of 3000 s the flywheel body (time constant ~20 min) still holds heat
    assert _maxima(long)[1] > _maxima(long)[0]


def test_a_single_engagement_is_one_row_with_launch_1(campaign):
    spec = next(r for r in campaign.runs if r.series == LaunchSeries())
    (record, ts), = execute_task(spec)
    assert record["run_id"] == record["series_id"] == spec.run_id and record["launch"] == 1
    assert ts is not None


def test_a_failed_launch_fails_the_later_ones_and_keeps_the_earlier(campaign, monkeypatch):
    real, calls = pipeline.simulate, []

    def fail_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise SimulationError("state diverged at t = 0.5 s")
        return real(*args, **kwargs)

    monkeypatch.setattr(pipeline, "simulate", fail_second)
    pairs = execute_task(_queue(campaign))
    assert [r["status"] for r, _ in pairs] == ["ok", "failed", "failed"]
    assert "state diverged" in pairs[1][0]["error"]
    assert pairs[2][0]["error"] == "not run: launch 2 failed"
    assert [r["launch"] for r, _ in pairs] == [1, 2, 3] and len(calls) == 2


def _results(directory):
    return read_archive(directory).results.drop(columns=NON_DETERMINISTIC)


def test_serial_and_process_runs_give_the_same_series_archive(campaign, tmp_path):
    serial = run_campaign(campaign, tmp_path / "s", jobs=1, backend="serial")
    process = run_campaign(campaign, tmp_path / "p", jobs=2, backend="process")
    assert serial.n_ok == process.n_ok == 8 and serial.n_failed == 0
    pd.testing.assert_frame_equal(_results(serial.archive_dir), _results(process.archive_dir))
    ts_s = read_archive(serial.archive_dir).timeseries()
    ts_p = read_archive(process.archive_dir).timeseries()
    pd.testing.assert_frame_equal(ts_s, ts_p)


def test_resume_reruns_a_partial_series_whole(campaign, tmp_path):
    done = run_campaign(campaign, tmp_path / "a", jobs=1, backend="serial").archive_dir
    expected = _results(done)
    spec = _queue(campaign, "paper-mu043-flat")
    # killed after the series' first row was committed: L02 and L03 never were
    for row in launch_row_ids(spec)[1:]:
        run_file(done, row, "result").unlink()
        timeseries_file(done, row).unlink(missing_ok=True)
    (done / "results.parquet").unlink()
    seen = []
    resumed = run_campaign(campaign, tmp_path / "a", jobs=1, backend="serial", resume_dir=done,
                           progress=lambda *args: seen.append(args[3]["run_id"]))
    assert resumed.n_ok == 8
    assert seen == launch_row_ids(spec)[1:]          # only the missing rows are new
    pd.testing.assert_frame_equal(_results(done), expected)


def test_robustness_judges_a_series_by_its_worst_launch():
    rows = pd.DataFrame({
        "run_id": ["a__L01", "a__L02", "b__L01", "b__L02", "c"],
        "series_id": ["a", "a", "b", "b", "c"], "launch": [1, 2, 1, 2, 1],
        "status": ["ok", "ok", "ok", "failed", "ok"], "amplitude_m_s2": [0.1, 0.3, 0.2, 0.0, 0.5]})
    worst = series_worst(rows, "amplitude_m_s2").set_index("run_id")
    assert sorted(worst.index) == ["a", "b", "c"]
    assert worst.loc["a", "amplitude_m_s2"] == 0.3 and worst.loc["a", "launch"] == 2
    assert worst.loc["b", "status"] == "failed" and worst.loc["c", "amplitude_m_s2"] == 0.5


def test_a_robustness_campaign_of_series_counts_each_series_once(tmp_path):
    import json

    from tests.paths import MATERIALS

    text = SERIES.read_text(encoding="utf-8").replace(
        'database = "../../materials"', f'database = "{MATERIALS.as_posix()}"').replace(
        'materials = ["paper-mu043-flat", "paper-mu043-n008"]',
        'materials = ["paper-mu043-n008"]').replace('drivers = ["queue", "once"]',
                                                    'drivers = ["queue"]')
    text += ('\n[robustness]\nsamples = 4\nseed = 1\nmethod = "sobol"\nconfidence = 0.9\n'
             'metric = "interface_temperature_max_c"\nthreshold = 30.75\n'
             '[robustness.parameters]\n'
             '"driver.throttle" = { dist = "uniform", low = 0.12, high = 0.24 }\n')
    path = tmp_path / "series-robustness.toml"
    path.write_text(text, encoding="utf-8")
    result = run_campaign(load_campaign(path), tmp_path / "out", jobs=1, backend="serial")
    assert result.n_ok == 12                                # 4 samples x 3 launches
    summary = json.loads((result.archive_dir / "robustness.json").read_text())
    assert summary["n"] == 4 and summary["metric"] == "interface_temperature_max_c"
    worst = series_worst(read_archive(result.archive_dir).results,
                         "interface_temperature_max_c")
    assert summary["p_exceed"] == pytest.approx(
        (worst["interface_temperature_max_c"] > 30.75).mean())
    # the worst launch decides: here the last launches straddle the threshold, the first
    # launches all stay below it (28.6-30.7 C against 30.2-32.6 C in the third launch)
    assert 0.0 < summary["p_exceed"] < 1.0
    first = read_archive(result.archive_dir).results.query("launch == 1")
    assert (first["interface_temperature_max_c"] < 30.75).all()
