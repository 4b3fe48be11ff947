"""Regression comparison: tolerances, exact columns, missing runs, baseline round trip."""

from __future__ import annotations

import hashlib
import math

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from clutch_judder.archive.files import atomic_write_parquet
from clutch_judder.archive.schema import failed_record, result_fields
from clutch_judder.cli.regress import changes_table
from clutch_judder.errors import InputError
from clutch_judder.signoff.policy import load_policy
from clutch_judder.signoff.regress import (TOLERANCES_KEY, compare_results, read_baseline,
                                           summary_by_material, write_baseline)
from tests.paths import BASELINE, REPO

TOL = load_policy().regression


def _row(material: str, driver: str = "normal", **scores) -> dict:
    row = failed_record(f"{material}__{driver}__base",
                        {"material": material, "driver": driver, "variant": "base"}, "")
    row.update(status="ok", error="", verdict="pass", amplitude_m_s2=0.1, damping_ratio=0.2,
               dmu_dv_s_m=0.0, growth_rate_1_s=-2.0, n_steps=100, n_rhs=900, n_events=3,
               wall_time_s=3.0, lockup_time_s=3.7)
    row.update(scores)
    return row


def _table(*rows: dict) -> pd.DataFrame:
    return pd.DataFrame(list(rows), columns=list(result_fields()))


BASE = _table(_row("a"), _row("b"), _row("b", "hasty"))


def _changed(**scores) -> pd.DataFrame:
    return _table(_row("a", **scores), _row("b"), _row("b", "hasty"))


def test_identical_results_hold():
    assert compare_results(BASE.copy(), BASE, TOL) == []


def test_relative_tolerance_separates_last_digit_noise_from_a_regression():
    within = compare_results(_changed(amplitude_m_s2=0.1 * (1 + 5e-7)), BASE, TOL)
    assert [(c.column, c.kind, c.regressed) for c in within] == [("amplitude_m_s2", "moved", False)]
    beyond = compare_results(_changed(amplitude_m_s2=0.1 * (1 + 2e-6)), BASE, TOL)
    assert beyond[0].regressed and beyond[0].delta == pytest.approx(2e-7)
    assert "1e-06" in beyond[0].tolerance


def test_absolute_floor_covers_scores_at_zero():
    assert not compare_results(_changed(dmu_dv_s_m=5e-9), BASE, TOL)[0].regressed
    assert compare_results(_changed(dmu_dv_s_m=5e-8), BASE, TOL)[0].regressed


def test_nan_equals_nan_but_not_a_number():
    nan_base = _changed(lockup_time_s=math.nan)
    assert compare_results(nan_base.copy(), nan_base, TOL) == []
    change = compare_results(BASE, nan_base, TOL)
    assert [c.column for c in change] == ["lockup_time_s"] and change[0].regressed


def test_status_verdict_and_event_count_compare_exactly():
    moved = compare_results(_changed(verdict="fail", n_events=4), BASE, TOL)
    assert {(c.column, c.kind, c.regressed) for c in moved} == {
        ("verdict", "changed", True), ("n_events", "changed", True)}
    failed = BASE.copy()
    failed.loc[0, "status"] = "failed"
    assert any(c.column == "status" and c.regressed for c in compare_results(failed, BASE, TOL))


def test_wall_time_and_solver_counts_are_not_compared():
    assert compare_results(_changed(wall_time_s=99.0, n_steps=7, n_rhs=8), BASE, TOL) == []


def test_missing_and_new_runs_are_regressions():
    changes = compare_results(_table(_row("a"), _row("b"), _row("c")), BASE, TOL)
    assert {(c.run_id, c.kind) for c in changes} == {("b__hasty__base", "missing"),
                                                     ("c__normal__base", "new")}
    assert all(c.regressed for c in changes)


def test_table_and_material_summary_name_what_moved():
    changes = compare_results(_changed(amplitude_m_s2=0.2, damping_ratio=0.3), BASE, TOL)
    text = changes_table(changes)
    assert "a__normal__base" in text and "REGRESSED" in text and "amplitude_m_s2" in text
    assert summary_by_material(changes, BASE) == {"a": 2}


def test_baseline_round_trip_keeps_provenance_and_tolerances(tmp_path):
    path = write_baseline(BASE, tmp_path / "b.parquet", {"tool_version": "x"}, TOL)
    back = read_baseline(path)
    assert back.tolerances == TOL and back.provenance["tool_version"] == "x"
    assert back.results["wall_time_s"].isna().all()  # not deterministic: not stored
    assert compare_results(BASE, back.results, back.tolerances) == []


