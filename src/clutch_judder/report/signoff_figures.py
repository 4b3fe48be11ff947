"""Sign-off figures: the mu-v curve zoomed to where a gradient criterion is worst.

``gradient_zoom`` draws, over the slip-speed range that sets a gradient criterion's verdict
(signoff/gradients.py), the measured points, the smoothed curve the model runs on and its
pointwise confidence band (top), and its slope dmu/dv with its band against the run's
limit (bottom). Base64 PNG, matplotlib Agg, deterministic like report/figures.py.
"""

from __future__ import annotations

import matplotlib.style
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from clutch_judder.materials.smoothing import SmoothedCurve
from clutch_judder.report import figures

SIZE_IN = (8.0, 5.6)
# The zoom shows the worst interval plus this fraction of its width (at least the smoothing
# window at the worst speed) on each side, so the points that set the slope are in view.
ZOOM_PAD = 0.25


def zoom_range_m_s(curve: SmoothedCurve, record: dict) -> tuple[float, float]:
    """Slip-speed range [m/s] to show: the worst interval, padded, within the data."""
    lo, hi = record["interval_m_s"]
    speeds = np.asarray(curve.speed_m_s)
    window = float(np.interp(record["worst_speed_m_s"], speeds, curve.window_m_s))
    pad = max(ZOOM_PAD * (hi - lo), window if window > 0 else 0.0, 1e-3)
    return max(float(speeds.min()), lo - pad), min(float(speeds.max()), hi + pad)


def _mu_panel(ax, curve: SmoothedCurve, band: dict, shown: np.ndarray, record: dict) -> None:
    v = np.asarray(curve.speed_m_s)
    ax.fill_between(v[shown], band["mu_lo"][shown], band["mu_hi"][shown], color="tab:blue",
                    alpha=0.2, lw=0, label=f"{record['confidence']:.0%} band")
    ax.plot(v[shown], np.asarray(curve.mu)[shown], color="tab:blue", label="smoothed (model)")
    raw_v, raw_mu = np.asarray(curve.raw_speed_m_s), np.asarray(curve.raw_mu)
    inside = (raw_v >= v[shown].min()) & (raw_v <= v[shown].max())
    ax.plot(raw_v[inside], raw_mu[inside], "o", color="k", ms=4, label="measured points")
    ax.set_ylabel("mu [-]")


def _slope_panel(ax, curve: SmoothedCurve, band: dict, shown: np.ndarray, record: dict) -> None:
    v = np.asarray(curve.speed_m_s)
    ax.fill_between(v[shown], band["slope_lo"][shown], band["slope_hi"][shown],
                    color="tab:blue", alpha=0.2, lw=0)
    ax.plot(v[shown], np.asarray(curve.dmu_dv_s_m)[shown], color="tab:blue",
            label="dmu/dv of the smoothed curve")
    ax.axhline(record["limit_s_m"], color="tab:red", ls="--", lw=1.2,
               label=f"limit {record['limit_s_m']:+.4f} s/m")
    ax.plot([record["worst_speed_m_s"]], [record["worst_slope_s_m"]], "v", color="tab:red",
            ms=8, label=f"worst {record['worst_slope_s_m']:+.4f} s/m")
    ax.set_ylabel("dmu/dv [s/m]")
    ax.set_xlabel("slip speed v [m/s]")


def gradient_zoom(curve: SmoothedCurve, record: dict, title: str) -> str:
    """mu-v and dmu/dv around a gradient criterion's worst interval (base64 PNG).

    ``record`` is ``CriterionResult.gradient`` (interval_m_s, worst speed and slope [m/s],
    [s/m], limit_s_m, confidence).
    """
    lo, hi = zoom_range_m_s(curve, record)
    v = np.asarray(curve.speed_m_s)
    shown = (v >= lo) & (v <= hi)
    if shown.sum() < 2:
        shown = np.ones(v.size, bool)
    band = curve.pointwise_band(record["confidence"])
    with matplotlib.style.context("default"):
        fig = Figure(figsize=SIZE_IN, dpi=figures.DPI, layout="constrained")
        FigureCanvasAgg(fig)
        top, bottom = fig.subplots(2, 1, sharex=True)
        _mu_panel(top, curve, band, shown, record)
        _slope_panel(bottom, curve, band, shown, record)
        for ax in (top, bottom):
            ax.axvspan(*record["interval_m_s"], color="tab:orange", alpha=0.15, lw=0)
            ax.grid(True, lw=0.5, alpha=0.5)
            ax.legend(loc="best", fontsize="small")
        top.set_title(title, fontsize="medium")
        return figures.to_png_base64(fig)


@figures.default_style
def exceedance_chart(values: np.ndarray, limit: float, bound: str, p_max: float,
                     upper_bound: float, title: str, unit: str) -> str:
    """A probability criterion: the share of runs beyond each value of the measure
    (1 - empirical CDF for bound "max", the CDF for "min"), log scale, with the per-run
    limit (dashed), p_max (dotted) and the Clopper-Pearson upper bound (dash-dot).

    Runs that failed or are not measurable have no value and are not drawn (the criterion
    counts them outside the limit)."""
    finite = np.sort(np.asarray(values, dtype=float)[np.isfinite(values)])
    fig, (ax,) = figures.new_figure(figures.WIDE_IN)
    if finite.size:
        n = finite.size
        share = (n - np.arange(n)) / n if bound == "max" else (np.arange(n) + 1.0) / n
        ax.step(finite, share, where="post" if bound == "min" else "pre", color="tab:blue",
                label=f"share of runs {'above' if bound == 'max' else 'below'} ({n} runs)")
    ax.set_yscale("log")
    ax.axvline(limit, color="k", ls="--", lw=1.0, label=f"limit {limit:g}")
    ax.axhline(p_max, color="tab:red", ls=":", lw=1.2, label=f"p_max {p_max:g}")
    if np.isfinite(upper_bound) and upper_bound > 0.0:
        ax.axhline(upper_bound, color="tab:orange", ls="-.", lw=1.0,
                   label=f"upper bound {upper_bound:.3g}")
    ax.set_xlabel(f"{title} [{unit}]")
    ax.set_ylabel("share of runs [-]")
    ax.legend(loc="best", fontsize="small")
    return figures.to_png_base64(fig)
