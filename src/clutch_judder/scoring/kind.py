"""Which judder a take-up shows: the band-passed acceleration split into the part the clamp-load
forcing caused and the rest (``forced_split``), and the kind from the evidence
(``judder_kind``: self-excited, forced, both, transient or none). Amplitudes in the signal's
unit (m/s^2 for the vehicle acceleration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from clutch_judder.scoring.spectrum import band_passed


KINDS = ("self-excited", "forced", "both", "transient", "none")


@dataclass(frozen=True)
class ForcedSplit:
    """The judder-band vehicle acceleration of a forced take-up split into the part the
    forcing caused and the rest (``forced_split``); amplitudes in the signal's unit.

    Attributes:
        forced_amplitude: half peak-to-peak, over the take-up window, of the band-passed
            difference between the take-up and the same take-up without the forcing.
        unforced_amplitude: half peak-to-peak of the band-passed take-up without the
            forcing over the same window (its ``peak_amplitude_m_s2``).
    """

    forced_amplitude: float
    unforced_amplitude: float


def forced_split(time_s, signal, unforced_signal, window, band_hz=(5.0, 20.0)) -> ForcedSplit:
    """Split the band-passed ``signal`` over ``window`` into the part the forcing caused and
    the rest.

    ``unforced_signal`` is the same take-up simulated from the same state with the forcing's
    amplitudes set to zero (``engagement.Engagement.unforced_accel_m_s2``), on the same time
    grid ``time_s`` [s]. Both are band-passed as ``band_peak_amplitude`` does (zero phase,
    the whole record) and the difference is the forced part: what the forcing adds to the
    take-up, the response at the forcing's frequency and the mode ringing it excites. It is
    exactly 0 without forcing, and proportional to the forcing's amplitude as long as the
    driveline responds linearly to it (docs/forcing.md: why a fit of one record to the
    forcing's frequency track cannot be). NaN parts when the window cannot be band-passed.
    """
    passed = band_passed(time_s, signal, window, band_hz)
    unforced = band_passed(time_s, unforced_signal, window, band_hz)
    if passed is None or unforced is None:
        return ForcedSplit(math.nan, math.nan)
    filtered, inside = passed
    difference = (filtered - unforced[0])[inside]
    rest = unforced[0][inside]
    return ForcedSplit(float(0.5 * (difference.max() - difference.min())),
                       float(0.5 * (rest.max() - rest.min())))


def judder_kind(peak_amplitude: float, growth_rate_1_s: float,
                least_stable_damping_ratio: float, forced_amplitude: float,
                floor: float) -> str:
    """Which judder a take-up shows, from the evidence of its simulation (``KINDS``).

    * "none": the peak judder-band amplitude (``peak_amplitude``, ``peak_amplitude_m_s2``)
      is below ``floor`` (``Thresholds.judder_floor_m_s2``, the perception threshold) or not
      finite: nothing a driver feels.
    * "self-excited": the fitted envelope grows (``growth_rate_1_s`` > 0) while the judder
      mode is self-excited where the take-up is least stable
      (``least_stable_damping_ratio`` < 0, eq. 5's negative friction damping).
    * "forced": the part of the oscillation the clamp-load forcing caused
      (``forced_amplitude``, ``forced_split``; NaN without forcing) is itself at least the
      floor: the forcing alone makes a perceptible judder.
    * "both": both of the above hold.
    * "transient": above the floor and neither holds: the oscillation is what the
      engagement itself excites, the contact jolt decaying at a stable mode (or an envelope
      that decays although the mode is unstable: the growth has not shown in the window).
    """
    if not (math.isfinite(peak_amplitude) and peak_amplitude >= floor):
        return "none"
    self_excited = growth_rate_1_s > 0.0 and least_stable_damping_ratio < 0.0   # NaN: no
    forced = forced_amplitude >= floor                                          # NaN: no
    if self_excited and forced:
        return "both"
    if self_excited:
        return "self-excited"
    return "forced" if forced else "transient"
