"""The driveline right-hand side compiled by numba, on the arrays of ``solve.packed``.

A line-by-line transcription of ``model.driveline.evaluate`` and the functions it calls
(``Table.value``, ``DamperCurve.torque``, ``AxialChain.clamp_load``/``accelerations``,
``forcing.cushion_arguments``,
``Engine.torque``/``fuel_command``, ``DriverProfile.pedal_travel``/``pedal_rate``/
``throttle_at``, ``road_load_nm``, the road block's ``tyre.tyre_torque_nm``/
``brake_torque_nm``/``release_rate``), in the same order of operations, so that it agrees with
the Python model to rounding; ``tests/unit/test_compiled_model.py`` checks that over random
states in both clutch modes and every pedal shape. The Python model stays the definition
(and the reference solver's); change both together. Units as there: SI throughout.
Compiled once per machine (``cache=True`` keeps the machine code on disk).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import njit

from clutch_judder.model import driveline as dv
from clutch_judder.model import tyre
from clutch_judder.solve.compile_cache import drop_stale_cache
from clutch_judder.solve.packed import D, P

# slots of the signal rows written by ``evaluate``: driveline.SIGNAL_NAMES, then the inputs
N_SIGNALS = len(dv.SIGNAL_NAMES)
PEDAL, THROTTLE = N_SIGNALS, N_SIGNALS + 1
N_OUTPUT_SIGNALS = N_SIGNALS + 2
SLIP, STUCK = dv.SLIP, dv.STUCK
TH, W, YB, VB, XP, VP, XC, VC, UF = dv.TH, dv.W, dv.YB, dv.VB, dv.XP, dv.VP, dv.XC, dv.VC, dv.UF
TEMP, E_AMB = dv.TEMP, dv.E_AMB
FACE_FW, FACE_PP, DISC = dv.FACE_FW, dv.FACE_PP, dv.TEMP + dv.DISC   # thermal block's nodes
LINK_NEAR = np.array([TEMP + near for near, _deep in dv.LINKS])
LINK_DEEP = np.array([TEMP + deep for _near, deep in dv.LINKS])
CONVECTED = np.array([TEMP + node for node in dv.CONVECTED])
TYRE, HOLD, E_ENG, E_TYRE = dv.TYRE, dv.HOLD, dv.E_ENG, dv.E_TYRE
HOLD_OFF, HOLD_SCHEDULE = tyre.HOLD_OFF, tyre.HOLD_SCHEDULE
SHAPE_HASTY, SHAPE_SLOW, SHAPE_DWELL, SHAPE_TABLE = 1, 2, 3, 4   # driver.SHAPES order
RAMP_FLOOR_S = 1e-9           # as DriverProfile.throttle_at
PA_PER_MPA = dv.PA_PER_MPA


@njit(cache=True, error_model="numpy", inline="always")
def _segment(p, x_at, n, xq):
    """i with x_i <= xq < x_(i+1) for breakpoints p[x_at : x_at + n] (x_0 < xq < x_(n-1))."""
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if p[x_at + mid] <= xq:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy", inline="always")
def table_value(p, at, xq):
    """PCHIP table packed at ``at``, held flat outside its breakpoints (``Table.value``)."""
    n = int(p[at])
    x_at = at + 1
    if xq <= p[x_at]:
        return p[x_at + 5 * n - 4]
    if xq >= p[x_at + n - 1]:
        return p[x_at + 5 * n - 3]
    i = _segment(p, x_at, n, xq)
    h = xq - p[x_at + i]
    c = x_at + n + 4 * i
    return ((p[c] * h + p[c + 1]) * h + p[c + 2]) * h + p[c + 3]


@njit(cache=True, error_model="numpy", inline="always")
def table_slope(p, at, xq):
    """Its derivative, zero outside the breakpoints (``Table.slope``)."""
    n = int(p[at])
    x_at = at + 1
    if xq <= p[x_at] or xq >= p[x_at + n - 1]:
        return 0.0
    i = _segment(p, x_at, n, xq)
    h = xq - p[x_at + i]
    c = x_at + n + 4 * i
    return (3.0 * p[c] * h + 2.0 * p[c + 1]) * h + p[c + 2]


@njit(cache=True, error_model="numpy", inline="always")
def _axis_weight(p, x_at, n, xq):
    """(i, w) of xq on the n nodes at p[x_at:], held at the ends (``axis_weight``)."""
    if n == 1 or xq <= p[x_at]:
        return 0, 0.0
    if xq >= p[x_at + n - 1]:
        return n - 1, 0.0
    i = _segment(p, x_at, n, xq)
    return i, (xq - p[x_at + i]) / (p[x_at + i + 1] - p[x_at + i])


@njit(cache=True, error_model="numpy", inline="always")
def _node_value(p, at, i, j, v):
    """mu of node (T_i, p_j) of the surface packed at ``at``, at slip speed v [m/s]."""
    n_t, n_p = int(p[at]), int(p[at + 1])
    return table_value(p, at + int(p[at + 2 + n_t + n_p + i * n_p + j]), v)


@njit(cache=True, error_model="numpy")
def surface_value(p, at, v, temperature_c, pressure_mpa):
    """mu(v, T, p) of the surface packed at ``at`` (``SurfaceTable.value``, ``blend``)."""
    n_t, n_p = int(p[at]), int(p[at + 1])
    if n_t == 1 and n_p == 1:
        return _node_value(p, at, 0, 0, v)
    i, wt = _axis_weight(p, at + 2, n_t, temperature_c)
    j, wp = _axis_weight(p, at + 2 + n_t, n_p, pressure_mpa)
    a = _node_value(p, at, i, j, v)
    if wp != 0.0:
        a = a + wp * (_node_value(p, at, i, j + 1, v) - a)
    if wt != 0.0:
        b = _node_value(p, at, i + 1, j, v)
        if wp != 0.0:
            b = b + wp * (_node_value(p, at, i + 1, j + 1, v) - b)
        a = a + wt * (b - a)
    return a


@njit(cache=True, error_model="numpy", inline="always")
def contact_pressure_mpa(p, clamp_n):
    """Contact pressure [MPa] of a clamp load [N] (``driveline.contact_pressure_mpa``)."""
    return clamp_n / p[P.lining_area_m2] / PA_PER_MPA


@njit(cache=True, error_model="numpy", inline="always")
def static_mu(p, temperature_c, clamp_n):
    """Static mu [-] for the stick capacity (``driveline.static_mu``)."""
    if p[P.static_from_surface] == 0.0:
        return p[P.mu_static]
    return surface_value(p, int(p[P.surface_at]), 0.0, temperature_c,
                         contact_pressure_mpa(p, clamp_n))


@njit(cache=True, error_model="numpy", inline="always")
def _driver_table(p, at, t_s):
    """Linear interpolation of a driver table ``[n, t_1..t_n, v_1..v_n]`` packed at ``at``
    (the pedal's or the throttle's), held at its ends (``np.interp``)."""
    n = int(p[at])
    t_at, v_at = at + 1, at + 1 + n
    if t_s <= p[t_at]:
        return p[v_at]
    if t_s >= p[t_at + n - 1]:
        return p[v_at + n - 1]
    i = _segment(p, t_at, n, t_s)
    slope = (p[v_at + i + 1] - p[v_at + i]) / (p[t_at + i + 1] - p[t_at + i])
    return slope * (t_s - p[t_at + i]) + p[v_at + i]


@njit(cache=True, error_model="numpy", inline="always")
def _release_time(p, d, t_s):
    """Time into the release [s] with a dwell's pause taken out (``pedal_travel``)."""
    t = t_s - p[d + D.start_s]
    if int(p[d + D.shape]) == SHAPE_DWELL:
        t_dwell = (1.0 - p[d + D.dwell_travel]) * p[d + D.pedal_release_s]
        if t > t_dwell:
            t = max(t_dwell, t - p[d + D.dwell_s])
    return t


