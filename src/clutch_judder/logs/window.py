"""The take-up window of a measured launch, from the engine and gearbox speeds.

A log has no clutch torque and no stick flag, the two signals ``scoring.window.takeup_window``
reads on a simulated run. Their measured counterparts:

* **contact** (first transmitted torque): the vehicle, at rest in gear, starts to move, so
  the gearbox input speed leaves its resting level. The level and its noise are those of
  the record's first ``REST_S``; contact is the last sample at or below rest + 3 sigma
  before the speed first exceeds rest + max(``RISE_FLOOR_RPM``, 8 sigma) (the start of
  the rise, not the instant it clears the noise).
* **lock-up**: the slip ``engine - gearbox`` speed first falls to ``lock_slip_rpm`` and
  stays locked: its mean over the next ``LOCK_CONFIRM_S`` (clipped to the record) is within
  ``LOCK_MEAN_RPM``; lock-up is then the first sample at the earliest instant one of the
  slip's steps over the last ``LOCK_FIT_S``, extended, reaches zero (the simulated run's stuck flag is set at
  zero slip, not at the tolerance). The mean, not every sample: after lock-up the torsional damper winds
  up and down at the judder mode, so the gearbox speed swings about the engine speed by
  as much as the judder (well over 100 rpm in a juddering launch).

Both become the indicator arrays that ``scoring.window.takeup_window`` reads (transmitted from
contact on; stuck from lock-up on), so the window rule - the start, the 50 ms lock-up hold,
an unlocked record scored to its end - is the simulated run's.
"""

from __future__ import annotations

import math

import numpy as np

from clutch_judder.errors import InputError
from clutch_judder.scoring.window import takeup_window

REST_S = 0.2              # the record's first 0.2 s give the resting gearbox speed and noise
RISE_FLOOR_RPM = 5.0      # the gearbox must rise this far above rest to count as moving
RISE_SIGMAS = 8.0         # ... and this many noise sigmas (no false start in 1e5 samples)
START_SIGMAS = 3.0        # the rise starts at the last sample within 3 sigma of rest
LOCK_SLIP_RPM = 10.0      # slip at which the clutch counts as locked (default)
LOCK_CONFIRM_S = 0.3      # the slip's mean over this long after lock-up ...
LOCK_MEAN_RPM = 30.0      # ... stays within this (a slipping clutch's is hundreds of rpm)
LOCK_FIT_S = 0.02         # the slip's steps over the last 20 ms give the zero crossing


def contact_index(time_s: np.ndarray, gearbox_rpm: np.ndarray, source) -> int:
    """Index of the first sample of the gearbox speed's rise from rest (see module doc)."""
    rest = time_s <= time_s[0] + REST_S
    if rest.sum() < 5:
        raise InputError(source, None, f"no take-up in the record: it needs {REST_S:g} s at "
                         "rest before the clutch engages")
    level = float(np.median(gearbox_rpm[rest]))
    sigma = float(np.std(gearbox_rpm[rest]))
    moving = np.flatnonzero(gearbox_rpm > level + max(RISE_FLOOR_RPM, RISE_SIGMAS * sigma))
    if abs(level) > max(RISE_FLOOR_RPM, RISE_SIGMAS * sigma) or not moving.size \
            or moving[0] < rest.sum():
        raise InputError(source, None, "no take-up in the record: the gearbox speed does not "
                         f"rise from rest after the first {REST_S:g} s (rest level "
                         f"{level:.3g} rpm)")
    quiet = np.flatnonzero(gearbox_rpm[:moving[0]] <= level + START_SIGMAS * sigma)
    return int(quiet[-1]) if quiet.size else int(moving[0])


def lockup_index(time_s: np.ndarray, slip_rpm: np.ndarray, start: int,
                 lock_slip_rpm: float = LOCK_SLIP_RPM) -> int | None:
    """Index of lock-up at or after ``start`` (see module doc), None if the clutch never locks."""
    for i in np.flatnonzero(slip_rpm[start:] <= lock_slip_rpm) + start:
        after = (time_s >= time_s[i]) & (time_s <= time_s[i] + LOCK_CONFIRM_S)
        if abs(float(np.mean(slip_rpm[after]))) <= LOCK_MEAN_RPM:
            return _at_zero_slip(time_s, slip_rpm, int(i), start)
    return None


def _at_zero_slip(time_s: np.ndarray, slip_rpm: np.ndarray, i: int, start: int) -> int:
    """The first sample at the instant the slip reached zero, by its steps over the last
    ``LOCK_FIT_S`` up to sample ``i`` (where it fell to the tolerance): each step extended
    to zero slip, the earliest of those instants taken. The tolerance alone would lock up
    early by tolerance / slip rate (4 ms at 10 rpm and 2,500 rpm/s); the last step alone
    late, because the slip falls ever faster towards lock-up and a logger's sampling (speeds
    interpolated between 100 Hz samples) rounds off the corner there."""
    steps = np.arange(max(start + 1, 1), i + 1)
    steps = steps[time_s[steps] >= time_s[i] - LOCK_FIT_S]
    rate = (slip_rpm[steps] - slip_rpm[steps - 1]) / (time_s[steps] - time_s[steps - 1])
    falling = rate < 0.0
    if not falling.any():
        return i
    zero_s = float(np.min(time_s[steps][falling] - slip_rpm[steps][falling] / rate[falling]))
    zero_s = min(zero_s, float(time_s[i]) + LOCK_CONFIRM_S)
    return min(max(int(np.searchsorted(time_s, zero_s - 1e-9)), start), time_s.size - 1)


def measured_window(time_s, engine_rpm, gearbox_rpm, source,
                    lock_slip_rpm: float = LOCK_SLIP_RPM) -> tuple[float, float, bool]:
    """(start_s, end_s, locked) of a measured take-up, by ``scoring.window.takeup_window``."""
    t = np.asarray(time_s, float)
    gearbox = np.asarray(gearbox_rpm, float)
    start = contact_index(t, gearbox, source)
    lock = lockup_index(t, np.asarray(engine_rpm, float) - gearbox, start, lock_slip_rpm)
    transmitted = (np.arange(t.size) >= start).astype(float)
    stuck = np.zeros(t.size) if lock is None else (np.arange(t.size) >= lock).astype(float)
    window = takeup_window(t, transmitted, stuck, torque_threshold_nm=0.5)
    if not math.isfinite(window[0]):
        raise InputError(source, None, "no take-up in the record")
    return window
