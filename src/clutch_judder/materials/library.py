"""Friction-material files: load, validate, resolve ids and globs, import CSV, write.

A material file (``materials/<id>.toml``, format in docs/architecture.md) holds one lining's
kinetic mu-v curve, tabulated at slip speeds ``v`` [m/s] at the mean friction radius (schema
1 ``[curve]``, or schema 2 ``[measured]`` points with their smoothing), or a mu(v, T, p)
table over slip speed, interface temperature [degC] and contact pressure [MPa] (schema 2
``[surface]``), with metadata saying where the numbers come from. The loader treats every
file as untrusted: any content either becomes a valid :class:`Material` or raises one
:class:`~clutch_judder.errors.InputError` naming the file, the field and the reason.
"""

from __future__ import annotations

import difflib
import fnmatch
import hashlib
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import tomli_w

from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, Spec, optional, type_name
from clutch_judder.inputs.files import check_path, read_toml
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.friction_surface import INTERPOLATION, FrictionSurface
from clutch_judder.model.memo import Memo, exact_key
from clutch_judder.materials.smoothing import (DEFAULT_SPAN, METHOD_EXACT, METHOD_LOCAL,
                                               SmoothedCurve, smooth_curve)
from clutch_judder.inputs.rigcsv import RigCurve, condition_values, nominal_levels, read_rig_csv

SCHEMA_VERSION = 1            # an exact table; schema 1 files load unchanged
MEASURED_SCHEMA_VERSION = 2   # a measured material (kind = "measured") needs schema 2
SURFACE_SCHEMA_VERSION = 2    # a mu(v, T, p) table (kind = "surface") needs schema 2
KIND_EXACT, KIND_MEASURED, KIND_SURFACE = "exact", "measured", "surface"
KINDS = (KIND_EXACT, KIND_MEASURED, KIND_SURFACE)
CURVE_TABLE = {KIND_EXACT: "curve", KIND_MEASURED: "measured", KIND_SURFACE: "surface"}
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
MATERIAL_SUFFIXES = (".toml", ".csv")  # a material file, or a supplier CSV to import
GLOB_CHARS = "*?["

TOP_REQUIRED = ("schema", "id", "name", "supplier", "grade", "revision", "source",
                "test_conditions", "curve")
TOP_OPTIONAL = ("notes", "mu_static", "kind", "measured", "surface")
CURVE_REQUIRED = ("slip_speed_unit", "mu_unit", "slip_speed_m_s", "mu")
# Text fields shown on one line in tables and reports; the others may span lines.
ONE_LINE_FIELDS = ("id", "name", "supplier", "grade", "revision", "source")
NON_EMPTY_FIELDS = ("name", "revision", "source")


# The mu(v) curves built in this process, by their exact (speeds, mu, mu_static): a curve is
# immutable, so equal tables may share one (model/memo.py).
CURVES = Memo(64)