@njit(cache=True, error_model="numpy", inline="always")
def pedal_travel(p, t_s):
    """Pedal travel fraction (``DriverProfile.pedal_travel``)."""
    d = int(p[P.driver_at])
    shape = int(p[d + D.shape])
    if shape == SHAPE_TABLE:
        return _driver_table(p, int(p[P.pedal_table_at]), t_s)
    tau = min(max(_release_time(p, d, t_s) / p[d + D.pedal_release_s], 0.0), 1.0)
    if shape == SHAPE_HASTY:
        return 1.0 - tau * tau
    if shape == SHAPE_SLOW:
        return (1.0 - tau) * (1.0 - tau)
    return 1.0 - tau


@njit(cache=True, error_model="numpy", inline="always")
def pedal_rate(p, t_s):
    """Pedal rate [1/s] (``DriverProfile.pedal_rate``)."""
    d = int(p[P.driver_at])
    shape = int(p[d + D.shape])
    if shape == SHAPE_TABLE:
        at = int(p[P.pedal_table_at])
        n = int(p[at])
        t_at, v_at = at + 1, at + 1 + n
        for i in range(n - 1):
            if p[t_at + i] <= t_s < p[t_at + i + 1]:
                return (p[v_at + i + 1] - p[v_at + i]) / (p[t_at + i + 1] - p[t_at + i])
        return 0.0
    release = p[d + D.pedal_release_s]
    t = t_s - p[d + D.start_s]
    if shape == SHAPE_DWELL:
        t_dwell = (1.0 - p[d + D.dwell_travel]) * release
        if t_dwell < t <= t_dwell + p[d + D.dwell_s]:
            return 0.0
        if t > t_dwell:
            t -= p[d + D.dwell_s]
    if not 0.0 <= t < release:
        return 0.0
    tau = t / release
    rate = 1.0
    if shape == SHAPE_HASTY:
        rate = 2.0 * tau
    elif shape == SHAPE_SLOW:
        rate = 2.0 * (1.0 - tau)
    return -rate / release


