"""The robustness section of the campaign report (issue 12): P(metric > threshold) with its
Clopper-Pearson interval and n, a bar chart of the drivers' Spearman rank correlations, and
the metric against the top driver with the threshold line; with several conditions
(materials, drivers or variants), the probability, its interval and the top drivers per
condition, computed from the results (``condition_rows``).

``robustness_context(archive_dir, results)`` is None for an archive without
``robustness.json``; the template shows the section only when it is not None. Numbers
become strings here; every text goes through jinja2's autoescape in the template.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from clutch_judder.campaign import robustness
from clutch_judder.report.figures import WIDE_IN, default_style, new_figure, to_png_base64
from clutch_judder.report.series import SERIES_ID, condition_labels
from clutch_judder.scoring.record import result_column

TOP_DRIVERS = 8


@default_style
def driver_bars(drivers: list[dict]) -> str:
    """Horizontal bars: Spearman rho [-] of the top drivers, largest |rho| on top."""
    shown = [d for d in drivers if d["spearman_rho"] is not None][:TOP_DRIVERS]
    fig, (ax,) = new_figure((WIDE_IN[0], 0.9 + 0.35 * max(len(shown), 1)))
    fig.subplots_adjust(left=0.35)
    rhos = np.array([d["spearman_rho"] for d in shown], dtype=float)
    positions = np.arange(len(shown))[::-1]
    ax.barh(positions, rhos, color=np.where(rhos >= 0, "tab:red", "tab:blue"))
    ax.set_yticks(positions, [d["parameter"] for d in shown], fontsize="small")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlim(-1.0, 1.0)
    ax.set_xlabel("Spearman rank correlation with the metric [-]")
    return to_png_base64(fig)


def with_unit(name: str, unit: str) -> str:
    """An axis label ``name [unit]`` (no bracket for '' or a ratio '1'; m/s^2 typeset)."""
    if not unit or unit in ("1", "-"):
        return name
    return f"{name} [{unit.replace('m/s^2', 'm/s$^2$')}]"


def metric_unit(metric: str) -> str:
    """The results registry's unit of the metric column ('' for an unknown column)."""
    try:
        return result_column(metric).unit
    except KeyError:
        return ""


@default_style
def metric_against_driver(x: np.ndarray, metric: np.ndarray, threshold: float,
                          parameter: str, metric_name: str, parameter_unit: str = "",
                          metric_unit_text: str = "") -> str:
    """Scatter of the metric against one sampled parameter, with the study's threshold
    line; axes labelled with their units."""
    fig, (ax,) = new_figure(WIDE_IN)
    above = metric > threshold
    ax.plot(x[~above], metric[~above], ls="none", marker="o", ms=4, label="below threshold")
    ax.plot(x[above], metric[above], ls="none", marker="o", ms=4, color="tab:red",
            label="above threshold")
    ax.axhline(threshold, color="tab:red", ls="--", lw=1.0,
               label=f"study threshold {threshold:g}")
    ax.set_xlabel(with_unit(parameter, parameter_unit))
    ax.set_ylabel(with_unit(metric_name, metric_unit_text))
    ax.legend(loc="best", fontsize="small")
    return to_png_base64(fig)


def _percent(value) -> str:
    return "–" if value is None else f"{100.0 * value:.2f} %"


def _rows(drivers: list[dict]) -> list[dict]:
    fmt = lambda v, f: "–" if v is None else format(v, f)  # noqa: E731
    return [{"parameter": d["parameter"], "rho": fmt(d["spearman_rho"], "+.3f"),
             "p_value": fmt(d["p_value"], ".2g")} for d in drivers]


def sample_key(results: pd.DataFrame, samples: pd.DataFrame) -> str:
    """The results column ``samples.parquet``'s run ids name: ``run_id``, or ``series_id``
    when the samples are drawn per launch series and the rows are its launches."""
    if results["run_id"].isin(samples["run_id"]).any() or SERIES_ID not in results:
        return "run_id"
    return SERIES_ID if results[SERIES_ID].isin(samples["run_id"]).any() else "run_id"