def test_update_reads_a_baseline_written_before_a_column_existed(tmp_path):
    """``regress --update`` after a new results column: the old baseline is read without it,
    its other columns are compared, and the new column is named, not a difference."""
    older = BASE.drop(columns=["judder_kind"])
    path = tmp_path / "old.parquet"
    atomic_write_parquet(pa.Table.from_pandas(older, preserve_index=False), path,
                         {TOLERANCES_KEY: TOL.to_dict()})
    with pytest.raises(InputError, match=r"lacks columns \['judder_kind'\]"):
        read_baseline(path)
    old = read_baseline(path, require_all_columns=False)
    assert compare_results(BASE, old.results, TOL) == []
    moved = compare_results(_changed(amplitude_m_s2=0.2), old.results, TOL)
    assert [(c.run_id, c.column) for c in moved] == [("a__normal__base", "amplitude_m_s2")]


def test_bad_baselines_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="baseline not found"):
        read_baseline(tmp_path / "none.parquet")
    plain = tmp_path / "plain.parquet"
    pq.write_table(pa.table({"run_id": ["x"]}), plain)
    with pytest.raises(InputError, match="not a baseline"):
        read_baseline(plain)
    lacking = tmp_path / "lacking.parquet"
    atomic_write_parquet(pa.table({"run_id": ["x"]}), lacking,
                         {TOLERANCES_KEY: TOL.to_dict()})
    with pytest.raises(InputError, match="lacks columns"):
        read_baseline(lacking)
    no_tol = tmp_path / "no_tol.parquet"
    atomic_write_parquet(BASE, no_tol, {"tool_version": "x"})
    with pytest.raises(InputError, match="tolerances"):
        read_baseline(no_tol)


def test_committed_baseline_was_made_by_the_tool_from_the_regression_campaign():
    baseline = read_baseline(BASELINE)
    prov = baseline.provenance
    campaign = REPO / "campaigns" / "regression.toml"
    assert prov["campaign"] == "regression"
    assert prov["campaign_sha256"] == hashlib.sha256(campaign.read_bytes()).hexdigest()
    assert prov["tool_version"] and "git_revision" in prov and prov["vehicle_sha256"]
    materials = {"paper-mu043-flat", "paper-mu043-p008", "paper-mu043-n008", "maucher-n0075",
                 "stribeck-organic", "lowspeed-negative"}
    assert set(prov["material_sha256"]) == materials
    for material, digest in prov["material_sha256"].items():
        data = (REPO / "materials" / f"{material}.toml").read_bytes()
        assert hashlib.sha256(data).hexdigest() == digest
    assert len(baseline.results) <= 8 and (baseline.results["status"] == "ok").all()
    assert baseline.tolerances == TOL


def test_a_directory_given_as_the_baseline_is_refused(tmp_path):
    with pytest.raises(InputError, match="not a regular file"):
        read_baseline(tmp_path)


def test_the_readme_states_exactly_what_is_compared():
    """README "Regression in your CI" item 4 lists the policy's exact and not-compared
    columns, no more and no fewer (n_events was compared exactly while the README said
    solver counts are not)."""
    import re

    text = (REPO / "README.md").read_text(encoding="utf-8")
    item = text[text.index("4. Tolerances:"):text.index("5. The output leads")]
    exact, _, rest = item.partition("Compared exactly:")[2].partition("Not compared:")
    assert set(re.findall(r"`(\w+)`", exact)) == set(TOL.exact)
    assert set(re.findall(r"`(\w+)`", rest)) - {"status", "verdict"} == set(TOL.not_compared)


def test_the_cause_leads_material_before_code_with_short_hashes():
    from clutch_judder.signoff.regress import causes, short

    old = {"material_sha256": {"m": "a" * 64, "n": "c" * 64}, "vehicle_sha256": "v" * 64,
           "git_revision": "1" * 40}
    new = {**old, "material_sha256": {"m": "b" * 64, "n": "c" * 64},
           "git_revision": "2" * 40 + "-dirty"}
    assert causes(old, new) == [f"material m: file changed (sha256 {'a' * 12} -> {'b' * 12})",
                                f"code: git revision {'1' * 12} -> {'2' * 12}-dirty"]
    assert causes(old, old) == []
    assert short("abc") == "abc" and short(None) == ""


def test_per_run_the_verdict_change_and_the_largest_relative_change():
    from clutch_judder.cli.regress import runs_table
    from clutch_judder.signoff.regress import run_changes

    changes = compare_results(_changed(amplitude_m_s2=0.2, damping_ratio=0.21, verdict="fail"),
                              BASE, TOL)
    (entry,) = run_changes(changes)
    assert entry["verdict"] == "pass -> fail" and entry["column"] == "amplitude_m_s2"
    assert entry["relative"] == pytest.approx(1.0) and entry["regressed"] == 3
    line = runs_table(changes).splitlines()[1]
    assert line.split()[:4] == ["a__normal__base", "pass", "->", "fail"]
    assert "amplitude_m_s2 1.00e+00" in line