@njit(cache=True, error_model="numpy", inline="always")
def throttle_at(p, t_s):
    """Accelerator position (``DriverProfile.throttle_at``): the throttle table, else the ramp."""
    at = int(p[P.throttle_table_at])
    if p[at] > 0.0:
        return _driver_table(p, at, t_s)
    d = int(p[P.driver_at])
    if p[d + D.throttle] == 0.0:
        return 0.0
    ramp = (t_s - p[d + D.throttle_start_s]) / max(p[d + D.throttle_ramp_s], RAMP_FLOOR_S)
    return p[d + D.throttle] * min(max(ramp, 0.0), 1.0)


@njit(cache=True, error_model="numpy", inline="always")
def damper_torque(p, theta):
    """Two-stage damper spring torque [N m] (``DamperCurve.torque``)."""
    if theta >= 0.0:
        if theta <= p[P.dmp_knee_pos]:
            return p[P.dmp_k1_pos] * theta
        return p[P.dmp_k1_pos] * p[P.dmp_knee_pos] \
            + p[P.dmp_k2_pos] * (theta - p[P.dmp_knee_pos])
    if theta >= -p[P.dmp_knee_neg]:
        return p[P.dmp_k1_neg] * theta
    return -p[P.dmp_k1_neg] * p[P.dmp_knee_neg] \
        + p[P.dmp_k2_neg] * (theta + p[P.dmp_knee_neg])


@njit(cache=True, error_model="numpy", inline="always")
def engine_torque(p, w, fuel, crank_angle):
    """Net engine torque [N m] (``Engine.torque``)."""
    fric = (p[P.fric_idle_nm] + p[P.fric_slope_nms] * abs(w)) \
        * math.tanh(w / p[P.fric_speed])
    t = fuel * table_value(p, int(p[P.full_load_at]), w) - fric
    if p[P.ripple_nm] != 0.0:
        t += p[P.ripple_nm] * math.sin(p[P.ripple_order] * crank_angle)
    return t


