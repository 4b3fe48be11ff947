"""The 7-DOF torsional driveline with the axial actuation chain: state layout and RHS.

Torsional degrees of freedom (Section 4, Fig. 4), referred to the gearbox input shaft by
eqs. 21-22, angles [rad] and speeds [rad/s]:

    0 engine side (crankshaft, flywheel, cover, pressure plate)   J_e
    1 friction disc                                               J_d
    2 hub with input shaft                                        J_h
    3 gearbox                                                     J_g
    4 differential                                                J_f
    5 wheels                                                      J_w
    6 vehicle fore-aft motion as a referred rotation              J_v

Connections: engine-disc by the clutch friction (eq. 1) or locked; disc-hub by the torsional
damper (eq. 23) with hysteresis friction; hub-gearbox, gearbox-differential (driveshaft),
differential-wheels (half-shafts) by linear springs with stiffness-proportional damping;
wheels-vehicle by the tyres' grip on the road (``model/tyre.py``: a transient-slip tyre whose
tread deflection is a state, saturating at the road's friction times the driven axle's load);
road load on the vehicle; the hill-hold brake on the wheels (``model/tyre.py``).

State vector ``y`` (``N_STATES``): 7 angles, 7 speeds, then bearing stroke and rate, plate lift
and rate, cover deflection and rate (actuation.py), the governor's fuel fraction, the road
block (the tyres' tread deflection referred to the input shaft [rad] and the hill-hold
brake's release fraction [-], ``model/tyre.py``), and seven running energy integrals [J]
(engine work, clutch friction loss, viscous loss, damper hysteresis loss, road-load work,
tyre slip loss, brake loss) used for the energy balance, then the thermal block
(``model/thermal.py``): the node temperatures [degC] (each iron part's conduction nodes
from its friction face, and the disc) and the heat lost to ambient [J], an integral like the
energies (it feeds nothing).

Two clutch modes change the degrees of freedom. ``SLIP``: the disc is free and the friction
torque is ``(n/2) [mu(|v|, T_flywheel, p) + mu(|v|, T_plate, p)] F_n R sign(v)`` (eq. 1 with each
face at its own temperature; true Coulomb law, no regularisation). ``STUCK``: the
disc is locked to the engine side exactly; its angle is the engine's plus a fixed ``offset``
and its speed is the engine's; the states of slot 1 are frozen and unused, and the clutch
torque is the one that keeps both inertias together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from clutch_judder.model.actuation import AxialChain, build_axial_chain
from clutch_judder.model.damper import DamperCurve
from clutch_judder.model.engine import Engine, build_engine
from clutch_judder.model.forcing import NO_FORCING, ClampForcing, build_forcing, cushion_arguments
from clutch_judder.model.friction import FrictionCurve, mean_friction_radius
from clutch_judder.model.friction_surface import FrictionSurface, SurfaceTable
from clutch_judder.model.memo import Memo, exact_key
from clutch_judder.model.parameters import VehicleParameters
from clutch_judder.model.thermal import (CONVECTED, DISC, FLYWHEEL_FACE, LINKS, N_NODES,
                                         NODE_NAMES, PLATE_FACE, ThermalNetwork, build_network)
from clutch_judder.model.thermal import derivatives as thermal_derivatives
from clutch_judder.model.tyre import (Grip, brake_torque_nm, build_grip, hold_mode, release_rate,
                                      tyre_energy_j, tyre_torque_nm)

SLIP, STUCK = 0, 1
N_DOF = 7
TH, W = 0, 7
YB, VB, XP, VP, XC, VC, UF = 14, 15, 16, 17, 18, 19, 20
# The road block (model/tyre.py): tread deflection [rad at the input shaft], brake release [-]
TYRE, HOLD = 21, 22
E_ENG, E_FRIC, E_VISC, E_HYST, E_ROAD = 23, 24, 25, 26, 27
E_TYRE, E_BRAKE = 28, 29          # tyre slip loss, brake loss [J] (the road block's integrals)
N_CORE = 30                       # the states before the thermal block
TEMP = N_CORE                     # first node temperature; the nodes are TEMP .. TEMP + 4
E_AMB = TEMP + N_NODES            # heat lost to ambient [J]
N_STATES = E_AMB + 1
# The states of the two friction faces' temperatures (the iron face nodes).
FACE_FW, FACE_PP = TEMP + FLYWHEEL_FACE, TEMP + PLATE_FACE
# The running integrals (feed nothing) and the thermal node states, by index.
INTEGRALS = (E_ENG, E_FRIC, E_VISC, E_HYST, E_ROAD, E_TYRE, E_BRAKE, E_AMB)
THERMAL_NODES = tuple(range(TEMP, TEMP + N_NODES))

# The state layout by name (the index constants above, in order; units in the names).
STATE_NAMES = (
    "angle_engine_rad", "angle_disc_rad", "angle_hub_rad", "angle_gearbox_rad",
    "angle_differential_rad", "angle_wheels_rad", "angle_vehicle_rad",
    "speed_engine_rad_s", "speed_disc_rad_s", "speed_hub_rad_s", "speed_gearbox_rad_s",
    "speed_differential_rad_s", "speed_wheels_rad_s", "speed_vehicle_rad_s",
    "bearing_stroke_m", "bearing_rate_m_s", "plate_lift_m", "plate_rate_m_s",
    "cover_deflection_m", "cover_rate_m_s", "fuel_fraction",
    "tyre_deflection_rad", "brake_release",
    "engine_work_j", "clutch_friction_loss_j", "viscous_loss_j", "damper_hysteresis_loss_j",
    "road_load_work_j", "tyre_slip_loss_j", "brake_loss_j",
    *(f"temperature_{name}_c" for name in NODE_NAMES), "heat_to_ambient_j",
)
assert len(STATE_NAMES) == N_STATES


class Signals(NamedTuple):
    """The internal signals of the model at one instant (``evaluate``'s second result)."""

    engine_torque_nm: float
    clutch_torque_nm: float          # friction torque on the disc (engine to disc)
    damper_torque_nm: float          # disc to hub, spring plus hysteresis
    clamp_load_n: float
    road_load_nm: float              # at the input shaft
    vehicle_accel_rad_s2: float      # referred vehicle acceleration


SIGNAL_NAMES = Signals._fields


@dataclass(frozen=True)
class Driveline:
    """Compiled torsional parameters, referred to the input shaft (SI units)."""

    inertia: tuple[float, ...]      # J_e .. J_v [kg m^2]
    shaft_k: tuple[float, ...]      # hub-gbx, gbx-dif, dif-whe, whe-veh [N m/rad]
    shaft_c: tuple[float, ...]      # their damping [N m s/rad]
    damper: DamperCurve
    hysteresis_nm: float
    hysteresis_w: float
    radius_m: float                 # mean friction radius R (eq. 2)
    faces: float
    overall_ratio: float            # input shaft to wheels [-]
    wheel_over_ratio_m: float       # wheel radius / overall ratio: vehicle m/s per rad/s
    mass_kg: float
    rolling_n: float                # rolling resistance force at speed [N]
    rolling_v_m_s: float
    grade_n: float
    aero_n_s2_m2: float             # 1/2 rho Cd A [N s^2/m^2]
    lining_area_m2: float           # one face's area pi (Re^2 - Ri^2) [m^2], for the pressure
    grip: Grip                      # tyre-road grip and hill-hold brake (model/tyre.py)


@dataclass(frozen=True)
class Model:
    """Everything the right-hand side needs: driveline, actuation chain, engine, friction."""

    driveline: Driveline
    chain: AxialChain
    engine: Engine
    law: FrictionCurve | FrictionSurface   # the material's friction law (model.friction)
    mu: SurfaceTable                # that law as the RHS evaluates it: mu(v [m/s], T, p)
    mu_static: float                # the law's static mu [-] when it is one number ...
    static_from_surface: bool       # ... else mu(0, T, p) of the surface (driveline.static_mu)
    thermal: ThermalNetwork         # the clutch's thermal nodes (model/thermal.py)
    forcing: ClampForcing = NO_FORCING  # clamp-load modulation (model/forcing.py)


def build_driveline(p: VehicleParameters) -> Driveline:
    """Refer a vehicle's inertias and stiffnesses (parameters ``p``, SI) to the input shaft
    (eqs. 21-22)."""
    ig, i_all = p.driveline.gear_ratio, p.overall_ratio
    kappa = p.calibration.post_gearbox_stiffness_factor
    j, stiff, d = p.inertia, p.stiffness, p.damper
    inertia = (
        j.crankshaft + j.flywheel + j.cover + j.pressure_plate,
        j.friction_disc,
        j.hub + j.input_shaft,
        j.gearbox,
        j.differential / ig**2,
        j.wheels / i_all**2,
        j.vehicle / i_all**2,
    )
    shaft_k = (
        stiff.gearbox,
        kappa * stiff.driveshaft / ig**2,
        kappa * stiff.half_shafts / i_all**2,
        kappa * stiff.tyres / i_all**2,
    )
    beta = 2.0 * p.damping.modal_damping_ratio / (2.0 * math.pi * p.damping.reference_frequency)
    body = p.vehicle
    mass, g = body.mass, body.gravity
    grade_angle = math.atan(body.grade)
    return Driveline(
        inertia=inertia, shaft_k=shaft_k, shaft_c=tuple(beta * k for k in shaft_k),
        damper=DamperCurve(d.k1_positive, d.k2_positive, d.knee_positive,
                           d.k1_negative, d.k2_negative, d.knee_negative),
        hysteresis_nm=d.hysteresis_torque, hysteresis_w=d.hysteresis_speed,
        radius_m=mean_friction_radius(p.lining.outer_radius, p.lining.inner_radius),
        faces=p.lining.friction_faces, overall_ratio=i_all,
        wheel_over_ratio_m=p.wheel_radius_m / i_all,
        mass_kg=mass,
        rolling_n=mass * g * math.cos(grade_angle) * body.rolling_resistance_coefficient,
        rolling_v_m_s=body.rolling_resistance_speed,
        grade_n=mass * g * math.sin(grade_angle),
        aero_n_s2_m2=0.5 * body.air_density * body.drag_area,
        lining_area_m2=p.lining.area_m2,
        grip=build_grip(p, shaft_k[3], p.wheel_radius_m / i_all, i_all),
    )


def build_model(vehicle, law: FrictionCurve | FrictionSurface) -> Model:
    """Compile a vehicle (a loaded ``Vehicle``) and a friction law (a mu(v) curve or a
    mu(v, T, p) surface) into the model the solver integrates."""
    return Model(law=law, **_vehicle_parts(vehicle.parameters), **_law_parts(law))


def _vehicle_parts(p: VehicleParameters) -> dict:
    """The model's fields that the vehicle's parameters ``p`` alone determine."""
    return {"driveline": build_driveline(p), "chain": build_axial_chain(p.actuation),
            "engine": build_engine(p.engine), "thermal": build_network(p.thermal, p.lining),
            "forcing": build_forcing(p.forcing)}


def _law_parts(law: FrictionCurve | FrictionSurface) -> dict:
    """The model's fields that the friction law alone determines."""
    from_surface = isinstance(law, FrictionSurface) and law.mu_static is None
    return {"mu": SurfaceTable.of(law),
            "mu_static": math.nan if from_surface else law.static_mu_at(),
            "static_from_surface": from_surface}


# Built parts kept per process (model/memo.py): a campaign's runs share a few vehicles (one
# per clamp-load variant, say) and a few laws; ~1.2 ms of building a run otherwise.
VEHICLE_PARTS = Memo(32)
LAW_PARTS = Memo(32)


def model_for(vehicle, law: FrictionCurve | FrictionSurface) -> Model:
    """``build_model(vehicle, law)``, its parts memoised per process on the exact content of
    the vehicle's parameters and of the law (``memo.exact_key``): the same model content.

    The parts are shared between the models of equal inputs and must not be changed (none
    of the model's users does). ``model.law`` is the ``law`` given.
    """
    p = vehicle.parameters
    parts = VEHICLE_PARTS.get(exact_key(p), lambda: _vehicle_parts(p))
    return Model(law=law, **parts, **LAW_PARTS.get(exact_key(law), lambda: _law_parts(law)))


PA_PER_MPA = 1e6


def face_temperatures_c(y) -> tuple[float, float]:
    """(flywheel face, pressure-plate face) temperatures [degC] at state ``y``
    (``thermal.face_temperatures_c``): the temperature each face's mu(v, T, p) sees."""
    return float(y[FACE_FW]), float(y[FACE_PP])


def interface_temperature_c(y) -> float:
    """The hotter face's temperature [degC] at state ``y`` (``thermal.interface_temperature_c``)."""
    return max(face_temperatures_c(y))


def contact_pressure_mpa(clamp_n: float, dl: Driveline) -> float:
    """Mean contact pressure [MPa] of the clamp load [N] on one lining face (uniform
    pressure, as eq. 2 assumes): ``F_n / (pi (Re^2 - Ri^2)) / 1e6``."""
    return clamp_n / dl.lining_area_m2 / PA_PER_MPA


def static_mu(m: Model, temperature_c: float, clamp_n: float) -> float:
    """Static friction coefficient [-] for the stick capacity: the law's one number, or the
    surface's mu at v = 0 at this temperature [degC] and clamp load [N]."""
    if not m.static_from_surface:
        return m.mu_static
    return m.mu.value(0.0, temperature_c, contact_pressure_mpa(clamp_n, m.driveline))


def road_load_nm(dl: Driveline, w_v: float) -> float:
    """Road-load torque at the input shaft [N m] for referred vehicle speed w_v [rad/s]."""
    v = w_v * dl.wheel_over_ratio_m
    force = dl.rolling_n * math.tanh(v / dl.rolling_v_m_s) + dl.grade_n \
        + dl.aero_n_s2_m2 * v * abs(v)
    return force * dl.wheel_over_ratio_m


def stuck_clutch_torque(dl: Driveline, engine_torque_nm: float, damper_torque_nm: float) -> float:
    """Clutch torque [N m] that keeps disc and engine together (both accelerate equally)."""
    j_e, j_d = dl.inertia[0], dl.inertia[1]
    return (j_d * engine_torque_nm + j_e * damper_torque_nm) / (j_e + j_d)


def flywheel_share(mu_flywheel: float, mu_plate: float) -> float:
    """The flywheel face's share of the friction torque and of the slip power [-]:
    ``mu_fw / (mu_fw + mu_pp)`` (exactly 0.5 when both faces read the same mu, or none)."""
    total = mu_flywheel + mu_plate
    return mu_flywheel / total if total > 0.0 else 0.5


def clutch_coupling(m: Model, mode: int, direction: float, w_e: float, w_d: float,
                    clamp_n: float, t_eng: float, t_dmp: float, flywheel_c: float,
                    plate_c: float):
    """The clutch between engine and disc: (torque [N m], dw_e, dw_d [rad/s^2], power [W],
    the flywheel face's share of it [-]).

    Slipping: eq. 1 with each face at its own temperature, ``(n/2) [mu(v, T_fw, p) +
    mu(v, T_pp, p)] F_n R`` (a mu(v) law: ``n mu F_n R`` bit for bit), with the sign of the
    slip phase, not of the instantaneous slip, so the right-hand side stays smooth up to the
    slip reversal, which the solver locates as an event (mu is held at mu(0) for the few
    stage points beyond it); T_fw, T_pp the face temperatures [degC], p the contact pressure
    of ``clamp_n``. Stuck: the torque that keeps both inertias together; the disc slot's
    derivative is zero, no power.
    """
    dl = m.driveline
    j_e, j_d = dl.inertia[0], dl.inertia[1]
    if mode == SLIP:
        v_slip = direction * dl.radius_m * (w_e - w_d)
        p_mpa = contact_pressure_mpa(clamp_n, dl)
        mu_fw = m.mu.value(v_slip, flywheel_c, p_mpa)
        mu_pp = m.mu.value(v_slip, plate_c, p_mpa)
        t_clutch = direction * (0.5 * dl.faces) * (mu_fw + mu_pp) * clamp_n * dl.radius_m
        return t_clutch, (t_eng - t_clutch) / j_e, (t_clutch - t_dmp) / j_d, \
            t_clutch * (w_e - w_d), flywheel_share(mu_fw, mu_pp)
    t_clutch = stuck_clutch_torque(dl, t_eng, t_dmp)
    return t_clutch, (t_eng - t_dmp) / (j_e + j_d), 0.0, 0.0, 0.5


def engine_rates(en: Engine, driver, t: float, th_e: float, w_e: float, fuel: float):
    """Engine torque [N m] at crank angle ``th_e`` [rad] and speed ``w_e`` [rad/s], and the
    governor's fuel-fraction rate [1/s] for the driver's throttle at time ``t`` [s]."""
    t_eng = en.torque(w_e, fuel, th_e)
    return t_eng, (en.fuel_command(w_e, driver.throttle_at(t)) - fuel) / en.tau_s


# --- thermal block (model/thermal.py)

def thermal_rates(m: Model, y, p_fric: float, flywheel_share: float):
    """(dT/dt of each thermal node [K/s], heat lost to ambient [W]) at state ``y``: each face
    heated by its own share of the slip power ``p_fric`` [W] (``clutch_coupling``)."""
    p_flywheel = flywheel_share * p_fric
    return thermal_derivatives(m.thermal, y[TEMP:TEMP + N_NODES], p_flywheel,
                               p_fric - p_flywheel)


def evaluate(t, y, m: Model, driver, mode: int, offset: float, direction: float):
    """State derivative and the internal signals at one instant.

    Args:
        t: time [s]; y: state (``N_STATES``); m: the model; driver: a ``DriverProfile``;
        mode: ``SLIP`` or ``STUCK``; offset: disc minus engine angle while stuck [rad];
        direction: sign of the slip (+1 engine faster than disc) while slipping.

    Returns:
        (dydt list, ``Signals``).
    """
    # Python floats, not numpy scalars: the arithmetic below is the same IEEE double
    # arithmetic (identical results) at about half the cost per operation.
    t = float(t)
    y = y.tolist() if isinstance(y, np.ndarray) else [float(v) for v in y]
    dl, ch, en = m.driveline, m.chain, m.engine
    j_e, j_d, j_h, j_g, j_f, j_w, j_v = dl.inertia
    k1, k2, k3, k4 = dl.shaft_k
    c1, c2, c3, c4 = dl.shaft_c
    th_e, th_d, th_h, th_g, th_f, th_w, th_v = y[0:7]
    w_e, w_d, w_h, w_g, w_f, w_w, w_v = y[7:14]
    if mode == STUCK:
        th_d, w_d = th_e + offset, w_e

    t_eng, dfuel = engine_rates(en, driver, t, th_e, w_e, y[UF])

    rel_w = w_d - w_h
    t_hys = dl.hysteresis_nm * math.tanh(rel_w / dl.hysteresis_w)
    t_dmp = dl.damper.torque(th_d - th_h) + t_hys
    d1, d2, d3 = w_h - w_g, w_g - w_f, w_f - w_w
    t1 = k1 * (th_h - th_g) + c1 * d1
    t2 = k2 * (th_g - th_f) + c2 * d2
    t3 = k3 * (th_f - th_w) + c3 * d3
    gr, hold = dl.grip, hold_mode(dl.grip, driver)
    t4, t_tread, dtread = tyre_torque_nm(gr, k4, c4, y[TYRE], w_w, w_v)
    t_brake, t_road = brake_torque_nm(gr, hold, y[HOLD], w_w), road_load_nm(dl, w_v)

    clamp = ch.clamp_load(*cushion_arguments(m.forcing, y[XP], y[VP], th_e - th_d, w_e - w_d,
                                             th_e, w_e))
    t_clutch, dw_e, dw_d, p_fric, share = clutch_coupling(
        m, mode, direction, w_e, w_d, clamp, t_eng, t_dmp, *face_temperatures_c(y))
    dw_v = (t4 - t_road) / j_v
    drelease = release_rate(gr, driver, hold, t, y[HOLD], t_clutch)
    dtemp, heat_lost_w = thermal_rates(m, y, p_fric, share)

    stroke = ch.stroke_m
    a_b, a_p, a_c = ch.accelerations(
        driver.pedal_travel(t) * stroke, driver.pedal_rate(t) * stroke,
        y[YB], y[VB], y[XP], y[XC], y[VC], clamp, t_clutch)

    dydt = [
        w_e, w_d if mode == SLIP else 0.0, w_h, w_g, w_f, w_w, w_v,
        dw_e, dw_d, (t_dmp - t1) / j_h, (t1 - t2) / j_g, (t2 - t3) / j_f,
        (t3 - t4 - t_brake) / j_w, dw_v,
        y[VB], a_b, y[VP], a_p, y[VC], a_c, dfuel, dtread, drelease,
        t_eng * w_e, p_fric, c1 * d1 * d1 + c2 * d2 * d2 + c3 * d3 * d3, t_hys * rel_w,
        t_road * w_v, t4 * (w_w - w_v) - t_tread * dtread, t_brake * w_w, *dtemp, heat_lost_w,
    ]
    return dydt, Signals(t_eng, t_clutch, t_dmp, clamp, t_road, dw_v)


def rhs(t, y, m: Model, driver, mode: int, offset: float, direction: float) -> np.ndarray:
    """The right-hand side dy/dt for scipy's solvers (see ``evaluate``)."""
    return np.array(evaluate(t, y, m, driver, mode, offset, direction)[0])


def jacobian_sparsity(forced: bool = False, heated: bool = False) -> np.ndarray:
    """Which states each derivative of ``evaluate`` can depend on, in either clutch mode.

    ``forced``: the model's clamp-load forcing is on (``Model.forcing.active``), which makes
    the clamp load depend on the engine and disc angles too (model/forcing.py).
    The road block: the tread deflection feeds the wheel and vehicle rows, the brake's
    release the wheel row; the release follows the clutch torque (either mode).
    ``heated``: the friction law reads the face temperatures (``reads_temperature``),
    which makes the clutch torque depend on the two face nodes.

    Returns an (``N_STATES``, ``N_STATES``) bool array: entry (i, j) is True when dy_i/dt
    may change with y_j. The torsional rows are a banded chain; the clutch couples the
    engine and disc rows to the plate (clamp load) and, while stuck, to the hub; the
    straps couple the plate row back to the clutch torque. The energy integrals (five
    states, and the heat lost to ambient) feed nothing; each node temperature depends on its
    conduction neighbours (``thermal.LINKS``), the face nodes and the disc on the slip power
    too, and the faces feed the clutch only through a mu(v, T, p) law (``heated``). The solver
    differences structurally independent columns together;
    tests/validation/test_solver_accuracy.py probes that nothing is missing.
    """
    th_e, th_d, th_h, th_g, th_f, th_w, th_v = range(TH, TH + N_DOF)
    w_e, w_d, w_h, w_g, w_f, w_w, w_v = range(W, W + N_DOF)
    clutch_slip = ((w_e, w_d, XP, VP) + ((th_e, th_d) if forced else ())
                   + ((FACE_FW, FACE_PP) if heated else ()))
    clutch_stuck = (th_e, th_h, w_e, w_h, UF)
    depends_on = {
        w_e: (th_e, w_e, UF) + clutch_slip + (th_h, w_h),
        w_d: clutch_slip + (th_d, th_h, w_h),
        w_h: (th_e, th_d, th_h, th_g, w_e, w_d, w_h, w_g),
        w_g: (th_h, th_g, th_f, w_h, w_g, w_f),
        w_f: (th_g, th_f, th_w, w_g, w_f, w_w),
        w_w: (th_f, th_w, w_f, w_w, w_v, TYRE, HOLD),
        w_v: (w_w, w_v, TYRE),
        YB: (VB,), VB: (YB, VB, XP, XC),
        XP: (VP,), VP: (YB, XP, VP, XC) + clutch_slip + clutch_stuck,
        XC: (VC,), VC: (YB, XP, XC, VC),
        UF: (w_e, UF),
        TYRE: (w_w, w_v, TYRE),
        HOLD: clutch_slip + clutch_stuck + (HOLD,),   # the clutch torque, either mode
        E_ENG: (th_e, w_e, UF), E_FRIC: clutch_slip, E_VISC: (w_h, w_g, w_f, w_w),
        E_HYST: (w_e, w_d, w_h), E_ROAD: (w_v,), E_TYRE: (w_w, w_v, TYRE),
        E_BRAKE: (w_w, HOLD),
    }
    nodes = THERMAL_NODES
    for node in nodes:   # each node: itself and its conduction neighbours
        depends_on[node] = (node,)
    for near, deep in LINKS:
        depends_on[TEMP + near] += (TEMP + deep,)
        depends_on[TEMP + deep] += (TEMP + near,)
    for node in (FACE_FW, FACE_PP, TEMP + DISC):   # the heated nodes: the slip power
        depends_on[node] += clutch_slip
    depends_on[E_AMB] = tuple(TEMP + node for node in CONVECTED)
    pattern = np.zeros((N_STATES, N_STATES), dtype=bool)
    for i in range(N_DOF):
        pattern[TH + i, W + i] = True
    for row, cols in depends_on.items():
        pattern[row, list(cols)] = True
    return pattern


def reads_temperature(m: Model) -> bool:
    """Whether the model's friction law varies with the face temperatures (a mu(v, T, p)
    table with more than one temperature node)."""
    return len(m.mu.temperature_c) > 1


def mechanical_energy(y, dl: Driveline, mode: int, offset: float) -> float:
    """Kinetic plus spring energy of the torsional system [J], the tyres' tread included
    (``tyre.tyre_energy_j`` of the deflection state)."""
    th = list(y[0:7])
    w = list(y[7:14])
    if mode == STUCK:
        th[1], w[1] = th[0] + offset, w[0]
    kinetic = 0.5 * sum(j * wi * wi for j, wi in zip(dl.inertia, w))
    springs = dl.damper.energy(th[1] - th[2]) + 0.5 * sum(
        k * (th[i] - th[i + 1]) ** 2 for i, k in zip(range(2, 5), dl.shaft_k))
    return kinetic + springs + tyre_energy_j(dl.grip, dl.shaft_k[3], float(y[TYRE]))


def mass_stiffness_damping(dl: Driveline, damper_stiffness: float, locked: bool):
    """M, K, C matrices of the linearised torsional system.

    Slipping (``locked=False``): 7 DOFs, the engine joined to the disc only through the
    friction damping that the caller adds (eq. 5). Locked: the disc merged into the engine
    (6 DOFs). The damper contributes its local stiffness and the linearised hysteresis
    friction ``M_h / w_h`` as viscous damping.
    """
    n = N_DOF
    M = np.diag(dl.inertia)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    springs = [(1, 2, damper_stiffness, dl.hysteresis_nm / dl.hysteresis_w)]
    springs += [(i, i + 1, k, c) for i, k, c in zip(range(2, 6), dl.shaft_k, dl.shaft_c)]
    for i, j, k, c in springs:
        for mat, val in ((K, k), (C, c)):
            mat[i, i] += val
            mat[j, j] += val
            mat[i, j] -= val
            mat[j, i] -= val
    if locked:
        T = np.zeros((n, n - 1))
        T[0, 0] = T[1, 0] = 1.0
        T[2:, 1:] = np.eye(n - 2)
        return T.T @ M @ T, T.T @ K @ T, T.T @ C @ T
    return M, K, C
