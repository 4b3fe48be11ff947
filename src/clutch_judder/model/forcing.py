"""Forced judder: geometric modulation of the clamp load (issue 12, "Forced judder").

Two sources, both as an axial displacement that closes the gap the cushion spring sits in:

* **Runout / misalignment of the friction faces** (pressure plate or disc face axial runout,
  plate-to-flywheel non-parallelism). The geometry is fixed to the parts, so the stack
  between flywheel and plate changes once per revolution of the *slip*, the angle of the
  engine side relative to the disc: ``delta_r = a_r cos(theta_e - theta_d + phi_r)``.
  While the clutch is stuck there is no slip revolution: theta_e - theta_d is the locked
  angle (``-offset`` in ``driveline``), so the modulation stays frozen at its value at
  lock-up. That follows from the geometry (the parts no longer move relative to each other)
  rather than being a choice.
* **Engine orders** (crankshaft bending under the firing forces makes the flywheel wobble
  axially at orders of the crank angle): ``delta_k = a_k cos(k theta_e + phi_k)`` for each
  order k with its amplitude and phase.

How it enters (a modelling choice, recorded in the vehicle file beside the values): the
displacement ``delta = delta_r + sum delta_k`` is added to the cushion's compression, so the
cushion force is evaluated at plate lift ``x_p - delta`` and its damping at the compression
rate ``-(v_p - d delta/dt)``. At a held plate this changes the clamp load by
``k_cushion delta`` (the local cushion stiffness); the plate then moves against the
diaphragm, straps and release system (the axial chain feels the same load), so the net
clamp-load modulation is what the axial chain's dynamics leave of it. A displacement rather
than a fractional force amplitude because runout is specified as TIR in mm on drawings and
service manuals, and because the same runout then gives a larger force where the cushion is
stiffer, as it physically does. The effective displacement amplitude is taken as half the
TIR (the peak of a once-per-revolution sine whose total indicator reading is TIR). This is
an upper bound of the net axial effect: a pure tilt of a uniformly cushioned disc changes the
local pressure, not the net load.

All functions are pure; SI units (m, rad, rad/s).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from clutch_judder.model.parameters import Forcing


@dataclass(frozen=True)
class ClampForcing:
    """Compiled forcing parameters.

    Attributes:
        runout_m: effective axial displacement amplitude of the face runout, TIR / 2 [m].
        runout_phase_rad: its phase at zero slip angle [rad].
        orders: engine orders k [cycles per crank revolution].
        order_m: displacement amplitude of each order, TIR / 2 [m].
        order_phase_rad: phase of each order at zero crank angle [rad].
    """

    runout_m: float = 0.0
    runout_phase_rad: float = 0.0
    orders: tuple[float, ...] = ()
    order_m: tuple[float, ...] = ()
    order_phase_rad: tuple[float, ...] = ()

    @property
    def active(self) -> bool:
        """Whether any amplitude is non-zero (off: the clamp load is exactly unmodulated)."""
        return self.runout_m != 0.0 or any(a != 0.0 for a in self.order_m)

    @property
    def active_orders(self) -> tuple[float, ...]:
        """The engine orders with a non-zero amplitude."""
        return tuple(k for k, a in zip(self.orders, self.order_m) if a != 0.0)


NO_FORCING = ClampForcing()


def build_forcing(f: Forcing) -> ClampForcing:
    """Compile a vehicle's ``[forcing]`` record ``f`` (SI; TIR -> amplitude)."""
    return ClampForcing(
        runout_m=0.5 * f.runout_tir,
        runout_phase_rad=f.runout_phase,
        orders=tuple(f.engine_orders),
        order_m=tuple(0.5 * tir for tir in f.engine_order_tir),
        order_phase_rad=tuple(f.engine_order_phase),
    )


def without_forcing(v):
    """Vehicle ``v`` (a ``Vehicle``) with every forcing amplitude zero, all else the same.

    The counterfactual of a forced take-up (``engagement.simulate``): off, the model passes
    the plate state through unchanged (``cushion_arguments``), so this vehicle gives the
    same bits as one whose file never had the forcing.
    """
    f = v.parameters.forcing
    off = dataclasses.replace(f, runout_tir=0.0,
                              engine_order_tir=tuple(0.0 for _ in f.engine_order_tir))
    return dataclasses.replace(v, parameters=dataclasses.replace(v.parameters, forcing=off))


def face_displacement(f: ClampForcing, slip_angle_rad: float, slip_speed_rad_s: float,
                      engine_angle_rad: float, engine_speed_rad_s: float):
    """Gap closure delta [m] and its rate [m/s] at one instant (module docstring).

    ``slip_angle_rad`` = theta_e - theta_d, ``slip_speed_rad_s`` = w_e - w_d (0 while stuck),
    ``engine_angle_rad``, ``engine_speed_rad_s`` of the engine side.
    """
    arg = slip_angle_rad + f.runout_phase_rad
    delta = f.runout_m * math.cos(arg)
    rate = -f.runout_m * math.sin(arg) * slip_speed_rad_s
    for k, a, phi in zip(f.orders, f.order_m, f.order_phase_rad):
        arg = k * engine_angle_rad + phi
        delta += a * math.cos(arg)
        rate -= a * math.sin(arg) * k * engine_speed_rad_s
    return delta, rate


def cushion_arguments(f: ClampForcing, x_p: float, v_p: float, slip_angle_rad: float,
                      slip_speed_rad_s: float, engine_angle_rad: float,
                      engine_speed_rad_s: float):
    """(plate lift [m], plate rate [m/s]) at which to evaluate the cushion's clamp load.

    ``(x_p - delta, v_p - d delta/dt)``; with no forcing exactly ``(x_p, v_p)`` (the same
    floats, so an unforced model is bit-identical to one without this hook).
    """
    if not f.active:
        return x_p, v_p
    delta, rate = face_displacement(f, slip_angle_rad, slip_speed_rad_s, engine_angle_rad,
                                    engine_speed_rad_s)
    return x_p - delta, v_p - rate
