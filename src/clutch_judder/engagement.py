"""One clutch take-up: vehicle + friction curve + driver -> time histories and solver stats."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SimulationSettings:
    """Integration settings of one engagement.

    Attributes:
        duration_s: simulated time [s] (the paper: 6 s).
        output_rate_hz: sample rate of the stored time histories [Hz].
        rtol, atol: relative and absolute tolerances of the reference solver [-].
    """

    duration_s: float = 6.0
    output_rate_hz: float = 1000.0
    rtol: float = 1e-8
    atol: float = 1e-9
