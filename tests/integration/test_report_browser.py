"""The rendered report in a real browser: every image decodes and the summary table is there.

Opens a copy of the report with a tiny probe script (the report's own only script is its
inline table sort) in headless Chromium; the probe writes the counts into the document title, which ``--dump-dom``
prints. Skipped when Chromium is missing, unless the CI environment variable is set.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from clutch_judder.report.render import render_campaign_report
from tests.fixtures_archive import write_synthetic_archive

pytestmark = pytest.mark.browser

CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-extensions", "--virtual-time-budget=10000",
]
BROWSER_TIMEOUT_S = 120

PROBE = """<script>
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var loaded = images.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  var rows = document.querySelectorAll("#summary-table tbody tr").length;
  document.title = "probe images=" + loaded.length + "/" + images.length + " rows=" + rows;
});
</script>
"""


def _chromium() -> str:
    found = shutil.which("chromium") or (
        "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else None)
    if found is None:
        reason = "headless Chromium not found (apt-get install chromium)"
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    return found


def _probe_title(chromium: str, page: Path, profile_dir: Path) -> str:
    completed = subprocess.run(
        [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile_dir}", "--dump-dom",
         page.resolve().as_uri()],
        capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S, check=False)
    match = re.search(r"<title>(probe [^<]*)</title>", completed.stdout)
    assert match, f"no probe title in the DOM (exit {completed.returncode}): " \
                  f"{completed.stderr[-2000:]}"
    return match.group(1)


def test_every_image_loads_and_the_summary_table_is_present(tmp_path):
    chromium = _chromium()
    archive = write_synthetic_archive(tmp_path / "archive", n_runs=3, with_failure=True,
                                      material_name="<script>alert(1)</script>")
    html = render_campaign_report(archive).read_text(encoding="utf-8")
    n_images = html.count("<img ")
    assert n_images == 3 + 2 * 2
    page = tmp_path / "probed.html"
    page.write_text(html.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    title = _probe_title(chromium, page, tmp_path / "profile")
    assert title == f"probe images={n_images}/{n_images} rows=3"


# --- first screens (issue 20): what a reader sees at 1280 x 900 before scrolling ------------

SCREEN = (1280, 900)


def _first_screen_probe(ids: list[str]) -> str:
    """A probe that writes, for each element id, the top of its box [CSS px] (or 'absent'),
    and the rows of every table outside a closed <details>, into the title."""
    wanted = ", ".join(f'"{i}"' for i in ids)
    return """<script>
