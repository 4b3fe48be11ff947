"""The results row of a measured launch, by the scoring a simulated run gets.

The measured acceleration and gearbox speed go through ``scoring.fit.score_signals`` and
``scoring.spectrum.band_peak_amplitude`` over the window of ``logs.window`` (itself
``scoring.window.takeup_window``), exactly as ``record.score_take_up`` feeds a simulated run's.
What needs the model or a signal a logger does not record is NaN (or '' / 0), and
``ABSENT`` says why, per column.

``judder_kind``'s measurable part: ``scoring.kind.judder_kind`` with the damping ratio the
measured envelope implies, ``-growth_rate / (2 pi f)`` (sigma = -zeta omega for a lightly
damped mode), in place of the linear model's, and no forced part. A simulated run's forced
part is the take-up against the same take-up without the forcing (``scoring.kind.forced_split``);
one measured record has no such counterfactual, and a fit of the record to the slip-angle
track attributes unrelated signal to it (docs/forcing.md), so ``forced_amplitude_m_s2`` is
NaN for a log and its kind is one of none, transient or self-excited.
"""

from __future__ import annotations

import math
import time

import numpy as np

from clutch_judder.logs.reading import MeasuredLog
from clutch_judder.logs.window import LOCK_SLIP_RPM, measured_window
from clutch_judder.model.driveline import build_driveline
from clutch_judder.scoring.columns import RESULT_COLUMNS
from clutch_judder.scoring.fit import score_signals
from clutch_judder.scoring.kind import judder_kind
from clutch_judder.scoring.record import SIGNAL_SCORES
from clutch_judder.scoring.spectrum import band_peak_amplitude, band_spectrum
from clutch_judder.settings import ScoringSettings, Thresholds

RAD_S_PER_RPM = math.pi / 30.0

# Columns a log cannot fill, and why.
ABSENT = {
    "dmu_dv_s_m": "needs the lining's mu(v) and the modelled slip range",
    "dmu_dv_min_s_m": "needs the lining's mu(v)",
    "peak_clamp_load_n": "clamp load is not measured",
    "min_clamp_load_n": "clamp load is not measured",
    "slip_energy_j": "clutch torque is not measured",
    "linear_frequency_hz": "linear analysis of the model (log compare / calibrate give it)",
    "damping_ratio": "linear analysis of the model",
    "critical_dmu_dv_s_m": "linear analysis of the model",
    "critical_margin_s_m": "linear analysis of the model",
    "temperature_beyond_data_c": "needs a material's data range",
    "pressure_beyond_data_mpa": "needs a material's data range",
    "interface_temperature_max_c": "the friction-interface temperature is not measured",
    "forced_amplitude_m_s2": "needs the same launch without the forcing (a simulation's "
                             "counterfactual): one record cannot separate it",
    "verdict": "the verdict needs the mode's damping ratio (linear analysis)",
    "n_steps": "no solver (0)", "n_rhs": "no solver (0)", "n_events": "no solver (0)",
}
def measured_kind(window_fit: dict, peak: float, thresholds: Thresholds) -> str:
    """``judder_kind`` of a measured launch (module doc): the damping ratio its envelope
    implies stands in for the linear model's; no forced part."""
    f_hz, sigma = window_fit["dominant_frequency_hz"], window_fit["growth_rate_1_s"]
    zeta = -sigma / (2.0 * math.pi * f_hz) if math.isfinite(f_hz) and f_hz > 0 else math.nan
    return judder_kind(peak, sigma, zeta, math.nan, thresholds.judder_floor_m_s2)


def run_fields(log: MeasuredLog) -> dict:
    """The ``run`` and ``outcome`` columns of a log's row: its file stem names it."""
    name = log.path.stem
    return {"run_id": name, "series_id": name, "launch": 1, "campaign": "log",
            "material": "", "material_name": "", "material_revision": "",
            "material_sha256": "", "driver": "log", "driver_shape": "measured",
            "variant": "", "pedal_release_s": math.nan, "throttle": math.nan,
            "status": "ok", "error": ""}


def slip_speed_max_m_s(signals: dict, window, vehicle) -> float:
    """Largest slip speed [m/s] at the mean friction radius in the window (NaN without a
    vehicle, whose lining gives the radius)."""
    if vehicle is None:
        return math.nan
    t = signals["time_s"]
    inside = (t >= window[0]) & (t <= window[1])
    slip = (signals["engine_speed_rpm"] - signals["gearbox_speed_rpm"])[inside]
    radius_m = build_driveline(vehicle.parameters).radius_m
    return float(np.max(np.abs(slip))) * RAD_S_PER_RPM * radius_m \
        if slip.size else math.nan


def score_log(log: MeasuredLog, scoring: ScoringSettings = ScoringSettings(),
              thresholds: Thresholds = Thresholds(), vehicle=None,
              lock_slip_rpm: float = LOCK_SLIP_RPM) -> dict:
    """The results row (every ``columns.RESULT_COLUMNS`` column) of a measured launch."""
    started = time.perf_counter()
    ts = log.signals
    window = measured_window(ts["time_s"], ts["engine_speed_rpm"], ts["gearbox_speed_rpm"],
                             log.path, lock_slip_rpm)
    fit = score_signals(ts["time_s"], ts["vehicle_accel_m_s2"], ts["gearbox_speed_rpm"],
                        window, scoring.band_hz)
    peak = band_peak_amplitude(ts["time_s"], ts["vehicle_accel_m_s2"], window, scoring.band_hz)
    kind = measured_kind(fit, peak, thresholds)
    row = {c.name: (math.nan if c.dtype == "float64" else 0 if c.dtype.startswith("int")
                    else "") for c in RESULT_COLUMNS}
    row.update(run_fields(log))
    row.update({name: fit[name] for name in SIGNAL_SCORES})
    row.update({"peak_amplitude_m_s2": peak, "takeup_start_s": window[0],
                "slip_window_s": window[1] - window[0] if window[2] else math.nan,
                "lockup_time_s": window[1] if window[2] else math.nan,
                "slip_speed_max_m_s": slip_speed_max_m_s(ts, window, vehicle),
                "judder_kind": kind,
                "wall_time_s": time.perf_counter() - started})
    return row


def log_spectrum(log: MeasuredLog, row: dict, scoring: ScoringSettings = ScoringSettings()):
    """``scoring.spectrum.band_spectrum`` of the measured acceleration over the scored window."""
    t = log.signals["time_s"]
    end = row["lockup_time_s"] if math.isfinite(row["lockup_time_s"]) else float(t[-1])
    inside = (t >= row["takeup_start_s"]) & (t <= end)
    lock = row["lockup_time_s"] if math.isfinite(row["lockup_time_s"]) else None
    return band_spectrum(t[inside], log.signals["vehicle_accel_m_s2"][inside], scoring.band_hz,
                         lock)