@njit(cache=True, error_model="numpy", inline="always")
def fuel_command(p, w, accelerator):
    """Governor fuel command in [0, 1] (``Engine.fuel_command``)."""
    w_set = p[P.w_idle] + accelerator * (p[P.w_max] - p[P.w_idle])
    u = p[P.gain] * (w_set - w) / w_set
    return 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)


@njit(cache=True, error_model="numpy", inline="always")
def road_load_nm(p, w_v):
    """Road-load torque at the input shaft [N m] (``driveline.road_load_nm``)."""
    v = w_v * p[P.wheel_over_ratio_m]
    force = p[P.rolling_n] * math.tanh(v / p[P.rolling_v_m_s]) + p[P.grade_n] \
        + p[P.aero_n_s2_m2] * v * abs(v)
    return force * p[P.wheel_over_ratio_m]


@njit(cache=True, error_model="numpy", inline="always")
def clamp_load(p, x_p, v_p):
    """Clamp load F_n [N], never negative (``AxialChain.clamp_load``)."""
    c = -x_p
    if c <= 0.0:
        f_cush, k_cush = 0.0, 0.0
    elif c >= p[P.c_max]:
        f_cush = p[P.f_max] + p[P.k_solid] * (c - p[P.c_max])
        k_cush = p[P.k_solid]
    else:
        at = int(p[P.cushion_at])
        f_cush, k_cush = table_value(p, at, c), table_slope(p, at, c)
    clamp = f_cush - p[P.c_cush] * (k_cush / p[P.k_cush_nom]) * v_p
    return clamp if clamp > 0.0 else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def cushion_arguments(p, x_p, v_p, slip_angle, slip_speed, engine_angle, engine_speed):
    """(plate lift, plate rate) for the cushion's clamp load (``forcing.cushion_arguments``)."""
    if p[P.forcing_active] == 0.0:
        return x_p, v_p
    arg = slip_angle + p[P.runout_phase_rad]
    delta = p[P.runout_m] * math.cos(arg)
    rate = -p[P.runout_m] * math.sin(arg) * slip_speed
    at = int(p[P.forcing_at])
    n = int(p[at])
    for i in range(n):
        k = p[at + 1 + i]
        arg = k * engine_angle + p[at + 1 + 2 * n + i]
        delta += p[at + 1 + n + i] * math.cos(arg)
        rate -= p[at + 1 + n + i] * math.sin(arg) * k * engine_speed
    return x_p - delta, v_p - rate


@njit(cache=True, error_model="numpy", inline="always")
def chain_accelerations(p, y_cmd, v_cmd, y, clamp_n, torque_nm):
    """Accelerations of bearing, plate and cover [m/s^2] (``AxialChain.accelerations``)."""
    f_cable = p[P.k_cable] * (y_cmd - y[YB]) + p[P.c_cable] * (v_cmd - y[VB])
    f_cable = (f_cable if f_cable > 0.0 else 0.0) + p[P.preload_n]
    s = p[P.s_inst] + (y[XP] - p[P.x_p_inst]) - (y[XC] - p[P.x_c_inst])
    y_tip = p[P.i_f] * (s - p[P.s_inst]) - (y[XC] - p[P.x_c_inst])
    f_b = p[P.k_f] * (y[YB] - y_tip)
    if f_b < 0.0:
        f_b = 0.0
    h, t = p[P.h], p[P.t]
    shape = s * ((h - s) * (h - 0.5 * s) * t + t**3)
    f_pp = p[P.p_scale] * shape - p[P.i_f] * f_b
    f_strap = p[P.k_s] * (p[P.x_strap_free] - y[XP]) + p[P.strap_gain] * 0.5 * torque_nm
    a_b = (f_cable - f_b - p[P.c_b] * y[VB]) / p[P.m_b]
    a_p = (clamp_n - f_pp + f_strap) / p[P.m_p]
    a_c = (f_pp - f_b - p[P.k_c] * y[XC] - p[P.c_c] * y[VC]) / p[P.m_c]
    return a_b, a_p, a_c


