"""Robustness (issue 12): the sampler against known distributions, determinism from the
seed, Clopper-Pearson against closed forms and by coverage, Spearman recovering a known
driver, the ``[robustness]`` table's validation and expansion, and the outputs."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from clutch_judder.campaign import robustness
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.campaign.sampling import samples_frame
from clutch_judder.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
N_KS = 2000


def _settings(parameters, n=N_KS, method="sobol", seed=7) -> robustness.RobustnessSettings:
    params = tuple(robustness.Parameter(f"driver.p{i}", d) for i, d in enumerate(parameters))
    return robustness.RobustnessSettings(n, seed, method, 0.9, "amplitude_m_s2", 0.3, params)


# --------------------------------------------------------------------------- sampler

@pytest.mark.parametrize("method", robustness.METHODS)
def test_samples_follow_their_distributions(method):
    """KS at n = 2000 against scipy's own CDFs, moments, truncation respected."""
    normal = robustness.Distribution("normal", mean=5.0, sd=0.8)
    uniform = robustness.Distribution("uniform", low=0.1, high=0.25)
    trunc = robustness.Distribution("normal", mean=1.0, sd=0.5, low=0.6, high=2.0)
    values = robustness.draw(_settings([normal, uniform, trunc], method=method))
    assert values.shape == (N_KS, 3)
    a, b = (0.6 - 1.0) / 0.5, (2.0 - 1.0) / 0.5
    cdfs = [stats.norm(5.0, 0.8).cdf, stats.uniform(0.1, 0.15).cdf,
            stats.truncnorm(a, b, loc=1.0, scale=0.5).cdf]
    for j, cdf in enumerate(cdfs):
        assert stats.kstest(values[:, j], cdf).pvalue > 0.01
    assert values[:, 0].mean() == pytest.approx(5.0, abs=0.8 * 4 / math.sqrt(N_KS))
    assert values[:, 0].std() == pytest.approx(0.8, rel=0.05)
    assert values[:, 1].min() >= 0.1 and values[:, 1].max() <= 0.25
    assert values[:, 1].var() == pytest.approx(0.15 ** 2 / 12, rel=0.05)
    truncated = stats.truncnorm(a, b, loc=1.0, scale=0.5)
    assert values[:, 2].min() >= 0.6 and values[:, 2].max() <= 2.0
    assert values[:, 2].mean() == pytest.approx(truncated.mean(), abs=4 * truncated.std()
                                                / math.sqrt(N_KS))
    assert values[:, 2].std() == pytest.approx(truncated.std(), rel=0.05)


def test_one_sided_truncation_only_cuts_that_side():
    values = robustness.draw(_settings([robustness.Distribution("normal", mean=0.0, sd=1.0, low=0.0)]))
    assert values.min() >= 0.0
    assert stats.kstest(values[:, 0], stats.halfnorm().cdf).pvalue > 0.01


def test_same_seed_same_bits_other_seed_other_samples():
    dists = [robustness.Distribution("normal", mean=5.0, sd=0.8), robustness.Distribution("uniform", low=0, high=1)]
    for method in robustness.METHODS:
        first = robustness.draw(_settings(dists, n=64, method=method))
        again = robustness.draw(_settings(dists, n=64, method=method))
        assert first.tobytes() == again.tobytes()
        assert not np.array_equal(first, robustness.draw(_settings(dists, n=64, method=method, seed=8)))


def test_sample_labels_are_stable_and_sortable():
    assert robustness.sample_label(0, 200) == "s0001"
    assert robustness.sample_label(199, 200) == "s0200"
    assert robustness.sample_label(0, 12000) == "s00001"


@pytest.mark.parametrize("dist, field", [
    (robustness.Distribution("gamma", mean=1, sd=1), "dist"),
    (robustness.Distribution("normal", mean=1, sd=0), "sd"),
    (robustness.Distribution("normal", mean=1, sd=-1), "sd"),
    (robustness.Distribution("normal", mean=1), "sd"),
    (robustness.Distribution("normal", mean=1, sd=1, low=2, high=1), "low"),
    (robustness.Distribution("uniform", low=1, high=1), "low"),
    (robustness.Distribution("uniform", low=1), "high"),
    (robustness.Distribution("uniform", low=0, high=1, sd=1), "sd"),
])
def test_bad_distributions_name_their_field(dist, field):
    assert robustness.distribution_problem(dist)[0] == field


# --------------------------------------------------------------------------- statistics