def _sampled_units(results: pd.DataFrame, samples: pd.DataFrame, metric: str,
                   key: str) -> pd.DataFrame:
    """One row per sampled unit (a run, or a series of launches): its condition, the sample
    values, and ``value``: the metric (a series': its worst launch), NaN when any of its
    rows failed or is not scored."""
    rows = results[results[key].isin(samples["run_id"])]
    value = pd.to_numeric(rows[metric], errors="coerce").where(rows["status"] == "ok")
    frame = pd.DataFrame({"unit": rows[key].astype(str), "condition": condition_labels(rows),
                          "value": value})
    units = frame.groupby("unit", sort=False).agg(
        condition=("condition", "first"), value=("value", "max"),
        missing=("value", lambda v: bool(v.isna().any())))
    units.loc[units["missing"], "value"] = np.nan
    params = samples.drop(columns="sample", errors="ignore").set_index("run_id")
    return units.drop(columns="missing").join(params, how="inner")


def _top_drivers_text(units: pd.DataFrame, parameters: list[str], n_top: int = 3) -> str:
    ranked = [d for d in robustness.rank_drivers(units[parameters], units["value"].to_numpy())
              if d["spearman_rho"] is not None][:n_top]
    return ", ".join(f"{d['parameter']} ({d['spearman_rho']:+.2f})" for d in ranked) or "–"


def condition_rows(results: pd.DataFrame, samples: pd.DataFrame, content: dict) -> list[dict]:
    """P(metric > threshold) with its two-sided Clopper-Pearson interval (at the confidence
    of robustness.json) and the top drivers, per condition; [] with a single condition.

    robustness.json holds one figure over every sampled run; these are computed here from
    the results with ``robustness.exceedances`` / ``clopper_pearson`` / ``rank_drivers``.
    A series counts once: it exceeds when its worst launch does. ``worst`` is the largest
    metric value of the condition's counted units (a series': its worst launch).
    """
    key = sample_key(results, samples)
    units = _sampled_units(results, samples, content["metric"], key)
    if units["condition"].nunique() < 2:
        return []
    parameters = [c for c in samples.columns if c not in ("run_id", "sample")]
    rows = []
    for condition, group in units.groupby("condition", sort=True, observed=True):
        finite = group[np.isfinite(group["value"].to_numpy(float))]
        x, n = robustness.exceedances(finite["value"].to_numpy(float), content["threshold"])
        low, high = robustness.clopper_pearson(x, n, content["confidence"])
        worst = float(finite["value"].max()) if n else None
        rows.append({"condition": str(condition), "n": n, "x": x,
                     "n_unscored": len(group) - n,
                     "p": x / n if n else None, "low": low if n else None,
                     "high": high if n else None, "worst_value": worst,
                     "worst": "–" if worst is None else f"{worst:.3f}",
                     "p_exceed": _percent(x / n if n else None),
                     "ci_low": _percent(low if n else None),
                     "ci_high": _percent(high if n else None),
                     "drivers": _top_drivers_text(finite, parameters)})
    return rows


@default_style
def condition_intervals(rows: list[dict], metric: str, threshold: float, confidence: float,
                        p_max: float | None = None) -> str:
    """One horizontal interval bar per condition on one axis: P(metric > threshold) [%]
    with its two-sided Clopper-Pearson interval at ``confidence`` (``condition_rows``),
    the point estimate marked; dotted: the requirement ``p_max`` when the study states one."""
    shown = [r for r in rows if r["p"] is not None]
    fig, (ax,) = new_figure((WIDE_IN[0], 0.9 + 0.4 * max(len(shown), 1)))
    fig.subplots_adjust(left=0.2)
    positions = np.arange(len(shown))[::-1]
    p = np.array([100.0 * r["p"] for r in shown])
    low = np.array([100.0 * r["low"] for r in shown])
    high = np.array([100.0 * r["high"] for r in shown])
    ax.errorbar(p, positions, xerr=np.vstack([p - low, high - p]), fmt="o", color="tab:red",
                ecolor="tab:gray", elinewidth=6, capsize=0,
                label=f"P and its {100.0 * confidence:g} % interval")
    if p_max is not None:
        ax.axvline(100.0 * p_max, color="k", ls=":", lw=1.0,
                   label=f"requirement P < {100.0 * p_max:g} %")
    ax.set_yticks(positions, [r["condition"] for r in shown], fontsize="small")
    ax.set_xlim(-2.0, 102.0)   # an estimate at 0 % or 100 % stays visible
    ax.set_ylim(-0.7, len(shown) - 0.3)
    unit = metric_unit(metric)
    unit_text = "" if unit in ("", "1") else " " + unit.replace("m/s^2", "m/s$^2$")
    ax.set_xlabel(f"P({metric} > {threshold:g}{unit_text}) [%]")
    ax.legend(loc="best", fontsize="small")
    return to_png_base64(fig)


