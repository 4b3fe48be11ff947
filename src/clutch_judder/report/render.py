"""The campaign report: one self-contained HTML file written into the archive directory.

``render_campaign_report`` reads an archive (docs/architecture.md "Archive"), draws the
figures of ``report.figures`` and fills ``templates/campaign.html.j2``. Everything is inline
(CSS, PNGs as data URIs), nothing is fetched. All text from the archive is escaped by jinja2's
autoescape; the template never marks it safe. The output depends only on the archive, so the
same archive renders to the same bytes.
"""

from __future__ import annotations

import math
from pathlib import Path

import jinja2
import numpy as np
import pandas as pd

from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.archive import read_archive, scoring_band_hz
from clutch_judder.report import figures
from clutch_judder.report.robustness import robustness_context
from clutch_judder.scores import result_column
from clutch_judder.scoring import band_spectrum

REPORT_NAME = "report.html"
SPECTRUM_SIGNAL = "vehicle_accel_m_s2"

# Summary-table columns: (header, results column, format); units from the registry.
SUMMARY_COLUMNS = (
    ("dominant frequency", "dominant_frequency_hz", "{:.2f}"),
    ("amplitude", "amplitude_m_s2", "{:.3f}"),
    ("growth rate", "growth_rate_1_s", "{:.3f}"),
    ("damping ratio", "damping_ratio", "{:.4f}"),
    ("critical-gradient margin", "critical_margin_s_m", "{:+.4f}"),
    ("lock-up time", "lockup_time_s", "{:.2f}"),
)
# How a registry unit is typeset in HTML (others as written).
_UNIT_HTML = {"m/s^2": "m/s²", "1": "–"}


def unit_html(column: str) -> str:
    """The unit of a results column (``scores`` registry) as the report prints it."""
    unit = result_column(column).unit
    return _UNIT_HTML.get(unit, unit)


# --- spectra --------------------------------------------------------------------------------

def takeup_spectrum(window: pd.DataFrame, band_hz: tuple[float, float], lockup_time_s: float):
    """Spectrum of the primary signal over a take-up window: ``(freq_hz, amp, dominant_hz)``,
    by ``scoring.band_spectrum`` (the same detrending as the score)."""
    time_s = window["time_s"].to_numpy(float)
    signal = window[SPECTRUM_SIGNAL].to_numpy(float)
    lockup = lockup_time_s if np.isfinite(lockup_time_s) else None
    spectrum = band_spectrum(time_s, signal, band_hz, lockup_time_s=lockup)
    return (np.asarray(spectrum.frequency_hz, float), np.asarray(spectrum.amplitude, float),
            float(spectrum.peak_frequency_hz))


def takeup_rows(ts_one_run: pd.DataFrame, takeup_start_s: float,
                lockup_time_s: float) -> pd.DataFrame:
    """Rows of one run inside [takeup_start_s, lockup_time_s] (to the end if no lock-up)."""
    t_s = ts_one_run["time_s"]
    start_s = takeup_start_s if np.isfinite(takeup_start_s) else -np.inf
    end_s = lockup_time_s if np.isfinite(lockup_time_s) else np.inf
    return ts_one_run[(t_s >= start_s) & (t_s <= end_s)]


# --- context ------------------------------------------------------------------------------

