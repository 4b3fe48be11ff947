"""The page of a measured launch (``log.html``): its traces, the scored window, the spectrum,
the scores; with a replay, the simulated traces over the measured ones and the differences.

Plain data in (the log's signals, results rows, a ``BandSpectrum``), one self-contained HTML
page out (jinja2 autoescape: channel names, file names and every other text of the user's
is escaped).
"""

from __future__ import annotations

import math

import numpy as np

from clutch_judder.report.figures import log_traces, spectrum
from clutch_judder.report.formatting import format_number
from clutch_judder.scoring.columns import result_column

def score_rows(row: dict, absent: dict) -> list[tuple[str, str, str, str]]:
    """(column, value, unit, why it is empty) of each score column of a log's row."""
    out = []
    for name, value in row.items():
        column = result_column(name)
        if column.kind not in ("score",):
            continue
        text = value if isinstance(value, str) else format_number(value, "{:.4g}", "NaN")
        out.append((name, text, column.unit, absent.get(name, "")))
    return out


def comparison_rows(rows) -> list[tuple[str, str, str, str, str]]:
    """The replay comparison (``logs.replay.comparison``) as text cells."""
    def cell(v):
        return v if isinstance(v, str) else format_number(v, "{:.4g}", "NaN")
    return [(label, unit, cell(m), cell(s), cell(d)) for label, unit, m, s, d in rows]


def log_context(log, row: dict, absent: dict, band_hz, band, replay=None,
                compared=None) -> dict:
    """The template's context for ``log.html``."""
    simulated = replay.engagement.signals if replay is not None else None
    return {
        "name": log.path.name, "sha256": log.sha256, "format": log.format,
        "channels": [use.line() for use in log.used],
        "traces": log_traces(log.signals, row, simulated),
        "spectrum": spectrum(band.frequency_hz, band.amplitude, tuple(band_hz),
                             row["dominant_frequency_hz"], "measured acceleration, take-up "
                             "window") if np.size(band.frequency_hz) else "",
        "scores": score_rows(row, absent),
        "window": (format_number(row["takeup_start_s"], "{:.3f}"),
                   format_number(row["lockup_time_s"], "{:.3f}")
                   if math.isfinite(row["lockup_time_s"]) else "never (scored to the end)"),
        "comparison": comparison_rows(compared) if compared else [],
    }


def render_log_page(context: dict) -> str:
    """The HTML of ``log.html``."""
    from clutch_judder.report.render import environment

    return environment().get_template("log.html.j2").render(**context)
