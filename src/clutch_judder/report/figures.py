"""Report figures: matplotlib (Agg) plots returned as base64 PNG strings.

Every function takes plain DataFrames / arrays and returns the PNG as base64 text, ready for
``<img src="data:image/png;base64,...">``. Figures are built on ``matplotlib.figure.Figure``
directly (no pyplot state), drawn with matplotlib's default style regardless of the user's
matplotlibrc, and saved without a ``Software`` tag, so the same input gives the same bytes.

matplotlib is imported when the first figure is drawn (~0.4 s), not with this module: a
command that draws nothing (``--help``, ``run --dry-run``, the workers of a campaign) does
not pay for it. The per-run figures (``time_history``, ``spectrum``) reuse one figure per
process (``_reused``): creating its axes and ticks cost more than drawing it.
"""

from __future__ import annotations

import base64
import functools
import io
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 100
# The size [in] of a full-width figure of one row (the report's time histories, the
# robustness and sign-off plots); ``new_figure(WIDE_IN)``.
WIDE_IN = (8.0, 3.2)
_TALL_IN = (8.0, 7.0)
_SHADE = {"color": "tab:orange", "alpha": 0.15, "lw": 0}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


# Fixed margins [in] instead of constrained layout, whose solver was 40 % of a report's time.
_MARGIN_IN = {"left": 0.95, "right": 0.2, "bottom": 0.55, "top": 0.4}


