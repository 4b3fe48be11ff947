"""The campaign report: one self-contained HTML file written into the archive directory.

``render_campaign_report`` reads an archive (docs/architecture.md "Archive") and fills
``templates/campaign.html.j2``, which draws the sections registered in ``report/sections.py``
in order (each from ``templates/sections/``, when its predicate holds). The report leads with what a reader needs at any campaign
size: counts, verdict totals, the limits that decided the verdicts (and where they came
from), the criterion each failing run failed; then summary plots drawn for many runs, the
table of every run, and per-run time histories and spectra for a bounded set only (the
``DETAIL_WORST_N`` worst runs whose histories the archive kept, and any run asked for).
Those per-run figures and the summary plots are drawn in one process pool
(``details.draw_figures``, ``executor.ProcessExecutor``), each worker reading its run's
histories from the archive itself. ``render_run_report`` writes
one run's detail page on demand.

Everything is inline (CSS, PNGs as data URIs), nothing is fetched. All text from the archive
is escaped by jinja2's autoescape; the template never marks it safe. The output depends only
on the archive (and the runs asked for), so the same archive renders to the same bytes.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Callable

import jinja2
import numpy as np
import pandas as pd

from clutch_judder.archive.files import safe_child
from clutch_judder.archive.provenance import keep_settings, scoring_band_hz
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import validate_run_id
from clutch_judder.archive.writer import worst_first
from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.errors import InputError
from clutch_judder.report import details, figures, verdicts
from clutch_judder.report.details import figure_entry, text_of
from clutch_judder.report.details import takeup_rows, takeup_spectrum  # noqa: F401 (API)
from clutch_judder.report.formatting import (counts_text, format_number, neutral_text,  # noqa: F401 (API)
                                             outcome_counts)
from clutch_judder.report.sections import (TEMPLATE_SOURCES, SectionInputs, page_sections,
                                           section_data)
from clutch_judder.scoring.columns import result_column
from clutch_judder.scoring.verdict import limit_broken

REPORT_NAME = "report.html"
# Every run's row of the run table as CSV, beside the report (README "Archive").
RUNS_CSV_NAME = "runs.csv"
RUNS_CSV_TEXT_COLUMNS = ("run_id", "material", "material_name", "driver", "variant", "status",
                         "verdict", "fail_reason", "judder_kind")
# Detail sections (time histories + spectrum, ~110 KB of page each) for at most this many
# of the worst runs: a 1,000-run report stays a few MB and renders in seconds.
DETAIL_WORST_N = 20
# A list of failing runs longer than this starts folded (its totals per limit lead); the run
# table shows its worst this many rows open and the whole table folded below them.
OPEN_TABLE_ROWS = 25
# The per-material summary lists each driver's fails while there are at most this many drivers.
MAX_SUMMARY_DRIVERS = 6

# Summary-table columns: (header, results column, format); units from the registry.
SUMMARY_COLUMNS = (
    ("dominant frequency", "dominant_frequency_hz", "{:.2f}"),
    ("amplitude (fitted envelope)", "amplitude_m_s2", "{:.3f}"),
    ("peak amplitude (band-passed)", "peak_amplitude_m_s2", "{:.3f}"),
    ("growth rate", "growth_rate_1_s", "{:.3f}"),
    ("damping ratio (least stable)", "damping_ratio", "{:.4f}"),
    ("damping ratio (mean slope)", "mean_slope_damping_ratio", "{:.4f}"),
    ("critical-gradient margin", "critical_margin_s_m", "{:+.4f}"),
    ("self-excited", "self_excited_s", "{:.2f}"),
    ("lock-up time", "lockup_time_s", "{:.2f}"),
)
# How a registry unit is typeset in HTML (others as written).
_UNIT_HTML = {"m/s^2": "m/s²", "1": "–"}


def unit_html(column: str) -> str:
    """The unit of a results column (``scores`` registry) as the report prints it."""
    unit = result_column(column).unit
    return _UNIT_HTML.get(unit, unit)


# --- context ------------------------------------------------------------------------------

def _summary_row(row: dict, detailed: set[str], found: list[verdicts.Limit]) -> dict:
    ok = row["status"] == "ok"
    cells = [format_number(row.get(col), fmt) if ok else "–" for _, col, fmt in SUMMARY_COLUMNS]
    if ok and not np.isfinite(float(row.get("lockup_time_s", math.nan))):
        cells[-1] = "no lock-up"
    return {"run_id": text_of(row["run_id"]), "material": text_of(row["material"]),
            "material_name": text_of(row["material_name"]), "driver": text_of(row["driver"]),
            "variant": text_of(row["variant"]), "cells": cells, "ok": ok,
            "detail": row["run_id"] in detailed,
            "kind": text_of(row.get("judder_kind")) if ok else "",
            "reason": verdicts.reason_of(row, found) if ok else text_of(row.get("error")),
            "verdict": (text_of(row["verdict"]) or "not scored") if ok else "error"}


def _csv_value(value) -> str:
    """A CSV cell: '' for a missing or non-finite number, ``repr`` precision for a float
    (it reads back to the same float), the text itself otherwise (plain data, no HTML)."""
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if math.isfinite(float(value)) else ""
    return text_of(value)


def runs_csv_text(rows: list[dict], found: list[verdicts.Limit]) -> str:
    """Every run's row of the run table as CSV text: the text columns
    (``RUNS_CSV_TEXT_COLUMNS``; ``fail_reason`` the table's reason, a failed run's error)
    and the table's score columns under their results names, whose suffix is the unit the
    table states (``SUMMARY_COLUMNS``, the ``scores`` registry). Rows in planned order."""
    score_columns = [col for _, col, _ in SUMMARY_COLUMNS]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([*RUNS_CSV_TEXT_COLUMNS, *score_columns])
    for row in rows:
        ok = row["status"] == "ok"
        reason = verdicts.reason_of(row, found) if ok else text_of(row.get("error"))
        texts = {**{col: row.get(col) for col in RUNS_CSV_TEXT_COLUMNS}, "fail_reason": reason,
                 "judder_kind": row.get("judder_kind") if ok else ""}
        writer.writerow([_csv_value(texts[col]) for col in RUNS_CSV_TEXT_COLUMNS]
                        + [_csv_value(row.get(col)) if ok else "" for col in score_columns])
    return out.getvalue()


def _material_rows(rows: list[dict], found: list[verdicts.Limit]) -> list[dict]:
    """The per-material summary (``verdicts.material_summary``) as table cells."""
    shown = []
    for entry in verdicts.material_summary(rows, found):
        drivers = entry["drivers"]
        listed = drivers if len(drivers) <= MAX_SUMMARY_DRIVERS else \
            {d: t for d, t in drivers.items() if t[0]}
        by_driver = ", ".join(f"{d} {f}/{n}" for d, (f, n) in sorted(listed.items()))
        if len(listed) < len(drivers):
            by_driver = (by_driver + "; " if by_driver else "") + \
                f"{len(drivers) - len(listed)} other drivers: none"
        binding = (f"{entry['binding']} ({entry['n_binding']} of {entry['fail']} fails)"
                   if entry["binding"] else "none broken")
        shown.append({"material": text_of(entry["material"]),
                      "material_name": text_of(entry["material_name"]),
                      "runs": entry["runs"], "pass": entry["pass"], "fail": entry["fail"],
                      "errors": entry["errors"], "by_driver": by_driver,
                      "amplitude": format_number(entry["amplitude_max"], "{:.3f}"),
                      "peak": format_number(entry["peak_amplitude_max"], "{:.3f}"),
                      "damping": format_number(entry["damping_ratio_min"], "{:+.4f}"),
                      "binding": binding})
    return shown


def _reached_slip_m_s(results: pd.DataFrame) -> tuple[float, float] | None:
    reached = pd.to_numeric(results.loc[results["status"] == "ok", "slip_speed_max_m_s"],
                            errors="coerce").dropna()
    return (0.0, float(reached.max())) if not reached.empty else None


def _overview_calls(results: pd.DataFrame, materials: pd.DataFrame,
                    found: list[verdicts.Limit]) -> dict:
    """The overview plots by name, each as ``(figure function, args)``: drawn in the figure
    pool beside the per-run figures (``details.draw_figures``), their PNGs handed back to
    ``_overview_figures`` under the same names."""
    limit = verdicts.limit_value(found, "amplitude_m_s2")
    return {"gradient": (figures.amplitude_vs_gradient, (results, limit)),
            "by_driver": (figures.amplitude_distribution, (results, limit)),
            "mu_v": (figures.mu_v_curves, (materials, _reached_slip_m_s(results)))}


def _overview_figures(results: pd.DataFrame, materials: pd.DataFrame,
                      pngs: dict[str, str]) -> dict:
    """The overview entries: the PNGs of ``_overview_calls`` (by name) with their alt texts
    and captions."""
    gradient, by_driver, mu_v = pngs["gradient"], pngs["by_driver"], pngs["mu_v"]
    n_ok = int((results["status"] == "ok").sum())
    return {
        "gradient": figure_entry(gradient,
                            "Judder amplitude against friction gradient: colour per driver, "
                            "marker per variant",
                            f"Judder amplitude (amplitude_m_s2, the fitted envelope's mean) "
                            f"against mean dmu/dv, {n_ok} completed runs (errors omitted); "
                            "dashed: the amplitude limit."),
        "by_driver": figure_entry(by_driver,
                             "Judder amplitude per driver: per material when few, "
                             "else its distribution",
                             figures.distribution_caption(results)),
        "mu_v": figure_entry(mu_v,
                        "Friction coefficient against slip speed for every material",
                        f"mu-v curves of {materials['material'].nunique()} materials; "
                        "shaded: slip-speed range reached in the runs."),
    }


def provenance_rows(provenance: dict) -> list[tuple[str, str]]:
    keys = ("tool_version", "git_revision", "created_utc", "schema_version",
            "campaign_sha256", "vehicle_sha256")
    rows = [(key, text_of(provenance.get(key))) for key in keys if key in provenance]
    material_hashes = provenance.get("material_sha256") or {}
    if isinstance(material_hashes, dict):
        rows += [(f"material_sha256[{m}]", text_of(h)) for m, h in material_hashes.items()]
    return rows


def _provenance_split(rows: list[tuple[str, str]]) -> dict:
    """``provenance`` rows, with the per-material hashes moved to ``material_hashes`` (shown
    folded) when there are more than ``OPEN_TABLE_ROWS`` of them."""
    hashes = [row for row in rows if row[0].startswith("material_sha256[")]
    if len(hashes) <= OPEN_TABLE_ROWS:
        return {"provenance": rows, "material_hashes": []}
    return {"provenance": [row for row in rows if row not in hashes], "material_hashes": hashes}


def _limit_row(limit: verdicts.Limit, rows: list[dict]) -> dict:
    unit = unit_html(limit.column)
    sign = "≤" if limit.kind == "max" else "≥"
    broken = sum(row["status"] == "ok" and limit_broken(row, limit) for row in rows)
    return {"name": limit.name, "rule": f"{limit.column} {sign} {limit.value:g}",
            "unit": unit, "source": limit.source, "n_broken": broken}


def _failing_rows(rows: list[dict], found: list[verdicts.Limit], detailed: set[str]) -> list:
    failing = []
    for row in rows:
        if row["status"] == "ok" and row["verdict"] == "fail":
            reason = verdicts.reason_of(row, found)
            failing.append({"run_id": text_of(row["run_id"]), "detail": row["run_id"] in detailed,
                            "material_name": text_of(row["material_name"]),
                            "driver": text_of(row["driver"]),
                            "criteria": [reason or "no limit broken by the stored scores"]})
    return failing


def _keep_text(provenance: dict) -> str:
    keep = keep_settings(provenance)
    return {"all": "every completed run", "none": "no run (scores only)",
            "failing": "every run scored 'fail'",
            "worst": f"the {keep.worst_n} worst runs"}[keep.timeseries]


def build_context(archive, named: tuple[str, ...] = (), jobs: int | None = None,
                  worst_n: int | None = None) -> dict:
    """Everything the template shows, as plain strings, lists and base64 PNGs: the core
    page (``_core_context``), the data of each registered section by its name
    (``sections.section_data``) and which sections are drawn (``sections.page_sections``).

    Detail sections for ``details.detail_run_ids`` (the ``worst_n`` worst, plus ``named``),
    drawn with ``jobs`` worker processes.
    """
    context = _core_context(archive, named, jobs, worst_n)
    inputs = SectionInputs(archive, archive.results.reset_index(drop=True),
                           verdicts.limits(archive.provenance or {}))
    for name, data in section_data(inputs).items():
        if name in context:
            raise ValueError(f"report section {name!r} would replace the page's {name!r}")
        context[name] = data
    return context | page_sections(context)


def _core_context(archive, named: tuple[str, ...], jobs: int | None,
                  worst_n: int | None) -> dict:
    """The page's core: counts, limits, tables, the overview plots and the per-run detail
    (drawn in one figure pool), as ``build_context`` describes."""
    worst_n = DETAIL_WORST_N if worst_n is None else worst_n
    results = archive.results.reset_index(drop=True)
    rows = results.to_dict("records")
    provenance = archive.provenance or {}
    band_hz = scoring_band_hz(provenance)
    found = verdicts.limits(provenance)
    stored = archive.timeseries_run_ids()
    detail_ids = details.detail_run_ids(archive, worst_n, named, stored)
    by_id = {row["run_id"]: row for row in rows}
    materials = archive.materials()
    calls = _overview_calls(results, materials, found)
    drawn, overview_pngs = details.draw_figures(archive, [by_id[i] for i in detail_ids],
                                                band_hz, jobs, tuple(calls.values()))
    overview = dict(zip(calls, overview_pngs))
    campaign = provenance.get("campaign") or (
        text_of(results["campaign"].iloc[0]) if len(results) else "")
    counts = outcome_counts(results)
    return {
        "campaign": text_of(campaign), "counts": counts, "counts_text": counts_text(counts),
        **_provenance_split(provenance_rows(provenance)),
        "campaign_toml": text_of(provenance.get("campaign_toml")),
        "band_hz": band_hz, "limits": [_limit_row(limit, rows) for limit in found],
        "kept": _keep_text(provenance), "n_stored": len(stored),
        "worst_n": worst_n, "open_rows": OPEN_TABLE_ROWS, "runs_csv": RUNS_CSV_NAME,
        "summary_headers": [(h, unit_html(col)) for h, col, _ in SUMMARY_COLUMNS],
        "summary": [_summary_row(row, set(detail_ids), found) for row in rows],
        "summary_worst": [_summary_row(row, set(detail_ids), found)
                          for row in worst_first(rows)[:OPEN_TABLE_ROWS]]
        if len(rows) > OPEN_TABLE_ROWS else [],
        "materials_summary": _material_rows(rows, found),
        "failing": _failing_rows(rows, found, set(detail_ids)),
        "overview": _overview_figures(results, materials, overview),
        "runs": [_run_section(by_id[i], figs, archive.unreadable.get(i), found)
                 for i, figs in zip(detail_ids, drawn)],
        "errors": [{"run_id": text_of(r["run_id"]), "material_name": text_of(r["material_name"]),
                    "error": text_of(r["error"]) or "no reason recorded"}
                   for r in rows if r["status"] != "ok"],
    }


def _run_section(row: dict, drawn: list[dict], unreadable: str | None = None,
                 found: list | None = None) -> dict:
    """A run's detail section; ``unreadable``: why its stored histories could not be read;
    ``found``: the verdict limits, for its fail reason."""
    run_id = text_of(row["run_id"])
    verdict = (text_of(row["verdict"]) or "not scored") if row["status"] == "ok" else "error"
    return {"run_id": run_id, "label": f"{run_id} ({text_of(row['material_name'])})",
            "verdict": verdict, "figures": drawn, "error": text_of(row.get("error")),
            "stability": text_of(row.get("stability_explanation")),
            "unreadable": text_of(unreadable),
            "reason": verdicts.reason_of(row, found) if found else ""}


# --- rendering ----------------------------------------------------------------------------

def environment() -> jinja2.Environment:
    """The report's jinja2 environment: templates from ``report/templates/``, then those
    registered as text (``sections.TEMPLATE_SOURCES``); autoescape, undefined names fail."""
    return jinja2.Environment(
        loader=jinja2.ChoiceLoader([jinja2.PackageLoader("clutch_judder.report", "templates"),
                                    jinja2.DictLoader(TEMPLATE_SOURCES)]),
        autoescape=True, undefined=jinja2.StrictUndefined, finalize=neutral_text,
        trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)


def render_html(context: dict, template: str = "campaign.html.j2") -> str:
    """The report HTML for a context from ``build_context``."""
    return environment().get_template(template).render(**context)


def render_campaign_report(archive_dir: str | Path, out_path: str | Path | None = None,
                           runs: tuple[str, ...] = (), jobs: int | None = None,
                           notify: Callable[[str], None] | None = None) -> Path:
    """Render the archive in ``archive_dir`` to a self-contained HTML report.

    Args:
        archive_dir: a campaign archive directory (holding ``results.parquet``).
        out_path: where to write; default ``<archive_dir>/report.html``. Written atomically,
            as is ``runs.csv`` beside it (every run's table row, ``runs_csv_text``).
        runs: run ids that get a detail section besides the worst ones.
        jobs: worker processes drawing the per-run figures (default: one per CPU).
        notify: called with each note on what was skipped or rebuilt (``Archive.notes``:
            a damaged time-series file, materials file or marker, a rebuilt results table).

    Returns the path written. Raises ``ArchiveError`` if the directory is not an archive,
    ``InputError`` for a run id that is not in it.
    """
    archive_dir = Path(archive_dir)
    out = Path(out_path) if out_path is not None else archive_dir / REPORT_NAME
    archive = read_archive(archive_dir)
    named = tuple(_check_named(archive, run_id) for run_id in runs)
    context = build_context(archive, named, jobs)
    rows = archive.results.reset_index(drop=True).to_dict("records")
    atomic_write_text(out.parent / RUNS_CSV_NAME,
                      runs_csv_text(rows, verdicts.limits(archive.provenance or {})))
    atomic_write_text(out, render_html(context))
    _tell(archive, notify)
    return out


def _tell(archive, notify: Callable[[str], None] | None) -> None:
    for note in archive.notes if notify else ():
        notify(note)


def _check_named(archive, run_id: str) -> str:
    if run_id not in set(archive.results["run_id"]):
        raise InputError(archive.path, "--run", f"no run {run_id!r} in this archive")
    return run_id


def run_report_name(run_id: str) -> str:
    """File name of one run's detail page: ``report-<run_id>.html``."""
    return f"report-{validate_run_id(run_id)}.html"


def render_run_report(archive_dir: str | Path, run_id: str,
                      out_path: str | Path | None = None,
                      notify: Callable[[str], None] | None = None) -> Path:
    """Render one run's detail page (scores, verdict criteria, time histories, spectrum).

    Default ``<archive_dir>/report-<run_id>.html``, written atomically. A run whose histories
    the archive did not keep gets the page without figures, saying so.
    """
    archive_dir = Path(archive_dir)
    archive = read_archive(archive_dir)
    _check_named(archive, run_id)
    out = Path(out_path) if out_path is not None else safe_child(archive_dir,
                                                                 run_report_name(run_id))
    row = archive.results.set_index("run_id", drop=False).loc[run_id].to_dict()
    provenance = archive.provenance or {}
    found = verdicts.limits(provenance)
    band_hz = scoring_band_hz(provenance)
    drawn = details.draw_runs(archive, [row], band_hz, jobs=1)[0]
    context = {"campaign": text_of(provenance.get("campaign") or row.get("campaign")),
               "run": _run_section(row, drawn, archive.unreadable.get(run_id), found),
               "kept": _keep_text(provenance),
               "limits": [_limit_row(limit, [row]) for limit in found],
               "failing": _failing_rows([row], found, set()),
               "scores": [(h, format_number(row.get(col), fmt), unit_html(col))
                          for h, col, fmt in SUMMARY_COLUMNS]}
    atomic_write_text(out, render_html(context, "run.html.j2"))
    _tell(archive, notify)
    return out
