"""The limits of a material file and the field checks every friction table shares.

A material file (``materials/<id>.toml``, format in docs/architecture.md) states its numbers
in fixed units: slip speed [m/s] at the mean friction radius, mu [-], interface temperature
[degC], contact pressure [MPa]. The ranges below are those of a dry clutch lining; a value
outside them is almost surely a data mistake (a unit, a column mix-up) and is refused with
one :class:`~clutch_judder.errors.InputError` naming the file, the field and the reason.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from clutch_judder.inputs.fields import Document

SCHEMA_VERSION = 1            # an exact table; schema 1 files load unchanged
MEASURED_SCHEMA_VERSION = 2   # a measured material (kind = "measured") needs schema 2
SURFACE_SCHEMA_VERSION = 2    # a mu(v, T, p) table (kind = "surface") needs schema 2
# A stored scatter is the one the points give: recomputed on load, they must agree to this
# relative tolerance (the file is a record of the smoothing, not an input to it).
SIGMA_REL_TOL = 1e-6
ID_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]{0,63}")
SPEED_UNIT = "m/s"
MU_UNIT = "1"
TEMPERATURE_UNIT = "degC"
PRESSURE_UNIT = "MPa"

# Axes of a mu(v, T, p) table. Temperatures: from an arctic cold start to past where organic
# facings fade and char (~350-450 C); a table beyond 600 is in kelvin or fahrenheit.
# Pressures: dry clutch facings run at ~0.1-1.5 MPa; above 10 MPa is a value in kPa or bar.
MIN_TEMPERATURE_C, MAX_TEMPERATURE_C = -60.0, 600.0
MAX_PRESSURE_MPA = 10.0

# Physical range of a dry clutch lining's friction coefficient [-]. Organic and ceramic
# linings run at about 0.25-0.5; the bounds are deliberately wider so that steep synthetic
# sweeps still fit, yet they catch the usual data mistakes: mu in percent (43), a sign
# error, a column mix-up with the speed, or a lining so slippery it is not a dry clutch.
MU_MIN = 0.05
MU_MAX = 1.0

# Slip-speed table limits [m/s]. A 0.15 m mean radius slipping at 6000 rpm moves at 94 m/s,
# so a larger speed is almost surely a column in rpm or km/h. Points closer than 1 um/s are
# below any tribometer's resolution and make the interpolated gradient dmu/dv blow up.
MAX_SLIP_SPEED_M_S = 100.0
MIN_SPEED_STEP_M_S = 1e-6

MIN_POINTS = 2
# Text fields shown on one line in tables and reports; the others may span lines.
ONE_LINE_FIELDS = ("id", "name", "supplier", "grade", "revision", "source")
NON_EMPTY_FIELDS = ("name", "revision", "source")


def text_field(doc: Document, table: Mapping, key: str) -> str:
    """A metadata string; some must not be empty, some must fit on one line."""
    value = doc.text_value(table.get(key, ""), (key,))
    if key in NON_EMPTY_FIELDS and not value.strip():
        doc.fail((key,), "must not be empty")
    if key in ONE_LINE_FIELDS and any(c in value for c in "\n\r\t"):
        doc.fail((key,), "must be a single line")
    return value


def mu_value(doc: Document, value: object, where: tuple) -> float:
    """A friction coefficient [-] inside the physical range of a dry clutch lining."""
    mu = doc.number(value, where)
    if not MU_MIN <= mu <= MU_MAX:
        doc.fail(where, f"friction coefficient {mu:g} is outside the physical range "
                        f"[{MU_MIN:g}, {MU_MAX:g}] of a dry clutch lining")
    return mu


def speed_reason(speed: float, previous: float | None) -> str | None:
    """Why a slip speed [m/s] cannot follow ``previous`` in the table (None: it can)."""
    if speed < 0:
        return f"slip speed {speed:g} m/s is negative"
    if previous is not None and speed == previous:
        return f"duplicate slip speed {speed:g} m/s"
    if previous is not None and speed < previous:
        return f"slip speeds must be increasing: {speed:g} follows {previous:g} m/s"
    if previous is not None and speed - previous < MIN_SPEED_STEP_M_S:
        return (f"slip speed {speed:g} m/s is closer than {MIN_SPEED_STEP_M_S:g} m/s to the "
                "previous point")
    if speed > MAX_SLIP_SPEED_M_S:
        return f"slip speed {speed:g} m/s is above {MAX_SLIP_SPEED_M_S:g} m/s (a speed in rpm or km/h?)"
    return None


def check_speeds(doc: Document, values: list, table: str = "curve") -> tuple[float, ...]:
    """A table's slip speeds [m/s]: numbers, strictly increasing, in range (``speed_reason``);
    errors name ``table.slip_speed_m_s[i]``."""
    speeds: list[float] = []
    for index, value in enumerate(values):
        where = (table, "slip_speed_m_s", index)
        speed = doc.number(value, where)
        reason = speed_reason(speed, speeds[-1] if speeds else None)
        if reason:
            doc.fail(where, reason)
        speeds.append(speed)
    return tuple(speeds)


def check_units(doc: Document, table: Mapping, name: str) -> None:
    """A table's stated units: ``slip_speed_unit`` "m/s" and ``mu_unit`` "1"."""
    for key, unit in (("slip_speed_unit", SPEED_UNIT), ("mu_unit", MU_UNIT)):
        if table[key] != unit:
            doc.fail((name, key), f"unit must be \"{unit}\", got {table[key]!r}"[:160])
