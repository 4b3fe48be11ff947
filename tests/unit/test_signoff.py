"""Sign-off policy: loader validation, criterion evaluation, material resolution, report escaping."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pandas as pd
import pytest
import tomli_w

from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import failed_record, result_fields
from clutch_judder.errors import InputError
from clutch_judder.materials.material import Material
from clutch_judder.model.friction import ValidRange
from clutch_judder.signoff.evaluate import (EXTRAPOLATION, FAIL, PASS, RUNS_COMPLETED,
                                            evaluate_policy, extrapolation_rows, overall_verdict)
from clutch_judder.signoff.orchestrate import SignoffOutcome, resolve_material, sanitise_id
from clutch_judder.signoff.policy import (check_policy_against_campaign, default_policy_path,
                                          load_policy)
from tests.fixtures_archive import write_synthetic_archive
from tests.paths import REPO

POLICY = load_policy()


# --------------------------------------------------------------------------- policy loader

def test_packaged_policy_states_a_basis_for_every_threshold():
    assert POLICY.version and POLICY.sha256 and "ISO 2631-1" in POLICY.text
    ids = [c.id for c in POLICY.criteria]
    assert ids == ["gradient-mean", "gradient-local", "damping-ratio", "critical-margin",
                   "amplitude", "amplitude-vs-flat", "peak-amplitude"]
    assert all(len(c.basis) > 20 for c in POLICY.criteria)
    peak = next(c for c in POLICY.criteria if c.id == "peak-amplitude")
    assert (peak.column, peak.bound, peak.threshold) == ("peak_amplitude_m_s2", "max", 0.15)
    assert "hasty" not in peak.drivers and "ISO 2631-1" in peak.basis
    damping = next(c for c in POLICY.criteria if c.id == "damping-ratio")
    assert (damping.column, damping.bound, damping.threshold) == ("damping_ratio", "min", 0.0)
    assert POLICY.max_beyond_table_m_s == 0.0
    assert POLICY.regression.rel == 1e-6 and "wall_time_s" in POLICY.regression.not_compared


def _doc() -> dict:
    return tomllib.loads(default_policy_path().read_text(encoding="utf-8"))


def _write(tmp_path: Path, doc: dict) -> Path:
    path = tmp_path / "policy.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


def _mutations():
    def unknown_top(d): d["extra"] = 1
    def unknown_key(d): d["criteria"][1]["thresold"] = 0.0
    def missing(d): del d["criteria"][0]["threshold"]
    def bad_bound(d): d["criteria"][2]["bound"] = "at-least"
    def bad_column(d): d["criteria"][0]["column"] = "dmu_dv"
    def string_column(d): d["criteria"][0]["column"] = "material"
    def not_number(d): d["criteria"][4]["threshold"] = "0.3"
    def contradiction(d):
        d["criteria"].append({**d["criteria"][2], "id": "damping-max", "bound": "max",
                              "threshold": -0.1})
    def duplicate(d): d["criteria"][3]["id"] = d["criteria"][2]["id"]
    def zeta(d): d["criteria"][2]["threshold"] = 1.5
    def amplitude_zero(d): d["criteria"][4]["threshold"] = 0.0
    def floor_alone(d): d["criteria"][4]["floor"] = 0.1
    def ratio_min(d): d["criteria"][5]["bound"] = "min"
    def both_lists(d): d["regression"]["exact"].append("wall_time_s")
    def floor_exact(d): d["regression"]["abs_floor"]["verdict"] = 1e-6
    def negative_beyond(d): d["extrapolation"]["max_beyond_table_m_s"] = -1.0
    def schema(d): d["schema"] = 2
    def no_criteria(d): d["criteria"] = []
    return [(f.__name__, f, field) for f, field in [
        (unknown_top, "extra"), (unknown_key, "criteria[1].thresold"),
        (missing, "criteria[0].threshold"), (bad_bound, "criteria[2].bound"),
        (bad_column, "criteria[0].column"), (string_column, "criteria[0].column"),
        (not_number, "criteria[4].threshold"), (contradiction, "criteria[7].threshold"),
        (duplicate, "criteria[3].id"), (zeta, "criteria[2].threshold"),
        (amplitude_zero, "criteria[4].threshold"), (floor_alone, "criteria[4].floor"),
        (ratio_min, "criteria[5].threshold"), (both_lists, "regression.not_compared"),
        (floor_exact, "regression.abs_floor.verdict"),
        (negative_beyond, "extrapolation.max_beyond_table_m_s"), (schema, "schema"),
        (no_criteria, "criteria")]]


@pytest.mark.parametrize("name,mutate,field", _mutations(), ids=[m[0] for m in _mutations()])
def test_policy_faults_are_one_line_input_errors_naming_the_field(tmp_path, name, mutate, field):
    doc = _doc()
    mutate(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(InputError) as info:
        load_policy(path)
    assert info.value.field == field
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path))


def test_contradiction_message_names_both_criteria(tmp_path):
    doc = _doc()
    doc["criteria"].append({**doc["criteria"][4], "id": "amp-floor", "bound": "min",
                            "threshold": 0.5, "per_driver": False})
    with pytest.raises(InputError, match=r"contradicts criteria\[4\] \('amplitude'\)"):
        load_policy(_write(tmp_path, doc))


def test_disjoint_driver_scopes_do_not_contradict(tmp_path):
    doc = _doc()
    doc["criteria"][4]["drivers"] = ["hasty"]
    doc["criteria"].append({**doc["criteria"][4], "id": "amp-min", "bound": "min",
                            "threshold": 0.5, "drivers": ["normal"]})
    assert len(load_policy(_write(tmp_path, doc)).criteria) == len(POLICY.criteria) + 1


def test_toml_syntax_error_and_missing_file(tmp_path):
    bad = tmp_path / "p.toml"
    bad.write_text("schema = = 1\n", encoding="utf-8")
    with pytest.raises(InputError, match="TOML syntax error"):
        load_policy(bad)
    with pytest.raises(InputError, match="file not found"):
        load_policy(tmp_path / "absent.toml")


def test_toml_error_line_of_an_unknown_criterion_key(tmp_path):
    text = default_policy_path().read_text(encoding="utf-8").replace(
        'id = "damping-ratio"', 'id = "damping-ratio"\nlimit = 0.0', 1)
    path = tmp_path / "p.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_policy(path)
    assert info.value.field == "criteria[2].limit"
    assert text.splitlines()[info.value.line - 1] == "limit = 0.0"


# --------------------------------------------------------------------------- evaluation

def _row(material: str, driver: str, variant: str, **scores) -> dict:
    base = {"dmu_dv_s_m": 0.008, "dmu_dv_min_s_m": 0.008, "critical_dmu_dv_s_m": -0.001,
            "critical_margin_s_m": 0.009, "damping_ratio": 0.2, "amplitude_m_s2": 0.1,
            "peak_amplitude_m_s2": 0.1, "slip_speed_max_m_s": 16.9, "lockup_time_s": 3.7}
    row = failed_record(f"{material}__{driver}__{variant}",
                        {"material": material, "driver": driver, "variant": variant},
                        "")
    row.update(status="ok", error="", verdict="pass", **{**base, **scores})
    return row


def _results(*rows: dict) -> pd.DataFrame:
    return pd.DataFrame(list(rows), columns=list(result_fields()))


FLAT = "paper-mu043-flat"


def _reference_rows(amplitude: float = 0.1) -> list[dict]:
    return [_row(FLAT, d, v, dmu_dv_s_m=0.0, dmu_dv_min_s_m=0.0, amplitude_m_s2=amplitude)
            for d in ("normal", "hasty") for v in ("c1", "c2")]


def _by_id(results: list) -> dict:
    return {r.id: r for r in results}


def test_a_judder_burst_fails_the_peak_criterion_but_not_on_the_hasty_driver():
    """A forced-judder burst (band-passed peak 0.17 m/s^2, envelope mean 0.05: p008 with
    0.1 mm runout) fails "peak-amplitude" on the normal driver; the same peak from a hasty
    release's contact jolt is not judged by it."""
    burst = [_row("m", "normal", v, amplitude_m_s2=0.05, peak_amplitude_m_s2=0.17)
             for v in ("c1", "c2")]
    jolt = [_row("m", "hasty", v, amplitude_m_s2=0.08, peak_amplitude_m_s2=0.25)
            for v in ("c1", "c2")]
    peak = _by_id(evaluate_policy(_results(*burst, *_reference_rows()), POLICY, "m"))
    assert peak["peak-amplitude"].verdict == FAIL
    assert peak["amplitude[normal]"].verdict == PASS           # the envelope mean passes it
    jolted = _by_id(evaluate_policy(_results(*jolt, *_reference_rows(),
                                             *[_row("m", "normal", v) for v in ("c1", "c2")]),
                                    POLICY, "m"))
    assert jolted["peak-amplitude"].verdict == PASS
    assert jolted["peak-amplitude"].n_runs == 2                # the normal driver's runs only