def agg_figure(size_in: tuple[float, float], **kwargs) -> Figure:
    """A ``Figure`` of ``size_in`` [in] at ``DPI`` on an Agg canvas (``kwargs`` to Figure)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, dpi=DPI, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def new_figure(size_in: tuple[float, float], nrows: int = 1,
                sharex: bool = False) -> tuple[Figure, np.ndarray]:
    """A figure with ``nrows`` stacked axes, sized ``size_in`` [in] (width, height), on an
    Agg canvas, with the report's fixed margins and a light grid on each axes; returns the
    figure and its axes (an array, one per row). Draw inside ``default_style``."""
    fig = agg_figure(size_in)
    width_in, height_in = size_in
    fig.subplots_adjust(left=_MARGIN_IN["left"] / width_in,
                        right=1.0 - _MARGIN_IN["right"] / width_in,
                        bottom=_MARGIN_IN["bottom"] / height_in,
                        top=1.0 - _MARGIN_IN["top"] / height_in, hspace=0.12)
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, lw=0.5, alpha=0.5)
    return fig, axes


def default_style(plot):
    """Decorator: ``plot`` draws with matplotlib's default style, whatever the user's
    matplotlibrc says (so a report's figures do not depend on the machine)."""

    @functools.wraps(plot)
    def wrapper(*args, **kwargs):
        import matplotlib.style

        with matplotlib.style.context("default"):
            return plot(*args, **kwargs)

    return wrapper


def to_png_base64(fig: Figure) -> str:
    """Render ``fig`` to PNG and return it as base64 ASCII text.

    The pixels are Agg's, as ``savefig(format="png", dpi=DPI)`` writes them (the same draw),
    stored as RGB when every pixel is opaque (the default white figure: the same picture in
    3/4 of the data, ~25 % less zlib time and ~9 % fewer bytes), else as RGBA; the PNG keeps
    the DPI and has no text chunks (no ``Software`` tag), so equal figures give equal bytes.
    """
    from PIL import Image

    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    image = Image.frombuffer("RGBA", (rgba.shape[1], rgba.shape[0]), rgba, "raw", "RGBA", 0, 1)
    if rgba[..., 3].min() == 255:
        image = image.convert("RGB")  # drops the alpha byte (no compositing), in C
    buffer = io.BytesIO()
    image.save(buffer, format="png", dpi=(DPI, DPI))
    return base64.b64encode(buffer.getvalue()).decode("ascii")


# One figure per kind and process for the per-run figures, made on first use.
_REUSED: dict[str, tuple] = {}


def _reused(kind: str, make):
    """The figure parts ``make()`` returns, made once per process for ``kind`` and reused.

    A reused figure is reset by its caller (data, marks, title, legend, limits) so that it
    draws the same pixels as a new one (tests/unit/test_report.py compares the two).
    """
    if kind not in _REUSED:
        _REUSED[kind] = make()
    return _REUSED[kind]


def _replace_marks(parts: dict, marks: list) -> None:
    """Remove the run-specific artists of the previous figure, remember ``marks`` instead."""
    for artist in parts["marks"]:
        artist.remove()
    parts["marks"] = marks


def _rescale(axes) -> None:
    """Data limits from the artists now present, then the view (every axes before any view:
    shared axes scale on each other's limits)."""
    for ax in axes:
        ax.relim()
    for ax in axes:
        ax.autoscale_view()


def _mark_takeup(ax, takeup_start_s: float, lockup_time_s: float, end_s: float) -> list:
    """Shade the take-up window and mark lock-up with a dashed line (if there is one); the
    artists added."""
    added = []
    if np.isfinite(takeup_start_s):
        window_end_s = lockup_time_s if np.isfinite(lockup_time_s) else end_s
        added.append(ax.axvspan(takeup_start_s, window_end_s, **_SHADE))
    if np.isfinite(lockup_time_s):
        added.append(ax.axvline(lockup_time_s, color="k", ls="--", lw=0.8))
    return added


@default_style
def time_history(ts_one_run: pd.DataFrame, takeup_start_s: float, lockup_time_s: float,
                 title: str, note: str = "") -> str:
    """Four stacked time histories of one take-up, after the paper's Figs. 5-7.

    Panels share time [s]: flywheel (engine) speed [rpm], clutch disc speed [rpm] (with the
    flywheel speed faint behind it, so lock-up shows as the two meeting), clamp load [N] and
    vehicle fore-aft acceleration [m/s^2]. The take-up window ``takeup_start_s`` ..
    ``lockup_time_s`` (or the end of the run if it never locks up, NaN) is shaded; lock-up is
    a dashed line; a key on the clamp-load panel says so. ``note`` (e.g. the verdict, frequency,
    amplitude and fail reason) is boxed in the acceleration panel's top left.
    """
    parts = _reused("time_history", _history_parts)
    parts["note"].set_text(note)
    parts["note"].set_visible(bool(note))
    t_s = ts_one_run["time_s"].to_numpy(float)
    engine_rpm = ts_one_run["engine_speed_rpm"].to_numpy(float)
    columns = (engine_rpm, engine_rpm, ts_one_run["disc_speed_rpm"].to_numpy(float),
               ts_one_run["clamp_load_n"].to_numpy(float),
               ts_one_run["vehicle_accel_m_s2"].to_numpy(float))
    for line, values in zip(parts["lines"], columns):
        line.set_data(t_s, values)
    end_s = float(t_s[-1]) if t_s.size else float("nan")
    _replace_marks(parts, [mark for ax in parts["axes"]
                           for mark in _mark_takeup(ax, takeup_start_s, lockup_time_s, end_s)])
    _rescale(parts["axes"])
    parts["axes"][0].set_title(title, fontsize="medium")
    return to_png_base64(parts["figure"])


def _history_parts() -> dict:
    """The time-history figure without data: axes, labels, legend, and its five lines
    (flywheel; flywheel faint and disc; clamp load; vehicle acceleration)."""
    fig, axes = new_figure(_TALL_IN, nrows=4, sharex=True)
    ax_engine, ax_disc, ax_clamp, ax_accel = axes
    lines = [ax_engine.plot([], [], lw=1.0)[0],
             ax_disc.plot([], [], lw=0.8, color="0.7", label="flywheel")[0],
             ax_disc.plot([], [], lw=1.0, color="tab:purple", label="disc")[0],
             ax_clamp.plot([], [], lw=1.0, color="tab:green")[0],
             ax_accel.plot([], [], lw=0.8, color="tab:red")[0]]
    ax_engine.set_ylabel("flywheel [rpm]")
    ax_disc.set_ylabel("disc [rpm]")
    ax_disc.legend(loc="lower right", fontsize="small")  # "best" scans every point: slow
    ax_clamp.set_ylabel("clamp load [N]")
    ax_clamp.legend(handles=_takeup_key(), loc="lower right", fontsize="small")
    ax_accel.set_ylabel("accel. [m/s$^2$]")
    ax_accel.set_xlabel("time [s]")
    note = ax_accel.text(0.01, 0.97, "", transform=ax_accel.transAxes, va="top", ha="left",
                         fontsize="small", bbox={"facecolor": "white", "alpha": 0.85,
                                                 "edgecolor": "0.6", "lw": 0.5})
    return {"figure": fig, "axes": list(axes), "lines": lines, "marks": [], "note": note}


def _takeup_key() -> list:
    """Legend handles for the take-up shading and the lock-up line (``_mark_takeup``)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    return [Patch(facecolor=_SHADE["color"], alpha=_SHADE["alpha"],
                  label="take-up (the scored window)"),
            Line2D([], [], color="k", ls="--", lw=0.8, label="lock-up")]


@default_style
def spectrum(freq_hz, amp, band_hz: tuple[float, float], dominant_hz: float, title: str) -> str:
    """Amplitude spectrum [signal units] against frequency [Hz], judder band shaded.

    The dominant in-band frequency ``dominant_hz`` (NaN if none) is marked with a dot.
    """
    freq_hz = np.asarray(freq_hz, float)
    amp = np.asarray(amp, float)
    parts = _reused("spectrum", _spectrum_parts)
    (ax,) = parts["axes"]
    parts["lines"][0].set_data(freq_hz, amp)
    marks = [ax.axvspan(band_hz[0], band_hz[1], **_SHADE,
                        label=f"band {band_hz[0]:g}-{band_hz[1]:g} Hz")]
    if np.isfinite(dominant_hz) and freq_hz.size:
        peak = amp[int(np.argmin(np.abs(freq_hz - dominant_hz)))]
        marks += ax.plot([dominant_hz], [peak], "o", color="tab:red",
                         label=f"dominant {dominant_hz:.2f} Hz")
    _replace_marks(parts, marks)
    upper_hz = min(float(freq_hz.max()), 3.0 * band_hz[1]) if freq_hz.size else band_hz[1]
    ax.set_xlim(0.0, upper_hz)
    _rescale(parts["axes"])
    ax.set_title(title, fontsize="medium")
    ax.legend(loc="best", fontsize="small")
    return to_png_base64(parts["figure"])


def _spectrum_parts() -> dict:
    """The spectrum figure without data: one axes, its labels and the spectrum's line."""
    fig, (ax,) = new_figure(WIDE_IN)
    lines = ax.plot([], [], lw=1.0)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("spectral amplitude [m/s$^2$]")
    return {"figure": fig, "axes": [ax], "lines": lines, "marks": []}


def _ok_runs(results: pd.DataFrame) -> pd.DataFrame:
    return results[results["status"] == "ok"]


# Label and legend limits that keep summary plots readable from 10 to 1,000 runs.
MAX_POINT_LABELS = 12     # label points with their material only up to this many points
MAX_BAR_MATERIALS = 15    # per-material bars up to this many materials, else distributions
MAX_LEGEND_MATERIALS = 12  # a legend entry per mu-v curve up to this many materials
MAX_LEGEND_DRIVERS = 10   # a colour (and legend entry) per driver up to this many drivers
MAX_LEGEND_ENTRIES = 12   # a driver / variant legend with more: one marker, colour per driver
MAX_BAR_DRIVERS = 4       # grouped bars only while each group has at most this many bars
# ``ax.legend(**LEGEND_OUT)``: the legend outside the axes, right of it (a summary figure,
# ``summary_figure``, keeps that room), so labels never cover data.
LEGEND_OUT = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
               "fontsize": "small"}
