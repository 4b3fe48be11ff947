"""Full tables sortable or downloadable, conditions side by side (issue 20 item 2/3):
``runs.csv`` beside the report, the inline header-click sort, and the robustness
conditions as one column each with the interval figure."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pandas as pd
import pytest

from clutch_judder.archive.reader import read_archive
from clutch_judder.campaign import robustness
from clutch_judder.report import render
from clutch_judder.report.render import (RUNS_CSV_NAME, SUMMARY_COLUMNS, render_campaign_report,
                                         runs_csv_text)
from clutch_judder.report.robustness import robustness_context
from tests.fixtures_archive import write_synthetic_archive
from tests.unit.test_report_series import _archive_with

EVIL = "<script>alert(1)</script>"


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    directory = write_synthetic_archive(tmp_path_factory.mktemp("tables") / "archive",
                                        n_runs=30, with_failure=True, material_name=EVIL,
                                        failure_reason=f"died {EVIL}, \"badly\"")
    html = render_campaign_report(directory, jobs=1).read_text(encoding="utf-8")
    return directory, html


def test_runs_csv_has_every_run_with_the_archives_verdicts(rendered):
    directory, html = rendered
    results = pd.read_parquet(directory / "results.parquet")
    with open(directory / RUNS_CSV_NAME, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["run_id"] for r in rows] == list(results["run_id"])
    expected = [v if isinstance(v, str) else "" for v in results["verdict"]]
    assert [r["verdict"] for r in rows] == expected
    assert [r["status"] for r in rows] == list(results["status"])
    assert set(rows[0]) >= {"material", "driver", "variant", "fail_reason", "judder_kind",
                            *(col for _, col, _ in SUMMARY_COLUMNS)}
    # scores as the archive holds them (full precision, the units in their names)
    ok = results["status"] == "ok"
    for row, amplitude in zip([r for r, k in zip(rows, ok) if k], results.loc[ok, "amplitude_m_s2"]):
        assert float(row["amplitude_m_s2"]) == amplitude
    # user text is plain data here (escaped only in the HTML)
    assert rows[0]["material_name"].startswith(EVIL)
    assert rows[-1]["status"] != "ok" and rows[-1]["fail_reason"] == f"died {EVIL}, \"badly\""
    assert rows[-1]["amplitude_m_s2"] == ""
    assert EVIL not in html
    assert f'<a href="{RUNS_CSV_NAME}" download>all 30 runs as CSV</a>' in html
    assert [p.name for p in directory.iterdir() if p.name.endswith(".tmp")] == []


def test_a_run_id_with_a_comma_and_quotes_round_trips():
    row = {"run_id": 'odd, "quoted" id', "material": "m", "material_name": "a\nb",
           "driver": "d", "variant": "v", "status": "ok", "verdict": "pass",
           "fail_reason": None, "judder_kind": "none", "amplitude_m_s2": 0.1 + 0.2,
           "lockup_time_s": math.nan}
    back = next(csv.DictReader(io.StringIO(runs_csv_text([row], []))))
    assert back["run_id"] == 'odd, "quoted" id' and back["material_name"] == "a\nb"
    assert float(back["amplitude_m_s2"]) == 0.1 + 0.2 and back["lockup_time_s"] == ""
    assert back["fail_reason"] == "" and back["dominant_frequency_hz"] == ""


def test_the_run_tables_carry_the_sort_hook_and_the_script(rendered):
    _, html = rendered
    assert html.count('<script id="table-sort">') == 1 and "<script src" not in html
    for table in ("summary-worst-table", "summary-table"):
        assert f'<table id="{table}" class="sortable">' in html
    n_headers = 4 + len(SUMMARY_COLUMNS) + 3
    assert html.count('<th data-sort="num">') == 2 * len(SUMMARY_COLUMNS)
    assert html.count("<th data-sort=") == 2 * n_headers
    assert "parseFloat" in html and "table.sortable th[data-sort]" in html


def test_robustness_conditions_side_by_side_hold_robustness_jsons_numbers(tmp_path):
    """Three conditions, one column each; the counts add up to robustness.json's x of n
    (written by ``robustness.write_outputs`` from the same results), each column's
    interval is Clopper-Pearson of its own count, its worst the largest metric value."""
    amplitudes = [0.1, 0.5, 0.5, 0.1, 0.1, 0.4]
    variants = ["cold", "warm", "hot"] * 2

    def three_variants(results):
        return results.assign(variant=variants, material="syn-m00", driver="normal",
                              amplitude_m_s2=amplitudes)
    directory, archive = _archive_with(tmp_path, three_variants)
    ids = list(archive.results["run_id"])
    samples = pd.DataFrame({"run_id": ids, "sample": [f"s{i:04d}" for i in range(6)],
                            "driver.throttle": np.linspace(0.1, 0.2, 6)})
    settings = robustness.RobustnessSettings(6, 1, "sobol", 0.9, "amplitude_m_s2", 0.3, (),
                                             p_max=0.2)
    robustness.write_outputs(directory, settings, samples, archive.results)
    content = json.loads((directory / robustness.JSON_NAME).read_text(encoding="utf-8"))
    table = robustness_context(directory, archive.results)["conditions"]
    assert table["conditions"] == ["cold", "warm", "hot"]   # planned order
    cells = {name: row for name, row, _ in table["rows"]}
    assert all(len(v) == 3 for v in cells.values())
    counts = [tuple(map(int, c.split(" of "))) for c in cells["runs exceeding"]]
    assert counts == [(0, 2), (1, 2), (2, 2)]
    assert sum(x for x, _ in counts) == content["x"] and sum(n for _, n in counts) == content["n"]
    for (x, n), interval in zip(counts, cells["90 % interval"]):
        low, high = robustness.clopper_pearson(x, n, content["confidence"])
        assert interval == f"[{100 * low:.2f} %, {100 * high:.2f} %]"
    assert cells["worst amplitude_m_s2 [m/s²]"] == ["0.100", "0.500", "0.500"]
    html = render.render_html(render.build_context(archive, jobs=1))
    assert '<table id="robustness-side-by-side">' in html
    assert '<th scope="col">cold</th><th scope="col">warm</th><th scope="col">hot</th>' in html
    assert "Clopper-Pearson interval; dotted: the requirement p_max" in html


def test_a_single_condition_has_no_side_by_side_table(tmp_path):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=4, with_failure=False)
    results = read_archive(directory).results
    samples = pd.DataFrame({"run_id": results["run_id"], "sample": ["s0", "s1", "s2", "s3"],
                            "driver.throttle": [0.1, 0.2, 0.3, 0.4]})
    settings = robustness.RobustnessSettings(4, 1, "sobol", 0.9, "amplitude_m_s2", 0.25, ())
    robustness.write_outputs(directory, settings, samples, results)
    context = robustness_context(directory, results.assign(variant="base", driver="d",
                                                           material="m"))
    assert context["conditions"] is None
