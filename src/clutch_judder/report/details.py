"""Per-run detail of a report: which runs get one, and their figures, drawn in a pool.

A detail section is a run's time histories and take-up spectrum (``report.figures``). They
are drawn for a bounded set of runs (``detail_run_ids``: the ``worst_n`` worst runs whose
histories the archive kept, plus any run asked for), in worker processes that each read
their run's histories from the archive: the parent never holds every history, and drawing
scales with the cores. The campaign report's overview plots go to the same pool
(``draw_figures``), first, so that neither core waits for the other. The sections come back in planned order whatever order the workers
finish in, so the report's bytes do not depend on the pool.
"""

from __future__ import annotations

import heapq
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from clutch_judder.archive.reader import Archive
from clutch_judder.archive.writer import severity_key
from clutch_judder.errors import ArchiveError
from clutch_judder.report import figures
from clutch_judder.report.formatting import format_number
from clutch_judder.run.executor import ProcessExecutor, SerialExecutor
from clutch_judder.scoring.spectrum import band_spectrum

SPECTRUM_SIGNAL = "vehicle_accel_m_s2"
# Up to this many runs the figures are drawn in this process: a pool costs more than it saves.
SERIAL_DETAIL_RUNS = 2
# What a figure worker imports before its first task. In a campaign the fork server already
# runs (it preloaded the pipeline, which it keeps: executor._start_forkserver), and each
# worker imports the rest itself; for ``clutch-judder report`` the server imports this once.
WORKER_MODULES = ("clutch_judder.report.details",)


def takeup_spectrum(window: pd.DataFrame, band_hz: tuple[float, float], lockup_time_s: float):
    """Spectrum of the primary signal over a take-up window: ``(freq_hz, amp, dominant_hz)``,
    by ``scoring.spectrum.band_spectrum`` (the same detrending as the score)."""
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


def detail_run_ids(archive, worst_n: int, named: tuple[str, ...] = (),
                   stored: list[str] | None = None) -> list[str]:
    """Runs (planned order) that get a detail section: the ``worst_n`` worst completed runs
    whose histories are stored (``stored``, default ``archive.timeseries_run_ids()``; by
    ``archive.severity_key``), and every run in ``named``."""
    ids = list(archive.results["run_id"])
    order = {run_id: i for i, run_id in enumerate(ids)}
    stored = set(archive.timeseries_run_ids() if stored is None else stored)
    rows = [row for row in archive.results.to_dict("records")
            if row["status"] == "ok" and row["run_id"] in stored]
    worst = heapq.nsmallest(worst_n, rows, key=lambda row: severity_key(row, order))
    chosen = {row["run_id"] for row in worst} | set(named)
    return [run_id for run_id in ids if run_id in chosen]


