"""Campaign report sections for launch series, lining temperature and judder kind (issue 12).

Pure on the results frame. The columns come from the thermal and forcing parts of issue 12
(``launch``: 1-based index of an engagement in its series; ``series_id``;
``interface_temperature_max_c`` [degC]: the peak friction-interface temperature of that
engagement; ``judder_kind``: ``scoring.kind.KINDS``). Each part of the section
is drawn only when its columns are in the results, so an archive without them renders as
before:

- the peak interface temperature [degC] against the launch, one line per condition;
- the judder amplitude [m/s^2] against the launch, same lines, the amplitude limit dashed;
- the judder kind counted per condition.

A *condition* is what tells runs apart besides the sampled scatter: the values of whichever
of material, driver and variant take more than one value in the results ("all runs" when
none do). Where a condition has several runs at one launch (a sampled campaign), the line
is their median and the band holds the middle ``BAND`` of them. Numbers become strings
here; every text goes through jinja2's autoescape in the template.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from clutch_judder.scoring.columns import result_column

from clutch_judder.report.figures import (LEGEND_OUT, default_style, limit_line,
                                          summary_figure, to_png_base64)

LAUNCH, SERIES_ID = "launch", "series_id"
TEMPERATURE, KIND, AMPLITUDE = "interface_temperature_max_c", "judder_kind", "amplitude_m_s2"
# ``scoring.kind.KINDS`` in its order (not imported: the report does not load the scorer)
KINDS = ("self-excited", "forced", "both", "transient", "none")
CONDITION_KEYS = ("material", "driver", "variant")
ALL_RUNS = "all runs"
# Quantiles of the band around the median: the middle 80 % of a condition's runs.
BAND = (0.1, 0.9)
MAX_LEGEND_CONDITIONS = 12  # beyond, lines are thin and only their count is given
MAX_TABLE_CONDITIONS = 12   # a per-condition table groups by fewer keys beyond this many rows


def condition_keys(results: pd.DataFrame, max_conditions: int | None = None) -> list[str]:
    """The keys of material / driver / variant that take more than one value; with
    ``max_conditions``, only as many of them (in that order, at least the first) as keep
    the number of distinct conditions within it: a table per condition stays short."""
    varying = [k for k in CONDITION_KEYS if k in results and results[k].nunique() > 1]
    if max_conditions is None:
        return varying
    kept = varying[:1]
    for key in varying[1:]:
        if len(results[kept + [key]].drop_duplicates()) > max_conditions:
            break
        kept.append(key)
    return kept


def condition_labels(results: pd.DataFrame, max_conditions: int | None = None) -> pd.Series:
    """Per row, its condition: the varying ones of material / driver / variant
    (``condition_keys``), joined; a categorical in the order the results first meet them
    (the campaign's run order)."""
    varying = condition_keys(results, max_conditions)
    if not varying:
        labels = pd.Series(ALL_RUNS, index=results.index, dtype=object)
    else:  # joined column-wise: the row-wise " / ".join took ~0.15 s at 1,000 runs
        labels = results[varying[0]].astype(str)
        for key in varying[1:]:
            labels = labels + " / " + results[key].astype(str)
    return pd.Series(pd.Categorical(labels, categories=list(dict.fromkeys(labels))),
                     index=results.index)


def has_series(results: pd.DataFrame) -> bool:
    """Whether the results hold launch series (a ``launch`` column reaching 2 or more)."""
    if LAUNCH not in results:
        return False
    return bool((pd.to_numeric(results[LAUNCH], errors="coerce") > 1).any())


def launch_statistics(results: pd.DataFrame, column: str) -> pd.DataFrame:
    """Per condition and launch over the completed runs with a finite ``column``: median,
    low and high (the ``BAND`` quantiles) and n. Columns: condition, launch, median, low,
    high, n; in condition order (``condition_labels``), then by launch."""
    ok = results[results["status"] == "ok"]
    frame = pd.DataFrame({"condition": condition_labels(ok),
                          "launch": pd.to_numeric(ok[LAUNCH], errors="coerce"),
                          "value": pd.to_numeric(ok[column], errors="coerce")})
    frame = frame[np.isfinite(frame["value"]) & np.isfinite(frame["launch"])]
    grouped = frame.groupby(["condition", "launch"], sort=True, observed=True)["value"]
    stats = grouped.agg(median="median", n="size")
    stats["low"] = grouped.quantile(BAND[0])
    stats["high"] = grouped.quantile(BAND[1])
    return stats.reset_index()[["condition", "launch", "median", "low", "high", "n"]]


@default_style
def launch_figure(stats: pd.DataFrame, ylabel: str, limit: float | None = None) -> str:
    """A quantity against the launch number: one line (median) per condition, its band
    shaded where a launch has several runs, the ``limit`` dashed if given."""
    fig, ax = summary_figure()
    conditions = list(dict.fromkeys(stats["condition"]))
    few = len(conditions) <= MAX_LEGEND_CONDITIONS
    for i, condition in enumerate(conditions):
        rows = stats[stats["condition"] == condition]
        colour = f"C{i % 10}" if few else "tab:blue"
        style = {"marker": "o", "ms": 4, "lw": 1.2, "label": str(condition)} if few else \
            {"lw": 0.6, "alpha": 0.4}
        ax.plot(rows["launch"], rows["median"], color=colour, **style)
        if (rows["n"] > 1).any():
            ax.fill_between(rows["launch"], rows["low"], rows["high"], color=colour,
                            alpha=0.15 if few else 0.05, lw=0)
    limit_line(ax, limit)
    ax.set_xlabel("launch in the series [-]")
    ax.set_ylabel(ylabel)
    ax.xaxis.get_major_locator().set_params(integer=True)
    if conditions:
        ax.legend(title="condition" if few else f"{len(conditions)} conditions", **LEGEND_OUT)
    return to_png_base64(fig)


def _band_text(stats: pd.DataFrame) -> str:
    if not (stats["n"] > 1).any():
        return ""
    return (f"; line: median over the condition's runs at that launch, band: their "
            f"{100 * BAND[0]:g}-{100 * BAND[1]:g} % quantiles")


def _launch_entry(results: pd.DataFrame, column: str, ylabel: str, what: str,
                  limit: float | None = None,
                  limit_name: str = "the verdict limit max_amplitude_m_s2") -> dict | None:
    stats = launch_statistics(results, column)
    if stats.empty:
        return None
    tail = f"; dashed: {limit_name} {limit:g}" if limit is not None else ""
    return {"png": launch_figure(stats, ylabel, limit),
            "alt": f"{what} against the launch number, one line per condition",
            "caption": f"{what} against the launch in the series, one line per condition "
                       f"({stats['condition'].nunique()}){_band_text(stats)}{tail}."}


def kind_counts(results: pd.DataFrame) -> dict:
    """Judder kind counted per condition over the completed runs: headers (the kinds, the
    known ones first, then any other value met, "not classified" for an empty one), rows of
    (condition, counts, n), and ``by``, the keys the conditions are made of (at most
    ``MAX_TABLE_CONDITIONS`` rows: ``condition_keys``)."""
    ok = results[results["status"] == "ok"]
    kinds = ok[KIND].fillna("").astype(str).replace("", "not classified")
    others = sorted(set(kinds) - set(KINDS))
    headers = [k for k in KINDS] + others
    table = pd.crosstab(condition_labels(ok, MAX_TABLE_CONDITIONS), kinds, dropna=False
                        ).reindex(columns=headers, fill_value=0)
    rows = [{"condition": str(condition), "counts": [int(v) for v in counts],
             "n": int(sum(counts))} for condition, counts in zip(table.index, table.values)]
    return {"headers": headers, "rows": rows,
            "by": " / ".join(condition_keys(ok, MAX_TABLE_CONDITIONS)) or "condition"}


def series_context(results: pd.DataFrame, amplitude_limit: float | None,
                   metric: tuple[str, float] | None = None) -> dict | None:
    """The section's context, or None when the results hold neither series nor kinds.

    ``metric``: a robustness study's (column, threshold) from robustness.json; when it is
    another column than ``amplitude_m_s2`` it gets its own per-launch figure too.
    """
    series = has_series(results)
    temperature = (_launch_entry(results, TEMPERATURE, "peak interface temperature [°C]",
                                 "Peak friction-interface temperature")
                   if series and TEMPERATURE in results else None)
    amplitude = (_launch_entry(results, AMPLITUDE, "judder amplitude [m/s$^2$]",
                               "Judder amplitude", amplitude_limit)
                 if series and AMPLITUDE in results else None)
    study = (_metric_entry(results, *metric)
             if series and metric and metric[0] != AMPLITUDE and metric[0] in results else None)
    classified = KIND in results and (results[KIND].fillna("").astype(str) != "").any()
    kinds = kind_counts(results) if classified else None  # none: an archive from before
    if temperature is None and amplitude is None and kinds is None:
        return None
    n_series = int(results[SERIES_ID].nunique()) if series and SERIES_ID in results else None
    n_launches = int(pd.to_numeric(results[LAUNCH], errors="coerce").max()) if series else None
    return {"temperature": temperature, "amplitude": amplitude, "metric": study,
            "metric_name": metric[0] if study else None, "kinds": kinds,
            "n_series": n_series, "n_launches": n_launches}


def _metric_entry(results: pd.DataFrame, column: str, threshold: float) -> dict | None:
    """The robustness metric against the launch, its threshold dashed."""
    try:
        unit = result_column(column).unit
    except KeyError:
        unit = ""
    label = f"{column} [{unit}]" if unit and unit not in ("1", "-") else column
    return _launch_entry(results, column, label.replace("m/s^2", "m/s$^2$"),
                         f"The robustness metric {column}", threshold,
                         "the study's threshold ([robustness] threshold)")
