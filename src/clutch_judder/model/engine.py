"""The engine: a diesel with an all-speed governor driving the flywheel.

Fig. 5a shows the flywheel speed falling during take-up: the engine side is a driven inertia,
not a prescribed speed. The accelerator position ``a`` (0..1) sets the governed speed
``n_set = n_idle + a (n_max - n_idle)``; the governor commands fuel
``u_cmd = clip(K (n_set - n) / n_set, 0, 1)`` and the fuel actuator follows with lag ``tau``.
Engine torque is ``u T_full(n) - T_fric(n)`` plus an optional firing-order ripple.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

from clutch_judder.model.parameters import EngineCharacteristics
from clutch_judder.model.tables import Table


@dataclass(frozen=True)
class Engine:
    """Compiled engine parameters; speeds in rad/s, torques in N m."""

    w_idle: float
    w_max: float
    gain: float
    tau_s: float
    full_load: Table          # torque [N m] against speed [rad/s]
    fric_idle_nm: float
    fric_slope_nms: float     # N m per rad/s
    fric_speed: float         # rad/s
    ripple_nm: float
    ripple_order: float       # ripple cycles per crank revolution

    def governed_speed(self, accelerator: float) -> float:
        """Governed speed [rad/s] for an accelerator position in [0, 1]."""
        return self.w_idle + accelerator * (self.w_max - self.w_idle)

    def fuel_command(self, w: float, accelerator: float) -> float:
        """Governor fuel command u_cmd in [0, 1] at speed w [rad/s]."""
        w_set = self.governed_speed(accelerator)
        u = self.gain * (w_set - w) / w_set
        return 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)

    def friction_torque(self, w: float) -> float:
        """Friction and pumping torque [N m], fading in near standstill."""
        return (self.fric_idle_nm + self.fric_slope_nms * abs(w)) * math.tanh(w / self.fric_speed)

    def torque(self, w: float, fuel: float, crank_angle: float = 0.0) -> float:
        """Net engine torque on the flywheel [N m] at speed w and fuel fraction ``fuel``."""
        t = fuel * self.full_load.value(w) - self.friction_torque(w)
        if self.ripple_nm:
            t += self.ripple_nm * math.sin(self.ripple_order * crank_angle)
        return t

    def idle_state(self) -> tuple[float, float]:
        """Unloaded steady state at zero accelerator: (speed [rad/s], fuel [-])."""
        def net(w):
            return self.torque(w, self.fuel_command(w, 0.0))
        w = brentq(net, 0.5 * self.w_idle, self.w_idle)
        return w, self.fuel_command(w, 0.0)


def build_engine(e: EngineCharacteristics) -> Engine:
    """Compile a vehicle's engine record ``e`` (SI) into the engine the RHS evaluates."""
    return Engine(
        w_idle=e.idle_speed, w_max=e.max_governed_speed, gain=e.governor_gain,
        tau_s=e.governor_time_constant,
        full_load=Table(e.full_load_speed, e.full_load_torque),
        fric_idle_nm=e.friction_torque_idle, fric_slope_nms=e.friction_torque_slope,
        fric_speed=e.friction_speed, ripple_nm=e.ripple_amplitude,
        ripple_order=e.cylinders / 2.0,
    )