@njit(cache=True, error_model="numpy", inline="always")
def _clutch(p, mode, direction, w_e, w_d, clamp, t_eng, t_dmp, flywheel_c, plate_c):
    """(torque, dw_e, dw_d, friction power, flywheel share) (``driveline.clutch_coupling``)."""
    j_e, j_d = p[P.j_e], p[P.j_d]
    if mode == SLIP:
        v_slip = direction * p[P.radius_m] * (w_e - w_d)
        at, p_mpa = int(p[P.surface_at]), contact_pressure_mpa(p, clamp)
        mu_fw = surface_value(p, at, v_slip, flywheel_c, p_mpa)
        mu_pp = surface_value(p, at, v_slip, plate_c, p_mpa)
        t_clutch = direction * (0.5 * p[P.faces]) * (mu_fw + mu_pp) * clamp * p[P.radius_m]
        total = mu_fw + mu_pp
        share = mu_fw / total if total > 0.0 else 0.5
        return t_clutch, (t_eng - t_clutch) / j_e, (t_clutch - t_dmp) / j_d, \
            t_clutch * (w_e - w_d), share
    t_clutch = (j_d * t_eng + j_e * t_dmp) / (j_e + j_d)
    return t_clutch, (t_eng - t_dmp) / (j_e + j_d), 0.0, 0.0, 0.5


# --- thermal block (model/thermal.py): the node rows and the face temperatures

@njit(cache=True, error_model="numpy", inline="always")
def thermal_rows(p, y, p_fric, share, dydt):
    """Node temperature rates [K/s] and heat lost to ambient [W] (``thermal.derivatives`` of
    the faces' powers ``share p_fric`` and ``p_fric - share p_fric``)."""
    p_fw = share * p_fric
    p_pp = p_fric - p_fw
    for i in range(TEMP, TEMP + dv.N_NODES):
        dydt[i] = 0.0
    dydt[FACE_FW] = p_fw * p[P.metal_share]
    dydt[FACE_PP] = p_pp * p[P.metal_share]
    dydt[DISC] = p_fw + p_pp - dydt[FACE_FW] - dydt[FACE_PP]
    for k in range(LINK_NEAR.size):
        near, deep = LINK_NEAR[k], LINK_DEEP[k]
        flow = p[P.g_0 + k] * (y[near] - y[deep])
        dydt[near] -= flow
        dydt[deep] += flow
    lost = 0.0
    for k in range(CONVECTED.size):
        i = CONVECTED[k]
        out = p[P.ha_0 + k] * (y[i] - p[P.ambient_c])
        dydt[i] -= out
        lost += out
    for i in range(dv.N_NODES):
        dydt[TEMP + i] = dydt[TEMP + i] / p[P.cap_0 + i]
    dydt[E_AMB] = lost



# ---------------------------------------------------------------- the road block (tyre.py)

@njit(cache=True, error_model="numpy", inline="always")
def tread_torque(p, k, phi):
    """(elastic torque [N m], slope / k) of the slip curve (``tyre.tread_torque_nm``)."""
    g = p[P.grip_nm]
    stretch = k * abs(phi)
    if stretch <= 0.5 * g:
        return k * phi, 1.0
    knee = 0.5 * g / stretch
    return math.copysign(g * (1.0 - 0.5 * knee), phi), knee * knee


@njit(cache=True, error_model="numpy", inline="always")
def tyre_torque(p, phi, w_wheel, w_vehicle):
    """(torque, elastic torque [N m], d phi/dt [rad/s]) of the tyres (``tyre.tyre_torque_nm``)."""
    dphi = (w_wheel - w_vehicle) - abs(w_vehicle) * p[P.relax_per_rad] * phi
    elastic, slope = tread_torque(p, p[P.k4], phi)
    return elastic + p[P.c4] * slope * dphi, elastic, dphi