def test_clopper_pearson_closed_forms():
    """x = 0: the upper bound is 1 - (1-c)^(1/n) (one-sided) and 1 - ((1-c)/2)^(1/n)."""
    assert robustness.clopper_pearson_upper(0, 230, 0.9) == pytest.approx(1 - 0.1 ** (1 / 230), rel=1e-9)
    assert robustness.clopper_pearson_upper(0, 230, 0.9) == pytest.approx(0.00996, abs=5e-5)
    low, high = robustness.clopper_pearson(0, 50, 0.95)
    assert low == 0.0 and high == pytest.approx(1 - 0.025 ** (1 / 50), rel=1e-9)
    low, high = robustness.clopper_pearson(50, 50, 0.95)
    assert high == 1.0 and low == pytest.approx(0.025 ** (1 / 50), rel=1e-9)
    # x = 1, n = 2: the lower bound solves 1 - (1-p)^2 = a/2 (P(X >= 1) at the bound)
    low, high = robustness.clopper_pearson(1, 2, 0.9)
    assert 1 - (1 - low) ** 2 == pytest.approx(0.05, rel=1e-9)
    assert 1 - high ** 2 == pytest.approx(0.05, rel=1e-9)  # P(X <= 1) at the upper bound


def test_clopper_pearson_matches_scipy_binomtest():
    for x, n in [(0, 10), (3, 17), (12, 40), (99, 100)]:
        ci = stats.binomtest(x, n).proportion_ci(confidence_level=0.9, method="exact")
        assert robustness.clopper_pearson(x, n, 0.9) == pytest.approx((ci.low, ci.high), rel=1e-9)


@pytest.mark.parametrize("p", [0.02, 0.2, 0.5])
def test_clopper_pearson_covers_at_least_its_confidence(p):
    """Exact intervals are conservative: coverage >= confidence, by simulation."""
    rng = np.random.default_rng(12)
    n, confidence, trials = 60, 0.9, 2000
    xs = rng.binomial(n, p, size=trials)
    bounds = {x: robustness.clopper_pearson(int(x), n, confidence) for x in set(xs.tolist())}
    covered = np.mean([bounds[x][0] <= p <= bounds[x][1] for x in xs])
    upper_covered = np.mean([p <= robustness.clopper_pearson_upper(int(x), n, confidence) for x in xs])
    slack = 3 * math.sqrt(confidence * (1 - confidence) / trials)
    assert covered >= confidence - slack
    assert upper_covered >= confidence - slack


def test_exceedances_count_finite_values_strictly_above():
    assert robustness.exceedances(np.array([0.1, 0.3, 0.31, np.nan, 1.0]), 0.3) == (2, 4)


def test_spearman_finds_the_monotone_driver_among_noise():
    rng = np.random.default_rng(3)
    n = 200
    samples = pd.DataFrame({f"noise{i}": rng.normal(size=n) for i in range(4)})
    samples["release"] = rng.uniform(1, 10, size=n)
    metric = np.exp(-samples["release"].to_numpy()) + 0.002 * rng.normal(size=n)
    drivers = robustness.rank_drivers(samples, metric)
    assert drivers[0]["parameter"] == "release"
    assert drivers[0]["spearman_rho"] < -0.9 and drivers[0]["p_value"] < 1e-10
    assert all(abs(d["spearman_rho"]) < 0.25 for d in drivers[1:])
    rhos = [abs(d["spearman_rho"]) for d in drivers]
    assert rhos == sorted(rhos, reverse=True)


def test_constant_parameter_has_no_correlation():
    drivers = robustness.rank_drivers(pd.DataFrame({"a": [1.0] * 5, "b": [1, 2, 3, 4, 5.0]}),
                              np.array([1, 2, 3, 4, 5.0]))
    assert drivers[0]["parameter"] == "b" and drivers[1]["spearman_rho"] is None


def test_probability_requirement_uses_the_one_sided_upper_bound():
    assert robustness.probability_requirement(0, 230, 0.01, 0.9)["passed"]
    assert not robustness.probability_requirement(0, 200, 0.01, 0.9)["passed"]
    assert not robustness.probability_requirement(1, 230, 0.01, 0.9)["passed"]
    assert not robustness.probability_requirement(0, 0, 0.01, 0.9)["passed"]