_SUMMARY_IN = (10.0, 3.8)
_SUMMARY_MARGIN_IN = {"left": 0.95, "right": 2.3, "bottom": 0.6, "top": 0.3}


# Longest tick label of a summary figure [characters]: a longer id is shortened in the middle
# ("first…last"); its slanted label then needs at most 0.45 + 0.055 x 40 = 2.65 in of the
# 3.8 in figure (a 64-character material id asked for 3.97 in, more than the figure).
MAX_TICK_CHARS = 40


def tick_label(text: str, max_chars: int = MAX_TICK_CHARS) -> str:
    """``text``, or its first and last characters around an ellipsis if it is longer than
    ``max_chars`` (the full id is in the report's tables)."""
    if len(text) <= max_chars:
        return text
    head = (max_chars - 1) // 2
    return f"{text[:head]}\u2026{text[len(text) - (max_chars - 1 - head):]}"


def summary_figure(bottom_in: float = _SUMMARY_MARGIN_IN["bottom"]) -> tuple[Figure, object]:
    """A summary figure (``_SUMMARY_IN`` [in]) of one axes with room on the right for a
    legend outside it (``LEGEND_OUT``; labels never overlap data) and ``bottom_in`` [in]
    below it for tick labels; returns (figure, axes)."""
    fig = agg_figure(_SUMMARY_IN)
    width_in, height_in = _SUMMARY_IN
    margin = _SUMMARY_MARGIN_IN
    fig.subplots_adjust(left=margin["left"] / width_in, right=1.0 - margin["right"] / width_in,
                        bottom=bottom_in / height_in, top=1.0 - margin["top"] / height_in)
    ax = fig.subplots()
    ax.grid(True, lw=0.5, alpha=0.5)
    return fig, ax