def side_by_side(rows: list[dict], content: dict, word: str) -> dict | None:
    """The per-condition figures with a column per condition (the template's
    ``robustness-side-by-side`` table) and their interval figure; None with one condition."""
    if not rows:
        return None
    unit = metric_unit(content["metric"])
    unit_text = "" if unit in ("", "1") else f" [{unit.replace('m/s^2', 'm/s²')}]"
    stated = content.get("requirement")
    # (row name, a cell per condition, numeric: right-aligned)
    table = [("probability", [r["p_exceed"] for r in rows], True),
             (f"{100.0 * content['confidence']:g} % interval",
              [f"[{r['ci_low']}, {r['ci_high']}]" for r in rows], True),
             (f"{word} exceeding", [f"{r['x']} of {r['n']}" for r in rows], True),
             (f"worst {content['metric']}{unit_text}", [r["worst"] for r in rows], True),
             ("not scored", [str(r["n_unscored"]) for r in rows], True),
             ("top drivers (Spearman rho)", [r["drivers"] for r in rows], False)]
    png = condition_intervals(rows, content["metric"], content["threshold"],
                              content["confidence"], stated["p_max"] if stated else None)
    return {"conditions": [r["condition"] for r in rows], "rows": table, "figure": {
        "png": png, "alt": "Probability of exceeding the threshold per condition with its "
        "interval", "caption": f"P({content['metric']} > {content['threshold']:g}) per "
        f"condition [%]: dot the estimate, bar its {100.0 * content['confidence']:g} % "
        "Clopper-Pearson interval" + ("; dotted: the requirement p_max" if stated else "")
        + "."}}


def robustness_metric(archive_dir: str | Path) -> tuple[str, float] | None:
    """The robustness study's (metric column, threshold), or None without robustness.json."""
    outputs = robustness.read_outputs(archive_dir)
    if outputs is None:
        return None
    return str(outputs[0]["metric"]), float(outputs[0]["threshold"])


def robustness_context(archive_dir: str | Path, results: pd.DataFrame) -> dict | None:
    """The section's context, or None when the archive has no robustness outputs."""
    outputs = robustness.read_outputs(archive_dir)
    if outputs is None:
        return None
    content, samples = outputs
    key = sample_key(results, samples)
    ok = results[results["status"] == "ok"].merge(samples, left_on=key, right_on="run_id",
                                                  suffixes=("", "_sample"))
    metric = pd.to_numeric(ok[content["metric"]], errors="coerce").to_numpy(float)
    top = next((d["parameter"] for d in content["drivers"] if d["spearman_rho"] is not None), None)
    units = content.get("parameter_units") or {}
    scatter, onset = None, ""
    if top is not None:
        onset = onset_text(ok[top].to_numpy(float), metric, content["threshold"], top,
                           units.get(top, ""))
        scatter = metric_against_driver(ok[top].to_numpy(float), metric, content["threshold"],
                                        top, content["metric"], units.get(top, ""),
                                        metric_unit(content["metric"]))
    # a sampled unit: a run, or a whole series of launches (its rows share one sample)
    n_units = int(results.loc[results[key].isin(samples["run_id"]), key].nunique())
    return {
        "answer": {**answer(content, key == SERIES_ID, n_units),
                   "onset": onset.removeprefix("; ")},
        "conditions": side_by_side(condition_rows(results, samples, content), content,
                                   _unit_word(key == SERIES_ID)),
        "per_series": key == SERIES_ID, "unit_word": _unit_word(key == SERIES_ID),
        "metric": content["metric"], "threshold": f"{content['threshold']:g}",
        "metric_unit": metric_unit(content["metric"]),
        "p_exceed": _percent(content["p_exceed"]), "ci_low": _percent(content["ci_low"]),
        "ci_high": _percent(content["ci_high"]),
        "confidence": f"{100.0 * content['confidence']:g} %", "n": content["n"],
        "n_failed": n_units - content["n"], "n_units": n_units,
        "drivers": _rows(content["drivers"]),
        "bars": {"png": driver_bars(content["drivers"]), "alt": "Spearman rank correlation "
                 "of each sampled parameter with the metric", "caption": "Rank correlation "
                 "of the top drivers with the metric (red: raises it, blue: lowers it)."},
        "scatter": None if scatter is None else {
            "png": scatter, "alt": f"{content['metric']} against {top}",
            "caption": f"{content['metric']} against the top driver {top}; dashed: the "
                       f"study's threshold {content['threshold']:g} ([robustness] threshold)"
                       f"{onset}."},
    }


