"""A material from a rig or supplier CSV export of slip speed [m/s] and mu [-].

``import_csv`` reads the export (``inputs/rigcsv.py``: delimiters, decimal commas, speed
units) and ``material_from_rig`` makes the material of the kind asked for, through the
kind's ``from_rig`` (``materials/kinds.py``): "measured" keeps the raw points and smooths
them, "exact" takes them as the table, "surface" reads temperature / pressure columns as
the axes of a mu(v, T, p) grid. Nothing is written; an error on a point names its CSV line.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

from clutch_judder.errors import InputError
from clutch_judder.inputs.rigcsv import RigCurve, read_rig_csv
from clutch_judder.materials.checks import SCHEMA_VERSION
from clutch_judder.materials.kinds import (KIND_MEASURED, KIND_SURFACE, KINDS, imported_kinds,
                                           kinds_text)
from clutch_judder.materials.material import Material
from clutch_judder.materials.smoothing import DEFAULT_SPAN
from clutch_judder.materials.toml_file import material_from_mapping

_POINT_FIELD = re.compile(r"(?:curve|measured)\.(?:slip_speed_m_s|mu)\[(\d+)\]")


def conditions_text(rig: RigCurve, given: str = "") -> str:
    """Test conditions: the given text, then the CSV's ``#`` comment lines, one per line."""
    comments = [line.lstrip("#").strip() for line in rig.comments]
    return "\n".join(part for part in [given.strip(), *comments] if part)


def _kind_tables(rig: RigCurve, kind: str, span: float, columns: Mapping | None) -> dict:
    """``kind`` (schema 2 kinds) and the kind's table made from the rig's points."""
    if kind not in imported_kinds():
        raise InputError(rig.path, "kind", f"must be {kinds_text(imported_kinds())}, "
                                           f"got {kind!r}")
    spec = KINDS[kind]
    named = {"kind": kind} if spec.schema != SCHEMA_VERSION else {}
    return {"schema": spec.schema}, {**named, spec.table: spec.from_rig(rig, span, columns)}


def material_from_rig(rig: RigCurve, material_id: str, name: str, *, kind: str = KIND_MEASURED,
                      span: float = DEFAULT_SPAN, supplier: str = "", grade: str = "",
                      source: str | None = None, test_conditions: str = "", notes: str = "",
                      revision: str = "1",
                      condition_columns: Mapping[str, str | int | None] | None = None
                      ) -> Material:
    """A material from a rig export (nothing is written).

    ``kind="measured"`` keeps the raw points and smooths them (local quadratic, ``span``);
    ``kind="exact"`` takes the points as the table itself (a supplier's fitted curve: speeds
    strictly increasing); ``kind="surface"`` takes ``condition_columns`` (``{"temperature":
    column, "pressure": column}``, either may be None) as axes of a mu(v, T, p) table whose
    points must lie on a grid. The CSV's comment lines are appended to ``test_conditions``.
    Errors on a point name its CSV line.
    """
    schema, tables = _kind_tables(rig, kind, span, condition_columns)
    doc = {**schema, "id": material_id, "name": name, "supplier": supplier,
           "grade": grade, "revision": revision,
           "source": source if source is not None else f"imported from {rig.path.name}",
           "test_conditions": conditions_text(rig, test_conditions), "notes": notes,
           **tables}
    try:
        return material_from_mapping(doc, rig.path)
    except InputError as exc:
        match = _POINT_FIELD.fullmatch(exc.field or "")
        if match and int(match.group(1)) < len(rig.lines):
            raise InputError(rig.path, exc.field, exc.reason,
                             line=rig.lines[int(match.group(1))]) from None
        raise


def import_csv(csv_path: str | Path, material_id: str, name: str, *,
               speed_column: str | int | None = None, mu_column: str | int | None = None,
               delimiter: str | None = None, decimal: str | None = None,
               speed_unit: str = "m/s", friction_radius_m: float | None = None,
               temperature_column: str | int | None = None,
               pressure_column: str | int | None = None, **material_options) -> Material:
    """Build a material from a rig CSV export (nothing is written).

    The reading options are those of :func:`clutch_judder.inputs.rigcsv.read_rig_csv`;
    ``material_options`` go to :func:`material_from_rig` (kind, span, supplier, grade,
    source, test_conditions, notes, revision). A temperature or pressure column makes the
    material a mu(v, T, p) table (kind "surface").
    """
    rig = read_rig_csv(Path(csv_path), delimiter=delimiter, decimal=decimal,
                       speed_unit=speed_unit, friction_radius_m=friction_radius_m,
                       speed_column=speed_column, mu_column=mu_column)
    columns = {"temperature": temperature_column, "pressure": pressure_column}
    if any(c is not None for c in columns.values()):
        material_options = {**material_options, "kind": KIND_SURFACE,
                            "condition_columns": columns}
    return material_from_rig(rig, material_id, name, **material_options)