def test_a_good_material_passes_every_criterion():
    rows = [_row("m", d, v, amplitude_m_s2=0.08) for d in ("normal", "hasty") for v in ("c1", "c2")]
    out = evaluate_policy(_results(*rows, *_reference_rows()), POLICY, "m", (0.0, 40.0))
    assert [r.verdict for r in out] == [PASS] * len(out)
    assert overall_verdict(out) == PASS
    ids = [r.id for r in out]
    assert ids[0] == RUNS_COMPLETED and ids[-1] == EXTRAPOLATION
    assert "amplitude[hasty]" in ids and "amplitude-vs-flat[normal]" in ids
    assert _by_id(out)["amplitude-vs-flat[normal]"].measured == pytest.approx(0.8)


def test_worst_run_and_value_are_reported_for_a_failing_clamp_load():
    rows = [_row("m", "normal", "c1", damping_ratio=0.05),
            _row("m", "normal", "c2", damping_ratio=-0.02, critical_margin_s_m=-0.0004)]
    out = _by_id(evaluate_policy(_results(*rows, *_reference_rows()), POLICY, "m"))
    damping = out["damping-ratio"]
    assert damping.verdict == FAIL and damping.measured == -0.02
    assert damping.run_id == "m__normal__c2" and damping.detail.startswith("1 of 2")
    assert out["critical-margin"].verdict == FAIL
    assert out["gradient-mean"].verdict == PASS
    assert EXTRAPOLATION not in out  # no table range given