def limit_line(ax, limit: float | None, vertical: bool = False) -> None:
    """The amplitude limit [m/s^2] as a dashed red line on ``ax`` (vertical: on the x
    axis), labelled for the legend; nothing when the limit is None or not finite."""
    if limit is not None and np.isfinite(limit):
        line = ax.axvline if vertical else ax.axhline
        line(limit, color="tab:red", ls="--", lw=1.0, label=f"verdict limit {limit:g} m/s$^2$")


@default_style
def amplitude_vs_gradient(results: pd.DataFrame, limit: float | None = None) -> str:
    """Judder amplitude [m/s^2] (``amplitude_m_s2``, the fitted envelope) against the
    lining's mean dmu/dv [s/m]: colour per driver, marker per variant (one marker when
    drivers x variants exceed ``MAX_LEGEND_ENTRIES``), the amplitude ``limit`` dashed.

    Errors are left out; points carry their material id only while there are few
    (``MAX_POINT_LABELS``); markers get smaller and translucent as runs get many.
    """
    ok = _ok_runs(results)
    fig, ax = summary_figure()
    drivers = sorted(ok["driver"].astype(str).unique())
    if len(drivers) > MAX_LEGEND_DRIVERS:  # one colour: 84 legend entries help no one
        ok = ok.assign(driver=f"all {len(drivers)} drivers")
        drivers = [f"all {len(drivers)} drivers"]
    variants = sorted(ok["variant"].astype(str).unique()) if "variant" in ok else []
    if len(drivers) * len(variants) > MAX_LEGEND_ENTRIES:  # 4 x 25 entries: colour only
        variants = []
    many = len(ok) > 100
    style = {"ls": "none", "ms": 4 if many else 6, "alpha": 0.5 if many else 0.9}
    for i, driver in enumerate(drivers):
        for j, variant in enumerate(variants or [""]):
            group = ok[(ok["driver"].astype(str) == driver)
                       & ((ok["variant"].astype(str) == variant) if variants else True)]
            label = driver if len(variants) <= 1 else f"{driver} / {variant}"
            ax.plot(group["dmu_dv_s_m"], group["amplitude_m_s2"], color=f"C{i % 10}",
                    marker=_MARKERS[j % len(_MARKERS)], label=label, **style)
    limit_line(ax, limit)
    if len(ok) <= MAX_POINT_LABELS:
        _label_worst_points(ax, ok)
    ax.set_xlabel("mean friction gradient dmu/dv [s/m]")
    ax.set_ylabel("judder amplitude, fitted envelope [m/s$^2$]")
    if not ok.empty:
        ax.legend(title="driver" if len(variants) <= 1 else "driver / variant", **LEGEND_OUT)
    return to_png_base64(fig)


