"""Replaying a measured launch: the model driven by the log's own pedal and throttle.

The pedal enters as a ``table`` driver profile (``model.driver``) whose knots are
the corners of the measured trace: the trace averaged over ``PEDAL_SMOOTH_S``, simplified by
Ramer-Douglas-Peucker to within ``PEDAL_TOLERANCE`` of travel, then the knot values fitted to
the raw trace by least squares (piecewise linear), clipped to [0, 1]. Few knots, for two
reasons: each is a solver restart, and the pedal's rate drives the release bearing, so a
knot per noisy sample would feed the sensor's noise into the clamp load as rate jitter
(0.1 % noise on 50 ms knots moved a replayed judder frequency by 0.12 Hz). The throttle
enters as the profile's throttle table, its knots found the same way (``trace_table``), so
a blip or a lift replays as logged: the ramp to a held level fitted before missed a 0.2 s
blip to 0.6 before a held 0.2 by 0.12 RMS, the table by 0.011 (its sensor noise and
smoothed edges, ``tests/unit/test_logs.py``), and on a logged launch with a blip to 0.4
the replayed engine speed came within 0.9 rpm of the run's instead of 15.8 rpm
(``tests/integration/test_cli_log.py``). The table's RMS deviation from the raw trace is
reported with it, and the held level (the median of the record's last quarter) labels
the run. A trace that stays below ``THROTTLE_OFF`` is no throttle (the engine at idle), not a
table of its noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clutch_judder.logs.reading import MeasuredLog
from clutch_judder.model.driveline import build_driveline
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.linear import JudderAssessment, assess_judder
from clutch_judder.scoring.record import score_take_up
from clutch_judder.settings import ScoringSettings, SimulationSettings, Thresholds
from clutch_judder.simulation.engagement import Engagement, simulate

PEDAL_SMOOTH_S = 0.05        # moving average of the pedal trace before simplifying [s]
PEDAL_TOLERANCE = 0.005      # the knots' polyline stays within this of the trace [-]
THROTTLE_OFF = 0.005         # a throttle trace below this throughout is none [-]
THROTTLE_TOLERANCE = 0.005   # the throttle knots' polyline stays within this of the trace [-]
REPLAY_RATE_HZ = 1000.0      # output rate of the replayed run (as a campaign's default)
# The quantities compared, measured against simulated: (results column, label, unit).
COMPARED = (("takeup_start_s", "take-up start", "s"), ("lockup_time_s", "lock-up time", "s"),
            ("dominant_frequency_hz", "judder frequency", "Hz"),
            ("amplitude_m_s2", "amplitude (envelope mean)", "m/s^2"),
            ("peak_amplitude_m_s2", "peak amplitude", "m/s^2"),
            ("growth_rate_1_s", "growth rate", "1/s"),
            ("gearbox_amplitude_rpm", "gearbox amplitude", "rpm"),
            ("judder_kind", "judder kind", ""))


@dataclass(frozen=True)
class ThrottleTrace:
    """The throttle as the replay drives it: the held level [-] (the run's label), the table
    (knot times [s], values [-]; empty for none) and its RMS deviation from the trace [-]."""

    level: float
    time_s: tuple
    value: tuple
    rms_misfit: float


def _simplified(t: np.ndarray, y: np.ndarray, tolerance: float) -> list[int]:
    """Indices of the Ramer-Douglas-Peucker simplification of (t, y) within ``tolerance``."""
    keep, stack = {0, t.size - 1}, [(0, t.size - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        chord = y[i] + (y[j] - y[i]) * (t[i + 1:j] - t[i]) / (t[j] - t[i])
        k = int(np.argmax(np.abs(y[i + 1:j] - chord)))
        if abs(y[i + 1 + k] - chord[k]) > tolerance:
            keep.add(i + 1 + k)
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return sorted(keep)


def trace_table(time_s: np.ndarray, trace: np.ndarray,
                tolerance: float) -> tuple[tuple, tuple]:
    """(knot times [s], values [-]) of a measured trace in [0, 1]: smoothed over
    ``PEDAL_SMOOTH_S``, simplified to within ``tolerance``, knot values least-squares fitted
    to the raw trace and clipped to [0, 1] (module doc)."""
    width = max(1, int(round(PEDAL_SMOOTH_S / float(np.median(np.diff(time_s))))))
    smooth = np.convolve(np.pad(trace, width // 2, mode="edge"), np.ones(width) / width,
                         mode="valid")[:trace.size]
    knots = time_s[_simplified(time_s, smooth, tolerance)]
    hats = np.column_stack([np.interp(time_s, knots, np.eye(knots.size)[i])
                            for i in range(knots.size)])
    values = np.clip(np.linalg.lstsq(hats, trace, rcond=None)[0], 0.0, 1.0)
    return tuple(float(k) for k in knots), tuple(float(v) for v in values)


def pedal_table(time_s: np.ndarray, travel: np.ndarray) -> tuple[tuple, tuple]:
    """(knot times [s], travel [-]) of the measured pedal (module doc)."""
    return trace_table(time_s, travel, PEDAL_TOLERANCE)


def throttle_trace(time_s: np.ndarray, throttle: np.ndarray) -> ThrottleTrace:
    """The measured throttle as a throttle table, and its held level (module doc)."""
    level = min(float(np.median(throttle[time_s >= 0.75 * time_s[-1]])), 1.0)
    if float(np.max(throttle)) < THROTTLE_OFF:
        return ThrottleTrace(0.0, (), (), float(np.sqrt(np.mean(throttle ** 2))))
    knots, values = trace_table(time_s, throttle, THROTTLE_TOLERANCE)
    misfit = float(np.sqrt(np.mean((np.interp(time_s, knots, values) - throttle) ** 2)))
    return ThrottleTrace(max(level, 0.0), knots, values, misfit)


def driver_from_log(log: MeasuredLog) -> tuple[DriverProfile, ThrottleTrace]:
    """The driver profile that replays the log's pedal and throttle, and the throttle table."""
    t = log.signals["time_s"]
    knot_t, knot_travel = pedal_table(t, log.signals["pedal_travel"])
    throttle = throttle_trace(t, log.signals["throttle"])
    return DriverProfile(name="log", shape="table", pedal_release_s=max(knot_t[-1], 1e-3),
                         throttle=throttle.level, table_time_s=knot_t,
                         table_travel=knot_travel, throttle_table_time_s=throttle.time_s,
                         throttle_table_value=throttle.value), throttle


@dataclass(frozen=True)
class Replay:
    """A replayed launch: its engagement, results row, linear judder mode and driver."""

    engagement: Engagement
    row: dict
    linear: JudderAssessment
    driver: DriverProfile
    throttle: ThrottleTrace


def replay(log: MeasuredLog, vehicle, law, solver: str = "fast",
           scoring: ScoringSettings = ScoringSettings(),
           thresholds: Thresholds = Thresholds()) -> Replay:
    """Simulate the log's launch over its duration and score it as any run."""
    driver, throttle = driver_from_log(log)
    settings = SimulationSettings(duration_s=float(log.signals["time_s"][-1]),
                                  output_rate_hz=REPLAY_RATE_HZ, solver=solver)
    eng = simulate(vehicle, law, driver, settings)
    row = score_take_up(eng, scoring, thresholds)
    return Replay(eng, row, operating_mode(eng, row, vehicle), driver, throttle)


def window_mean_torque_nm(eng: Engagement, row: dict) -> float:
    """Mean |friction torque| [N m] over a run's take-up window (``row``'s start to lock-up,
    or to the end): the torque the damper is linearised at (``record.score_take_up``)."""
    t = eng.signals["time_s"]
    end = row["lockup_time_s"] if math.isfinite(row["lockup_time_s"]) else t[-1]
    inside = (t >= row["takeup_start_s"]) & (t <= end)
    torque = np.abs(eng.signals["friction_torque_nm"][inside])
    return float(torque.mean()) if torque.size else 0.0


def operating_mode(eng: Engagement, row: dict, vehicle) -> JudderAssessment:
    """The linear judder mode at the replay's operating point (``record.score_take_up``'s:
    the reached mean gradient, the peak clamp load, the window's mean transmitted torque)."""
    return assess_judder(build_driveline(vehicle.parameters), row["dmu_dv_s_m"],
                         row["peak_clamp_load_n"],
                         window_mean_torque_nm(eng, row))


def comparison(measured: dict, simulated: dict) -> list[tuple[str, str, object, object, object]]:
    """(label, unit, measured, simulated, simulated - measured) of each ``COMPARED`` value."""
    rows = []
    for column, label, unit in COMPARED:
        m, s = measured[column], simulated[column]
        diff = "" if isinstance(m, str) else float(s) - float(m)
        rows.append((label, unit, m, s, diff))
    return rows
