"""Report figures: matplotlib (Agg) plots returned as base64 PNG strings.

Every function takes plain DataFrames / arrays and returns the PNG as base64 text, ready for
``<img src="data:image/png;base64,...">``. Figures are built on ``matplotlib.figure.Figure``
directly (no pyplot state), drawn with matplotlib's default style regardless of the user's
matplotlibrc, and saved without a ``Software`` tag, so the same input gives the same bytes.
"""

from __future__ import annotations

import base64
import functools
import io

import matplotlib.style
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

DPI = 100
_WIDE_IN = (8.0, 3.2)
_TALL_IN = (8.0, 7.0)
_SHADE = {"color": "tab:orange", "alpha": 0.15, "lw": 0}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


# Fixed margins [in] instead of constrained layout, whose solver was 40 % of a report's time.
_MARGIN_IN = {"left": 0.95, "right": 0.2, "bottom": 0.55, "top": 0.4}


def _new_figure(size_in: tuple[float, float], nrows: int = 1,
                sharex: bool = False) -> tuple[Figure, np.ndarray]:
    """A figure with ``nrows`` stacked axes, sized in inches, on an Agg canvas."""
    fig = Figure(figsize=size_in, dpi=DPI)
    FigureCanvasAgg(fig)
    width_in, height_in = size_in
    fig.subplots_adjust(left=_MARGIN_IN["left"] / width_in,
                        right=1.0 - _MARGIN_IN["right"] / width_in,
                        bottom=_MARGIN_IN["bottom"] / height_in,
                        top=1.0 - _MARGIN_IN["top"] / height_in, hspace=0.12)
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, lw=0.5, alpha=0.5)
    return fig, axes


def _default_style(plot):
    """Draw with matplotlib's default style, whatever the user's matplotlibrc says."""

    @functools.wraps(plot)
    def wrapper(*args, **kwargs):
        with matplotlib.style.context("default"):
            return plot(*args, **kwargs)

    return wrapper


def to_png_base64(fig: Figure) -> str:
    """Render ``fig`` to PNG, release it, and return the PNG as base64 ASCII text."""
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    finally:
        fig.clear()
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _mark_takeup(ax, takeup_start_s: float, lockup_time_s: float, end_s: float) -> None:
    """Shade the take-up window and mark lock-up with a dashed line (if there is one)."""
    if np.isfinite(takeup_start_s):
        window_end_s = lockup_time_s if np.isfinite(lockup_time_s) else end_s
        ax.axvspan(takeup_start_s, window_end_s, **_SHADE)
    if np.isfinite(lockup_time_s):
        ax.axvline(lockup_time_s, color="k", ls="--", lw=0.8)


@_default_style
def time_history(ts_one_run: pd.DataFrame, takeup_start_s: float, lockup_time_s: float,
                 title: str) -> str:
    """Four stacked time histories of one take-up, after the paper's Figs. 5-7.

    Panels share time [s]: flywheel (engine) speed [rpm], clutch disc speed [rpm] (with the
    flywheel speed faint behind it, so lock-up shows as the two meeting), clamp load [N] and
    vehicle fore-aft acceleration [m/s^2]. The take-up window ``takeup_start_s`` ..
    ``lockup_time_s`` (or the end of the run if it never locks up, NaN) is shaded; lock-up is
    a dashed line.
    """
    t_s = ts_one_run["time_s"].to_numpy(float)
    engine_rpm = ts_one_run["engine_speed_rpm"].to_numpy(float)
    fig, axes = _new_figure(_TALL_IN, nrows=4, sharex=True)
    ax_engine, ax_disc, ax_clamp, ax_accel = axes
    ax_engine.plot(t_s, engine_rpm, lw=1.0)
    ax_engine.set_ylabel("flywheel [rpm]")
    ax_disc.plot(t_s, engine_rpm, lw=0.8, color="0.7", label="flywheel")
    ax_disc.plot(t_s, ts_one_run["disc_speed_rpm"], lw=1.0, color="tab:purple", label="disc")
    ax_disc.set_ylabel("disc [rpm]")
    ax_disc.legend(loc="lower right", fontsize="small")  # "best" scans every point: slow
    ax_clamp.plot(t_s, ts_one_run["clamp_load_n"], lw=1.0, color="tab:green")
    ax_clamp.set_ylabel("clamp load [N]")
    ax_accel.plot(t_s, ts_one_run["vehicle_accel_m_s2"], lw=0.8, color="tab:red")
    ax_accel.set_ylabel("accel. [m/s$^2$]")
    ax_accel.set_xlabel("time [s]")
    end_s = float(t_s[-1]) if t_s.size else float("nan")
    for ax in axes:
        _mark_takeup(ax, takeup_start_s, lockup_time_s, end_s)
    ax_engine.set_title(title, fontsize="medium")
    return to_png_base64(fig)