@dataclass(frozen=True)
class Material:
    """One friction lining: its mu-v curve and where it comes from.

    Attributes:
        id: identifier, ``[a-z0-9][a-z0-9._-]{0,63}``, equal to the file stem.
        name, supplier, grade, revision, source, test_conditions, notes: metadata (text).
        mu_static: static friction coefficient at v = 0 [-], or None (use mu at v = 0).
        speed_m_s: slip speeds, strictly increasing, >= 0 [m/s].
        mu: kinetic friction coefficient at each speed [-].
        path: the file it was loaded from, or None when built in memory.
        sha256: hex digest of the file bytes, or of the canonical TOML text in memory.
        kind: ``"exact"`` (the table is the curve, used as it is) or ``"measured"`` (the
            raw points below are the data; speed_m_s / mu are their stated smoothing).
        raw_speed_m_s, raw_mu: measured points as measured, file order, repeats kept
            [m/s], [-]; empty for an exact table.
        smoothing_span: span [-] of the local-quadratic smoothing (measured only).
        sigma_mu: measurement scatter of mu [-] (0 for an exact table);
        sigma_source: ``"repeats"``, ``"residuals"`` or ``"exact"``.
        surface: the mu(v, T, p) table of a ``"surface"`` material, else None; speed_m_s
            / mu then hold its node at the lowest temperature and pressure.
    """

    id: str
    name: str
    supplier: str
    grade: str
    revision: str
    source: str
    test_conditions: str
    notes: str
    mu_static: float | None
    speed_m_s: tuple[float, ...]
    mu: tuple[float, ...]
    path: Path | None = None
    sha256: str = ""
    kind: str = KIND_EXACT
    raw_speed_m_s: tuple[float, ...] = ()
    raw_mu: tuple[float, ...] = ()
    smoothing_span: float | None = None
    sigma_mu: float = 0.0
    sigma_source: str = "exact"
    surface: FrictionSurface | None = None

    def curve(self) -> FrictionCurve:
        """The PCHIP mu(v) curve of this material (speeds in m/s): the model's curve for a
        mu(v) material; for a surface its mu(v) view, the node at the lowest temperature and
        pressure (what list, show and materials.parquet read; the curve-gradient criteria read
        the table at the conditions each run visited, signoff/gradients.py).
        Built once per process for each exact table (``CURVES``): a campaign's worker runs
        each material many times, and the PCHIP costs ~0.3 ms."""
        table = (self.speed_m_s, self.mu, self.mu_static)
        return CURVES.get(exact_key(table), lambda: FrictionCurve(*table))

    def law(self) -> FrictionCurve | FrictionSurface:
        """The friction law the model runs: the mu(v, T, p) surface, else the curve."""
        return self.surface if self.surface is not None else self.curve()

    def scaled_mu(self, factor: float) -> "Material":
        """The material with every friction coefficient times ``factor`` (material scatter)."""
        return replace(self, mu=tuple(m * factor for m in self.mu),
                       mu_static=None if self.mu_static is None else self.mu_static * factor,
                       surface=None if self.surface is None else self.surface.scaled(factor))

    def smoothed(self) -> SmoothedCurve:
        """The curve with its scatter and standard errors (zero for an exact table)."""
        if self.kind == KIND_MEASURED:
            return smooth_curve(self.raw_speed_m_s, self.raw_mu, method=METHOD_LOCAL,
                                bandwidth=self.smoothing_span)
        return smooth_curve(self.speed_m_s, self.mu, method=METHOD_EXACT)


# --------------------------------------------------------------------------- validation

def _text_spec(name: str, description: str, required: bool = True) -> Spec:
    return Spec(name, "text", required, description=description)


TOP_SPECS = (
    Spec("schema", "integer", description=f"format version: {SCHEMA_VERSION}, or "
                                          f"{MEASURED_SCHEMA_VERSION} for a measured material"),
    _text_spec("id", "identifier, equal to the file stem"),
    _text_spec("name", "human-readable name"),
    _text_spec("supplier", "who makes the lining"),
    _text_spec("grade", "the supplier's grade"),
    _text_spec("revision", "revision of the data"),
    _text_spec("source", "where the numbers come from"),
    _text_spec("test_conditions", "how and where the curve was measured"),
    optional("curve", "table", description="the mu-v table (an exact material)"),
    _text_spec("notes", "free text", required=False),
    optional("kind", "text", description='"exact" (default), "measured" or "surface" (the '
                                         'default with a [surface] table)'),
    optional("measured", "table", description="the measured points and their smoothing"),
    optional("surface", "table", description="the mu(v, T, p) table (schema 2)"),
    optional("mu_static", "number", unit=MU_UNIT, low=MU_MIN, high=MU_MAX,
             description="static friction coefficient at v = 0 (default: mu at v = 0)"),
)
CURVE_SPECS = (
    Spec("slip_speed_unit", "text", description=f'the unit of the speeds, "{SPEED_UNIT}"'),
    Spec("mu_unit", "text", description=f'the unit of mu, "{MU_UNIT}"'),
    Spec("slip_speed_m_s", "array", unit=SPEED_UNIT,
         description="slip speeds at the mean friction radius, increasing"),
    Spec("mu", "array", unit=MU_UNIT, description="kinetic friction coefficient per speed"),
)
MEASURED_SPECS = CURVE_SPECS[:2] + (
    Spec("slip_speed_m_s", "array", unit=SPEED_UNIT,
         description="slip speed of each measured point, file order, repeats allowed"),
    Spec("mu", "array", unit=MU_UNIT, description="measured friction coefficient per point"),
    Spec("smoothing", "text", description=f'the smoothing method, "{METHOD_LOCAL}"'),
    Spec("span", "number", unit="1", low=0.0, description="span of the smoothing (> 0)"),
    Spec("sigma_mu", "number", unit=MU_UNIT, low=0.0,
         description="scatter of mu the points give (recomputed and checked)"),
    Spec("sigma_source", "text", description='"repeats" or "residuals"'),
)
TOP_REQUIRED = tuple(s.name for s in TOP_SPECS if s.required)
TOP_OPTIONAL = tuple(s.name for s in TOP_SPECS if not s.required)
CURVE_REQUIRED = tuple(s.name for s in CURVE_SPECS)