def test_local_gradient_is_judged_against_the_runs_critical_gradient():
    rows = [_row("m", "normal", "c1", dmu_dv_min_s_m=-0.0005, critical_dmu_dv_s_m=-0.001),
            _row("m", "normal", "c2", dmu_dv_min_s_m=-0.0015, critical_dmu_dv_s_m=-0.001)]
    out = _by_id(evaluate_policy(_results(*rows), POLICY, "m"))
    local = out["gradient-local"]
    assert local.verdict == FAIL and local.run_id == "m__normal__c2"
    assert local.measured == pytest.approx(-0.0005)


def test_amplitude_is_judged_per_driver():
    rows = [_row("m", "normal", "c1", amplitude_m_s2=0.05),
            _row("m", "hasty", "c1", amplitude_m_s2=0.45)]
    out = _by_id(evaluate_policy(_results(*rows, *_reference_rows(0.4)), POLICY, "m"))
    assert out["amplitude[normal]"].verdict == PASS
    assert out["amplitude[hasty]"].verdict == FAIL and out["amplitude[hasty]"].measured == 0.45
    assert out["amplitude-vs-flat[hasty]"].measured == pytest.approx(0.45 / 0.4)
    assert out["amplitude-vs-flat[hasty]"].verdict == PASS  # 1.125 <= 1.2