def format_number(value, fmt: str, missing: str = "–") -> str:
    """``fmt`` applied to a finite number; ``missing`` for NaN or a non-number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return missing
    return fmt.format(number) if math.isfinite(number) else missing


def _text(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return str(value)


def _summary_row(row: pd.Series) -> dict:
    ok = row["status"] == "ok"
    cells = [format_number(row.get(col), fmt) if ok else "–" for _, col, fmt in SUMMARY_COLUMNS]
    if ok and not np.isfinite(float(row.get("lockup_time_s", math.nan))):
        cells[-1] = "no lock-up"
    return {"run_id": _text(row["run_id"]), "material": _text(row["material"]),
            "material_name": _text(row["material_name"]), "driver": _text(row["driver"]),
            "variant": _text(row["variant"]), "cells": cells, "ok": ok,
            "verdict": (_text(row["verdict"]) or "not scored") if ok else "failed"}


def _figure(png: str, alt: str, caption: str) -> dict:
    return {"png": png, "alt": alt, "caption": caption}


def _run_section(row: pd.Series, ts_one_run: pd.DataFrame, band_hz) -> dict:
    run_id = _text(row["run_id"])
    takeup_s = float(row["takeup_start_s"])
    lockup_s = float(row["lockup_time_s"])
    label = f"{run_id} ({_text(row['material_name'])})"
    history = figures.time_history(ts_one_run, takeup_s, lockup_s, run_id)
    freq_hz, amp, dominant_hz = takeup_spectrum(takeup_rows(ts_one_run, takeup_s, lockup_s),
                                                band_hz, lockup_s)
    spec = figures.spectrum(freq_hz, amp, band_hz, dominant_hz, run_id)
    return {"run_id": run_id, "label": label, "verdict": _text(row["verdict"]), "figures": [
        _figure(history, f"Time histories of run {label}: flywheel and disc speed, clamp load, "
                "vehicle acceleration", "Time histories; shaded: take-up, dashed: lock-up."),
        _figure(spec, f"Spectrum of the vehicle acceleration of run {label} during take-up",
                f"Take-up spectrum of the vehicle acceleration; shaded: band "
                f"{band_hz[0]:g}-{band_hz[1]:g} Hz."),
    ]}


def _reached_slip_m_s(results: pd.DataFrame) -> tuple[float, float] | None:
    reached = pd.to_numeric(results.loc[results["status"] == "ok", "slip_speed_max_m_s"],
                            errors="coerce").dropna()
    return (0.0, float(reached.max())) if not reached.empty else None


def _overview_figures(results: pd.DataFrame, materials: pd.DataFrame) -> dict:
    return {
        "gradient": _figure(figures.amplitude_vs_gradient(results),
                            "Judder amplitude against friction gradient, one marker per driver",
                            "Judder amplitude against mean dmu/dv (failed runs omitted)."),
        "by_driver": _figure(figures.amplitude_by_driver(results),
                             "Judder amplitude per material, grouped by driver",
                             "Judder amplitude per material and driver."),
        "mu_v": _figure(figures.mu_v_curves(materials, _reached_slip_m_s(results)),
                        "Friction coefficient against slip speed for every material",
                        "mu-v curves; shaded: slip-speed range reached in the runs."),
    }


def provenance_rows(provenance: dict) -> list[tuple[str, str]]:
    keys = ("tool_version", "git_revision", "created_utc", "schema_version",
            "campaign_sha256", "vehicle_sha256")
    rows = [(key, _text(provenance.get(key))) for key in keys if key in provenance]
    material_hashes = provenance.get("material_sha256") or {}
    if isinstance(material_hashes, dict):
        rows += [(f"material_sha256[{m}]", _text(h)) for m, h in material_hashes.items()]
    return rows


def build_context(archive) -> dict:
    """Everything the template shows, as plain strings, lists and base64 PNGs."""
    results = archive.results.reset_index(drop=True)
    provenance = archive.provenance or {}
    band_hz = scoring_band_hz(provenance)
    series = dict(tuple(archive.timeseries().groupby("run_id", sort=False)))
    ok_rows = [row for _, row in results.iterrows()
               if row["status"] == "ok" and row["run_id"] in series]
    campaign = provenance.get("campaign") or (
        _text(results["campaign"].iloc[0]) if len(results) else "")
    return {
        "campaign": _text(campaign),
        "provenance": provenance_rows(provenance),
        "campaign_toml": _text(provenance.get("campaign_toml")),
        "band_hz": band_hz,
        "n_runs": len(results), "n_ok": int((results["status"] == "ok").sum()),
        "summary_headers": [(h, unit_html(col)) for h, col, _ in SUMMARY_COLUMNS],
        "summary": [_summary_row(row) for _, row in results.iterrows()],
        "overview": _overview_figures(results, archive.materials()),
        "robustness": robustness_context(archive.path, results),
        "runs": [_run_section(row, series[row["run_id"]].sort_values("time_s"), band_hz)
                 for row in ok_rows],
        "failed": [{"run_id": _text(r["run_id"]), "material_name": _text(r["material_name"]),
                    "error": _text(r["error"]) or "no reason recorded"}
                   for _, r in results[results["status"] != "ok"].iterrows()],
    }


# --- rendering ----------------------------------------------------------------------------

def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("clutch_judder.report", "templates"),
        autoescape=True, undefined=jinja2.StrictUndefined,
        trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)


def render_html(context: dict) -> str:
    """The report HTML for a context from ``build_context``."""
    return environment().get_template("campaign.html.j2").render(**context)


def render_campaign_report(archive_dir: str | Path, out_path: str | Path | None = None) -> Path:
    """Render the archive in ``archive_dir`` to a self-contained HTML report.

    Args:
        archive_dir: a campaign archive directory (holding ``results.parquet``).
        out_path: where to write; default ``<archive_dir>/report.html``. Written atomically.

    Returns the path written. Raises ``ArchiveError`` if the directory is not an archive.
    """
    archive_dir = Path(archive_dir)
    out = Path(out_path) if out_path is not None else archive_dir / REPORT_NAME
    html = render_html(build_context(read_archive(archive_dir)))
    atomic_write_text(out, html)
    return out
