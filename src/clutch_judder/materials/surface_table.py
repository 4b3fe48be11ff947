"""The ``[surface]`` table of a material file: mu(v, T, p) (kind "surface", schema 2).

mu [-] on a grid of slip speed [m/s], interface temperature [degC] and contact pressure
[MPa] (either condition axis may be absent), read by ``model/friction_surface.py``'s
interpolation (stated in the file as ``INTERPOLATION``). ``check_surface`` turns the table
into ``Material`` fields, ``surface_table`` writes it back, ``surface_from_rig`` makes it
from a rig export whose points lie on a grid; ``materials/kinds.py`` registers them.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, Spec, optional
from clutch_judder.inputs.rigcsv import RigCurve, condition_values, nominal_levels
from clutch_judder.materials.checks import (MAX_PRESSURE_MPA, MAX_TEMPERATURE_C,
                                            MIN_POINTS, MIN_TEMPERATURE_C, MU_UNIT,
                                            PRESSURE_UNIT, SPEED_UNIT, TEMPERATURE_UNIT,
                                            check_speeds, mu_value)
from clutch_judder.model.friction_surface import INTERPOLATION, FrictionSurface

SURFACE_SPECS = (
    Spec("slip_speed_unit", "text", description=f'the unit of the speeds, "{SPEED_UNIT}"'),
    optional("temperature_unit", "text",
             description=f'the unit of the temperatures, "{TEMPERATURE_UNIT}"'),
    optional("pressure_unit", "text",
             description=f'the unit of the pressures, "{PRESSURE_UNIT}"'),
    Spec("mu_unit", "text", description=f'the unit of mu, "{MU_UNIT}"'),
    Spec("interpolation", "text", description=f'how mu is read between nodes: '
                                              f'"{INTERPOLATION}"'),
    Spec("slip_speed_m_s", "array", unit=SPEED_UNIT, description="slip speeds, increasing"),
    optional("temperature_c", "array", unit=TEMPERATURE_UNIT,
             description="interface temperatures, increasing (axis; may be absent)"),
    optional("pressure_mpa", "array", unit=PRESSURE_UNIT,
             description="contact pressures, increasing (axis; may be absent)"),
    Spec("mu", "array", unit=MU_UNIT,
         description="mu nested [temperature][pressure][speed] over the axes present"),
)
# axis key -> (unit key, unit, lowest, highest, what, the usual mistake beyond the range)
SURFACE_AXES = {
    "temperature_c": ("temperature_unit", TEMPERATURE_UNIT, MIN_TEMPERATURE_C,
                      MAX_TEMPERATURE_C, "temperature", "a temperature in kelvin or fahrenheit?"),
    "pressure_mpa": ("pressure_unit", PRESSURE_UNIT, 0.0, MAX_PRESSURE_MPA, "pressure",
                     "a pressure in kPa or bar?"),
}


# --------------------------------------------------------------------------- checking

def _check_axis(doc: Document, surface: Mapping, key: str) -> tuple[float, ...]:
    """A temperature [degC] or pressure [MPa] axis: two or more increasing values in range,
    with its unit stated; () when the table has no such axis."""
    unit_key, unit, low, high, what, hint = SURFACE_AXES[key]
    if key not in surface:
        if unit_key in surface:
            doc.fail(("surface", unit_key), f"states a unit but [surface] has no {key} axis")
        return ()
    if surface.get(unit_key) != unit:
        doc.fail(("surface", unit_key), f"unit must be \"{unit}\", got "
                                        f"{surface.get(unit_key)!r}"[:160])
    values = doc.numbers(surface[key], ("surface", key))
    if len(values) < MIN_POINTS:
        doc.fail(("surface", key), f"an axis needs at least {MIN_POINTS} values, got "
                                   f"{len(values)}")
    for index, value in enumerate(values):
        if not low <= value <= high:
            doc.fail(("surface", key, index), f"{what} {value:g} {unit} is outside "
                                              f"[{low:g}, {high:g}] {unit} ({hint})")
        if index and value <= values[index - 1]:
            doc.fail(("surface", key, index), f"{key} must be strictly increasing: {value:g} "
                                              f"follows {values[index - 1]:g}")
    return values


def _check_grid(doc: Document, value: object, dims: tuple, names: tuple, where: tuple):
    """mu nested to ``dims`` (lengths of the axes present, outermost first), each mu in the
    physical range; returns nested tuples."""
    rows = doc.array(value, where, "an array of numbers" if len(dims) == 1 else
                     f"an array nested {len(dims)} deep ([{']['.join(names)}])")
    if len(rows) != dims[0]:
        doc.fail(where, f"has {len(rows)} {'values' if len(dims) == 1 else 'rows'} but "
                        f"surface.{names[0]} has {dims[0]}")
    if len(dims) == 1:
        return tuple(mu_value(doc, v, where + (k,)) for k, v in enumerate(rows))
    return tuple(_check_grid(doc, row, dims[1:], names[1:], where + (i,))
                 for i, row in enumerate(rows))


def check_surface(doc: Document, table: Mapping, mu_static: float | None) -> dict:
    """The [surface] table -> Material fields (the surface, and its lowest node as mu(v))."""
    surface = doc.keys(table.get("surface"), ("surface",), SURFACE_SPECS)
    for key, unit in (("slip_speed_unit", SPEED_UNIT), ("mu_unit", MU_UNIT),
                      ("interpolation", INTERPOLATION)):
        if doc.value(surface, ("surface",), Spec(key, "text")) != unit:
            doc.fail(("surface", key), f"must be \"{unit}\", got {surface[key]!r}"[:200])
    speeds = check_speeds(doc, doc.array(surface["slip_speed_m_s"],
                                         ("surface", "slip_speed_m_s"), "an array of numbers"),
                          "surface")
    if len(speeds) < MIN_POINTS:
        doc.fail(("surface", "slip_speed_m_s"), f"needs at least {MIN_POINTS} points, got "
                                                f"{len(speeds)}")
    axes = {key: _check_axis(doc, surface, key) for key in SURFACE_AXES}
    if not any(axes.values()):
        doc.fail(("surface",), "needs a temperature_c or pressure_mpa axis (a mu(v) table "
                               "is a schema-1 [curve])")
    names = tuple(k for k in SURFACE_AXES if axes[k]) + ("slip_speed_m_s",)
    dims = tuple(len(axes[k]) for k in names[:-1]) + (len(speeds),)
    grid = _check_grid(doc, surface["mu"], dims, names, ("surface", "mu"))
    try:
        law = FrictionSurface(speeds, axes["temperature_c"], axes["pressure_mpa"], grid,
                              mu_static)
    except ValueError as exc:
        doc.fail(("surface",), f"not a usable friction table: {exc}")
    return {"surface": law, "speed_m_s": speeds, "mu": law.node_mu(0, 0)}


# --------------------------------------------------------------------------- writing

def surface_table(law: FrictionSurface) -> dict:
    """The ``[surface]`` table of a mu(v, T, p) law (axes present only, units stated)."""
    table: dict = {"slip_speed_unit": SPEED_UNIT}
    if law.temperature_c:
        table["temperature_unit"] = TEMPERATURE_UNIT
    if law.pressure_mpa:
        table["pressure_unit"] = PRESSURE_UNIT
    table |= {"mu_unit": MU_UNIT, "interpolation": INTERPOLATION,
              "slip_speed_m_s": [float(v) for v in law.speed_m_s]}
    if law.temperature_c:
        table["temperature_c"] = [float(t) for t in law.temperature_c]
    if law.pressure_mpa:
        table["pressure_mpa"] = [float(p) for p in law.pressure_mpa]
    table["mu"] = _lists(law.mu)
    return table


def material_surface_table(material) -> dict:
    """The ``[surface]`` table of a surface Material (``surface_table`` of its law)."""
    return surface_table(material.surface)


def _lists(nested):
    return [_lists(x) for x in nested] if isinstance(nested, tuple) else float(nested)


# --------------------------------------------------------------------------- from a rig

def _grid_axis(values: tuple, rig: RigCurve, column: str) -> list[float]:
    """The distinct values of a condition column, increasing; one value is no axis."""
    nodes = sorted(set(values))
    if len(nodes) < MIN_POINTS:
        raise InputError(rig.path, column, f"holds one value ({nodes[0]:g}); an axis of a "
                         "mu(v, T, p) table needs two or more", line=rig.header_line)
    return nodes


def surface_from_rig(rig: RigCurve, span: float | None,
                     columns: Mapping[str, str | int | None] | None) -> dict:
    """The ``[surface]`` table of rig points that lie on a grid v x T x p (each speed at every
    temperature and pressure, once); points off a grid are refused, not fitted: a table of
    measured nodes is what the interpolation of ``friction_surface`` is stated for. The
    temperatures and pressures are first bound to their nominal levels
    (``rigcsv.nominal_levels``: +-1 degC of rig scatter around a 150 degC set point is one
    level, within 3 degC; a pressure within 5 %). ``span`` is not used (no smoothing)."""
    if not columns or all(c is None for c in columns.values()):
        raise InputError(rig.path, "temperature_column", "a mu(v, T, p) table needs a "
                         "temperature or a pressure column")
    axes = {q: nominal_levels(condition_values(rig, c, q), q)  # scatter -> its set level
            for q, c in columns.items() if c is not None}
    nodes = {q: _grid_axis(v, rig, f"{q}_column") for q, v in axes.items()}
    speeds = sorted(set(rig.speed_m_s))
    found = _grid_points(rig, axes, nodes)
    grid_keys = [tuple(x) for x in np.array(np.meshgrid(*nodes.values(), speeds,
                                                        indexing="ij")).reshape(
                                                            len(nodes) + 1, -1).T]
    missing = [key for key in grid_keys if key not in found]
    if missing:
        raise InputError(rig.path, None, f"the points do not lie on a grid: no point at "
                         f"{_point_text(nodes, missing[0])} ({len(missing)} missing); a "
                         "mu(v, T, p) table needs every slip speed at every temperature and "
                         "pressure")
    mu = np.array([found[key][0] for key in grid_keys]).reshape(
        [len(n) for n in nodes.values()] + [len(speeds)])
    keys = {"temperature": "temperature_c", "pressure": "pressure_mpa"}
    return {"slip_speed_unit": SPEED_UNIT,
            **{SURFACE_AXES[keys[q]][0]: SURFACE_AXES[keys[q]][1] for q in nodes},
            "mu_unit": MU_UNIT, "interpolation": INTERPOLATION,
            "slip_speed_m_s": speeds, **{keys[q]: n for q, n in nodes.items()},
            "mu": mu.tolist()}


def _grid_points(rig: RigCurve, axes: Mapping, nodes: Mapping) -> dict[tuple, tuple]:
    """Each rig point by its grid key (condition levels..., speed) -> (mu, CSV line); a
    repeated grid point is refused naming both lines."""
    found: dict[tuple, tuple[float, int]] = {}
    for k, (v, mu, line) in enumerate(zip(rig.speed_m_s, rig.mu, rig.lines)):
        key = tuple(axes[q][k] for q in nodes) + (v,)
        if key in found:
            raise InputError(rig.path, None, f"repeats the grid point of line "
                             f"{found[key][1]} ({_point_text(nodes, key)})", line=line)
        found[key] = (mu, line)
    return found


def _point_text(nodes: Mapping, key: tuple) -> str:
    units = {"temperature": "C", "pressure": "MPa"}
    parts = [f"{q} {x:g} {units[q]}" for q, x in zip(nodes, key)]
    return ", ".join(parts + [f"slip speed {key[-1]:g} m/s"])