def test_requirement_from_results_counts_failed_and_nan_runs_against_it():
    ok = pd.DataFrame({"run_id": [f"r{i}" for i in range(230)], "status": ["ok"] * 230,
                       "amplitude_m_s2": np.linspace(0.0, 0.29, 230)})
    assert robustness.requirement_from_results(ok, "amplitude_m_s2", 0.3, 0.01, 0.9)["passed"]
    for change in ({"status": "failed"}, {"amplitude_m_s2": np.nan}, {"amplitude_m_s2": 0.5}):
        worse = ok.copy()
        for column, value in change.items():
            worse.loc[7, column] = value
        check = robustness.requirement_from_results(worse, "amplitude_m_s2", 0.3, 0.01, 0.9)
        assert check["x"] == 1 and not check["passed"]


def test_summary_counts_ok_runs_only_and_has_exactly_the_keys():
    settings = _settings([robustness.Distribution("uniform", low=0, high=1)])
    samples = pd.DataFrame({"driver.p0": [0.1, 0.2, 0.3, 0.4]}, index=list("abcd"))
    results = pd.DataFrame({"run_id": list("abcde"), "status": ["ok", "ok", "failed", "ok", "ok"],
                            "amplitude_m_s2": [0.1, 0.5, np.nan, 0.6, 9.0]})  # e: unsampled
    out = robustness.summary(settings, samples, results)
    assert set(out) == {"p_exceed", "ci_low", "ci_high", "confidence", "n", "x", "threshold",
                        "metric", "drivers"}  # "requirement" only when p_max is stated
    assert out["n"] == 3 and out["x"] == 2 and out["p_exceed"] == pytest.approx(2 / 3)
    assert (out["ci_low"], out["ci_high"]) == pytest.approx(robustness.clopper_pearson(2, 3, 0.9))
    assert out["drivers"][0]["spearman_rho"] == pytest.approx(1.0)


# --------------------------------------------------------------------------- campaign

def _campaign_copy(tmp_path: Path, replace: dict[str, str] | None = None) -> Path:
    text = (ROOT / "campaigns" / "scatter.toml").read_text(encoding="utf-8")
    text = text.replace('"../materials"', f'"{ROOT / "materials"}"')
    text = text.replace("samples = 256 ", "samples = 16 ")
    for old, new in (replace or {}).items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "scatter.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_shipped_campaign_expands_to_one_run_per_sample(tmp_path):
    campaign = load_campaign(_campaign_copy(tmp_path))
    assert len(campaign.runs) == 16
    assert campaign.runs[0].run_id == "maucher-n0075__normal__base__s0001"
    assert campaign.runs[-1].run_id == "maucher-n0075__normal__base__s0016"
    first = dict(campaign.runs[0].sample)
    run = campaign.runs[0]
    assert run.driver.pedal_release_s == first["driver.pedal_release_s"]
    assert run.driver.throttle == first["driver.throttle"]
    overrides = dict(run.vehicle_overrides)
    assert overrides["actuation.clamp_load_nominal"] == first["vehicle.actuation.clamp_load_nominal"]
    frame = samples_frame(campaign)
    assert list(frame.columns[:2]) == ["run_id", "sample"] and len(frame) == 16
    assert frame["sample"].iloc[3] == "s0004"


def test_material_scale_multiplies_the_curve(tmp_path):
    campaign = load_campaign(_campaign_copy(tmp_path))
    from clutch_judder.materials.database import load_database
    original = load_database(ROOT / "materials")["maucher-n0075"]
    for run in campaign.runs[:4]:
        scale = dict(run.sample)["material.mu_scale"]
        assert np.allclose(run.material.mu, np.array(original.mu) * scale, rtol=1e-15)


def test_same_file_same_runs_bit_for_bit(tmp_path):
    a = load_campaign(_campaign_copy(tmp_path))
    b = load_campaign(_campaign_copy(tmp_path))
    assert [r.sample for r in a.runs] == [r.sample for r in b.runs]
    assert [r.run_id for r in a.runs] == [r.run_id for r in b.runs]


