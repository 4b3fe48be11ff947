"""The sign-off report: verdict, criteria, the plots that justify them, policy, provenance.

``render_signoff_report`` reads the sign-off's campaign archive and a ``SignoffOutcome``
(``signoff.orchestrate``) and writes ``signoff.html`` into the archive directory. It reuses
the campaign report's base template, CSS and figure helpers; everything is inline, and all
text (material metadata, supplier names, the policy file) is escaped by jinja2's autoescape.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import matplotlib.style

from clutch_judder.archive.provenance import scoring_band_hz
from clutch_judder.archive.reader import read_archive
from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.materials.smoothing import slice_curve
from clutch_judder.report import figures
from clutch_judder.report.details import run_figures, text_of
from clutch_judder.report.render import (environment, format_number, provenance_rows, takeup_rows,
                                         takeup_spectrum)
from clutch_judder.report.signoff_figures import exceedance_chart, gradient_zoom, zoom_range_m_s
from clutch_judder.signoff.evaluate import criterion_values
from clutch_judder.signoff.explain import classification_label, disagreement_note

REPORT_NAME = "signoff.html"
_BAR_HEIGHT_IN = 0.22


def _fmt(value: float) -> str:
    return format_number(value, "{:.4g}")


def _figure(png: str, alt: str, caption: str) -> dict:
    return {"png": png, "alt": alt, "caption": caption}


def criterion_chart(values: pd.DataFrame, threshold: float, bound: str, title: str,
                    unit: str) -> str:
    """Horizontal bars of a criterion's measure per run, the threshold as a dashed line.

    Bars of exempt runs are grey; NaN (not measurable) runs are drawn as a red cross at 0.
    """
    with matplotlib.style.context("default"):
        height_in = max(1.8, 0.9 + _BAR_HEIGHT_IN * len(values))
        fig = Figure(figsize=(8.0, height_in), dpi=figures.DPI, layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        labels = [f"{d} / {v}" for d, v in zip(values["driver"], values["variant"])]
        vals = values["value"].to_numpy(float)
        ok = vals >= threshold if bound == "min" else vals <= threshold
        colours = np.where(values["exempt"].to_numpy(bool), "0.7",
                           np.where(ok, "tab:green", "tab:red"))
        ypos = np.arange(len(values))
        ax.barh(ypos, np.where(np.isfinite(vals), vals, 0.0), color=colours)
        nan = ~np.isfinite(vals)
        ax.plot(np.zeros(int(nan.sum())), ypos[nan], "x", color="tab:red", ms=8)
        ax.axvline(threshold, color="k", ls="--", lw=1.0, label=f"limit {threshold:g}")
        ax.set_yticks(ypos, labels, fontsize="small")
        ax.invert_yaxis()
        ax.set_xlabel(f"{title} [{unit}]")
        ax.grid(True, axis="x", lw=0.5, alpha=0.5)
        ax.legend(loc="best", fontsize="small")
        return figures.to_png_base64(fig)


def _criterion_figures(outcome, results: pd.DataFrame) -> dict[str, dict]:
    """One chart per policy criterion, keyed by criterion id."""
    charts, found = {}, {c.id: c.probability for c in outcome.criteria if c.probability}
    for crit in outcome.policy.criteria:
        values = criterion_values(crit, results, outcome.material.id)
        if values.empty:
            continue
        if crit.is_probability:
            charts[crit.id] = _probability_figure(crit, values, found.get(crit.id))
            continue
        png = criterion_chart(values, crit.threshold, crit.bound, crit.measure_text(), crit.unit)
        charts[crit.id] = _figure(png, f"{crit.title}: value per run against the limit",
                                  f"{crit.title}, per driver / clamp variant; dashed: limit "
                                  f"{crit.threshold_text()}; grey: exempt.")
    return charts


def _probability_figure(crit, values: pd.DataFrame, found: dict | None) -> dict:
    """The share of runs beyond each value, against the limit, p_max and the bound."""
    upper = found["upper_bound"] if found else math.nan
    png = exceedance_chart(values["value"].to_numpy(float), crit.threshold, crit.bound,
                           crit.p_max, upper, crit.column, crit.unit)
    return _figure(png, f"{crit.title}: share of runs beyond each value of {crit.column}",
                   f"{crit.title}: share of the material's completed runs beyond each value "
                   f"(log scale); dashed: the per-run limit {crit.threshold:g}; dotted: "
                   f"p_max {crit.p_max:g}; dash-dot: the {100 * crit.confidence:g} % upper "
                   "bound of the share outside the limit (failed runs count outside).")


def _measured_text(c) -> str:
    """The worst measured value; for a probability criterion its upper bound as a percentage."""
    p = c.probability
    if not p:
        return _fmt(c.measured)
    bound = format_number(100.0 * c.measured if math.isfinite(c.measured) else math.nan,
                          "{:.3g} %")
    return f"{bound} (upper bound; {p['x']} of {p['n']} runs outside)"


def _base_id(criterion_id: str) -> str:
    return criterion_id.split("[", 1)[0]


def _criteria_rows(outcome, charts: dict) -> list[dict]:
    rows, seen = [], set()
    for c in outcome.criteria:
        base = _base_id(c.id)
        rows.append({"id": c.id, "base": base, "repeat": base in seen, "title": c.title,
                     "measure": c.measure, "threshold": c.threshold,
                     "unit": "" if c.unit == "1" else c.unit, "measured": _measured_text(c),
                     "run_id": c.run_id, "verdict": c.verdict, "detail": c.detail,
                     "basis": c.basis, "figure": base if base in charts else None})
        seen.add(base)
    return rows


def _worst_run(outcome, results: pd.DataFrame) -> str | None:
    """The run to show in detail: the worst run of the first failed criterion, else the
    material's run with the largest judder amplitude."""
    ok_ids = set(results.loc[results["status"] == "ok", "run_id"])
    for crit in outcome.criteria:
        if not crit.passed and crit.run_id in ok_ids:
            return crit.run_id
    mine = results[(results["material"] == outcome.material.id) & (results["status"] == "ok")]
    if mine.empty:
        return None
    amplitude = pd.to_numeric(mine["amplitude_m_s2"], errors="coerce").fillna(-math.inf)
    return str(mine.loc[amplitude.idxmax(), "run_id"])