def _unit_word(per_series: bool) -> str:
    return "series of launches" if per_series else "runs"


def answer(content: dict, per_series: bool, n_units: int) -> dict:
    """The study's answer in words (the report's first screen, ``run``'s terminal):
    ``probability`` (P, its interval and what was counted) and ``requirement`` (the stated
    ``p_max`` and whether it is met, or that none is stated)."""
    metric, threshold = content["metric"], content["threshold"]
    unit = metric_unit(metric)
    unit_text = "" if unit in ("", "1") else f" {unit}"
    word = _unit_word(per_series)
    counted = content["n"]
    exceeding = content.get("x")
    if exceeding is None and content.get("p_exceed") is not None:
        exceeding = int(round(content["p_exceed"] * counted))
    of = f"{exceeding} of {counted} {word}" if exceeding is not None else f"{counted} {word}"
    judged = " (a series by its worst launch)" if per_series else ""
    unscored = n_units - counted
    probability = (f"P({metric} > {threshold:g}{unit_text}) = {_percent(content['p_exceed'])}, "
                   f"{100.0 * content['confidence']:g} % interval [{_percent(content['ci_low'])}, "
                   f"{_percent(content['ci_high'])}]: {of} exceed{judged}"
                   + (f"; {unscored} {word} failed or unscored, not counted" if unscored else ""))
    stated = content.get("requirement")
    if stated:
        verdict = "met" if stated["passed"] else "not met"
        requirement = (f"requirement P < {100.0 * stated['p_max']:g} % at "
                       f"{100.0 * stated['confidence']:g} % confidence: {verdict} (upper "
                       f"bound {_percent(stated['upper_bound'])})")
    else:
        requirement = "no requirement stated ([robustness] p_max)"
    return {"probability": probability, "requirement": requirement,
            "met": None if not stated else bool(stated["passed"])}


def answer_lines(archive_dir: str | Path, results: pd.DataFrame) -> list[str]:
    """The study's answer as terminal lines (``answer``), [] without robustness outputs."""
    outputs = robustness.read_outputs(archive_dir)
    if outputs is None:
        return []
    content, samples = outputs
    key = sample_key(results, samples)
    n_units = int(results.loc[results[key].isin(samples["run_id"]), key].nunique())
    found = answer(content, key == SERIES_ID, n_units)
    return [f"robustness: {found['probability']}", f"robustness: {found['requirement']}"]


def onset_text(x: np.ndarray, metric: np.ndarray, threshold: float, parameter: str,
               unit: str) -> str:
    """Where the exceedances start along the top driver: '; exceedances from about
    <parameter> = <smallest value that exceeds> <unit> (none below <largest value under it
    that did not>)', '' when nothing exceeds; for a driver that lowers the metric, the
    largest value that exceeds and 'up to'."""
    finite = np.isfinite(x) & np.isfinite(metric)
    x, metric = x[finite], metric[finite]
    above = metric > threshold
    if not above.any():
        return ""
    unit_text = "" if unit in ("", "1") else f" {unit}"
    rises = np.corrcoef(x, metric)[0, 1] >= 0 if x.size > 1 and x.std() > 0 else True
    if rises:
        onset = float(x[above].min())
        quiet = x[~above & (x < onset)]
        tail = f" (none exceeds below it; the largest quiet value is {quiet.max():.3g})" \
            if quiet.size else ""
        return f"; exceedances from about {parameter} = {onset:.3g}{unit_text}{tail}"
    onset = float(x[above].max())
    return f"; exceedances up to about {parameter} = {onset:.3g}{unit_text}"