@_default_style
def spectrum(freq_hz, amp, band_hz: tuple[float, float], dominant_hz: float, title: str) -> str:
    """Amplitude spectrum [signal units] against frequency [Hz], judder band shaded.

    The dominant in-band frequency ``dominant_hz`` (NaN if none) is marked with a dot.
    """
    freq_hz = np.asarray(freq_hz, float)
    amp = np.asarray(amp, float)
    fig, (ax,) = _new_figure(_WIDE_IN)
    ax.plot(freq_hz, amp, lw=1.0)
    ax.axvspan(band_hz[0], band_hz[1], **_SHADE, label=f"band {band_hz[0]:g}-{band_hz[1]:g} Hz")
    if np.isfinite(dominant_hz) and freq_hz.size:
        peak = amp[int(np.argmin(np.abs(freq_hz - dominant_hz)))]
        ax.plot([dominant_hz], [peak], "o", color="tab:red", label=f"dominant {dominant_hz:.2f} Hz")
    upper_hz = min(float(freq_hz.max()), 3.0 * band_hz[1]) if freq_hz.size else band_hz[1]
    ax.set_xlim(0.0, upper_hz)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude [m/s$^2$]")
    ax.set_title(title, fontsize="medium")
    ax.legend(loc="best", fontsize="small")
    return to_png_base64(fig)


def _ok_runs(results: pd.DataFrame) -> pd.DataFrame:
    return results[results["status"] == "ok"]


@_default_style
def amplitude_vs_gradient(results: pd.DataFrame) -> str:
    """Judder amplitude [m/s^2] against the lining's mean dmu/dv [s/m], one marker per driver.

    Failed runs are left out; each point is labelled with its material id.
    """
    ok = _ok_runs(results)
    fig, (ax,) = _new_figure(_WIDE_IN)
    for i, (driver, group) in enumerate(ok.groupby("driver", sort=True)):
        ax.plot(group["dmu_dv_s_m"], group["amplitude_m_s2"], ls="none",
                marker=_MARKERS[i % len(_MARKERS)], label=str(driver))
        for gradient, amplitude, material in zip(group["dmu_dv_s_m"], group["amplitude_m_s2"],
                                                 group["material"]):
            ax.annotate(str(material), (gradient, amplitude), fontsize="x-small",
                        xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("mean friction gradient dmu/dv [s/m]")
    ax.set_ylabel("judder amplitude [m/s$^2$]")
    if not ok.empty:
        ax.legend(title="driver", loc="best", fontsize="small")
    return to_png_base64(fig)


@_default_style
def amplitude_by_driver(results: pd.DataFrame) -> str:
    """Grouped bars: judder amplitude [m/s^2] per material (groups) and driver (bars)."""
    table = _ok_runs(results).pivot_table(index="material", columns="driver",
                                          values="amplitude_m_s2", aggfunc="max")
    fig, (ax,) = _new_figure(_WIDE_IN)
    n_drivers = max(len(table.columns), 1)
    width = 0.8 / n_drivers
    positions = np.arange(len(table.index))
    for i, driver in enumerate(table.columns):
        ax.bar(positions + (i - (n_drivers - 1) / 2) * width, table[driver].to_numpy(float),
               width=width, label=str(driver))
    ax.set_xticks(positions, [str(m) for m in table.index], rotation=30, ha="right",
                  fontsize="small")
    ax.set_ylabel("judder amplitude [m/s$^2$]")
    if len(table.columns):
        ax.legend(title="driver", loc="best", fontsize="small")
    return to_png_base64(fig)


@_default_style
def mu_v_curves(materials_df: pd.DataFrame,
                reached: tuple[float, float] | None = None) -> str:
    """Every material's friction coefficient mu [-] against slip speed [m/s].

    ``reached`` = (low, high) slip speed [m/s] actually reached in the runs, shaded if given.
    """
    fig, (ax,) = _new_figure(_WIDE_IN)
    for material, group in materials_df.groupby("material", sort=True):
        group = group.sort_values("slip_speed_m_s")
        ax.plot(group["slip_speed_m_s"], group["mu"], marker=".", lw=1.0, label=str(material))
    if reached is not None and all(np.isfinite(reached)):
        ax.axvspan(reached[0], reached[1], **_SHADE, label="slip speed reached")
    ax.set_xlabel("slip speed [m/s]")
    ax.set_ylabel("friction coefficient mu [-]")
    if not materials_df.empty:
        ax.legend(loc="best", fontsize="x-small", ncol=2)
    return to_png_base64(fig)