def _worst_figures(archive, results: pd.DataFrame, run_id: str | None,
                   band_hz: tuple[float, float]) -> list[dict]:
    if run_id is None:
        return []
    row = results.set_index("run_id").loc[run_id].to_dict()
    row["run_id"] = run_id
    return run_figures(row, archive.timeseries(run_id).sort_values("time_s"), band_hz)


def _overview_figures(outcome, archive, results: pd.DataFrame) -> dict:
    mine = results[(results["material"] == outcome.material.id) & (results["status"] == "ok")]
    reached = pd.to_numeric(mine["slip_speed_max_m_s"], errors="coerce").dropna()
    span = (0.0, float(reached.max())) if not reached.empty else None
    return {
        "mu_v": _figure(figures.mu_v_curves(archive.materials(), span),
                        "Friction coefficient against slip speed, material under test and "
                        "reference materials",
                        "mu-v curves (points: table); shaded: slip-speed range the material's "
                        "take-ups reached. Beyond a table mu is held flat."),
        "by_driver": _figure(figures.amplitude_by_driver(results),
                             "Judder amplitude per material, grouped by driver",
                             "Judder amplitude per material and driver (largest over the "
                             "clamp variants), against the reference materials."),
    }


def _verdict_reasons(outcome) -> dict:
    """The first screen: a sentence per failing criterion, gradients within noise, and why
    amplitude and stability both matter when they disagree."""
    failing = [{"id": c.id, "title": c.title, "why": c.why or c.detail,
                "runs": list(c.runs_showing)} for c in outcome.criteria if not c.passed]
    noisy = [{"id": c.id, "why": c.why} for c in outcome.criteria
             if c.passed and c.classification == "within noise"]
    shown = [{"id": c.id, "why": c.why} for c in outcome.criteria
             if c.passed and c.probability]
    return {"failing": failing, "noisy": noisy, "probabilities": shown,
            "disagreement": disagreement_note(outcome.criteria)}


