"""The driven tyres' grip on the road and the hill-hold brake on the driven wheels.

Everything here is referred to the gearbox input shaft like the rest of the driveline
(torques [N m], angles [rad], speeds [rad/s] there; ``contact_m`` = wheel radius / overall
ratio turns a referred angle into metres of tread and a referred speed into m/s).

**Tyre** (the transient-slip model of Pacejka, *Tyre and Vehicle Dynamics*, 3rd ed. 2012,
section 7.2, with the steady force-slip curve of Dugoff, Fancher & Segel, SAE 700377, 1970).
The tread deflection ``phi`` [rad, referred] is a state:

    d phi / dt = (w_wheel - w_vehicle) - |w_vehicle| phi a / sigma          (Pacejka 7.8)

(slip speed in, relaxation over the length ``sigma`` at the rolling speed out), and the
transient slip ``kappa' = a phi / sigma`` sets the force through the steady slip curve. At
v = 0 the equation is a spring (well-posed at launch, no division by the speed); rolling
steadily it settles to kappa' = slip / speed, the steady slip. The curve is Dugoff's for
pure longitudinal slip: linear ``C kappa`` up to half the grip, then
``G (1 - G / (4 C |kappa|))``, approaching the grip ``G = mu_road F_z`` and never reaching
it (continuous slope at the knee). In referred terms the linear part is the tyre stiffness
``k`` of the vehicle file (``k phi = a C kappa'`` fixes ``sigma = a^2 C / k``), so below half
the grip the tyre is exactly the old torsional spring apart from the relaxation term. The
carcass damping (the driveline's stiffness-proportional ``c = beta k``) acts on the
deflection rate, scaled by the local slope of the curve (``c dT/dphi / k``), so it fades
with the stiffness as the tread saturates. Power into the tyre ``T (w_wheel - w_vehicle)``
= the rate of its elastic energy ``U(phi)`` (closed form, ``tyre_energy_j``) + the slip
loss, which the energy balance counts.

**Hill-hold brake** (on the driven wheels, as a parking brake or a hill-start assist holds
them). A regularised Coulomb torque ``hold (1 - r)^2 tanh(w_wheel / hold_w)`` with the
capacity ``hold`` of the vehicle file, not a locked-wheel mode: the brake is not the
interface this tool studies, so it stays out of the hybrid stick-slip machinery
(``solve/hybrid.py``) and both solvers share it as one smooth term; held below capacity the
wheels creep at ``hold_w atanh(load / hold)`` (a fraction of a millimetre per second with
the reference's data), and the brake dissipates ``T_brake w_wheel >= 0``. ``r`` (a state,
0 = applied) is the release: it rises at ``1 / ramp_s`` once the release condition holds
and never falls (the release latches), so the capacity goes to zero over ``ramp_s``.
Released on the clutch torque (``"torque"``): the rate is scaled by a smooth step of
``(T_clutch - T_hold) / (band T_hold)`` from 0 (the clutch carries the grade and the
rolling resistance, ``T_hold``) to 1 (it carries ``1 + band`` times that). On a schedule
(``"schedule"``): from the driver's ``hill_hold_release_s``. ``"auto"`` (the default) is
``"torque"`` on an uphill grade and off elsewhere; ``"off"`` never applies it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from clutch_judder.model.parameters import VehicleParameters

HOLD_OFF, HOLD_TORQUE, HOLD_SCHEDULE = 0, 1, 2
HOLD_MODES = ("auto", "off", "torque", "schedule")   # the driver's ``hill_hold`` values


@dataclass(frozen=True)
class Grip:
    """Tyre-road grip and hill-hold data, referred to the input shaft (SI units)."""

    grip_nm: float            # mu_road F_z a: the tyres' largest traction torque [N m]
    relax_per_rad: float      # a / sigma [1/rad]: relaxation rate per referred vehicle speed
    hold_nm: float            # brake capacity [N m]
    hold_w: float             # brake regularisation speed [rad/s]
    hold_need_nm: float       # what holds the vehicle on the grade: grade + rolling [N m]
    release_band: float       # the torque release's smooth-step width, of hold_need_nm [-]
    uphill: bool              # the grade would roll the vehicle back (``"auto"`` holds)


def build_grip(p: VehicleParameters, tyre_k_nm_rad: float, contact_m: float,
               overall_ratio: float) -> Grip:
    """The grip and brake of a vehicle's parameters ``p`` (SI), for the referred tyre
    stiffness [N m/rad] and ``contact_m`` = wheel radius / overall ratio [m/rad]."""
    mass, g = p.vehicle.mass, p.vehicle.gravity
    grade_angle = math.atan(p.vehicle.grade)
    axle_n = mass * g * math.cos(grade_angle) * p.tyre.driven_axle_load_share
    slip_stiffness_n = p.tyre.slip_stiffness * axle_n          # C [N per unit slip]
    rolling_n = mass * g * math.cos(grade_angle) * p.vehicle.rolling_resistance_coefficient
    grade_n = mass * g * math.sin(grade_angle)
    need = (grade_n + rolling_n) * contact_m
    return Grip(
        grip_nm=p.road.friction_coefficient * axle_n * contact_m,
        relax_per_rad=tyre_k_nm_rad / (contact_m * slip_stiffness_n),
        hold_nm=p.brake.hold_torque / overall_ratio,
        hold_w=p.brake.hold_speed / contact_m,
        hold_need_nm=need if need > 0.0 else max(rolling_n * contact_m, 1e-9),
        release_band=p.brake.release_band, uphill=grade_n > 0.0)


def tread_torque_nm(gr: Grip, k: float, phi: float):
    """(elastic torque [N m], slope / k [-]) of the slip curve at tread deflection ``phi``
    [rad]: ``k phi`` up to half the grip, ``G (1 - G / (4 k |phi|))`` beyond (Dugoff)."""
    g = gr.grip_nm
    stretch = k * abs(phi)
    if stretch <= 0.5 * g:
        return k * phi, 1.0
    knee = 0.5 * g / stretch
    return math.copysign(g * (1.0 - 0.5 * knee), phi), knee * knee


def tyre_torque_nm(gr: Grip, k: float, c: float, phi: float, w_wheel: float, w_vehicle: float):
    """(torque on the vehicle [N m], its elastic part [N m], d phi/dt [rad/s]) of the tyres
    at deflection ``phi`` [rad] for wheel and vehicle speeds [rad/s] (module doc)."""
    dphi = (w_wheel - w_vehicle) - abs(w_vehicle) * gr.relax_per_rad * phi
    elastic, slope = tread_torque_nm(gr, k, phi)
    return elastic + c * slope * dphi, elastic, dphi


def tyre_energy_j(gr: Grip, k: float, phi: float) -> float:
    """Elastic energy of the tread [J] at deflection ``phi`` [rad]: the integral of
    ``tread_torque_nm`` from 0 (``k phi^2 / 2``, then the log of Dugoff's branch)."""
    g = gr.grip_nm
    knee = 0.5 * g / k            # the deflection where the curve leaves the line [rad]
    a = abs(phi)
    if a <= knee:
        return 0.5 * k * phi * phi
    return 0.5 * k * knee * knee + g * (a - knee) - 0.25 * g * g / k * math.log(a / knee)


def deflection_for_rad(gr: Grip, k: float, torque_nm: float) -> float:
    """The deflection [rad] whose elastic torque is ``torque_nm`` (the inverse of
    ``tread_torque_nm``); 0 when the grip cannot carry it (the tyres slide)."""
    g = gr.grip_nm
    if abs(torque_nm) >= g:
        return 0.0
    if abs(torque_nm) <= 0.5 * g:
        return torque_nm / k
    return math.copysign(0.25 * g * g / (k * (g - abs(torque_nm))), torque_nm)


def hold_mode(gr: Grip, driver) -> int:
    """``HOLD_OFF``, ``HOLD_TORQUE`` or ``HOLD_SCHEDULE`` for the driver's ``hill_hold``."""
    mode = driver.hill_hold
    if mode == "auto":
        return HOLD_TORQUE if gr.uphill else HOLD_OFF
    return (HOLD_OFF, HOLD_TORQUE, HOLD_SCHEDULE)[HOLD_MODES.index(mode) - 1]


def brake_torque_nm(gr: Grip, mode: int, release: float, w_wheel: float) -> float:
    """Brake torque on the wheels [N m] (resisting ``w_wheel``) at release fraction ``release``."""
    if mode == HOLD_OFF or release >= 1.0:
        return 0.0
    left = 1.0 - release
    return gr.hold_nm * left * left * math.tanh(w_wheel / gr.hold_w)


def smooth_step(x: float) -> float:
    """0 below 0, 1 above 1, ``x^2 (3 - 2 x)`` between (continuous slope)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


def release_rate(gr: Grip, driver, mode: int, t_s: float, release: float,
                 clutch_nm: float) -> float:
    """d release / dt [1/s]: ``1 / hill_hold_ramp_s`` times the release condition (module doc)."""
    if mode == HOLD_OFF:
        return 0.0
    if mode == HOLD_SCHEDULE:
        gate = 1.0 if t_s >= driver.hill_hold_release_s else 0.0
    else:
        gate = smooth_step((clutch_nm - gr.hold_need_nm) / (gr.release_band * gr.hold_need_nm))
    return gate / driver.hill_hold_ramp_s
