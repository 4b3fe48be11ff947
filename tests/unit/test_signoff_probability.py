"""Sign-off criterion kind "probability": P(a run is outside its limit) < p_max at a
confidence, by the exact one-sided Clopper-Pearson bound (signoff/probability.py).

The bound is checked against its definition through the binomial distribution (an
independent route from scipy.stats.beta, which the code uses), 0-of-n against the closed
form n > ln(1 - c) / ln(1 - p), and the policy fields through the input layer.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w
from scipy import stats

from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import failed_record, result_fields
from clutch_judder.errors import InputError
from clutch_judder.materials.material import Material
from clutch_judder.signoff import probability
from clutch_judder.signoff.evaluate import FAIL, PASS, evaluate_policy, overall_verdict
from clutch_judder.signoff.explain import probability_sentence
from clutch_judder.signoff.orchestrate import SignoffOutcome, outcome_json
from clutch_judder.signoff.policy import default_policy_path, load_policy
from tests.fixtures_archive import write_synthetic_archive
from tests.paths import REPO

ROBUST_POLICY = REPO / "src" / "clutch_judder" / "data" / "policies" / "signoff-robust.toml"


def _ok(n: int) -> np.ndarray:
    return np.ones(n, dtype=bool)


# --------------------------------------------------------------------------- pure evaluation

@pytest.mark.parametrize("x,n,confidence", [(2, 96, 0.9), (0, 256, 0.9), (5, 40, 0.95),
                                            (1, 1001, 0.9), (12, 12, 0.9)])
def test_upper_bound_is_the_clopper_pearson_bound_by_its_definition(x, n, confidence):
    """The one-sided upper bound p_u solves P(X <= x | n, p_u) = 1 - confidence."""
    values = np.r_[np.full(n - x, 0.1), np.full(x, 0.5)]
    found = probability.evaluate(values, _ok(n), 0.3, "max", 0.01, confidence)
    assert (found["x"], found["n"]) == (x, n)
    if x == n:
        assert found["upper_bound"] == 1.0
        return
    assert found["upper_bound"] == pytest.approx(stats.beta.ppf(confidence, x + 1, n - x),
                                                 rel=1e-12)
    assert stats.binom.cdf(x, n, found["upper_bound"]) == pytest.approx(1.0 - confidence,
                                                                        rel=1e-9)


def test_hand_checked_figures():
    """2 of 96 at 90 %: 5.45 %; 0 of 256 at 90 %: 1 - 0.1^(1/256) = 0.895 %."""
    two = probability.evaluate(np.r_[np.full(94, 0.1), 0.4, 0.6], _ok(96), 0.3, "max",
                               0.01, 0.9)
    assert two["upper_bound"] == pytest.approx(0.054489, abs=1e-6) and not two["passed"]
    zero = probability.evaluate(np.full(256, 0.1), _ok(256), 0.3, "max", 0.01, 0.9)
    assert zero["upper_bound"] == pytest.approx(1.0 - 0.1 ** (1 / 256), rel=1e-12)
    assert zero["upper_bound"] == pytest.approx(0.008954, abs=1e-6) and zero["passed"]


@pytest.mark.parametrize("p_max,confidence", [(0.01, 0.9), (0.05, 0.95), (0.1, 0.9),
                                              (0.001, 0.99), (0.3, 0.5)])
def test_zero_of_n_passes_exactly_from_n_above_ln_ratio(p_max, confidence):
    threshold = math.log(1.0 - confidence) / math.log(1.0 - p_max)
    n_min = math.floor(threshold) + 1
    assert probability.runs_needed(0, p_max, confidence) == n_min
    for n, passes in ((n_min - 1, False), (n_min, True), (n_min + 1, True)):
        found = probability.evaluate(np.zeros(n), _ok(n), 0.3, "max", p_max, confidence)
        assert found["x"] == 0 and found["passed"] is passes, (n, found)


def test_one_percent_at_ninety_percent_needs_230_runs():
    assert probability.runs_needed(0, 0.01, 0.9) == 230


@pytest.mark.parametrize("x", [1, 2, 7])
def test_runs_needed_with_exceedances_is_the_smallest_n_that_shows_it(x):
    n = probability.runs_needed(x, 0.01, 0.9)
    upper = lambda m: stats.beta.ppf(0.9, x + 1, m - x)  # noqa: E731
    assert upper(n) < 0.01 <= upper(n - 1)


def test_failed_and_nan_runs_count_outside_and_min_bound_counts_below():
    values = np.array([0.1, np.nan, 0.2, 0.9, 0.1])
    ok = np.array([True, True, False, True, True])
    found = probability.evaluate(values, ok, 0.3, "max", 0.5, 0.9)
    assert (found["x"], found["n"], found["n_unmeasured"]) == (3, 5, 2)  # NaN, failed, 0.9
    zeta = probability.evaluate(np.array([0.05, -0.01, 0.2, 0.0]), _ok(4), 0.0, "min", 0.5,
                                0.9)
    assert zeta["x"] == 1  # only -0.01 is below 0 (0.0 holds)


# --------------------------------------------------------------------------- explanation

def _criterion(**changes):
    policy = load_policy(ROBUST_POLICY)
    from dataclasses import replace
    return replace(policy.criteria[0], **changes)


def test_explanation_says_the_bound_the_count_the_requirement_and_what_would_show_it():
    crit = _criterion()
    found = probability.evaluate(np.r_[np.full(1000, 0.1), 0.5], _ok(1001), 0.3, "max",
                                 0.001, 0.9)
    text = probability_sentence(_criterion(p_max=0.001), found)
    assert text == ("P(amplitude_m_s2 > 0.3 m/s^2) <= 0.388 % at 90 % confidence (1 of 1001 "
                    "runs exceed it); the requirement is < 0.1 %: it would need n >= 2302 "
                    "runs with none exceeding it to show it (or n >= 3889 with 1 exceeding "
                    "it).")
    shown = probability_sentence(crit, probability.evaluate(np.zeros(256), _ok(256), 0.3,
                                                            "max", 0.01, 0.9))
    assert shown == ("P(amplitude_m_s2 > 0.3 m/s^2) <= 0.895 % at 90 % confidence (0 of 256 "
                     "runs exceed it); the requirement is < 1 %: shown.")
    common = probability.evaluate(np.r_[np.zeros(94), 1.0, 1.0], _ok(96), 0.3, "max", 0.01,
                                  0.9)
    text = probability_sentence(crit, common)
    assert "<= 5.45 % at 90 % confidence (2 of 96 runs exceed it)" in text
    assert "the observed share 2.08 % is itself not below 1 %" in text


# --------------------------------------------------------------------------- policy fields

def test_the_shipped_robust_policy_loads_and_the_shipped_policy_has_no_probability():
    robust = load_policy(ROBUST_POLICY)
    assert [(c.id, c.kind, c.column, c.bound, c.threshold, c.p_max, c.confidence)
            for c in robust.criteria] == [
        ("p-judder", "probability", "amplitude_m_s2", "max", 0.3, 0.01, 0.9),
        ("p-self-excited", "probability", "damping_ratio", "min", 0.0, 0.01, 0.9),
        ("p-peak", "probability", "peak_amplitude_m_s2", "max", 0.15, 0.01, 0.9)]
    assert all(not c.is_probability for c in load_policy().criteria)


def _doc() -> dict:
    return tomllib.loads(default_policy_path().read_text(encoding="utf-8"))


PROBABILITY = {"kind": "probability", "id": "p-judder", "title": "P judder",
               "column": "amplitude_m_s2", "limit": 0.3, "p_max": 0.01, "confidence": 0.9,
               "unit": "m/s^2", "basis": "the example of issue 12"}


def _with(**changes) -> dict:
    doc = _doc()
    doc["criteria"].append({k: v for k, v in {**PROBABILITY, **changes}.items()
                            if v is not None})
    return doc


def _load(tmp_path: Path, doc: dict):
    path = tmp_path / "policy.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return load_policy(path), path


def test_limit_from_takes_the_threshold_of_the_named_criterion(tmp_path):
    policy, _ = _load(tmp_path, _with(limit=None, limit_from="amplitude"))
    crit = policy.criteria[-1]
    assert (crit.threshold, crit.limit_from) == (0.3, "amplitude")
    assert crit.measure_text() == "P(amplitude_m_s2 > 0.3)"
    assert crit.threshold_text() == "< 0.01 at 90 % confidence"


BAD = [
    ("threshold-given", dict(threshold=0.3), "criteria[7].threshold", "not `threshold`"),
    ("both-limits", dict(limit_from="amplitude"), "criteria[7].limit", "exactly one"),
    ("no-limit", dict(limit=None), "criteria[7].limit", "exactly one"),
    ("p-max-one", dict(p_max=1.0), "criteria[7].p_max", "must lie in (0, 1)"),
    ("p-max-string", dict(p_max="1 %"), "criteria[7].p_max", "must be a number"),
    ("confidence-low", dict(confidence=0.2), "criteria[7].confidence", "must lie in"),
    ("unknown-kind", dict(kind="chance"), "criteria[7].kind", 'must be "bound" or'),
    ("limit-from-unknown", dict(limit=None, limit_from="amplitud"),
     "criteria[7].limit_from", "not the id of a bound criterion"),
    ("limit-from-other-column", dict(limit=None, limit_from="damping-ratio"),
     "criteria[7].limit_from", "judges damping_ratio"),
    ("amplitude-limit-zero", dict(limit=0.0), "criteria[7].limit", "every run would exceed"),
    ("string-column", dict(column="material"), "criteria[7].column",
     "not a numeric results column"),
    ("misspelt", dict(p_max=None, pmax=0.01), "criteria[7].pmax", "did you mean 'p_max'"),
    ("bad-bound", dict(bound="above"), "criteria[7].bound", 'must be "min" or "max"'),
]


@pytest.mark.parametrize("name,changes,field,reason", BAD, ids=[b[0] for b in BAD])
def test_bad_probability_fields_are_one_line_errors_with_field_and_line(tmp_path, name,
                                                                        changes, field, reason):
    with pytest.raises(InputError) as info:
        _load(tmp_path, _with(**changes))
    error = info.value
    assert error.field == field and reason in error.reason, str(error)
    text = str(error)
    assert "\n" not in text and text.startswith(str(tmp_path / "policy.toml"))
    assert error.line is not None  # the locator found the criterion's line
    lines = (tmp_path / "policy.toml").read_text(encoding="utf-8").splitlines()
    key = field.rsplit(".", 1)[-1]
    assert lines[error.line - 1].startswith(key) or "[[criteria]]" in lines[error.line - 1]


def test_a_probability_criterion_does_not_contradict_a_bound_on_its_column(tmp_path):
    policy, _ = _load(tmp_path, _with(bound="min", limit=0.5))  # amplitude max 0.3 exists
    assert policy.criteria[-1].bound == "min"


# --------------------------------------------------------------------------- evaluation

def _rows(n: int, material: str, amplitudes, drivers=("normal",)) -> list[dict]:
    rows = []
    for i in range(n):
        driver = drivers[i % len(drivers)]
        row = failed_record(f"{material}__{driver}__base__s{i + 1:04d}",
                            {"material": material, "driver": driver,
                             "variant": "base"}, "")
        row.update(status="ok", error="", verdict="pass", amplitude_m_s2=amplitudes[i],
                   damping_ratio=0.1, dmu_dv_s_m=0.005, slip_speed_max_m_s=10.0,
                   lockup_time_s=2.0, dominant_frequency_hz=7.0, peak_clamp_load_n=5000.0)
        rows.append(row)
    return rows


def _results(rows) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=list(result_fields()))


def test_policy_evaluation_counts_the_materials_runs_and_a_failed_run(tmp_path):
    policy, _ = _load(tmp_path, _with())
    only = policy.__class__(**{**policy.__dict__, "criteria": (policy.criteria[-1],)})
    rows = _rows(300, "cand", [0.1] * 299 + [0.5]) + _rows(5, "other", [0.9] * 5)
    result = {c.id: c for c in evaluate_policy(_results(rows), only, "cand")}["p-judder"]
    assert (result.probability["x"], result.probability["n"]) == (1, 300)
    assert result.verdict == FAIL and result.runs_showing == ("cand__normal__base__s0300",)
    assert result.measured == pytest.approx(stats.beta.ppf(0.9, 2, 299))
    assert result.run_id == "cand__normal__base__s0300"
    assert result.detail == "1 of 300 runs exceed 0.3 m/s^2"
    zeta = {c.id: c for c in evaluate_policy(_results(rows), load_policy(ROBUST_POLICY),
                                             "cand")}["p-self-excited"]
    assert zeta.detail == "0 of 300 runs fall below 0"  # a unit of "1" is not printed
    rows = _rows(400, "cand", [0.1] * 400)
    rows[3].update(status="error", error="boom")
    result = {c.id: c for c in evaluate_policy(_results(rows), only, "cand")}["p-judder"]
    assert result.probability["x"] == 1 and result.probability["n_unmeasured"] == 1
    assert result.verdict == PASS  # upper(1, 400) = 0.97 % < 1 %
    assert "counted with them" in result.detail


def test_drivers_scope_the_probability(tmp_path):
    policy, _ = _load(tmp_path, _with(drivers=["slow"]))
    only = policy.__class__(**{**policy.__dict__, "criteria": (policy.criteria[-1],)})
    rows = _rows(10, "cand", [0.9] * 10, drivers=("normal", "slow"))
    rows[1]["amplitude_m_s2"] = 0.1  # a slow run
    result = {c.id: c for c in evaluate_policy(_results(rows), only, "cand")}["p-judder"]
    assert (result.probability["x"], result.probability["n"]) == (4, 5)


def test_signoff_json_entry_and_report_row(tmp_path):
    from clutch_judder.report.signoff import render_signoff_report

    policy, _ = _load(tmp_path, _with(p_max=0.9))
    directory = write_synthetic_archive(tmp_path / "arch", n_runs=3, with_failure=False)
    results = read_archive(directory).results
    material = Material(id="syn-m00", name="m", supplier="s", grade="", revision="1",
                        source="s", test_conditions="", notes="", mu_static=None,
                        speed_m_s=(0.0, 10.0), mu=(0.4, 0.41), sha256="ab" * 32)
    criteria = evaluate_policy(results, policy, "syn-m00", (0.0, 10.0))
    outcome = SignoffOutcome(overall_verdict(criteria), material, policy, tuple(criteria),
                             (), directory)
    entry = next(c for c in json.loads(outcome_json(outcome))["criteria"]
                 if c["id"] == "p-judder")
    p = entry["probability"]
    n = int((results["material"] == "syn-m00").sum())
    assert (p["n"], p["p_max"], p["confidence"]) == (n, 0.9, 0.9)
    assert entry["measured"] == pytest.approx(p["upper_bound"])
    assert entry["verdict"] == ("PASS" if p["upper_bound"] < 0.9 else "FAIL")
    assert entry["why"].startswith("P(amplitude_m_s2 > 0.3 m/s^2) <= ")
    html = render_signoff_report(directory, outcome).read_text(encoding="utf-8")
    assert 'id="criterion-p-judder"' in html
    assert f"(upper bound; {p['x']} of {n} runs outside)" in html
    assert 'id="chart-p-judder"' in html


def test_no_runs_is_json_safe_and_fails(tmp_path):
    policy, _ = _load(tmp_path, _with())
    only = policy.__class__(**{**policy.__dict__, "criteria": (policy.criteria[-1],)})
    result = {c.id: c for c in evaluate_policy(_results(_rows(3, "other", [0.1] * 3)), only,
                                               "cand")}["p-judder"]
    assert result.verdict == FAIL and result.probability["n"] == 0
    assert "needs n >= 230 runs with none exceeding it" in result.why


# --------------------------------------------------------------------------- sampled candidate

def test_in_a_robustness_campaign_the_material_under_test_runs_once_per_sample():
    from clutch_judder.campaign.expand import load_campaign
    from clutch_judder.signoff.orchestrate import prepare_signoff, resolve_material
    from tests.paths import CAMPAIGNS, MATERIALS

    campaign = load_campaign(CAMPAIGNS / "scatter.toml")
    policy = load_policy(ROBUST_POLICY)
    candidate = resolve_material("paper-mu043-p008", MATERIALS)
    prepared = prepare_signoff(candidate, campaign, policy)
    mine = [r for r in prepared.runs if r.material.id == candidate.id]
    n = campaign.robustness.samples
    assert len(mine) == n and len(prepared.runs) == 2 * n
    assert mine[0].run_id == "paper-mu043-p008__normal__base__s0001"
    theirs = {r.run_id.rsplit("__", 1)[-1]: r for r in campaign.runs}
    for run in mine:
        twin = theirs[run.run_id.rsplit("__", 1)[-1]]
        assert run.sample == twin.sample and run.driver == twin.driver
        assert run.vehicle_overrides == twin.vehicle_overrides
        scale = dict(run.sample)["material.mu_scale"]
        assert run.material.mu == pytest.approx([m * scale for m in candidate.mu], rel=1e-15)
        assert run.material.sha256 == candidate.sha256
    own = resolve_material("maucher-n0075", MATERIALS)
    assert prepare_signoff(own, campaign, policy).runs == campaign.runs  # nothing repeated


def test_the_terminal_table_shows_a_probability_as_its_bound_in_percent():
    from clutch_judder.cli.signoff import verdict_table
    from clutch_judder.signoff.evaluate import CriterionResult

    from clutch_judder.campaign.robustness import probability_requirement

    bound = probability_requirement(2, 96, 0.01, 0.9)
    row = CriterionResult(id="p-judder", title="t", measure="amplitude_m_s2", threshold="0.3",
                          unit="1", measured=bound["upper_bound"], run_id="", passed=False,
                          detail="", basis="", n_runs=96, probability=bound)
    text = verdict_table([row])
    assert "P <= 5.45 % (2 of 96)" in text and "< 1 % at 90 %" in text
