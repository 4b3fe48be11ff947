"""The take-up's slip window: where a take-up is scored (``takeup_window``: first transmitted
torque to lock-up, in s), and whether it is long enough to hold judder at all
(``MIN_JUDDER_WINDOW_S``, ``no_judder_window``, ``not_applicable``).
"""

from __future__ import annotations

import math

import numpy as np

from clutch_judder.scoring.scan import MIN_CYCLES_AT_BAND_LOW


def takeup_window(time_s, friction_torque_nm, stuck, torque_threshold_nm: float = 1.0,
                  lockup_hold_s: float = 0.05) -> tuple[float, float, bool]:
    """Slip window of a take-up: (start_s, end_s, locked).

    start_s is the first time |friction torque| exceeds ``torque_threshold_nm`` [N m] (1 N m by
    default: far below any launch torque, above solver noise on an open clutch). end_s is the
    first time at or after start_s that ``stuck`` becomes 1 and stays 1 for at least
    ``lockup_hold_s`` [s] (50 ms: longer than a momentary stick inside stick-slip, shorter than
    any real lock-up), measured to the next unstuck sample or the end of the record. If the
    clutch never locks, end_s is the last sample and locked is False. If torque never exceeds
    the threshold, returns (NaN, NaN, False).
    """
    t = np.asarray(time_s, dtype=float)
    torque = np.asarray(friction_torque_nm, dtype=float)
    is_stuck = np.asarray(stuck, dtype=float) > 0.5
    if not (t.ndim == 1 and t.shape == torque.shape == is_stuck.shape) or t.size == 0:
        raise ValueError("time_s, friction_torque_nm and stuck must be 1-D of equal length")
    above = np.flatnonzero(np.abs(torque) > torque_threshold_nm)
    if above.size == 0:
        return math.nan, math.nan, False
    i0 = int(above[0])
    tail = is_stuck[i0:].astype(np.int8)
    edges = np.diff(np.concatenate(([0], tail, [0])))
    run_starts = np.flatnonzero(edges == 1) + i0
    run_ends = np.flatnonzero(edges == -1) + i0   # first unstuck index after each run
    for j_start, j_end in zip(run_starts, run_ends):
        released_s = t[j_end] if j_end < t.size else t[-1]
        if released_s - t[j_start] >= lockup_hold_s:
            return float(t[i0]), float(t[j_start]), True
    return float(t[i0]), float(t[-1]), False


# The shortest slip phase that can hold judder: the envelope fit's shortest window
# (MIN_CYCLES_AT_BAND_LOW periods) at 5 Hz, the lower edge of the judder band the paper
# defines (5-20 Hz fore-aft, Section 1). A take-up that locks sooner (a hasty release on a
# gripping road locks within ~0.25 s) has no judder window: its envelope scores are NaN by
# construction, not for want of a fit.
MIN_JUDDER_WINDOW_S = MIN_CYCLES_AT_BAND_LOW / 5.0
ENVELOPE_COLUMNS = ("amplitude_m_s2", "amplitude_end_m_s2", "growth_rate_1_s",
                    "dominant_frequency_hz", "transient_amplitude_m_s2")


def no_judder_window(scores) -> bool:
    """True when the take-up locked before a judder window (``slip_window_s`` shorter than
    ``MIN_JUDDER_WINDOW_S``); False when it did not, or the column is absent or NaN."""
    try:
        window_s = float(scores["slip_window_s"])
    except (KeyError, TypeError, ValueError):
        return False
    return math.isfinite(window_s) and window_s < MIN_JUDDER_WINDOW_S


def not_applicable(scores, column: str) -> bool:
    """True when ``column`` is an envelope score left NaN because the take-up had no judder
    window (``no_judder_window``): a limit on it is not judged, not broken."""
    if column not in ENVELOPE_COLUMNS or not no_judder_window(scores):
        return False
    try:
        return not math.isfinite(float(scores[column]))
    except (KeyError, TypeError, ValueError):
        return True

