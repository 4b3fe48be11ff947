"""``clutch-judder run`` on a reduced copy of the shipped ``campaigns/scatter.toml``:
robustness.json with exactly its keys, samples.parquet matching the runs, the report
section, the same outputs from the serial and the process backend, and a bad metric
refused before anything is written."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from clutch_judder.campaign import robustness
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.campaign.sampling import samples_frame

from tests.integration.cli_support import archive_dir_of, comparable_results, invoke
from tests.paths import CAMPAIGNS, MATERIALS

N_SAMPLES = 8
KEYS = {"p_exceed", "ci_low", "ci_high", "confidence", "n", "threshold", "metric", "drivers",
        "x", "parameter_units"}  # "requirement" only with [robustness] p_max


def _reduced(tmp_path: Path, extra: dict[str, str] | None = None) -> Path:
    """The shipped campaign with N_SAMPLES samples, its database given absolutely."""
    text = (CAMPAIGNS / "scatter.toml").read_text(encoding="utf-8")
    replacements = {'"../materials"': f'"{MATERIALS}"', "samples = 256 ": f"samples = {N_SAMPLES} ",
                    **(extra or {})}
    for old, new in replacements.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "scatter.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def sampled_runs(tmp_path_factory):
    """The reduced campaign run on the process backend (2 jobs) and serially."""
    tmp = tmp_path_factory.mktemp("robustness")
    path = _reduced(tmp)
    dirs = {}
    for backend, jobs in (("process", "2"), ("serial", "1")):
        result = invoke("run", path, "--jobs", jobs, "--backend", backend,
                        "--out", tmp / backend)
        assert result.exit_code in (0, 1), result.output  # 1: a verdict failed, not a run
        dirs[backend] = archive_dir_of(result.stdout)
    return path, dirs


def test_robustness_json_has_the_issue_keys_and_consistent_numbers(sampled_runs):
    path, dirs = sampled_runs
    content = json.loads((dirs["process"] / "robustness.json").read_text(encoding="utf-8"))
    assert set(content) == KEYS
    results = pd.read_parquet(dirs["process"] / "results.parquet")
    ok = results[results["status"] == "ok"]
    assert content["n"] == len(ok)
    x = int((ok["amplitude_m_s2"] > content["threshold"]).sum())
    assert content["p_exceed"] == pytest.approx(x / len(ok)) and content["x"] == x
    assert (content["ci_low"], content["ci_high"]) == pytest.approx(
        robustness.clopper_pearson(x, len(ok), 0.9))
    assert content["threshold"] == 0.3 and content["metric"] == "amplitude_m_s2"
    parameters = {p.path for p in load_campaign(path).robustness.parameters}
    assert {d["parameter"] for d in content["drivers"]} == parameters
    rhos = [abs(d["spearman_rho"]) for d in content["drivers"]]
    assert rhos == sorted(rhos, reverse=True)


def test_samples_parquet_holds_the_drawn_values_of_every_run(sampled_runs):
    path, dirs = sampled_runs
    samples = pd.read_parquet(dirs["process"] / "samples.parquet")
    pd.testing.assert_frame_equal(samples, samples_frame(load_campaign(path)), check_exact=True)
    results = pd.read_parquet(dirs["process"] / "results.parquet")
    assert list(results["run_id"]) == list(samples["run_id"])
    merged = results.merge(samples, on="run_id")  # the driver columns are the sampled ones
    assert (merged["pedal_release_s"] == merged["driver.pedal_release_s"]).all()
    assert (merged["throttle"] == merged["driver.throttle"]).all()


def test_backends_give_the_same_robustness_outputs(sampled_runs):
    _, dirs = sampled_runs
    pd.testing.assert_frame_equal(comparable_results(dirs["process"]),
                                  comparable_results(dirs["serial"]), check_exact=True)
    for name in ("robustness.json", "samples.parquet"):
        assert (dirs["process"] / name).read_bytes() == (dirs["serial"] / name).read_bytes()


def test_report_shows_the_probability_and_the_drivers(sampled_runs):
    _, dirs = sampled_runs
    html = (dirs["process"] / "report.html").read_text(encoding="utf-8")
    assert 'id="robustness-probability"' in html and "Clopper-Pearson" in html
    assert "vehicle.actuation.clamp_load_nominal" in html
    section = html[html.index('id="robustness"'):html.index('id="runs"')]
    assert section.count("<img") == 2


def test_a_metric_that_is_no_results_column_is_bad_input(tmp_path):
    path = _reduced(tmp_path, {'metric = "amplitude_m_s2"': 'metric = "verdict"\nthreshold = 1.0'})
    out = tmp_path / "out"
    result = invoke("run", path, "--out", out)
    assert result.exit_code == 2, result.output
    assert "robustness.metric" in result.stderr and "not a number column" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists() or not any(out.rglob("*.parquet"))