def test_ratio_to_the_flat_lining_fails_above_the_floor_and_exempts_below_it():
    loud = _results(_row("m", "normal", "c1", amplitude_m_s2=0.09), *_reference_rows(0.03))
    quiet = _results(_row("m", "normal", "c1", amplitude_m_s2=0.04), *_reference_rows(0.01))
    ratio = _by_id(evaluate_policy(loud, POLICY, "m"))["amplitude-vs-flat[normal]"]
    assert ratio.verdict == FAIL and ratio.measured == pytest.approx(3.0)
    exempt = _by_id(evaluate_policy(quiet, POLICY, "m"))["amplitude-vs-flat[normal]"]
    assert exempt.verdict == PASS and exempt.measured == pytest.approx(4.0)
    assert "floor" in exempt.detail


def test_missing_reference_run_makes_the_ratio_not_measurable():
    results = _results(_row("m", "slow", "c1", amplitude_m_s2=0.2), *_reference_rows())
    ratio = _by_id(evaluate_policy(results, POLICY, "m"))["amplitude-vs-flat[slow]"]
    assert ratio.verdict == FAIL and math.isnan(ratio.measured) and "NaN" in ratio.detail


def test_nan_measure_and_failed_run_fail_on_missing_evidence():
    failed = failed_record("m__hasty__c1", {"material": "m", "driver": "hasty",
                                            "variant": "c1"}, "SimulationError: boom")
    rows = [_row("m", "normal", "c1", damping_ratio=math.nan), failed]
    out = _by_id(evaluate_policy(_results(*rows, *_reference_rows()), POLICY, "m"))
    assert out[RUNS_COMPLETED].verdict == FAIL and "boom" in out[RUNS_COMPLETED].detail
    assert out[RUNS_COMPLETED].run_id == "m__hasty__c1"
    assert out["damping-ratio"].verdict == FAIL and "not measurable" in out["damping-ratio"].detail
    assert out["amplitude[hasty]"].verdict == FAIL  # no ok run of that driver
    assert "no run" in out["amplitude[hasty]"].detail


def test_extrapolation_beyond_the_table_fails_and_is_listed():
    rows = [_row("m", "normal", "c1", slip_speed_max_m_s=16.0),
            _row("m", "normal", "c2", slip_speed_max_m_s=9.0)]
    results = _results(*rows)
    out = _by_id(evaluate_policy(results, POLICY, "m", (0.0, 10.0)))
    assert out[EXTRAPOLATION].verdict == FAIL and out[EXTRAPOLATION].measured == pytest.approx(6.0)
    listed = extrapolation_rows(results, "m", (0.0, 10.0))
    assert [r["run_id"] for r in listed] == ["m__normal__c1"]
    assert "mu held at mu(10)" in listed[0]["how"]
    low = extrapolation_rows(results, "m", (0.5, 20.0))  # locked runs slip down to 0
    assert len(low) == 2 and "0-0.5 m/s" in low[0]["how"]


def test_temperature_and_pressure_beyond_a_surface_fail_and_are_listed():
    rows = [_row("m", "normal", "c1", temperature_beyond_data_c=70.0,
                 pressure_beyond_data_mpa=0.0),
            _row("m", "normal", "c2", temperature_beyond_data_c=0.0,
                 pressure_beyond_data_mpa=0.0)]
    results = _results(*rows)
    surface = ValidRange((0.0, 20.0), (20.0, 350.0), (0.05, 1.0))
    out = _by_id(evaluate_policy(results, POLICY, "m", (0.0, 20.0), valid_range=surface))
    assert out["extrapolation-temperature"].verdict == FAIL
    assert out["extrapolation-temperature"].measured == 70.0
    assert out["extrapolation-temperature"].run_id == "m__normal__c1"
    assert out["extrapolation-pressure"].verdict == PASS
    listed = extrapolation_rows(results, "m", (0.0, 20.0))
    assert [r["run_id"] for r in listed] == ["m__normal__c1"]
    assert "interface temperature 70 C beyond the measured range" in listed[0]["how"]
    # a mu(v) law has no condition axes: no such criteria, whatever the columns hold
    plain = _by_id(evaluate_policy(results, POLICY, "m", (0.0, 20.0),
                                   valid_range=ValidRange((0.0, 20.0))))
    assert not any(key.startswith("extrapolation-") for key in plain)