_LABEL_CHAR_PX, _LABEL_HEIGHT_PX = 5.5, 10.0  # an x-small label's size at DPI = 100


def _label_worst_points(ax, ok: pd.DataFrame) -> None:
    """Label points with their material, worst (largest amplitude) first, skipping any label
    that would overlap one already placed or leave the axes: labels never collide or clip."""
    ax.autoscale_view()
    box = ax.get_window_extent()
    placed: list[tuple[float, float, float, float]] = []
    worst = ok.sort_values("amplitude_m_s2", ascending=False, na_position="last")
    for gradient, amplitude, material in zip(worst["dmu_dv_s_m"], worst["amplitude_m_s2"],
                                             worst["material"]):
        if not (np.isfinite(gradient) and np.isfinite(amplitude)):
            continue
        x_px, y_px = ax.transData.transform((gradient, amplitude))
        width = _LABEL_CHAR_PX * len(str(material))
        left = x_px + 3 if x_px + 3 + width <= box.x1 else x_px - 3 - width
        rect = (left, y_px + 3, left + width, y_px + 3 + _LABEL_HEIGHT_PX)
        inside = rect[0] >= box.x0 and rect[3] <= box.y1
        if inside and not any(rect[0] < r[2] and r[0] < rect[2] and rect[1] < r[3]
                              and r[1] < rect[3] for r in placed):
            placed.append(rect)
            ax.annotate(str(material), (gradient, amplitude), fontsize="x-small",
                        xytext=(3 if left > x_px else -3, 3), textcoords="offset points",
                        ha="left" if left > x_px else "right")


def _bars_fit(ok: pd.DataFrame) -> bool:
    return (ok["material"].nunique() <= MAX_BAR_MATERIALS
            and ok["driver"].nunique() <= MAX_BAR_DRIVERS)


def distribution_caption(results: pd.DataFrame) -> str:
    """What ``amplitude_distribution`` shows for these results."""
    if _bars_fit(_ok_runs(results)):
        return "Judder amplitude per material and driver; dashed: the amplitude limit."
    return ("Distribution of the judder amplitude per driver, or of all runs when drivers are "
            "many (empirical CDF: the share of runs at or below an amplitude); dashed: the "
            "amplitude limit.")


@default_style
def amplitude_distribution(results: pd.DataFrame, limit: float | None = None) -> str:
    """Judder amplitude [m/s^2] per driver: grouped bars per material while there are at most
    ``MAX_BAR_MATERIALS`` materials and ``MAX_BAR_DRIVERS`` drivers, else one empirical CDF
    per driver (one for all runs beyond ``MAX_LEGEND_DRIVERS`` drivers)."""
    ok = _ok_runs(results)
    if _bars_fit(ok):
        return _amplitude_bars(ok, limit)
    if ok["driver"].nunique() > MAX_LEGEND_DRIVERS:
        ok = ok.assign(driver=f"all {ok['driver'].nunique()} drivers")
    fig, ax = summary_figure()
    for i, (driver, group) in enumerate(ok.groupby("driver", sort=True)):
        amplitude = np.sort(group["amplitude_m_s2"].to_numpy(float))
        amplitude = amplitude[np.isfinite(amplitude)]
        share = np.arange(1, amplitude.size + 1) / max(amplitude.size, 1)
        ax.step(amplitude, share, where="post", color=f"C{i % 10}",
                label=f"{driver} ({amplitude.size})")
    limit_line(ax, limit, vertical=True)
    ax.set_xlabel("judder amplitude, fitted envelope [m/s$^2$]")
    ax.set_ylabel("share of runs [-]")
    ax.set_ylim(0.0, 1.02)
    ax.legend(title="driver (runs)", **LEGEND_OUT)
    return to_png_base64(fig)