@pytest.mark.parametrize("old, new, field, reason", [
    ('"driver.throttle"', '"driver.throtle"', 'robustness.parameters."driver.throtle"',
     "throttle"),
    ('"driver.throttle"', '"gearbox.ratio"', 'robustness.parameters."gearbox.ratio"',
     "starts with"),
    ('"material.mu_scale"', '"material.mu_offset"', 'robustness.parameters."material.mu_offset"',
     "unknown material parameter"),
    ("sd = 0.03", "sd = 0.0", 'robustness.parameters."material.mu_scale".sd', "positive"),
    ('dist = "uniform", low = 0.12', 'dist = "beta", low = 0.12',
     'robustness.parameters."driver.throttle".dist', "unknown distribution"),
    ("low = 0.12, high = 0.24", "low = 0.24, high = 0.12",
     'robustness.parameters."driver.throttle".low', "not below"),
    ('method = "sobol"', 'method = "halton"', "robustness.method", "halton"),
    ("confidence = 0.9", "confidence = 1.5", "robustness.confidence", "(0, 1)"),
    ("samples = 16 ", "samples = 0 ", "robustness.samples", "at least 1"),
    ('metric = "amplitude_m_s2"', 'metric = "growth_rate_1_s"', "robustness.metric",
     "max_growth_rate_1_s"),
    ("low = 0.12, high = 0.24", "low = 0.12, high = 1.5",
     'robustness.parameters."driver.throttle"', "[0, 1]"),
    ("mean = 2.0, sd = 0.15, low = 1.5, high = 2.5", "mean = 0.1, sd = 0.15, low = -3.0, high = 2.5",
     'robustness.parameters."vehicle.damper.k1_positive"', "vehicle rejects"),
    ('"vehicle.damper.k1_positive"', '"vehicle.damper.k1_posit"',
     'robustness.parameters."vehicle.damper.k1_posit"', "vehicle rejects"),
    ("mean = 5.0, sd = 0.8, low = 2.5, high = 7.5", "mean = 8.5, sd = 0.8, low = 2.5, high = 9.5",
     "robustness.parameters", "releases the pedal"),
])
def test_bad_robustness_tables_are_one_line_errors(tmp_path, old, new, field, reason):
    path = _campaign_copy(tmp_path, {old: new})
    with pytest.raises(InputError) as info:
        load_campaign(path)
    assert info.value.field == field, str(info.value)
    assert reason in info.value.reason
    assert info.value.line is not None and "\n" not in str(info.value)


# --------------------------------------------------------------------------- outputs

def test_write_outputs_writes_both_files(tmp_path):
    settings = _settings([robustness.Distribution("uniform", low=0, high=1)])
    samples = pd.DataFrame({"run_id": list("abc"), "sample": ["s0001", "s0002", "s0003"],
                            "driver.p0": [0.1, 0.2, 0.3]})
    results = pd.DataFrame({"run_id": list("abc"), "status": ["ok"] * 3,
                            "amplitude_m_s2": [0.1, 0.2, 0.4]})
    path = robustness.write_outputs(tmp_path, settings, samples, results)
    content = json.loads(path.read_text())
    assert content["n"] == 3 and content["p_exceed"] == pytest.approx(1 / 3)
    read = robustness.read_outputs(tmp_path)
    assert read is not None and read[1].equals(samples)
    assert not list(tmp_path.glob(".*.tmp"))
    shutil.rmtree(tmp_path)
    assert robustness.read_outputs(tmp_path) is None


def test_the_shipped_robustness_study_is_cold_warm_hot_series_with_runout():
    """campaigns/robustness.toml (issue 12's example): one mu(v, T, p) lining, three start
    temperatures, a 10-launch series per sample, runout among the drawn tolerances."""
    campaign = load_campaign(ROOT / "campaigns" / "robustness.toml")
    settings = campaign.robustness
    assert {p.path for p in settings.parameters} >= {"vehicle.forcing.runout_tir",
                                                     "driver.pedal_release_s"}
    runs = campaign.runs
    assert len(runs) == 3 * settings.samples
    assert {r.variant for r in runs} == {"cold", "warm", "hot"}
    assert all(r.series.launches == 10 and r.series.rest_s == 30.0 for r in runs)
    starts = {r.variant: dict(r.vehicle_overrides)["thermal.initial_temperature"]
              for r in runs if r.variant != "cold"}
    assert starts["warm"] < starts["hot"]
    assert {r.material.id for r in runs} == {"organic-vtp"}
    assert next(iter(runs)).material.law().valid_range.temperature_c is not None
    assert settings.metric == "peak_amplitude_m_s2"
    # judged in every launch's verdict, and the study's threshold by default
    assert settings.threshold == campaign.thresholds.max_peak_amplitude_m_s2 == 0.15
    # every condition gets the same draws
    by_sample = {}
    for r in runs:
        by_sample.setdefault(r.run_id.rsplit("__", 1)[-1], set()).add(r.sample)
    assert all(len(points) == 1 for points in by_sample.values())