def text_of(value) -> str:
    """A cell as text: '' for None / NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return str(value)


def figure_entry(png: str, alt: str, caption: str) -> dict:
    """A figure as the template shows it: base64 PNG, alt text, caption."""
    return {"png": png, "alt": alt, "caption": caption}


def run_figures(row: dict, ts_one_run: pd.DataFrame, band_hz) -> list[dict]:
    """The time-history and spectrum figures of one run (empty if it has no histories).

    The spectrum marks the run's dominant frequency as scored (the fit's, the one in the
    table and the archive), so every view of a run shows one frequency; the caption says
    that the post-lock-up shuffle, below the band, is not scored.
    """
    if ts_one_run.empty:
        return []
    run_id = text_of(row["run_id"])
    takeup_s, lockup_s = float(row["takeup_start_s"]), float(row["lockup_time_s"])
    label = f"{run_id} ({text_of(row['material_name'])})"
    history = figures.time_history(ts_one_run, takeup_s, lockup_s, run_id)
    freq_hz, amp, _ = takeup_spectrum(takeup_rows(ts_one_run, takeup_s, lockup_s),
                                      band_hz, lockup_s)
    dominant_hz = float(row["dominant_frequency_hz"])
    spec = figures.spectrum(freq_hz, amp, band_hz, dominant_hz, run_id)
    band = f"{band_hz[0]:g}-{band_hz[1]:g} Hz"
    envelope, peak = (format_number(row.get(c), "{:.3f}", "n/a")
                      for c in ("amplitude_m_s2", "peak_amplitude_m_s2"))
    return [
        figure_entry(history, f"Time histories of run {label}: flywheel and disc speed, clamp load, "
                "vehicle acceleration", "Time histories; shaded: take-up, dashed: lock-up. Only "
                "the take-up is scored: after lock-up the vehicle acceleration is dominated by "
                f"the driveline shuffle (about 1.4 Hz, below the {band} judder band), which is "
                "not scored."),
        figure_entry(spec, f"Spectrum of the vehicle acceleration of run {label} during take-up",
                f"Take-up spectrum of the vehicle acceleration; shaded: band {band}; marked: "
                f"the run's dominant frequency {dominant_hz:.2f} Hz (the fit's, as in the "
                "table and the archive). The height is the Hann-windowed spectral amplitude "
                "of the detrended take-up, an average over the window: lower than the "
                f"table's amplitude (the fitted envelope's mean, amplitude_m_s2 {envelope} "
                f"m/s²) and the band-passed peak (peak_amplitude_m_s2 {peak} m/s²)."),
    ]


def draw_run(archive_dir: str, row: dict, band_hz: tuple[float, float],
             schema_version: int) -> list[dict]:
    """Worker task: read one run's histories from the archive at ``archive_dir`` and draw them.

    The run is read through an ``Archive`` of its own row (``row``, ``schema_version``: the
    layout), not by re-reading the archive's whole results table for every run.
    """
    archive = Archive(results=pd.DataFrame([row]), path=Path(archive_dir),
                      provenance={"schema_version": schema_version})
    series = archive.timeseries(row["run_id"]).sort_values("time_s")
    return run_figures(row, series, band_hz)


# How a worker reports a run whose histories it could not read (``executor``'s one-line
# "<ExcType>: <message>" of the ``ArchiveError`` that ``Archive.timeseries`` raised).
UNREADABLE = "ArchiveError: "


def _draw(task: tuple) -> object:
    """Worker task: ``fn(*args)`` for a task ``(fn, args)`` (``fn`` a module-level function)."""
    fn, args = task
    return fn(*args)


def draw_figures(archive, rows: list[dict], band_hz, jobs: int | None = None,
                 calls: tuple = ()) -> tuple[list, list]:
    """(the figures of every run in ``rows``, the results of ``calls``), each in its order.

    ``calls`` are further figures as ``(fn, args)`` (the overview plots). Everything is drawn
    in one process pool of up to ``jobs`` workers (default one per CPU), ``calls`` first (the
    longest tasks), so that the pool stays balanced; in this process when at most
    ``SERIAL_DETAIL_RUNS`` runs are drawn or one job is asked for. A worker reads its run from
    the archive itself.
    """
    version = archive.schema_version
    tasks = list(calls) + [(draw_run, (str(archive.path), row, tuple(band_hz), version))
                           for row in rows]
    workers = min(jobs or os.cpu_count() or 1, len(tasks))
    executor = (SerialExecutor() if workers <= 1 or len(rows) <= SERIAL_DETAIL_RUNS
                else ProcessExecutor(workers, preload=WORKER_MODULES))
    drawn: list = [None] * len(tasks)
    for index, outcome in executor.map_unordered(_draw, tasks):
        if not outcome.ok and index >= len(calls) and outcome.error.startswith(UNREADABLE):
            # a damaged time-series file: the report goes on without that run's figures
            archive.skip_unreadable(rows[index - len(calls)]["run_id"],
                                    outcome.error.removeprefix(UNREADABLE))
            drawn[index] = []
            continue
        if not outcome.ok:
            what = (f"figures of run {rows[index - len(calls)]['run_id']}"
                    if index >= len(calls) else f"figure {tasks[index][0].__name__}")
            raise ArchiveError(f"{archive.path}: {what}: {outcome.error}")
        drawn[index] = outcome.value
    return drawn[len(calls):], drawn[:len(calls)]


def draw_runs(archive, rows: list[dict], band_hz, jobs: int | None = None) -> list:
    """The figures of every run in ``rows`` (in that order), drawn as ``draw_figures`` does."""
    return draw_figures(archive, rows, band_hz, jobs)[0]
