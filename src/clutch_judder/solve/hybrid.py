"""The hybrid stick-slip model that every solver shares: modes, switching functions, switches.

The clutch is in one of two modes (``driveline.SLIP``, ``driveline.STUCK``). A solver
integrates the smooth model of the current mode and watches that mode's switching function
``g``; where ``g`` falls through zero it locates the instant and calls ``switch``, which
decides what happens there:

- slipping -> stuck when the slip speed reaches zero and the torque needed to keep the disc
  with the engine is within the static capacity ``n mu_s F_n R``; otherwise the slip goes on
  in the direction of that torque (Karnopp), reversing or grazing zero;
- stuck -> slipping (breakaway) when the torque needed exceeds the capacity; the slip starts
  in the direction of that torque.

Integration also restarts at every corner of the driver's pedal and throttle history
(``segment_ends``), so no step straddles a discontinuity of the inputs.
"""

from __future__ import annotations

import math

from clutch_judder.errors import SimulationError
from clutch_judder.model import driveline as dv
from clutch_judder.solve.trajectory import SolverStats

MAX_SWITCHES = 500          # more mode switches than this in one run is chatter: give up
EVENT_XTOL_S = 1e-12        # how exactly a switching instant is located [s]


class Phase:
    """The discrete state of the clutch: mode, slip direction, locked angle offset [rad]."""

    def __init__(self):
        self.mode = dv.SLIP
        self.direction = 1.0
        self.offset = 0.0

    def args(self):
        """(mode, offset, direction): the discrete arguments of ``driveline.evaluate``."""
        return self.mode, self.offset, self.direction


def segment_ends(driver, t_end_s: float) -> list[float]:
    """Ends of the smooth segments [s]: the driver's corners inside (0, t_end), then t_end."""
    return [c for c in driver.breakpoints_s() if 0.0 < c < t_end_s] + [t_end_s]


def static_capacity_nm(model: dv.Model, clamp_load_n: float, flywheel_c: float,
                       plate_c: float) -> float:
    """Torque the stuck clutch can hold [N m]: ``(n/2) [mu_s(T_fw) + mu_s(T_pp)] F_n R``
    (eq. 1 with mu_s, the law's static mu at each face's temperature [degC] and this clamp
    load's pressure; ``n mu_s F_n R`` bit for bit when both faces read the same mu_s)."""
    dl = model.driveline
    mu_sum = dv.static_mu(model, flywheel_c, clamp_load_n) \
        + dv.static_mu(model, plate_c, clamp_load_n)
    return (0.5 * dl.faces) * mu_sum * clamp_load_n * dl.radius_m


def slip_switching_value(direction: float, w_engine: float, w_disc: float) -> float:
    """Slipping mode's g [rad/s]: the slip speed in the phase's direction (falls to 0 at stick)."""
    return direction * (w_engine - w_disc)


def stuck_switching_value(model: dv.Model, signals: dv.Signals, flywheel_c: float,
                          plate_c: float) -> float:
    """Stuck mode's g [N m]: spare static capacity (falls to 0 at breakaway)."""
    return static_capacity_nm(model, signals.clamp_load_n, flywheel_c, plate_c) \
        - abs(signals.clutch_torque_nm)


def switching_function(model: dv.Model, driver, phase: Phase):
    """g(t, y) of the phase's current mode (see the two ``*_switching_value``)."""
    if phase.mode == dv.SLIP:
        return lambda t, y: slip_switching_value(phase.direction, y[dv.W], y[dv.W + 1])

    def spare_capacity(t, y):
        return stuck_switching_value(model, dv.evaluate(t, y, model, driver, *phase.args())[1],
                                     *dv.face_temperatures_c(y))

    return spare_capacity


def switch(t, y, model: dv.Model, driver, phase: Phase, stats: SolverStats) -> str:
    """Apply the mode change at a located switching instant to ``phase`` and ``y``.

    Returns its kind: "lock", "graze" (touched zero slip, slips on the same way), "reverse"
    or "break".
    """
    stats.n_events += 1
    if phase.mode == dv.SLIP:
        offset = y[dv.TH + 1] - y[dv.TH]
        sig = dv.evaluate(t, y, model, driver, dv.STUCK, offset, phase.direction)[1]
        if abs(sig.clutch_torque_nm) <= static_capacity_nm(model, sig.clamp_load_n,
                                                           *dv.face_temperatures_c(y)):
            phase.mode, phase.offset = dv.STUCK, offset
            y[dv.W + 1] = y[dv.W]
            stats.n_lock += 1
            return "lock"
        # Karnopp: the slip goes on in the direction of the torque the disc would need
        direction = math.copysign(1.0, sig.clutch_torque_nm)
        if direction == phase.direction:
            return "graze"
        phase.direction = direction
        stats.n_reverse += 1
        return "reverse"
    sig = dv.evaluate(t, y, model, driver, *phase.args())[1]
    y[dv.TH + 1] = y[dv.TH] + phase.offset
    y[dv.W + 1] = y[dv.W]
    phase.mode = dv.SLIP
    torque = sig.clutch_torque_nm
    phase.direction = math.copysign(1.0, torque) if torque != 0.0 else 1.0
    stats.n_break += 1
    return "break"


def check_departure(g_old: float, g_new: float, t_s: float) -> None:
    """Right after a switch g starts at zero and must rise; if it falls, the switch is wrong."""
    if g_old == 0.0 and g_new < 0.0:
        raise SimulationError(
            f"inconsistent stick-slip switch at t = {t_s:.6f} s "
            f"(slip moved against the direction chosen for it)")


def record_switch(switches: list, t_s: float, kind: str) -> None:
    """Append a switch; more than ``MAX_SWITCHES`` of them is chatter, an error."""
    switches.append((t_s, kind))
    if len(switches) > MAX_SWITCHES:
        raise SimulationError(
            f"clutch chatter: more than {MAX_SWITCHES} stick-slip switches by t = {t_s:.4f} s")


def lock_disc_slots(y, phase: Phase) -> None:
    """While stuck the disc slots are frozen: write the engine's angle + offset and speed."""
    if phase.mode == dv.STUCK:
        y[dv.TH + 1], y[dv.W + 1] = y[dv.TH] + phase.offset, y[dv.W]