def _text_field(doc: Document, table: Mapping, key: str) -> str:
    """A metadata string; some must not be empty, some must fit on one line."""
    value = doc.text_value(table.get(key, ""), (key,))
    if key in NON_EMPTY_FIELDS and not value.strip():
        doc.fail((key,), "must not be empty")
    if key in ONE_LINE_FIELDS and any(c in value for c in "\n\r\t"):
        doc.fail((key,), "must be a single line")
    return value


def _mu_value(doc: Document, value: object, where: tuple) -> float:
    """A friction coefficient [-] inside the physical range of a dry clutch lining."""
    mu = doc.number(value, where)
    if not MU_MIN <= mu <= MU_MAX:
        doc.fail(where, f"friction coefficient {mu:g} is outside the physical range "
                        f"[{MU_MIN:g}, {MU_MAX:g}] of a dry clutch lining")
    return mu


def _check_id(doc: Document, table: Mapping, stem: str | None) -> str:
    material_id = _text_field(doc, table, "id")
    if not ID_PATTERN.fullmatch(material_id):
        doc.fail(("id",), f"'{material_id[:80]}' is not a valid id (1-64 characters of "
                          "a-z 0-9 . _ -, starting with a letter or digit)")
    if stem is not None and material_id != stem:
        doc.fail(("id",), f"'{material_id}' does not match the file name '{stem}.toml'")
    return material_id


def _speed_reason(speed: float, previous: float | None) -> str | None:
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


def _check_speeds(doc: Document, values: list, table: str = "curve") -> tuple[float, ...]:
    speeds: list[float] = []
    for index, value in enumerate(values):
        where = (table, "slip_speed_m_s", index)
        speed = doc.number(value, where)
        reason = _speed_reason(speed, speeds[-1] if speeds else None)
        if reason:
            doc.fail(where, reason)
        speeds.append(speed)
    return tuple(speeds)


def _check_curve(doc: Document, table: Mapping) -> tuple[tuple[float, ...], tuple[float, ...]]:
    curve = doc.keys(table["curve"], ("curve",), CURVE_SPECS)
    for key, unit in (("slip_speed_unit", SPEED_UNIT), ("mu_unit", MU_UNIT)):
        if curve[key] != unit:
            doc.fail(("curve", key), f"unit must be \"{unit}\", got {curve[key]!r}"[:160])
    raw_speeds = doc.array(curve["slip_speed_m_s"], ("curve", "slip_speed_m_s"),
                           "an array of numbers")
    raw_mu = doc.array(curve["mu"], ("curve", "mu"), "an array of numbers")
    speeds = _check_speeds(doc, raw_speeds)
    mu = tuple(_mu_value(doc, value, ("curve", "mu", index))
               for index, value in enumerate(raw_mu))
    if len(speeds) < MIN_POINTS:
        doc.fail(("curve", "slip_speed_m_s"), f"needs at least {MIN_POINTS} points, got "
                                              f"{len(speeds)}")
    if len(mu) != len(speeds):
        doc.fail(("curve", "mu"), f"has {len(mu)} values but curve.slip_speed_m_s has "
                                  f"{len(speeds)}")
    return speeds, mu