window.addEventListener("load", function () {
  var parts = [];
  [%s].forEach(function (id) {
    var el = document.getElementById(id);
    parts.push(id + ":" + (el ? Math.round(el.getBoundingClientRect().top) : "absent"));
  });
  var open = Array.prototype.slice.call(document.querySelectorAll("table")).filter(
    function (t) { var d = t.closest("details"); return !d || d.open; });
  var rows = open.map(function (t) { return t.querySelectorAll("tbody tr").length; });
  document.title = "probe " + parts.join(",") + " maxrows=" + Math.max.apply(null, rows.concat([0]));
});
</script>
""" % wanted


def _first_screen(chromium: str, html: str, ids: list[str], tmp_path: Path) -> dict:
    page = tmp_path / "first-screen.html"
    page.write_text(html.replace("</body>", _first_screen_probe(ids) + "</body>"),
                    encoding="utf-8")
    completed = subprocess.run(
        [chromium, *CHROMIUM_FLAGS, f"--window-size={SCREEN[0]},{SCREEN[1]}",
         f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", page.resolve().as_uri()],
        capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S, check=False)
    match = re.search(r"<title>probe ([^<]*) maxrows=(\d+)</title>", completed.stdout)
    assert match, f"no probe title (exit {completed.returncode}): {completed.stderr[-2000:]}"
    tops = dict(part.split(":") for part in match.group(1).split(","))
    return {"tops": tops, "max_rows": int(match.group(2))}


def _on_first_screen(found: dict, element_id: str) -> bool:
    top = found["tops"][element_id]
    return top != "absent" and 0 <= int(top) < SCREEN[1]


def test_a_campaign_reports_first_screen_is_its_per_material_summary(tmp_path):
    """60 runs: the counts and the per-material summary are on the first screen, and no
    table open on the page is longer than the worst-N run table (the full one is folded)."""
    from clutch_judder.report.render import OPEN_TABLE_ROWS

    chromium = _chromium()
    archive = write_synthetic_archive(tmp_path / "archive", n_runs=60, with_failure=True)
    html = render_campaign_report(archive, jobs=1).read_text(encoding="utf-8")
    found = _first_screen(chromium, html, ["counts", "materials-table", "summary-table",
                                           "summary-worst-table"], tmp_path)
    assert _on_first_screen(found, "counts") and _on_first_screen(found, "materials-table")
    assert found["tops"]["summary-worst-table"] != "absent"
    assert found["max_rows"] <= OPEN_TABLE_ROWS


def test_a_robustness_reports_first_screen_gives_the_answer(tmp_path):
    import numpy as np
    import pandas as pd

    from clutch_judder.campaign import robustness
    from clutch_judder.archive.reader import read_archive

    chromium = _chromium()
    archive = write_synthetic_archive(tmp_path / "archive", n_runs=8, with_failure=False)
    results = read_archive(archive).results
    samples = pd.DataFrame({"run_id": results["run_id"],
                            "sample": [f"s{i:04d}" for i in range(len(results))],
                            "driver.throttle": np.linspace(0.1, 0.2, len(results))})
    settings = robustness.RobustnessSettings(len(results), 1, "sobol", 0.9, "amplitude_m_s2",
                                             0.25, (), p_max=0.05)
    robustness.write_outputs(archive, settings, samples, results)
    html = render_campaign_report(archive, jobs=1).read_text(encoding="utf-8")
    found = _first_screen(chromium, html, ["robustness-answer", "robustness"], tmp_path)
    assert _on_first_screen(found, "robustness-answer")
    assert "requirement P &lt; 5 % at 90 % confidence: not met" in html


SORT_PROBE = """<script>
window.addEventListener("load", function () {
  var table = document.getElementById("summary-table");
  var th = table.querySelectorAll("thead th")[%d];
  var read = function () { return Array.prototype.slice.call(table.tBodies[0].rows).map(
    function (tr) { return tr.cells[%d].textContent.trim(); }).join("|"); };
  th.click(); var up = read(); th.click(); var down = read();
  document.title = "probe up=" + up + " down=" + down + " aria=" + th.getAttribute("aria-sort");
});
</script>
"""


def test_clicking_a_numeric_header_sorts_the_run_table_numerically(tmp_path):
    """The amplitude column sorts as numbers (0.1 < 0.2 < 1.5 even where the text would
    not), the error row's '–' last either way, and a second click reverses it."""
    from clutch_judder.report.render import SUMMARY_COLUMNS

    chromium = _chromium()
    archive = write_synthetic_archive(tmp_path / "archive", n_runs=12, with_failure=True)
    column = 4 + [col for _, col, _ in SUMMARY_COLUMNS].index("amplitude_m_s2")
    html = render_campaign_report(archive, jobs=1).read_text(encoding="utf-8")
    page = tmp_path / "sorted.html"
    page.write_text(html.replace("</body>", SORT_PROBE % (column, column) + "</body>"),
                    encoding="utf-8")
    title = _probe_title(chromium, page, tmp_path / "profile")
    match = re.fullmatch(r"probe up=(.*) down=(.*) aria=descending", title)
    assert match, title
    up, down = (part.split("|") for part in match.groups())
    assert len(up) == 12 and up[-1] == "–" and down[-1] == "–"
    values = [float(v) for v in up[:-1]]
    assert values == sorted(values) and len(set(values)) > 1
    assert [float(v) for v in down[:-1]] == sorted(values, reverse=True)


@pytest.mark.slow
def test_a_signoff_reports_first_screen_states_the_verdict_and_the_one_target(tmp_path):
    from typer.testing import CliRunner

    from clutch_judder.cli.main import app
    from tests.paths import DATA

    chromium = _chromium()
    out = tmp_path / "signoff"
    result = CliRunner().invoke(app, ["signoff", str(DATA / "rig" / "negative-lining.csv"),
                                      "--campaign", str(DATA / "signoff-quick.toml"),
                                      "--jobs", "1", "--out", str(out)])
    assert result.exit_code == 1, result.output  # this lining fails
    html = (out / "signoff.html").read_text(encoding="utf-8")
    found = _first_screen(chromium, html, ["verdict", "binding-requirement", "why-failing"],
                          tmp_path)
    assert _on_first_screen(found, "verdict")
    assert _on_first_screen(found, "binding-requirement")
    assert "per rpm over" in html and "Binding requirement (" in html