def _gradient_sections(outcome) -> list[dict]:
    """Per gradient criterion judged on the curve: where it is worst, the zoomed mu-v plot
    with the points, curve and band, and what would pass."""
    sections = []
    for c in outcome.criteria:
        g = c.gradient
        if not g:
            continue
        curve = _assessed_curve(outcome.material, g)
        lo, hi = g["interval_m_s"]
        sections.append({
            "id": c.id, "title": c.title, "verdict": c.verdict,
            "classification": classification_label(c.classification), "why": c.why,
            "range": f"{lo:.3g}-{hi:.3g} m/s", "run_id": g["run_id"],
            "condition": _condition_text(g),
            "worst": f"{g['worst_slope_s_m']:+.4f} s/m at {g['worst_speed_m_s']:.3g} m/s",
            "bound": f"{g['slope_bound_s_m']:+.4f} s/m ({g['confidence']:.0%}, at "
                     f"{g['bound_speed_m_s']:.3g} m/s)",
            "limit": f"{g['limit_s_m']:+.4f} s/m", "margin": f"{g['margin_s_m']:+.4f} s/m",
            "needed": f"{g['needed_slope_s_m']:+.4f} s/m (shown to hold beyond the noise at "
                      f"{g['needed_slope_confident_s_m']:+.4f} s/m); mu rising "
                      f"{g['mu_rise_needed']:.4f} more across {lo:.3g}-{hi:.3g} m/s",
            "figure": _figure(gradient_zoom(curve, g, f"{c.id}: {lo:.3g}-{hi:.3g} m/s"),
                              f"{c.id}: mu-v zoomed to {lo:.3g}-{hi:.3g} m/s",
                              _zoom_caption(curve, g))})
    return sections


def _zoom_caption(curve, record: dict) -> str:
    """The zoomed plot's caption, naming the range it shows: the criterion's interval
    (shaded), padded, or, for a mean over the whole reached range, that range."""
    lo, hi = record["interval_m_s"]
    shown_lo, shown_hi = zoom_range_m_s(curve, record)
    speeds = curve.speed_m_s
    whole = shown_lo <= min(speeds) and shown_hi >= max(speeds)
    where = ("the whole measured range: the criterion is judged over all of "
             f"{lo:.3g}-{hi:.3g} m/s (shaded)" if whole else
             f"{shown_lo:.3g}-{shown_hi:.3g} m/s around {lo:.3g}-{hi:.3g} m/s (shaded), where "
             "the criterion is worst")
    return (f"Shown: {where}; measured points, the smoothed curve the model uses and its "
            "band (top); its slope, band and the run's limit (bottom).")


def _assessed_curve(material, g: dict):
    """The curve a gradient assessment judged: the lining's table at the worst condition
    for a mu(v, T, p) lining, else its smoothed curve."""
    if g.get("temperature_c") is not None and g.get("pressure_mpa") is not None:
        return slice_curve(material.law(), g["temperature_c"], g["pressure_mpa"])
    return material.smoothed()


def _condition_text(g: dict) -> str:
    if g.get("temperature_c") is None or g.get("pressure_mpa") is None:
        return ""
    return f"{g['temperature_c']:.0f} degC, {g['pressure_mpa']:.3g} MPa"


def _stability_rows(outcome, results: pd.DataFrame, worst: str | None) -> list[dict]:
    """The stability sentence (``stability_explanation``) of the material's least stable run
    and of the worst run shown, once each."""
    mine = results[(results["material"] == outcome.material.id) & (results["status"] == "ok")]
    zeta = pd.to_numeric(mine.get("damping_ratio"), errors="coerce")
    picks = [("least stable run", str(mine.loc[zeta.idxmin(), "run_id"]))
             if zeta.notna().any() else None, ("worst run", worst) if worst else None]
    by_id = results.set_index("run_id")
    rows = []
    for role, run_id in (p for p in picks if p):
        sentence = text_of(by_id.loc[run_id].get("stability_explanation"))
        if sentence and run_id not in {r["run_id"] for r in rows}:
            rows.append({"role": role, "run_id": run_id, "sentence": sentence})
    return rows


