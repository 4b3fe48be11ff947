"""The campaign HTML report: content, escaping, self-containment, determinism."""

from __future__ import annotations

import base64
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from clutch_judder.archive.provenance import scoring_band_hz
from clutch_judder.errors import ArchiveError
from clutch_judder.report import figures
from clutch_judder.report.render import render_campaign_report, takeup_rows, takeup_spectrum
from tests.fixtures_archive import (
    FAILURE_REASON, JUDDER_FREQUENCY_HZ, write_synthetic_archive,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EVIL = "<script>alert(1)</script>"
OVERVIEW_FIGURES = 3   # amplitude vs gradient, by driver, mu-v curves
FIGURES_PER_RUN = 2    # time history, spectrum


class _ReportParser(HTMLParser):
    """Collects images, table body rows by table id, and the text of each table."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[dict] = []
        self.tags: list[str] = []
        self.body_rows: dict[str, int] = {}
        self.table_text: dict[str, str] = {}
        self._table: str | None = None
        self._in_tbody = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append(tag)
        if tag == "img":
            self.images.append(attrs)
        elif tag == "table":
            self._table = attrs.get("id", "")
            self.body_rows[self._table] = 0
            self.table_text[self._table] = ""
        elif tag == "tbody":
            self._in_tbody = True
        elif tag == "tr" and self._table is not None and self._in_tbody:
            self.body_rows[self._table] += 1

    def handle_endtag(self, tag):
        if tag == "table":
            self._table = None
        elif tag == "tbody":
            self._in_tbody = False

    def handle_data(self, data):
        if self._table is not None:
            self.table_text[self._table] += data


def _parse(html: str) -> _ReportParser:
    parser = _ReportParser()
    parser.feed(html)
    return parser


def _png_bytes(src: str) -> bytes:
    prefix = "data:image/png;base64,"
    assert src.startswith(prefix)
    return base64.b64decode(src[len(prefix):], validate=True)


def _evil_archive(directory: Path) -> Path:
    return write_synthetic_archive(directory, n_runs=3, with_failure=True, material_name=EVIL,
                                   failure_reason=f"solver died {EVIL} & stopped")


@pytest.fixture()
def archive_dir(tmp_path: Path) -> Path:
    return _evil_archive(tmp_path / "archive")


@pytest.fixture(scope="module")
def report_html(tmp_path_factory) -> str:
    """The report of one shared archive, rendered once for the read-only checks."""
    directory = _evil_archive(tmp_path_factory.mktemp("shared") / "archive")
    return render_campaign_report(directory).read_text(encoding="utf-8")


def test_report_is_written_into_the_archive_by_default(archive_dir):
    out = render_campaign_report(archive_dir)
    assert out == archive_dir / "report.html"
    assert out.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert [p.name for p in archive_dir.iterdir() if p.name.endswith(".tmp")] == []


def test_report_can_be_written_elsewhere(archive_dir, tmp_path):
    out = render_campaign_report(archive_dir, out_path=tmp_path / "elsewhere.html")
    assert out == tmp_path / "elsewhere.html" and out.exists()
    assert not (archive_dir / "report.html").exists()


def test_summary_table_has_one_row_per_run_and_marks_the_error(report_html):
    parsed = _parse(report_html)
    assert parsed.body_rows["summary-table"] == 3
    assert len(re.findall(r'<tr class="error" id="summary-', report_html)) == 1
    assert "syn-m01__normal__base" in report_html
    assert "error" in parsed.table_text["summary-table"]


def test_summary_shows_the_scores(report_html):
    text = _parse(report_html).table_text["summary-table"]
    assert f"{JUDDER_FREQUENCY_HZ:.2f}" in text
    assert "0.100" in text and "0.200" in text   # amplitudes of the two ok runs
    assert "+0.0020" in text                      # critical-gradient margin


def test_every_figure_is_an_inline_png_with_alt_text(report_html):
    images = _parse(report_html).images
    n_ok = 2
    assert len(images) == OVERVIEW_FIGURES + FIGURES_PER_RUN * n_ok
    for image in images:
        png = _png_bytes(image["src"])
        assert png.startswith(PNG_SIGNATURE)
        assert len(png) > 1000
        assert image.get("alt", "").strip()


def test_report_needs_no_external_resources(report_html):
    parsed = _parse(report_html)
    assert not {"link", "iframe", "object", "embed"} & set(parsed.tags)
    # one script: the inline table sort (no src, nothing fetched)
    assert report_html.count("<script") == 1 and '<script id="table-sort">' in report_html
    assert "http://" not in report_html and "https://" not in report_html
    assert "url(" not in report_html and "@import" not in report_html
    assert all(img["src"].startswith("data:image/png;base64,") for img in parsed.images)


def test_detail_sections_give_the_stability_sentence_escaped(report_html):
    """Issue 18: each run shown in detail says what its stability analysis found, and the
    summary shows the least-stable and the mean-slope damping ratios side by side."""
    assert "Stability: least stable at 1 m/s &lt;of run 0&gt;." in report_html
    assert "<of run" not in report_html
    assert "damping ratio (least stable)" in report_html
    assert "damping ratio (mean slope)" in report_html


def test_errors_are_listed_with_their_reason(report_html):
    parsed = _parse(report_html)
    assert parsed.body_rows["errors-table"] == 1
    text = parsed.table_text["errors-table"]
    assert "syn-m01__normal__base" in text
    assert f"solver died {EVIL} & stopped" in text   # the parser unescapes entities


def test_user_text_is_escaped_and_never_raw(report_html):
    assert EVIL not in report_html
    assert "<script>" not in report_html.lower()   # only the report's own <script id=...>
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in report_html
    assert "&amp; stopped" in report_html
    assert "&lt;b&gt;campaign&lt;/b&gt;" in report_html   # the campaign TOML's description


def test_campaign_inputs_and_provenance_are_shown(report_html):
    parsed = _parse(report_html)
    provenance = parsed.table_text["provenance"]
    for expected in ("0.1.0", "0123456789abcdef", "2024-01-01T00:00:00Z", "ab" * 32,
                     "material_sha256[syn-m00]"):
        assert expected in provenance
    assert '<pre id="campaign-toml">[campaign]' in report_html


def test_rendering_twice_gives_identical_html(archive_dir, tmp_path):
    first = render_campaign_report(archive_dir, tmp_path / "a.html").read_bytes()
    second = render_campaign_report(archive_dir, tmp_path / "b.html").read_bytes()
    assert first == second


def test_archive_without_failures_has_no_empty_sections(tmp_path):
    """Sections appear only with content: no errors, no failing runs, no launch series ->
    no such headings (the counts line still says 0 errors)."""
    directory = write_synthetic_archive(tmp_path / "a", n_runs=2, with_failure=False)
    html = render_campaign_report(directory).read_text(encoding="utf-8")
    parsed = _parse(html)
    assert "errors-table" not in parsed.body_rows
    assert len(parsed.images) == OVERVIEW_FIGURES + FIGURES_PER_RUN * 2
    assert 'id="errors"' not in html and "Errors: runs that did not complete" not in html
    assert "Launch series" not in html
    assert re.search(r"0 errors", html)


def test_archive_where_every_run_failed_still_renders(tmp_path):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=1, with_failure=True)
    parsed = _parse(render_campaign_report(directory).read_text(encoding="utf-8"))
    assert parsed.body_rows["summary-table"] == 1
    assert parsed.body_rows["errors-table"] == 1
    assert len(parsed.images) == OVERVIEW_FIGURES


def test_missing_archive_is_an_archive_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ArchiveError):
        render_campaign_report(tmp_path / "empty")
    assert not (tmp_path / "empty" / "report.html").exists()


# --- helpers -----------------------------------------------------------------------------

def test_report_spectrum_is_the_scorers_and_finds_a_sine_on_a_ramp():
    rate_hz, amplitude = 500.0, 0.4
    t_s = np.arange(0.0, 4.0, 1.0 / rate_hz)
    window = pd.DataFrame({"time_s": t_s,
                           "vehicle_accel_m_s2": 2.0 * t_s
                           + amplitude * np.sin(2 * np.pi * 7.25 * t_s)})
    freq_hz, amp, dominant_hz = takeup_spectrum(window, (5.0, 20.0), math.nan)
    assert dominant_hz == pytest.approx(7.25, abs=0.25)
    assert amp.max() == pytest.approx(amplitude, rel=0.15)
    assert freq_hz.size == amp.size


def test_takeup_rows_run_to_the_end_without_lockup():
    frame = pd.DataFrame({"time_s": np.arange(0.0, 6.0, 0.5)})
    assert takeup_rows(frame, 1.0, 4.0)["time_s"].tolist() == [1.0 + 0.5 * i for i in range(7)]
    assert takeup_rows(frame, 1.0, math.nan)["time_s"].iloc[-1] == 5.5


@pytest.mark.parametrize("toml, expected", [
    ('[scoring]\nband_hz = [4.0, 12.0]\n', (4.0, 12.0)),
    ('[scoring]\nband_hz = [12.0, 4.0]\n', (5.0, 20.0)),
    ('not toml = = =', (5.0, 20.0)),
    ('', (5.0, 20.0)),
])
def test_band_of_an_old_archive_comes_from_its_campaign_toml(toml, expected):
    assert scoring_band_hz({"campaign_toml": toml}) == expected


@pytest.mark.parametrize("stored, expected", [
    ([4.0, 12.0], (4.0, 12.0)), ([12.0, 4.0], (5.0, 20.0)), ("x", (5.0, 20.0)),
])
def test_band_stored_in_the_provenance_wins_over_the_campaign_toml(stored, expected):
    toml = '[scoring]\nband_hz = [6.0, 9.0]\n'
    assert scoring_band_hz({"scoring_band_hz": stored, "campaign_toml": toml}) == expected


def test_figures_are_deterministic_pngs_and_survive_missing_lockup(tmp_path):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=2, with_failure=False)
    series = pd.read_parquet(directory / "timeseries")  # plain pandas: the dataset directory
    one = series[series["run_id"] == series["run_id"].iloc[0]]
    first = figures.time_history(one, 1.0, math.nan, "no lock-up")
    assert first == figures.time_history(one, 1.0, math.nan, "no lock-up")
    assert base64.b64decode(first).startswith(PNG_SIGNATURE)
    assert first != figures.time_history(one, 1.0, 4.0, "no lock-up")


def _run_series(directory: Path, index: int) -> pd.DataFrame:
    series = pd.read_parquet(directory / "timeseries")  # plain pandas: the dataset directory
    return series[series["run_id"] == sorted(series["run_id"].unique())[index]]


def test_a_reused_figure_draws_the_same_png_as_a_new_one(tmp_path, monkeypatch):
    """The per-run figures are reused within a process: whatever was drawn before, a run's
    figures are byte for byte those of a newly made figure (data, take-up marks, title,
    legend and limits all reset)."""
    directory = write_synthetic_archive(tmp_path / "a", n_runs=3, with_failure=False)
    first, other = _run_series(directory, 0), _run_series(directory, 1)
    other = other.assign(clamp_load_n=3.0 * other["clamp_load_n"] + 500.0,
                         time_s=other["time_s"] * 1.5)
    freq_hz = np.linspace(0.0, 60.0, 241)
    amp = np.exp(-((freq_hz - 8.0) / 2.0) ** 2)
    monkeypatch.setattr(figures, "_REUSED", {})
    new_history = figures.time_history(first, 1.0, 4.0, "first")
    new_spectrum = figures.spectrum(freq_hz, amp, (5.0, 20.0), 8.0, "first")
    for takeup_s, lockup_s in ((math.nan, math.nan), (2.0, math.nan), (0.5, 5.5)):
        figures.time_history(other, takeup_s, lockup_s, "other, a longer title")
    figures.spectrum(freq_hz[:100], 3.0 * amp[:100], (4.0, 12.0), math.nan, "other")
    assert figures.time_history(first, 1.0, 4.0, "first") == new_history
    assert figures.spectrum(freq_hz, amp, (5.0, 20.0), 8.0, "first") == new_spectrum


def _pixels(png: bytes):
    from PIL import Image
    import io

    image = Image.open(io.BytesIO(png))
    return image.mode, np.asarray(image.convert("RGBA"))


@pytest.mark.parametrize("alpha, mode", [(1.0, "RGB"), (0.0, "RGBA")])
def test_png_has_savefigs_pixels_as_rgb_when_opaque(alpha, mode):
    import io

    fig = figures.agg_figure((3.0, 2.0))
    ax = fig.subplots()
    ax.plot([0.0, 1.0, 2.0], [0.0, 1.0, 0.5], lw=1.0)
    ax.set_title("pixels")
    fig.patch.set_alpha(alpha)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=figures.DPI, metadata={"Software": None})
    got_mode, got = _pixels(base64.b64decode(figures.to_png_base64(fig)))
    assert got_mode == mode
    assert np.array_equal(got, _pixels(buffer.getvalue())[1])


def _legend_labels(monkeypatch, draw) -> list[str]:
    """The legend texts of the figure ``draw()`` makes (captured before it is encoded)."""
    seen = []
    encode = figures.to_png_base64
    monkeypatch.setattr(figures, "to_png_base64",
                        lambda fig: seen.append([t.get_text() for ax in fig.axes
                                                 if ax.get_legend()
                                                 for t in ax.get_legend().texts])
                        or encode(fig))
    draw()
    return seen[0]


@pytest.mark.parametrize("n_variants, expected", [(25, 4), (3, 12), (1, 4)])
def test_scatter_legend_is_grouped_to_at_most_12_entries(monkeypatch, n_variants, expected):
    """4 drivers x 25 clamp variants (the 1,000-run campaign) was a 100-row legend cut off
    after 18: now one entry per driver; 4 x 3 still fits and keeps driver / variant."""
    rng = np.random.default_rng(3)
    n = 400
    results = pd.DataFrame({
        "status": "ok", "material": [f"m{i % 10}" for i in range(n)],
        "driver": [("dwell", "hasty", "normal", "slow")[i % 4] for i in range(n)],
        "variant": [f"clamp-{i % n_variants:03d}" for i in range(n)],
        "dmu_dv_s_m": rng.normal(0.0, 0.01, n), "amplitude_m_s2": rng.uniform(0.0, 0.4, n)})
    labels = _legend_labels(monkeypatch, lambda: figures.amplitude_vs_gradient(results, 0.3))
    entries = [t for t in labels if not t.startswith("verdict limit")]
    assert len(entries) == expected <= figures.MAX_LEGEND_ENTRIES
    assert all((" / " in t) == (expected == 12) for t in entries)


def test_overview_figures_accept_results_without_ok_runs():
    results = pd.DataFrame({"status": ["failed"], "driver": ["normal"], "material": ["m"],
                            "dmu_dv_s_m": [math.nan], "amplitude_m_s2": [math.nan]})
    results["variant"] = "base"
    for png in (figures.amplitude_vs_gradient(results), figures.amplitude_distribution(results)):
        assert base64.b64decode(png).startswith(PNG_SIGNATURE)
    empty = pd.DataFrame(columns=["material", "slip_speed_m_s", "mu"])
    assert base64.b64decode(figures.mu_v_curves(empty)).startswith(PNG_SIGNATURE)


def test_an_interrupted_archive_of_the_real_writer_renders(tmp_path):
    """Records replayed through ``ArchiveWriter`` without ``finalize``: per-run files only."""
    from clutch_judder.archive.files import read_provenance
    from clutch_judder.archive.reader import read_archive
    from clutch_judder.archive.writer import ArchiveWriter

    source = write_synthetic_archive(tmp_path / "source", n_runs=3, with_failure=True)
    results = read_archive(source).results
    series = pd.read_parquet(source / "timeseries")
    writer = ArchiveWriter(tmp_path / "live", list(results["run_id"]) + ["not-run-yet"],
                           read_provenance(source / "results.parquet"))
    for record in results.to_dict("records"):
        one = series[series["run_id"] == record["run_id"]].drop(columns="run_id")
        writer.add(record, one if record["status"] == "ok" else None)
    assert not (tmp_path / "live" / "timeseries.parquet").exists()
    parsed = _parse(render_campaign_report(tmp_path / "live").read_text(encoding="utf-8"))
    assert parsed.body_rows["summary-table"] == 3
    assert len(parsed.images) == OVERVIEW_FIGURES + FIGURES_PER_RUN * 2


def test_a_64_character_material_id_renders_a_report(tmp_path):
    """Issue 21: a 56-64-character id asked the per-material bars for a bottom margin
    taller than the figure ("bottom cannot be >= top"), so no report.html was written."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from clutch_judder.archive.files import atomic_write_parquet, read_provenance

    directory = write_synthetic_archive(tmp_path / "a", n_runs=4)
    long_ids = {}
    for name in ("results.parquet", "materials.parquet"):
        table = pq.read_table(directory / name)
        column = [long_ids.setdefault(m, (m + "-" + "x" * 64)[:64])
                  for m in table.column("material").to_pylist()]
        table = table.set_column(table.schema.get_field_index("material"),
                                 table.schema.field("material"), pa.array(column, pa.string()))
        atomic_write_parquet(table, directory / name, read_provenance(directory / name))
    html = render_campaign_report(directory).read_text(encoding="utf-8")
    assert all(len(m) == 64 and m in html for m in long_ids.values())
    assert figures.tick_label("a" * 64) == "a" * 19 + "\u2026" + "a" * 20
    assert figures.tick_label("short") == "short"
