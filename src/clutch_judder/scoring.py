"""Scoring of one take-up: oscillation in the judder band, its growth, and the verdict.

(Settings types are defined here first so that campaign files can be parsed against them;
the scoring functions are added below them.)
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ScoringSettings:
    """How a run is scored.

    Attributes:
        band_hz: judder band (low, high) [Hz]; the paper's 5-20 Hz by default.
        primary_signal: time-history column scored for the headline amplitude.
        secondary_signal: second scored column (gearbox input speed).
    """

    band_hz: tuple[float, float] = (5.0, 20.0)
    primary_signal: str = "vehicle_accel_m_s2"
    secondary_signal: str = "gearbox_speed_rpm"


@dataclass(frozen=True)
class Thresholds:
    """Pass/fail limits for a campaign's verdict.

    Attributes:
        max_amplitude_m_s2: largest acceptable judder amplitude of the vehicle acceleration.
        min_damping_ratio: smallest acceptable linear damping ratio of the judder mode [-].
    """

    max_amplitude_m_s2: float = 0.3
    min_damping_ratio: float = 0.0