def _curve_rows(material) -> list[tuple[str, str]]:
    if material.kind != "measured":
        return [("curve", f"exact table, {len(material.speed_m_s)} points, "
                          f"{material.speed_m_s[0]:g}-{material.speed_m_s[-1]:g} m/s, used "
                          "as it is")]
    raw = material.raw_speed_m_s
    return [("curve", f"measured: {len(raw)} points ({len(set(raw))} distinct speeds, "
                      f"{min(raw):g}-{max(raw):g} m/s), local-quadratic smoothing, span "
                      f"{material.smoothing_span:g}"),
            ("scatter", f"sigma_mu = {material.sigma_mu:.3g} (from {material.sigma_source})")]


def _material_rows(material) -> list[tuple[str, str]]:
    return [("id", material.id), ("name", material.name), ("supplier", material.supplier),
            ("revision", material.revision), ("grade", material.grade),
            ("source", material.source), ("test conditions", material.test_conditions),
            ("file", str(material.path) if material.path else "(in memory)"),
            ("sha256", material.sha256), *_curve_rows(material)]


def build_signoff_context(archive, outcome, binding: str = "") -> dict:
    """Everything the sign-off template shows, as plain strings, lists and base64 PNGs;
    ``binding``: the binding requirement's sentence (``signoff.explain.binding_requirement``)."""
    results = archive.results.reset_index(drop=True)
    provenance = archive.provenance or {}
    band_hz = scoring_band_hz(provenance)
    charts = _criterion_figures(outcome, results)
    worst = _worst_run(outcome, results)
    return {
        "verdict": outcome.verdict, "binding": binding,
        "material": _material_rows(outcome.material),
        "material_id": outcome.material.id, "material_name": outcome.material.name,
        "policy_name": outcome.policy.name, "policy_version": outcome.policy.version,
        "policy_sha256": outcome.policy.sha256, "policy_text": outcome.policy.text,
        "criteria": _criteria_rows(outcome, charts), "charts": charts,
        "reasons": _verdict_reasons(outcome), "gradients": _gradient_sections(outcome),
        "extrapolated": [{**row, "slip": f"{row['slip_speed_max_m_s']:.2f}",
                          "beyond": _fmt(row["beyond_m_s"])} for row in outcome.extrapolated],
        "overview": _overview_figures(outcome, archive, results),
        "worst_run": worst or "", "worst": _worst_figures(archive, results, worst, band_hz),
        "stability": _stability_rows(outcome, results, worst),
        "n_runs": len(results),
        "n_material_runs": int((results["material"] == outcome.material.id).sum()),
        "provenance": provenance_rows(provenance),
        "campaign": str(provenance.get("campaign", "")),
        "campaign_toml": str(provenance.get("campaign_toml", "")),
    }


def render_signoff_html(context: dict) -> str:
    """The sign-off HTML for a context from ``build_signoff_context``."""
    return environment().get_template("signoff.html.j2").render(**context)


def render_signoff_report(archive_dir: str | Path, outcome,
                          out_path: str | Path | None = None, binding: str = "") -> Path:
    """Write the self-contained sign-off report (default ``<archive_dir>/signoff.html``).

    ``outcome`` is the ``signoff.orchestrate.SignoffOutcome`` of the archive's sign-off;
    ``binding`` the binding requirement's sentence, shown under the verdict.
    """
    archive_dir = Path(archive_dir)
    out = Path(out_path) if out_path is not None else archive_dir / REPORT_NAME
    html = render_signoff_html(build_signoff_context(read_archive(archive_dir), outcome,
                                                     binding))
    atomic_write_text(out, html)
    return out
