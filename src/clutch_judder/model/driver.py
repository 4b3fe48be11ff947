"""Driver behaviour: the prescribed pedal travel and throttle (the paper's motion 27, Table 2).

Pedal travel is a fraction of full travel: 1.0 = pedal fully pressed (clutch open),
0.0 = pedal released (clutch clamped). Time is in seconds from the start of the run.

Shapes (tau = normalised release time, 0..1 over ``pedal_release_s``):

- ``linear``: constant pedal speed, ``1 - tau`` (the paper's actuation, 5 s "normal").
- ``hasty``: accelerating release, ``1 - tau**2``; the foot comes off the pedal faster and
  faster, so the engagement zone near the released end is crossed at twice the mean speed.
- ``slow``: decelerating (careful) release, ``(1 - tau)**2``; the engagement zone is crossed
  slowly and the clamp load creeps on.
- ``dwell``: linear, but the driver holds the pedal at ``dwell_travel`` for ``dwell_s`` (a
  bite-point dwell); the total time is ``pedal_release_s + dwell_s``.
- ``table``: a tabulated pedal-travel history (``table_time_s``, ``table_travel``),
  linearly interpolated and held at its end values.

The throttle ramps linearly from 0 to ``throttle`` over ``throttle_ramp_s`` from
``throttle_start_s``, or, with a throttle table (``throttle_table_time_s``,
``throttle_table_value``; any pedal shape), follows that history: linearly interpolated and
held at its end values, as the pedal table (a measured trace, ``logs/replay.py``).

On a grade the driver holds the vehicle with the brake until the clutch carries it
(``hill_hold``, ``model/tyre.py``): ``"auto"`` (default: held, released on the clutch
torque, wherever the grade would roll the vehicle back), ``"torque"`` (the same on any
road), ``"schedule"`` (released from ``hill_hold_release_s``) or ``"off"``; the brake lets
off over ``hill_hold_ramp_s``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clutch_judder.model.tyre import HOLD_MODES

SHAPES = ("linear", "hasty", "slow", "dwell", "table")


@dataclass(frozen=True)
class DriverProfile:
    """How the driver releases the pedal and holds the throttle.

    Attributes:
        name: label used in run ids and reports (filename-safe).
        shape: one of ``SHAPES``.
        pedal_release_s: duration of the release from fully pressed to released [s].
        start_s: time at which the release starts [s].
        throttle: accelerator position held during take-up [-]; the engine's all-speed
            governor turns it into a governed speed between idle (0) and maximum (1).
        throttle_start_s: time at which the throttle starts to open [s].
        throttle_ramp_s: time for the throttle to reach ``throttle`` [s].
        dwell_travel: pedal travel at which a ``dwell`` driver pauses [-].
        dwell_s: duration of that pause [s].
        table_time_s, table_travel: the ``table`` history [s], [-].
        throttle_table_time_s, throttle_table_value: a tabulated throttle history [s], [-]
            (increasing times, values in [0, 1]); when given it replaces the ramp. ``throttle``
            then only labels the run (the replay's held level).
        hill_hold: one of ``tyre.HOLD_MODES`` (module doc).
        hill_hold_release_s: when a ``"schedule"`` hold starts to release [s].
        hill_hold_ramp_s: how long the brake takes to let off once released [s].
    """

    name: str = "normal"
    shape: str = "linear"
    pedal_release_s: float = 5.0
    start_s: float = 0.0
    throttle: float = 0.0
    throttle_start_s: float = 0.0
    throttle_ramp_s: float = 0.5
    dwell_travel: float = 0.2
    dwell_s: float = 0.0
    table_time_s: tuple[float, ...] = field(default_factory=tuple)
    table_travel: tuple[float, ...] = field(default_factory=tuple)
    throttle_table_time_s: tuple[float, ...] = field(default_factory=tuple)
    throttle_table_value: tuple[float, ...] = field(default_factory=tuple)
    hill_hold: str = "auto"
    hill_hold_release_s: float = 0.0
    hill_hold_ramp_s: float = 0.3

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"unknown pedal shape {self.shape!r}; expected one of {SHAPES}")
        if not (np.isfinite(self.pedal_release_s) and self.pedal_release_s > 0):
            raise ValueError("pedal_release_s must be a positive number of seconds")
        if not 0.0 <= self.throttle <= 1.0:
            raise ValueError("throttle must lie in [0, 1]")
        if self.shape == "table" and len(self.table_time_s) < 2:
            raise ValueError("a table profile needs at least two points")
        if self.throttle_table_time_s or self.throttle_table_value:
            _check_throttle_table(self.throttle_table_time_s, self.throttle_table_value)
        if self.hill_hold not in HOLD_MODES:
            raise ValueError(f"unknown hill_hold {self.hill_hold!r}; expected one of {HOLD_MODES}")
        if not (np.isfinite(self.hill_hold_ramp_s) and self.hill_hold_ramp_s > 0):
            raise ValueError("hill_hold_ramp_s must be a positive number of seconds")

    @property
    def release_end_s(self) -> float:
        """Time at which the pedal is fully released [s]."""
        if self.shape == "table":
            return float(self.table_time_s[-1])
        extra = self.dwell_s if self.shape == "dwell" else 0.0
        return self.start_s + self.pedal_release_s + extra

    def pedal_travel(self, t_s: float) -> float:
        """Pedal travel fraction at time ``t_s`` (1 = pressed, 0 = released)."""
        if self.shape == "table":
            return float(np.interp(t_s, self.table_time_s, self.table_travel))
        t = t_s - self.start_s
        if self.shape == "dwell":
            t_dwell = (1.0 - self.dwell_travel) * self.pedal_release_s
            if t > t_dwell:
                t = max(t_dwell, t - self.dwell_s)
        tau = min(max(t / self.pedal_release_s, 0.0), 1.0)
        if self.shape == "hasty":
            return 1.0 - tau * tau
        if self.shape == "slow":
            return (1.0 - tau) ** 2
        return 1.0 - tau

    def pedal_rate(self, t_s: float) -> float:
        """Time derivative of ``pedal_travel`` [1/s] (one-sided at corners)."""
        if self.shape == "table":
            times, travel = self.table_time_s, self.table_travel
            for i in range(len(times) - 1):
                if times[i] <= t_s < times[i + 1]:
                    return (travel[i + 1] - travel[i]) / (times[i + 1] - times[i])
            return 0.0
        t = t_s - self.start_s
        if self.shape == "dwell":
            t_dwell = (1.0 - self.dwell_travel) * self.pedal_release_s
            if t_dwell < t <= t_dwell + self.dwell_s:
                return 0.0
            if t > t_dwell:
                t -= self.dwell_s
        if not 0.0 <= t < self.pedal_release_s:
            return 0.0
        tau = t / self.pedal_release_s
        rate = {"hasty": 2.0 * tau, "slow": 2.0 * (1.0 - tau)}.get(self.shape, 1.0)
        return -rate / self.pedal_release_s

    def throttle_at(self, t_s: float) -> float:
        """Accelerator position at time ``t_s`` [-]: the throttle table interpolated, else
        ramped linearly from 0."""
        if self.throttle_table_time_s:
            return float(np.interp(t_s, self.throttle_table_time_s, self.throttle_table_value))
        if self.throttle == 0.0:
            return 0.0
        ramp = (t_s - self.throttle_start_s) / max(self.throttle_ramp_s, 1e-9)
        return self.throttle * min(max(ramp, 0.0), 1.0)

    def breakpoints_s(self) -> tuple[float, ...]:
        """Times where the pedal or throttle history has a corner [s].

        The solver restarts its integration there so that a step never straddles a corner.
        """
        if self.shape == "table":
            pts = list(self.table_time_s)
        else:
            pts = [self.start_s, self.release_end_s]
            if self.shape == "dwell" and self.dwell_s > 0:
                t_dwell = self.start_s + (1.0 - self.dwell_travel) * self.pedal_release_s
                pts += [t_dwell, t_dwell + self.dwell_s]
        if self.throttle_table_time_s:
            pts += list(self.throttle_table_time_s)
        elif self.throttle > 0:
            pts += [self.throttle_start_s, self.throttle_start_s + self.throttle_ramp_s]
        if self.hill_hold == "schedule":
            pts.append(self.hill_hold_release_s)
        return tuple(sorted(set(float(p) for p in pts)))


def _check_throttle_table(times: tuple, values: tuple) -> None:
    """A throttle table: two or more points, one value a time, times increasing, values in
    [0, 1] (the campaign layer states the same rules with the file and field)."""
    if len(times) < 2:
        raise ValueError("a throttle table needs at least two points")
    if len(values) != len(times):
        raise ValueError(f"throttle_table_value has {len(values)} values for {len(times)} times")
    if any(not b > a for a, b in zip(times, times[1:])):
        raise ValueError("throttle_table_time_s must increase strictly")
    if any(not 0.0 <= v <= 1.0 for v in values):
        raise ValueError("throttle_table_value must lie in [0, 1]")
