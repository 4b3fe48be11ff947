"""The model and the driver as flat float arrays, for the compiled right-hand side.

``pack_model`` copies every parameter that ``driveline.evaluate`` reads into one vector whose
slots are named by ``PARAMETER_NAMES`` (the index of a name is ``P.name``), and every PCHIP
table (``physics.tables.Table``) into breakpoints, cubic coefficients and end values, the
same numbers the Python ``Table`` evaluates. ``pack_driver`` does the same for a
``DriverProfile``. Nothing here computes physics: it only moves numbers.
"""

from __future__ import annotations

from collections import namedtuple
from typing import NamedTuple

import numpy as np

from clutch_judder.physics import driveline as dv
from clutch_judder.physics.driver import SHAPES, DriverProfile
from clutch_judder.physics.tables import Table

PARAMETER_NAMES = (
    "j_e", "j_d", "j_h", "j_g", "j_f", "j_w", "j_v",
    "k1", "k2", "k3", "k4", "c1", "c2", "c3", "c4",
    "dmp_k1_pos", "dmp_k2_pos", "dmp_knee_pos", "dmp_k1_neg", "dmp_k2_neg", "dmp_knee_neg",
    "hysteresis_nm", "hysteresis_w", "radius_m", "faces", "wheel_over_ratio_m",
    "rolling_n", "rolling_v_m_s", "grade_n", "aero_n_s2_m2",
    "stroke_m", "k_cable", "c_cable", "m_b", "c_b", "preload_n", "i_f", "k_f", "h", "t",
    "s_inst", "p_scale", "m_p", "k_s", "x_strap_free", "strap_gain", "m_c", "k_c", "c_c",
    "c_cush", "k_cush_nom", "k_solid", "c_max", "f_max", "x_p_inst", "x_c_inst",
    "w_idle", "w_max", "gain", "tau_s", "fric_idle_nm", "fric_slope_nms", "fric_speed",
    "ripple_nm", "ripple_order", "mu_static",
)
P = namedtuple("ParameterSlots", PARAMETER_NAMES)(*range(len(PARAMETER_NAMES)))
DRIVER_NAMES = ("shape", "start_s", "pedal_release_s", "throttle", "throttle_start_s",
                "throttle_ramp_s", "dwell_travel", "dwell_s")
D = namedtuple("DriverSlots", DRIVER_NAMES)(*range(len(DRIVER_NAMES)))


class PackedTable(NamedTuple):
    """A PCHIP ``Table``: breakpoints, coefficients (n-1, 4) highest power first, (y0, yn)."""

    x: np.ndarray
    c: np.ndarray
    ends: np.ndarray


class PackedModel(NamedTuple):
    """Everything the compiled right-hand side reads (a tuple numba passes as one argument)."""

    p: np.ndarray
    mu: PackedTable
    cushion: PackedTable
    full_load: PackedTable
    driver: np.ndarray
    driver_time_s: np.ndarray
    driver_travel: np.ndarray


def pack_table(table: Table) -> PackedTable:
    """The breakpoints, Horner coefficients and end values of a ``Table``."""
    return PackedTable(np.array(table.x, dtype=float), np.array(table.c, dtype=float),
                       np.array([table.y0, table.yn]))


def _parameters(model: dv.Model) -> dict:
    dl, ch, en = model.driveline, model.chain, model.engine
    d = dl.damper
    values = dict(zip(PARAMETER_NAMES[:15], dl.inertia + dl.shaft_k + dl.shaft_c))
    values.update(dmp_k1_pos=d.k1_pos, dmp_k2_pos=d.k2_pos, dmp_knee_pos=d.knee_pos,
                  dmp_k1_neg=d.k1_neg, dmp_k2_neg=d.k2_neg, dmp_knee_neg=d.knee_neg)
    for name in PARAMETER_NAMES[21:30]:
        values[name] = getattr(dl, name)
    for name in PARAMETER_NAMES[30:56]:
        values[name] = getattr(ch, name)
    for name in PARAMETER_NAMES[56:65]:
        values[name] = getattr(en, name)
    values["mu_static"] = model.mu_static
    return values


def pack_model(model: dv.Model, driver: DriverProfile) -> PackedModel:
    """The model and the driver as arrays for ``solve.compiled_model``."""
    values = _parameters(model)
    p = np.array([float(values[name]) for name in PARAMETER_NAMES])
    drv = np.array([float(SHAPES.index(driver.shape))]
                   + [float(getattr(driver, name)) for name in DRIVER_NAMES[1:]])
    return PackedModel(p, pack_table(model.mu), pack_table(model.chain.cushion),
                       pack_table(model.engine.full_load), drv,
                       np.array(driver.table_time_s, dtype=float).reshape(-1),
                       np.array(driver.table_travel, dtype=float).reshape(-1))