def _check_measured_points(doc: Document, table: Mapping) -> tuple[tuple, tuple]:
    """Measured points [m/s], [-]: any order, repeats allowed, each in the physical range."""
    speeds, mus = [], []
    raw_speeds = doc.array(table["slip_speed_m_s"], ("measured", "slip_speed_m_s"),
                           "an array of numbers")
    raw_mu = doc.array(table["mu"], ("measured", "mu"), "an array of numbers")
    for index, value in enumerate(raw_speeds):
        where = ("measured", "slip_speed_m_s", index)
        speeds.append(doc.number(value, where))
        reason = _speed_reason(speeds[-1], None)
        if reason:
            doc.fail(where, reason)
    mus = [_mu_value(doc, value, ("measured", "mu", i)) for i, value in enumerate(raw_mu)]
    if len(mus) != len(speeds):
        doc.fail(("measured", "mu"), f"has {len(mus)} values but measured.slip_speed_m_s "
                                     f"has {len(speeds)}")
    return tuple(speeds), tuple(mus)


def _check_measured(doc: Document, table: Mapping) -> dict:
    """The [measured] table: points, smoothing and stated scatter -> Material fields."""
    measured = doc.keys(table.get("measured"), ("measured",), MEASURED_SPECS)
    for key, unit in (("slip_speed_unit", SPEED_UNIT), ("mu_unit", MU_UNIT)):
        if measured[key] != unit:
            doc.fail(("measured", key), f"unit must be \"{unit}\", got {measured[key]!r}"[:160])
    if measured["smoothing"] != METHOD_LOCAL:
        doc.fail(("measured", "smoothing"), f"must be \"{METHOD_LOCAL}\", got "
                                            f"{measured['smoothing']!r}"[:160])
    values = {spec.name: doc.value(measured, ("measured",), spec) for spec in MEASURED_SPECS}
    speeds, mus = _check_measured_points(doc, measured)
    try:
        smoothed = smooth_curve(speeds, mus, method=METHOD_LOCAL, bandwidth=values["span"])
    except ValueError as exc:
        doc.fail(("measured",), f"cannot smooth the points: {exc}")
    for key, got in (("sigma_mu", smoothed.sigma_mu), ("sigma_source", smoothed.sigma_source)):
        stated = values[key]
        same = (abs(stated - got) <= SIGMA_REL_TOL * max(abs(got), 1e-12)
                if isinstance(got, float) else stated == got)
        if not same:
            doc.fail(("measured", key), f"states {stated!r} but the points give {got!r}")
    return {"kind": KIND_MEASURED, "raw_speed_m_s": speeds, "raw_mu": mus,
            "smoothing_span": float(values["span"]), "sigma_mu": smoothed.sigma_mu,
            "sigma_source": smoothed.sigma_source,
            "speed_m_s": smoothed.speed_m_s, "mu": smoothed.mu}


def _check_kind(doc: Document, table: Mapping) -> str:
    """kind, its schema and its curve table: exact needs [curve], measured [measured],
    surface [surface] (the default kind when that table is there)."""
    default = KIND_SURFACE if "surface" in table else KIND_EXACT
    kind = doc.text_value(table.get("kind", default), ("kind",))
    if kind not in KINDS:
        doc.fail(("kind",), f"must be \"exact\", \"measured\" or \"surface\", got "
                            f"{kind!r}"[:160])
    if kind in (KIND_MEASURED, KIND_SURFACE):
        doc.schema(table, MEASURED_SCHEMA_VERSION)
    elif table.get("schema") == MEASURED_SCHEMA_VERSION and "kind" not in table:
        doc.fail(("schema",), f"unsupported schema {MEASURED_SCHEMA_VERSION} without kind = "
                              f"\"measured\" or a [surface] table (an exact table is schema "
                              f"{SCHEMA_VERSION})")
    else:
        doc.schema(table, SCHEMA_VERSION)
    needed = CURVE_TABLE[kind]
    if needed not in table:
        doc.fail((needed,), f"missing required table (kind = \"{kind}\")")
    for other in CURVE_TABLE.values():
        if other != needed and other in table:
            doc.fail((other,), f"not allowed with kind = \"{kind}\" (the material has one "
                               f"curve: [{needed}])")
    return kind