def test_evaluation_is_pure():
    results = _results(_row("m", "normal", "c1"), *_reference_rows())
    before = results.copy()
    first = evaluate_policy(results, POLICY, "m", (0.0, 40.0))
    assert evaluate_policy(results, POLICY, "m", (0.0, 40.0)) == first
    pd.testing.assert_frame_equal(results, before)


# --------------------------------------------------------------------------- the material

def test_sanitise_id_from_a_supplier_file_stem():
    assert sanitise_id("ACME Lining #7 (rev B)") == "acme-lining-7-rev-b"
    assert "__" not in sanitise_id("a__b")
    with pytest.raises(InputError):
        sanitise_id("###")


def test_resolve_material_by_id_toml_and_csv(tmp_path):
    by_id = resolve_material("paper-mu043-p008", REPO / "materials")
    assert by_id.id == "paper-mu043-p008" and by_id.sha256
    by_file = resolve_material(str(REPO / "materials" / "maucher-n0075.toml"), tmp_path)
    assert by_file.id == "maucher-n0075"
    csv = tmp_path / "Supplier X.csv"
    csv.write_text("v,mu\n0,0.40\n2,0.41\n6,0.405\n", encoding="utf-8")
    imported = resolve_material(str(csv), tmp_path, supplier="X GmbH", kind="exact")
    assert (imported.id, imported.supplier, imported.speed_m_s[-1]) == ("supplier-x", "X GmbH", 6.0)
    with pytest.raises(InputError, match="not a material id"):
        resolve_material("no-such-lining", REPO / "materials")


def test_policy_reference_must_be_in_the_campaign():
    from clutch_judder.campaign.expand import load_campaign

    campaign = load_campaign(REPO / "campaigns" / "signoff.toml")
    check_policy_against_campaign(POLICY, campaign)  # the shipped pair agrees
    regression_like = load_campaign(REPO / "tests" / "data" / "signoff-quick.toml")
    check_policy_against_campaign(POLICY, regression_like)
    import dataclasses
    no_flat = dataclasses.replace(campaign, materials=tuple(
        m for m in campaign.materials if m.id != FLAT))
    with pytest.raises(InputError, match="reference material 'paper-mu043-flat'"):
        check_policy_against_campaign(POLICY, no_flat)
    # "peak-amplitude" is limited to normal, slow and dwell: signoff-quick has only normal;
    # a campaign with none of them is an error naming the criterion
    only_hasty = dataclasses.replace(campaign, drivers={"hasty": campaign.drivers["hasty"]})
    with pytest.raises(InputError, match="none of the drivers") as info:
        check_policy_against_campaign(POLICY, only_hasty)
    assert info.value.field == f"criteria[{[c.id for c in POLICY.criteria].index('peak-amplitude')}].drivers"


# --------------------------------------------------------------------------- report

def test_report_escapes_supplier_text_and_shows_verdict_and_policy(tmp_path):
    from clutch_judder.report.signoff import render_signoff_report

    directory = write_synthetic_archive(tmp_path / "arch", n_runs=3, with_failure=False,
                                        material_name="<b>bold</b> lining")
    results = read_archive(directory).results
    material = Material(id="syn-m00", name="<i>x</i>", supplier="<script>alert(1)</script>",
                        grade="", revision="7", source="s", test_conditions="", notes="",
                        mu_static=None, speed_m_s=(0.0, 10.0), mu=(0.4, 0.41), sha256="ab" * 32)
    criteria = evaluate_policy(results, POLICY, "syn-m00", (0.0, 10.0))
    outcome = SignoffOutcome(overall_verdict(criteria), material, POLICY, tuple(criteria),
                             tuple(extrapolation_rows(results, "syn-m00", (0.0, 10.0))),
                             directory)
    html = render_signoff_report(directory, outcome).read_text(encoding="utf-8")
    assert "<script>alert" not in html and "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "<i>x</i>" not in html and "<b>bold" not in html
    assert 'id="verdict" class="banner FAIL"' in html
    assert "ISO 2631-1" in html and "ab" * 32 in html
    assert html.count("data:image/png;base64,") >= 4
    assert "http://" not in html and "https://" not in html
    # issue 18: the stability sentence of the least stable run (escaped like any text)
    assert '<section id="stability">' in html
    assert "least stable run <code>syn-m00" in html and "&lt;of run" in html