@njit(cache=True, error_model="numpy", inline="always")
def brake_torque(p, release, w_wheel):
    """Hill-hold brake torque on the wheels [N m] (``tyre.brake_torque_nm``)."""
    if p[P.hold_mode] == HOLD_OFF or release >= 1.0:
        return 0.0
    left = 1.0 - release
    return p[P.hold_nm] * left * left * math.tanh(w_wheel / p[P.hold_w])


@njit(cache=True, error_model="numpy", inline="always")
def release_rate(p, t_s, release, clutch_nm):
    """d release / dt [1/s] (``tyre.release_rate``)."""
    mode = p[P.hold_mode]
    if mode == HOLD_OFF:
        return 0.0
    d = int(p[P.driver_at])
    if mode == HOLD_SCHEDULE:
        gate = 1.0 if t_s >= p[d + D.hill_hold_release_s] else 0.0
    else:
        x = (clutch_nm - p[P.hold_need_nm]) / (p[P.release_band] * p[P.hold_need_nm])
        if x <= 0.0:
            gate = 0.0
        elif x >= 1.0:
            gate = 1.0
        else:
            gate = x * x * (3.0 - 2.0 * x)
    return gate / p[d + D.hill_hold_ramp_s]

# ----------------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy", inline="always")
def _loads(t, y, p, mode, offset, direction):
    """What ``evaluate`` and ``signals`` share: the disc's angle and speed (the engine's while
    stuck), the engine, damper and road torques [N m], the damper's hysteresis torque [N m]
    and relative speed [rad/s], the clamp load [N] and the clutch coupling (torque, the
    engine's and the disc's accelerations, friction power), the vehicle's acceleration, the
    tyres' (torque, elastic torque, deflection rate)."""
    th_e, w_e, th_d, w_d = y[0], y[7], y[1], y[8]
    if mode == STUCK:
        th_d, w_d = th_e + offset, w_e
    t_eng = engine_torque(p, w_e, y[UF], th_e)
    rel_w = w_d - y[9]
    t_hys = p[P.hysteresis_nm] * math.tanh(rel_w / p[P.hysteresis_w])
    t_dmp = damper_torque(p, th_d - y[2]) + t_hys
    tyres = tyre_torque(p, y[TYRE], y[12], y[13])
    t4 = tyres[0]
    t_road = road_load_nm(p, y[13])
    x_p, v_p = cushion_arguments(p, y[XP], y[VP], th_e - th_d, w_e - w_d, th_e, w_e)
    clamp = clamp_load(p, x_p, v_p)
    coupling = _clutch(p, mode, direction, w_e, w_d, clamp, t_eng, t_dmp, y[FACE_FW],
                       y[FACE_PP])
    dw_v = (t4 - t_road) / p[P.j_v]
    return th_d, w_d, t_eng, t_dmp, t_hys, rel_w, t4, t_road, clamp, coupling, dw_v, tyres