# --------------------------------------------------------------------------- mu(v, T, p)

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
        return tuple(_mu_value(doc, v, where + (k,)) for k, v in enumerate(rows))
    return tuple(_check_grid(doc, row, dims[1:], names[1:], where + (i,))
                 for i, row in enumerate(rows))


def _check_surface(doc: Document, table: Mapping, mu_static: float | None) -> dict:
    """The [surface] table -> Material fields (the surface, and its lowest node as mu(v))."""
    surface = doc.keys(table.get("surface"), ("surface",), SURFACE_SPECS)
    for key, unit in (("slip_speed_unit", SPEED_UNIT), ("mu_unit", MU_UNIT),
                      ("interpolation", INTERPOLATION)):
        if doc.value(surface, ("surface",), Spec(key, "text")) != unit:
            doc.fail(("surface", key), f"must be \"{unit}\", got {surface[key]!r}"[:200])
    speeds = _check_speeds(doc, doc.array(surface["slip_speed_m_s"],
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
    return {"kind": KIND_SURFACE, "surface": law, "speed_m_s": speeds,
            "mu": law.node_mu(0, 0)}


def material_from_mapping(doc: Mapping, source: Path | str, text: str | None = None,
                          stem: str | None = None, path: Path | None = None,
                          sha256: str | None = None) -> Material:
    """Validate a parsed material document and build the :class:`Material`.

    Args:
        doc: the parsed TOML document.
        source: what errors name (a path, or a label such as a CSV path).
        text: the TOML text, used only to find line numbers for errors.
        stem: the file stem the id must equal, or None (built in memory).
        path, sha256: recorded on the material; sha256 defaults to that of the canonical TOML.
    """
    check = Document(source, text)
    if not isinstance(doc, Mapping):
        check.fail((), "a material must be a TOML table")
    if not doc:
        check.fail((), "no material in the file (no keys)")
    check.keys(doc, (), TOP_SPECS)
    kind = _check_kind(check, doc)
    material_id = _check_id(check, doc, stem)
    texts = {key: _text_field(check, doc, key) for key in
             ("name", "supplier", "grade", "revision", "source", "test_conditions", "notes")}
    mu_static = None
    if "mu_static" in doc:
        mu_static = _mu_value(check, doc["mu_static"], ("mu_static",))
    if kind == KIND_MEASURED:
        curve_fields = _check_measured(check, doc)
    elif kind == KIND_SURFACE:
        curve_fields = _check_surface(check, doc, mu_static)
    else:
        speeds, mu = _check_curve(check, doc)
        curve_fields = {"speed_m_s": speeds, "mu": mu}
    material = Material(id=material_id, mu_static=mu_static, path=path, sha256="",
                        **curve_fields, **texts)
    try:
        material.curve()
    except ValueError as exc:  # a last guard: whatever loads must be usable by the physics
        check.fail(("curve",), f"not a usable friction curve: {exc}")
    if sha256 is None:
        sha256 = hashlib.sha256(material_to_toml(material).encode("utf-8")).hexdigest()
    return replace(material, sha256=sha256)


def load_material(path: str | Path) -> Material:
    """Load and validate one material file; any fault raises one InputError."""
    path = Path(path)
    data, text, doc = read_toml(path)
    return material_from_mapping(doc, path, text=text, stem=path.stem, path=path,
                                 sha256=hashlib.sha256(data).hexdigest())


_NOT_ID_CHARS = re.compile(r"[^a-z0-9._-]+")


def sanitise_id(stem: str) -> str:
    """A material id from a file stem: lower case, other characters to '-', max 64."""
    text = _NOT_ID_CHARS.sub("-", stem.lower())
    text = re.sub(r"_{2,}", "_", text).lstrip("._-")[:64].rstrip("._-")
    if not ID_PATTERN.fullmatch(text):
        raise InputError(stem, "--id", "cannot make a material id from the file name; give --id")
    return text


def is_material_file(spec: str | Path) -> bool:
    """Whether a material argument names a file (rather than a database id or glob)."""
    text = str(spec)
    return (Path(text).suffix.lower() in MATERIAL_SUFFIXES or os.sep in text
            or Path(text).is_file())


def load_material_file(path: str | Path, material_id: str | None = None, supplier: str = "",
                       imported_by: str = "clutch-judder",
                       kind: str = KIND_EXACT) -> Material:
    """A material from a file: a material ``.toml``, or a supplier rig ``.csv`` imported in
    memory (nothing is written) as ``kind`` ("measured": smoothed; "exact": as a table).

    A CSV gets the id ``material_id`` or its sanitised file stem, and ``supplier``; its
    test conditions say which command imported it. Any fault raises one InputError.
    """
    path = Path(path)
    if path.suffix.lower() != ".csv":
        return load_material(path)
    return import_csv(path, material_id or sanitise_id(path.stem),
                      name=f"{path.stem} (imported from {path.name})", supplier=supplier,
                      test_conditions=f"supplier CSV, imported by {imported_by}", kind=kind)


def index_by_id(materials: list[Material], source: Path | str) -> dict[str, Material]:
    """Materials keyed by id, sorted by id; a repeated id raises InputError naming both files."""
    by_id: dict[str, Material] = {}
    for material in materials:
        if material.id in by_id:
            raise InputError(source, "id", f"duplicate material id '{material.id}' in "
                                            f"{by_id[material.id].path} and {material.path}")
        by_id[material.id] = material
    return dict(sorted(by_id.items()))


def _database_files(directory: str | Path) -> list[Path]:
    """The ``*.toml`` files of a database directory (not recursive), sorted; a symbolic link
    among them is kept, so that a broken one is reported rather than skipped."""
    directory = check_path(directory)
    if not directory.is_dir():
        raise InputError(directory, None, "materials database directory not found")
    return sorted(p for p in directory.glob("*.toml") if p.is_file() or p.is_symlink())


def load_database(directory: str | Path) -> dict[str, Material]:
    """Load every ``*.toml`` in a directory (not recursive) into a dict sorted by id."""
    return index_by_id([load_material(p) for p in _database_files(directory)], directory)


class MaterialDatabase(Mapping):
    """A database directory read on demand: ids are the file stems (a material's id must
    equal its file's stem), a material is loaded (and checked) when it is first looked up.

    So a campaign that selects some materials reads only those files: one invalid file in
    the database is named in the error of exactly the campaigns that select it (by id, by a
    glob that matches its name, or by "all").
    """

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self._paths = {p.stem: p for p in _database_files(directory)}
        self._loaded: dict[str, Material] = {}

    def __getitem__(self, material_id: str) -> Material:
        if material_id not in self._loaded:
            self._loaded[material_id] = load_material(self._paths[material_id])
        return self._loaded[material_id]

    def __iter__(self):
        return iter(self._paths)

    def __len__(self) -> int:
        return len(self._paths)

    def __contains__(self, material_id: object) -> bool:
        return material_id in self._paths


def open_database(directory: str | Path) -> MaterialDatabase:
    """The database in ``directory``, its files read when a material is looked up."""
    return MaterialDatabase(directory)


def resolve_materials(patterns: list[str], database: Mapping[str, Material],
                      source: Path | str | None, field: str,
                      indexed: bool = True) -> list[Material]:
    """Select materials by exact id, fnmatch glob, or ``"all"``; sorted by id, no repeats.

    An unknown id, or a glob that matches nothing, raises InputError on ``field[i]`` (on
    ``field`` itself when not ``indexed``: a command's one MATERIAL argument).
    """
    if isinstance(patterns, str) or not isinstance(patterns, (list, tuple)):
        raise InputError(source, field, "must be a list of material ids or globs")
    if not patterns:
        raise InputError(source, field, "is empty: give material ids, globs, or \"all\"")
    chosen: dict[str, Material] = {}
    for index, pattern in enumerate(patterns):
        where = f"{field}[{index}]" if indexed else field
        if not isinstance(pattern, str):
            raise InputError(source, where, f"must be a string, got {type_name(pattern)}")
        chosen.update(_match_pattern(pattern, database, source, where))
    return [chosen[key] for key in sorted(chosen)]


def _match_pattern(pattern: str, database: Mapping[str, Material], source, where: str) -> dict:
    if pattern == "all":
        if not database:
            raise InputError(source, where, "\"all\" selects nothing: the database is empty")
        return dict(database)
    if pattern in database:
        return {pattern: database[pattern]}
    if any(char in pattern for char in GLOB_CHARS):
        hits = {key: database[key] for key in database if fnmatch.fnmatchcase(key, pattern)}
        if not hits:
            raise InputError(source, where, f"glob '{pattern}' matches no material in the "
                                            f"database ({len(database)} materials)")
        return hits
    close = difflib.get_close_matches(pattern, list(database), n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    raise InputError(source, where, f"unknown material id '{pattern}'{hint}")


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


def _lists(nested):
    return [_lists(x) for x in nested] if isinstance(nested, tuple) else float(nested)


def material_to_toml(material: Material) -> str:
    """The canonical TOML text of a material (the format of docs/architecture.md)."""
    measured = material.kind in (KIND_MEASURED, KIND_SURFACE)
    doc: dict = {"schema": MEASURED_SCHEMA_VERSION if measured else SCHEMA_VERSION}
    if measured:
        doc["kind"] = material.kind
    doc |= {"id": material.id, "name": material.name,
                 "supplier": material.supplier, "grade": material.grade,
                 "revision": material.revision, "source": material.source,
                 "test_conditions": material.test_conditions, "notes": material.notes}
    if material.mu_static is not None:
        doc["mu_static"] = float(material.mu_static)
    if material.kind == KIND_SURFACE:
        doc["surface"] = surface_table(material.surface)
        return tomli_w.dumps(doc)
    if measured:
        doc["measured"] = {"slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
                           "slip_speed_m_s": [float(v) for v in material.raw_speed_m_s],
                           "mu": [float(m) for m in material.raw_mu],
                           "smoothing": METHOD_LOCAL, "span": float(material.smoothing_span),
                           "sigma_mu": float(material.sigma_mu),
                           "sigma_source": material.sigma_source}
        return tomli_w.dumps(doc)
    doc["curve"] = {"slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
                    "slip_speed_m_s": [float(v) for v in material.speed_m_s],
                    "mu": [float(m) for m in material.mu]}
    return tomli_w.dumps(doc)


def write_material(material: Material, path: str | Path, overwrite: bool = False) -> Path:
    """Write a material atomically (temp file in the same directory, then os.replace).

    The material is validated as a file would be (nothing invalid is written); an existing
    file is replaced only with ``overwrite``; the file stem must be the id. Returns the path.
    """
    path = Path(path)
    if path.suffix != ".toml" or path.stem != material.id:
        raise InputError(path, "id", f"a material with id '{material.id}' must be written to "
                                     f"'{material.id}.toml'")
    if not path.parent.is_dir():
        raise InputError(path, None, "directory does not exist")
    if path.exists() and not overwrite:
        raise InputError(path, None, "file exists; refusing to overwrite it")
    text = material_to_toml(material)
    material_from_mapping(tomllib.loads(text), path, text=text, stem=path.stem)  # validate
    atomic_write_text(path, text)
    return path


# --------------------------------------------------------------------------- CSV import

_POINT_FIELD = re.compile(r"(?:curve|measured)\.(?:slip_speed_m_s|mu)\[(\d+)\]")


def conditions_text(rig: RigCurve, given: str = "") -> str:
    """Test conditions: the given text, then the CSV's ``#`` comment lines, one per line."""
    comments = [line.lstrip("#").strip() for line in rig.comments]
    return "\n".join(part for part in [given.strip(), *comments] if part)


def _curve_table(rig: RigCurve, kind: str, span: float, columns: Mapping | None) -> dict:
    """The material's curve table from the rig's points: exact as given, measured, or a
    mu(v, T, p) grid."""
    if kind == KIND_SURFACE:
        if not columns or all(c is None for c in columns.values()):
            raise InputError(rig.path, "temperature_column", "a mu(v, T, p) table needs a "
                             "temperature or a pressure column")
        return {"kind": KIND_SURFACE, **surface_from_rig(rig, columns)}
    if kind == KIND_EXACT:
        return {"curve": {"slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
                          "slip_speed_m_s": list(rig.speed_m_s), "mu": list(rig.mu)}}
    try:
        smoothed = smooth_curve(rig.speed_m_s, rig.mu, method=METHOD_LOCAL, bandwidth=span)
    except ValueError as exc:
        raise InputError(rig.path, "curve", f"cannot smooth the measured points: {exc}; a "
                                            "fitted table is imported as it is with --exact"
                         ) from None
    return {"kind": KIND_MEASURED, "measured": {
        "slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
        "slip_speed_m_s": list(rig.speed_m_s), "mu": list(rig.mu),
        "smoothing": METHOD_LOCAL, "span": float(span), "sigma_mu": smoothed.sigma_mu,
        "sigma_source": smoothed.sigma_source}}


def _grid_axis(values: tuple, rig: RigCurve, column: str) -> list[float]:
    """The distinct values of a condition column, increasing; one value is no axis."""
    nodes = sorted(set(values))
    if len(nodes) < MIN_POINTS:
        raise InputError(rig.path, column, f"holds one value ({nodes[0]:g}); an axis of a "
                         "mu(v, T, p) table needs two or more", line=rig.header_line)
    return nodes


def surface_from_rig(rig: RigCurve, columns: Mapping[str, str | int | None]) -> dict:
    """The ``[surface]`` table of rig points that lie on a grid v x T x p (each speed at every
    temperature and pressure, once); points off a grid are refused, not fitted: a table of
    measured nodes is what the interpolation of ``friction_surface`` is stated for. The
    temperatures and pressures are first bound to their nominal levels
    (``rigcsv.nominal_levels``: +-1 degC of rig scatter around a 150 degC set point is one
    level, within 3 degC; a pressure within 5 %)."""
    axes = {q: nominal_levels(condition_values(rig, c, q), q)  # scatter -> its set level
            for q, c in columns.items() if c is not None}
    nodes = {q: _grid_axis(v, rig, f"{q}_column") for q, v in axes.items()}
    speeds = sorted(set(rig.speed_m_s))
    found: dict[tuple, tuple[float, int]] = {}
    for k, (v, mu, line) in enumerate(zip(rig.speed_m_s, rig.mu, rig.lines)):
        key = tuple(axes[q][k] for q in nodes) + (v,)
        if key in found:
            raise InputError(rig.path, None, f"repeats the grid point of line "
                             f"{found[key][1]} ({_point_text(nodes, key)})", line=line)
        found[key] = (mu, line)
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
    return {"surface": {"slip_speed_unit": SPEED_UNIT,
                        **{SURFACE_AXES[keys[q]][0]: SURFACE_AXES[keys[q]][1] for q in nodes},
                        "mu_unit": MU_UNIT, "interpolation": INTERPOLATION,
                        "slip_speed_m_s": speeds, **{keys[q]: n for q, n in nodes.items()},
                        "mu": mu.tolist()}}


def _point_text(nodes: Mapping, key: tuple) -> str:
    units = {"temperature": "C", "pressure": "MPa"}
    parts = [f"{q} {x:g} {units[q]}" for q, x in zip(nodes, key)]
    return ", ".join(parts + [f"slip speed {key[-1]:g} m/s"])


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
    if kind not in KINDS:
        raise InputError(rig.path, "kind", f"must be \"exact\", \"measured\" or \"surface\", "
                                           f"got {kind!r}")
    schema = SCHEMA_VERSION if kind == KIND_EXACT else MEASURED_SCHEMA_VERSION
    doc = {"schema": schema, "id": material_id, "name": name, "supplier": supplier,
           "grade": grade, "revision": revision,
           "source": source if source is not None else f"imported from {rig.path.name}",
           "test_conditions": conditions_text(rig, test_conditions), "notes": notes,
           **_curve_table(rig, kind, span, condition_columns)}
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