# --------------------------------------------------------------------------- gradients on the curve

RIG = REPO / "tests" / "data" / "rig"


def _one_run(material_id: str, critical_s_m: float = -0.0009) -> pd.DataFrame:
    """A results table with one ok run of the material reaching 15 m/s (the columns the
    gradient criteria read)."""
    return pd.DataFrame([{"run_id": f"{material_id}__normal__base", "material": material_id,
                          "status": "ok", "error": "", "driver": "normal", "variant": "base",
                          "slip_speed_max_m_s": 15.0, "critical_dmu_dv_s_m": critical_s_m,
                          "peak_clamp_load_n": 3300.0, "dmu_dv_min_s_m": math.nan,
                          "dmu_dv_s_m": math.nan}])


def _gradient_policy(criterion_id: str):
    from dataclasses import replace
    return replace(POLICY, criteria=tuple(c for c in POLICY.criteria if c.id == criterion_id))


def test_one_noisy_pair_fails_the_raw_table_but_not_the_measured_curve():
    """Issue 11: the rising lining's raw table has a PCHIP slope of about -0.1 s/m between
    its noisy pair of points and fails gradient-local; judged on its smoothed curve with the
    scatter's band, it is not failed."""
    from clutch_judder.materials.supplier_csv import import_csv
    from clutch_judder.signoff.evaluate import evaluate_policy

    policy = _gradient_policy("gradient-local")
    verdicts = {}
    for kind in ("exact", "measured"):
        material = import_csv(RIG / "good-lining.csv", "good", "Good", kind=kind)
        result = evaluate_policy(_one_run("good"), policy, "good",
                                 curve=material.smoothed())[1]
        verdicts[kind] = result
    exact, measured = verdicts["exact"], verdicts["measured"]
    assert not exact.passed and exact.classification == "negative beyond noise"
    assert exact.gradient["worst_slope_s_m"] < -0.05
    assert exact.gradient["worst_speed_m_s"] < 0.1       # the dip is where the noisy pair is
    assert measured.passed and measured.classification in ("holds", "within noise")


def test_a_falling_lining_fails_beyond_noise_and_the_sentence_gives_range_limit_and_load():
    from clutch_judder.materials.supplier_csv import import_csv
    from clutch_judder.signoff.evaluate import evaluate_policy

    material = import_csv(RIG / "negative-lining.csv", "neg", "Neg")
    result = evaluate_policy(_one_run("neg"), _gradient_policy("gradient-local"), "neg",
                             curve=material.smoothed())[1]
    g = result.gradient
    assert not result.passed and result.runs_showing == ("neg__normal__base",)
    assert g["slope_bound_s_m"] < g["limit_s_m"] == pytest.approx(-0.0009)
    lo, hi = g["interval_m_s"]
    assert lo <= g["worst_speed_m_s"] <= hi and g["mu_rise_needed"] > 0
    assert f"between {lo:.2g} and {hi:.2g} m/s" in result.why
    assert "self-excited below -0.0009 s/m at 3,300 N" in result.why


def test_the_mean_gradient_within_noise_passes_and_reports_its_margin():
    """A flat measured lining: its mean slope is within the noise of 0 either way; if it
    is below 0 it is 'within noise' (passes, margin stated), never failed beyond noise."""
    from clutch_judder.materials.smoothing import smooth_curve
    from clutch_judder.signoff.evaluate import evaluate_policy

    import numpy as np

    rng = np.random.default_rng(5)
    speeds = [0.0, 0.5, 1, 2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 18, 20]
    mu = 0.4 + rng.normal(0.0, 0.002, len(speeds))
    curve = smooth_curve(speeds, mu)
    result = evaluate_policy(_one_run("flat"), _gradient_policy("gradient-mean"), "flat",
                             curve=curve)[1]
    assert result.classification in ("holds", "within noise")
    assert result.passed
    if result.classification == "within noise":
        assert "within the measurement noise" in result.why
        assert f"{-result.gradient['margin_s_m']:.4f} s/m below" in result.why