@njit(cache=True, error_model="numpy")
def evaluate(t, y, p, mode, offset, direction, dydt, sig):
    """dy/dt into ``dydt`` and the ``driveline.Signals`` into ``sig[:N_SIGNALS]``.

    ``p``: the vector of ``packed.pack_model``.
    """
    th_e, th_h, th_g, th_f, th_w = y[0], y[2], y[3], y[4], y[5]
    w_e, w_h, w_g, w_f, w_w, w_v = y[7], y[9], y[10], y[11], y[12], y[13]
    _, w_d, t_eng, t_dmp, t_hys, rel_w, t4, t_road, clamp, coupling, dw_v, tyres = \
        _loads(t, y, p, mode, offset, direction)
    t_clutch, dw_e, dw_d, p_fric, share = coupling
    t_tread, dtread = tyres[1], tyres[2]
    t_brake = brake_torque(p, y[HOLD], w_w)
    fuel = y[UF]
    dfuel = (fuel_command(p, w_e, throttle_at(p, t)) - fuel) / p[P.tau_s]
    d1, d2, d3 = w_h - w_g, w_g - w_f, w_f - w_w
    c1, c2, c3 = p[P.c1], p[P.c2], p[P.c3]
    t1 = p[P.k1] * (th_h - th_g) + c1 * d1
    t2 = p[P.k2] * (th_g - th_f) + c2 * d2
    t3 = p[P.k3] * (th_f - th_w) + c3 * d3
    stroke = p[P.stroke_m]
    a_b, a_p, a_c = chain_accelerations(p, pedal_travel(p, t) * stroke,
                                        pedal_rate(p, t) * stroke, y, clamp, t_clutch)
    dydt[0], dydt[1], dydt[2], dydt[3] = w_e, (w_d if mode == SLIP else 0.0), w_h, w_g
    dydt[4], dydt[5], dydt[6], dydt[7], dydt[8] = w_f, w_w, w_v, dw_e, dw_d
    dydt[9] = (t_dmp - t1) / p[P.j_h]
    dydt[10] = (t1 - t2) / p[P.j_g]
    dydt[11] = (t2 - t3) / p[P.j_f]
    dydt[12] = (t3 - t4 - t_brake) / p[P.j_w]
    dydt[13] = dw_v
    dydt[14], dydt[15], dydt[16], dydt[17], dydt[18], dydt[19] = y[VB], a_b, y[VP], a_p, \
        y[VC], a_c
    dydt[20], dydt[TYRE] = dfuel, dtread
    dydt[HOLD] = release_rate(p, t, y[HOLD], t_clutch)
    dydt[E_ENG], dydt[E_ENG + 1] = t_eng * w_e, p_fric
    dydt[E_ENG + 2] = c1 * d1 * d1 + c2 * d2 * d2 + c3 * d3 * d3
    dydt[E_ENG + 3], dydt[E_ENG + 4] = t_hys * rel_w, t_road * w_v
    dydt[E_TYRE], dydt[E_TYRE + 1] = t4 * (w_w - w_v) - t_tread * dtread, t_brake * w_w
    thermal_rows(p, y, p_fric, share, dydt)
    sig[0], sig[1], sig[2], sig[3], sig[4], sig[5] = t_eng, t_clutch, t_dmp, clamp, t_road, dw_v


@njit(cache=True, error_model="numpy")
def signals(t, y, p, mode, offset, direction, sig):
    """The ``driveline.Signals`` of ``evaluate`` into ``sig[:N_SIGNALS]``, without the
    derivatives (the same arithmetic, so the same bits: an output sample needs no dy/dt)."""
    _, _, t_eng, t_dmp, _, _, _, t_road, clamp, coupling, dw_v, _ = \
        _loads(t, y, p, mode, offset, direction)
    sig[0], sig[1], sig[2], sig[3], sig[4], sig[5] = t_eng, coupling[0], t_dmp, clamp, \
        t_road, dw_v


@njit(cache=True, error_model="numpy")
def switching_value(t, y, p, mode, offset, direction, sig):
    """g of the mode (``hybrid.slip_switching_value`` / ``stuck_switching_value``); ``sig``
    receives the signals when stuck."""
    if mode == SLIP:
        return direction * (y[W] - y[W + 1])
    signals(t, y, p, mode, offset, direction, sig)    # evaluate's signals, without dy/dt
    mu_sum = static_mu(p, y[FACE_FW], sig[3]) + static_mu(p, y[FACE_PP], sig[3])
    capacity = (0.5 * p[P.faces]) * mu_sum * sig[3] * p[P.radius_m]
    return capacity - abs(sig[1])


drop_stale_cache(sys.modules[__name__], evaluate)   # the files of BAKED_MODULES