def _amplitude_bars(ok: pd.DataFrame, limit: float | None) -> str:
    """Grouped bars: judder amplitude [m/s^2] per material (groups) and driver (bars)."""
    table = ok.pivot_table(index="material", columns="driver", values="amplitude_m_s2",
                           aggfunc="max")
    labels = [tick_label(str(m)) for m in table.index]
    longest = max((len(label) for label in labels), default=0)
    fig, ax = summary_figure(bottom_in=0.45 + 0.055 * longest)  # room for slanted labels
    n_drivers = max(len(table.columns), 1)
    width = 0.8 / n_drivers
    positions = np.arange(len(table.index))
    for i, driver in enumerate(table.columns):
        ax.bar(positions + (i - (n_drivers - 1) / 2) * width, table[driver].to_numpy(float),
               width=width, label=str(driver), color=f"C{i % 10}")
    ax.set_xticks(positions, labels, rotation=30, ha="right",
                  rotation_mode="anchor", fontsize="small")
    limit_line(ax, limit)
    ax.set_ylabel("largest judder amplitude,\nfitted envelope [m/s$^2$]")
    if len(table.columns):
        ax.legend(title="driver", **LEGEND_OUT)
    return to_png_base64(fig)


@default_style
def mu_v_curves(materials_df: pd.DataFrame,
                reached: tuple[float, float] | None = None) -> str:
    """Every material's friction coefficient mu [-] against slip speed [m/s].

    ``reached`` = (low, high) slip speed [m/s] actually reached in the runs, shaded if given.
    Each curve is in the legend while there are at most ``MAX_LEGEND_MATERIALS``; beyond,
    the curves are thin and translucent and only the count is given.
    """
    fig, ax = summary_figure()
    groups = list(materials_df.groupby("material", sort=True))
    few = len(groups) <= MAX_LEGEND_MATERIALS
    for material, group in groups:
        group = group.sort_values("slip_speed_m_s")
        style = {"marker": ".", "lw": 1.0, "label": str(material)} if few else \
            {"lw": 0.6, "alpha": 0.35, "color": "tab:blue"}
        ax.plot(group["slip_speed_m_s"], group["mu"], **style)
    if reached is not None and all(np.isfinite(reached)):
        ax.axvspan(reached[0], reached[1], **_SHADE, label="slip speed reached")
    ax.set_xlabel("slip speed [m/s]")
    ax.set_ylabel("friction coefficient mu [-]")
    if groups:
        ax.legend(fontsize="x-small", title=None if few else f"{len(groups)} materials",
                  **{k: v for k, v in LEGEND_OUT.items() if k != "fontsize"})
    return to_png_base64(fig)


def amplitude_by_driver(results: pd.DataFrame, limit: float | None = None) -> str:
    """Judder amplitude [m/s^2] per material and driver (``amplitude_distribution``; the name
    the sign-off report uses)."""
    return amplitude_distribution(results, limit)


# --------------------------------------------------------------------------- measured logs

LOG_TRACES = (("vehicle_accel_m_s2", "accel. [m/s$^2$]"), ("engine_speed_rpm", "engine [rpm]"),
              ("gearbox_speed_rpm", "gearbox [rpm]"), ("pedal_travel", "pedal, throttle [-]"))


@default_style
def log_traces(measured: dict, row: dict, simulated: dict | None = None) -> str:
    """A measured launch (``logs``): its acceleration, speeds and pedals stacked against time
    [s], the replay's (``simulated``, the engagement signals) dashed over them, the measured
    take-up window of ``row`` shaded."""
    shown = [(k, label) for k, label in LOG_TRACES if k in measured]
    fig, axes = new_figure((8.0, 1.9 * len(shown) + 0.9), nrows=len(shown), sharex=True)
    t = measured["time_s"]
    for ax, (key, label) in zip(axes, shown):
        ax.plot(t, measured[key], lw=0.8, label="measured")
        if key == "pedal_travel" and "throttle" in measured:
            ax.plot(t, measured["throttle"], lw=0.8, color="tab:green", label="throttle")
        if simulated is not None and key in simulated:
            ax.plot(simulated["time_s"], simulated[key], lw=0.9, ls="--", color="tab:red",
                    label="simulated")
        ax.set_ylabel(label)
        _mark_takeup(ax, row["takeup_start_s"], row["lockup_time_s"], float(t[-1]))
    axes[0].legend(loc="upper left", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    return to_png_base64(fig)