def test_curve_gradient_must_name_its_column(tmp_path):
    doc = tomllib.loads(default_policy_path().read_text(encoding="utf-8"))
    doc["criteria"][0]["curve_gradient"] = "local"         # gradient-mean reads dmu_dv_s_m
    with pytest.raises(InputError) as info:
        load_policy(_write(tmp_path, doc))
    assert info.value.field == "criteria[0].curve_gradient"
    assert "dmu_dv_min_s_m" in info.value.reason


# --------------------------------------------------------------------------- gradients at the conditions visited

# A mu(v, T) lining (issue 18): rising at 20 degC (the node the old judgement read) and
# falling at -0.004 s/m at 200 degC; mu linear in T between.
SURFACE_SPEEDS = (0.0, 5.0, 10.0, 20.0)
COLD_RISING = tuple(0.38 + 0.002 * v for v in SURFACE_SPEEDS)
HOT_FALLING = tuple(0.42 - 0.004 * v for v in SURFACE_SPEEDS)


def _surface():
    from clutch_judder.model.friction_surface import FrictionSurface
    return FrictionSurface(SURFACE_SPEEDS, (20.0, 200.0), (), (COLD_RISING, HOT_FALLING))


def _run_at(material_id: str, coldest_c: float, hottest_c: float) -> pd.DataFrame:
    """``_one_run`` with the window conditions visited_conditions reads."""
    return _one_run(material_id).assign(interface_temperature_min_c=coldest_c,
                                        interface_temperature_max_c=hottest_c,
                                        contact_pressure_max_mpa=0.3, min_clamp_load_n=0.0)


def test_a_surface_is_judged_at_the_temperatures_its_runs_visited():
    """Only a run that got hot is judged on the hot, falling part of the table; the worst
    condition is named (old: the cold node alone, a PASS for both runs)."""
    from clutch_judder.materials.smoothing import exact_curve

    policy = _gradient_policy("gradient-local")
    law, cold_node = _surface(), exact_curve(SURFACE_SPEEDS, COLD_RISING)
    stayed_cold = evaluate_policy(_run_at("s", 20.0, 40.0), policy, "s", curve=cold_node,
                                  law=law)[1]
    assert stayed_cold.passed
    got_hot = evaluate_policy(_run_at("s", 20.0, 180.0), policy, "s", curve=cold_node,
                              law=law)[1]
    g = got_hot.gradient
    assert not got_hot.passed and g["temperature_c"] == 180.0
    # at 180 degC the table is 8/9 of the way to the hot node: slope 2/18 0.002 - 16/18 0.004
    assert g["worst_slope_s_m"] == pytest.approx((2 * 0.002 - 16 * 0.004) / 18, rel=1e-6)
    assert "Worst condition: mu(v) at 180 degC" in got_hot.why
    assert evaluate_policy(_run_at("s", 20.0, 180.0), policy, "s", curve=cold_node)[1].passed


def test_a_surface_never_visited_cold_is_not_judged_on_its_cold_node():
    from clutch_judder.model.friction_surface import FrictionSurface
    from clutch_judder.materials.smoothing import exact_curve

    law = FrictionSurface(SURFACE_SPEEDS, (20.0, 200.0), (), (HOT_FALLING, COLD_RISING))
    result = evaluate_policy(_run_at("s", 190.0, 200.0), _gradient_policy("gradient-mean"),
                             "s", curve=exact_curve(SURFACE_SPEEDS, HOT_FALLING), law=law)[1]
    assert result.passed and result.gradient["temperature_c"] == 190.0
