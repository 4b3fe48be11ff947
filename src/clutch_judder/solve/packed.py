"""The model and the driver as one flat float vector, for the compiled right-hand side.

``pack_model`` copies every parameter that ``driveline.evaluate`` reads into the slots named
by ``PARAMETER_NAMES`` (the index of a name is ``P.name``), the driver's settings into the
slots ``DRIVER_NAMES`` after them (``D.name`` relative to ``P.driver_at``), and appends every
PCHIP table (``model.tables.Table``) as ``[n, x_1..x_n, c (n-1 rows of 4, highest power
first), y_1, y_n]``, the friction surface (``friction_surface.SurfaceTable``) as ``[n_T, n_p,
T_1..T_nT, p_1..p_np, offset of node (i, j) at i n_p + j relative to the block, the node
tables]``, the driver's pedal table as ``[n, t_1..t_n, travel_1..travel_n]`` and its
throttle table as ``[n, t_1..t_n, value_1..value_n]`` (n = 0: none, the ramp), their
offsets in the ``*_at`` slots. One vector, not a tuple of arrays: the compiled code then
passes a single array between its functions. Nothing here computes physics: it only moves
numbers.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import SHAPES, DriverProfile
from clutch_judder.model.friction_surface import SurfaceTable
from clutch_judder.model.tables import Table
from clutch_judder.model.tyre import hold_mode

# Slots by where their value comes from (each name is the source object's attribute name,
# except the per-element inertia/shaft/damper slots, filled from the tuples they name).
TORSIONAL_SLOTS = ("j_e", "j_d", "j_h", "j_g", "j_f", "j_w", "j_v",     # Driveline.inertia
                   "k1", "k2", "k3", "k4",                              # Driveline.shaft_k
                   "c1", "c2", "c3", "c4")                              # Driveline.shaft_c
DAMPER_FIELDS = ("k1_pos", "k2_pos", "knee_pos", "k1_neg", "k2_neg", "knee_neg")
DRIVELINE_FIELDS = ("hysteresis_nm", "hysteresis_w", "radius_m", "faces", "wheel_over_ratio_m",
                    "rolling_n", "rolling_v_m_s", "grade_n", "aero_n_s2_m2", "lining_area_m2")
CHAIN_FIELDS = ("stroke_m", "k_cable", "c_cable", "m_b", "c_b", "preload_n", "i_f", "k_f", "h",
                "t", "s_inst", "p_scale", "m_p", "k_s", "x_strap_free", "strap_gain", "m_c",
                "k_c", "c_c", "c_cush", "k_cush_nom", "k_solid", "c_max", "f_max", "x_p_inst",
                "x_c_inst")
ENGINE_FIELDS = ("w_idle", "w_max", "gain", "tau_s", "fric_idle_nm", "fric_slope_nms",
                 "fric_speed", "ripple_nm", "ripple_order")
FRICTION_FIELDS = ("mu_static", "static_from_surface")  # Model's
# --- thermal block: physics/thermal.ThermalNetwork, capacity_j_k per node, convection_w_k
# per convected node (thermal.CONVECTED order), conductance_w_k per link (thermal.LINKS
# order), then its scalars
THERMAL_SLOTS = (tuple(f"cap_{i}" for i in range(dv.N_NODES))
                 + tuple(f"ha_{i}" for i in range(len(dv.CONVECTED)))
                 + tuple(f"g_{i}" for i in range(len(dv.LINKS)))
                 + ("metal_share", "ambient_c"))
# Clamp-load forcing (model/forcing.py): 1.0 in "forcing_active" when any amplitude is
# non-zero; the engine orders are the block at "forcing_at": [n, orders, amplitudes, phases].
FORCING_FIELDS = ("runout_m", "runout_phase_rad")
# The road block (model/tyre.py): Driveline.grip's numbers, then "hold_mode" (tyre.hold_mode
# of the model and the driver: 0 off, 1 released on the clutch torque, 2 on the schedule).
ROAD_FIELDS = ("grip_nm", "relax_per_rad", "hold_nm", "hold_w", "hold_need_nm", "release_band")
OFFSET_SLOTS = ("surface_at", "cushion_at", "full_load_at", "driver_at", "pedal_table_at",
                "throttle_table_at", "forcing_at")
PARAMETER_NAMES = (TORSIONAL_SLOTS + tuple(f"dmp_{n}" for n in DAMPER_FIELDS) + DRIVELINE_FIELDS
                   + CHAIN_FIELDS + ENGINE_FIELDS + FRICTION_FIELDS + THERMAL_SLOTS
                   + FORCING_FIELDS + ("forcing_active",) + ROAD_FIELDS + ("hold_mode",)
                   + OFFSET_SLOTS)
P = namedtuple("ParameterSlots", PARAMETER_NAMES)(*range(len(PARAMETER_NAMES)))
DRIVER_NAMES = ("shape", "start_s", "pedal_release_s", "throttle", "throttle_start_s",
                "throttle_ramp_s", "dwell_travel", "dwell_s",
                "hill_hold_release_s", "hill_hold_ramp_s")   # the road block's
D = namedtuple("DriverSlots", DRIVER_NAMES)(*range(len(DRIVER_NAMES)))


def pack_table(table: Table) -> list[float]:
    """``[n, x..., c..., y_1, y_n]`` of a ``Table`` (the numbers its ``value`` uses)."""
    return [float(len(table.x)), *table.x, *(v for row in table.c for v in row),
            table.y0, table.yn]


def pack_surface(surface: SurfaceTable) -> list[float]:
    """``[n_T, n_p, T..., p..., node offsets, node tables...]`` of a ``SurfaceTable``."""
    nodes = [pack_table(table) for row in surface.nodes for table in row]
    head = [float(len(surface.temperature_c)), float(len(surface.pressure_mpa)),
            *surface.temperature_c, *surface.pressure_mpa]
    offsets, at = [], len(head) + len(nodes)
    for block in nodes:
        offsets.append(float(at))
        at += len(block)
    return head + offsets + [v for block in nodes for v in block]


def _parameters(model: dv.Model) -> dict:
    """Every named parameter slot's value (the offsets are added by ``pack_model``)."""
    dl, ch, en = model.driveline, model.chain, model.engine
    values = dict(zip(TORSIONAL_SLOTS, dl.inertia + dl.shaft_k + dl.shaft_c, strict=True))
    values.update({f"dmp_{n}": getattr(dl.damper, n) for n in DAMPER_FIELDS})
    for source, names in ((dl, DRIVELINE_FIELDS), (ch, CHAIN_FIELDS), (en, ENGINE_FIELDS)):
        values.update({n: getattr(source, n) for n in names})
    values.update({n: float(getattr(model, n)) for n in FRICTION_FIELDS})
    values.update({n: getattr(model.forcing, n) for n in FORCING_FIELDS})
    values["forcing_active"] = 1.0 if model.forcing.active else 0.0
    values.update({n: getattr(dl.grip, n) for n in ROAD_FIELDS})
    net = model.thermal   # --- thermal block
    values.update(zip(THERMAL_SLOTS, net.capacity_j_k + net.convection_w_k
                      + net.conductance_w_k + (net.metal_share, net.ambient_c), strict=True))
    return values


def pack_model(model: dv.Model, driver: DriverProfile) -> np.ndarray:
    """The model and the driver as one vector for ``solve.compiled_model``."""
    values = _parameters(model)
    values["hold_mode"] = float(hold_mode(model.driveline.grip, driver))
    blocks = {
        "surface_at": pack_surface(model.mu), "cushion_at": pack_table(model.chain.cushion),
        "full_load_at": pack_table(model.engine.full_load),
        "driver_at": [float(SHAPES.index(driver.shape))]
        + [float(getattr(driver, name)) for name in DRIVER_NAMES[1:]],
        "pedal_table_at": [float(len(driver.table_time_s)), *driver.table_time_s,
                           *driver.table_travel],
        "throttle_table_at": [float(len(driver.throttle_table_time_s)),
                              *driver.throttle_table_time_s, *driver.throttle_table_value],
        "forcing_at": [float(len(model.forcing.orders)), *model.forcing.orders,
                       *model.forcing.order_m, *model.forcing.order_phase_rad],
    }
    tail: list[float] = []
    for name, block in blocks.items():
        values[name] = len(PARAMETER_NAMES) + len(tail)
        tail += block
    return np.array([float(values[name]) for name in PARAMETER_NAMES] + tail)
