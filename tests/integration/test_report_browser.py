"""The rendered report in a real browser: every image decodes and the summary table is there.

Opens a copy of the report with a tiny probe script (the report itself has no scripts) in
headless Chromium; the probe writes the counts into the document title, which ``--dump-dom``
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
