"""Vehicle parameter files: every value with its unit and source, converted to SI.

A vehicle file is TOML whose tables hold entries ``{ value, unit, source, note? }``. The
loader checks each entry's unit against the unit the model expects for that key, converts it
to SI, and applies campaign overrides given as dotted keys (``"actuation.clamp_load_nominal"``),
whose values are in the file's unit for that key. The checked values become the vehicle's
typed records once (``Vehicle.parameters``, ``model/parameters.py``), which the physics
reads; every key, unit and rule below is derived from those records' declarations.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, Spec, optional, unknown_key_reason
from clutch_judder.inputs.files import decode_text, parse_toml, read_limited
from clutch_judder.model import parameters
from clutch_judder.model.memo import Memo, exact_key
from clutch_judder.model.parameters import UNIT_TO_SI, VehicleParameters
from clutch_judder.model.thermal import FACE_NODES

# Plausible magnitude of any non-zero value in SI. The reference spans 1e-5 (hub inertia) to
# 5e7 (N/m, the solid cushion); beyond these bounds a value is a unit or exponent slip, and
# the model's powers and products of it would overflow or underflow.
MIN_MAGNITUDE_SI = 1e-9
MAX_MAGNITUDE_SI = 1e10
# Smallest step between table abscissae, relative to their size: PCHIP needs distinct points.
MIN_TABLE_STEP = 1e-9

# Expected unit of every key the model reads: a file must state exactly these. Derived from
# the typed records (model/parameters.py), where each unit is declared once.
SCHEMA: dict[str, dict[str, str]] = {
    section: {name: entry.metadata["unit"] for of, name, entry in parameters.entries()
              if of == section}
    for section, _field in parameters.sections()}
# Sections a file written before they existed may leave out (old vehicle files load
# unchanged): a missing section's entries come from the packaged reference vehicle, with its
# sources. In [forcing] a single key may be left out too: it takes its declared ``absent``
# entry (value, unit, source), which switches its feature off.
OPTIONAL_ENTRIES: dict[str, tuple] = {
    f"{section}.{name}": (entry.metadata["absent"][0], entry.metadata["unit"],
                          entry.metadata["absent"][1])
    for section, name, entry in parameters.entries() if entry.metadata["absent"] is not None}
OPTIONAL_SECTIONS = frozenset(section for section, sec in parameters.sections()
                              if sec.metadata["optional"])

# Keys whose value is a table (list of numbers) rather than a scalar.
TABLE_KEYS = frozenset(f"{section}.{name}" for section, name, entry in parameters.entries()
                       if entry.metadata["table"])

# Aliases accepted in overrides: the SI-suffixed names campaign authors tend to write.
_OVERRIDE_ALIASES = {"actuation.clamp_load_nominal_n": "actuation.clamp_load_nominal"}


@dataclass(frozen=True)
class Vehicle:
    """A loaded vehicle file: its parameters (typed records in SI) and where they came from.

    ``parameters`` is the tree the physics reads (``model/parameters.py``); ``sources`` the
    cited source of each entry, keyed ``"section.name"``; ``name``, ``path`` and ``sha256``
    identify the file (and overrides) it came from; ``overrides`` the applied
    (key, value in the file's unit) pairs.
    """

    name: str
    parameters: VehicleParameters
    sources: dict
    path: str
    sha256: str
    overrides: tuple = field(default_factory=tuple)


def reference_vehicle_path() -> Path:
    """Path of the packaged reference vehicle file."""
    return Path(str(resources.files("clutch_judder") / "data" / "vehicles" / "reference.toml"))


def vehicle_path(source: str | Path = "reference") -> Path:
    """The file a vehicle source names: the packaged reference for ``"reference"``."""
    return reference_vehicle_path() if str(source) == "reference" else Path(source)


def read_vehicle_text(source: str | Path = "reference") -> str:
    """The text of a vehicle file (``"reference"`` or a path), read as untrusted text."""
    path = vehicle_path(source)
    return decode_text(read_limited(path), path)


def load_vehicle(source: str | Path = "reference", overrides: dict | None = None) -> Vehicle:
    """Load a vehicle file (``"reference"`` or a path) and apply dotted-key overrides.

    Override values are in the file's unit for that key. Any fault in the file or the
    overrides raises one ``InputError`` naming the file, the field and the reason.
    """
    return load_vehicle_text(read_vehicle_text(source), source, overrides)


def load_vehicle_text(text: str, source: str | Path = "reference",
                      overrides: dict | None = None) -> Vehicle:
    """A vehicle from the TEXT of its file (as a remote worker receives it), no file read.

    ``source`` names the file in errors and provenance (``"reference"`` or its path);
    the result equals ``load_vehicle(source, overrides)`` for that file's text.
    """
    path = vehicle_path(source)
    doc = Document(path, text)
    name, parsed_entries = PARSED.get(exact_key((text, str(path))),
                                      lambda: _parsed_entries(doc, path, text))
    entries = dict(parsed_entries)  # the overrides replace entries of this copy
    applied = []
    for key, value in sorted((overrides or {}).items(), key=lambda item: str(item[0])):
        canonical = _OVERRIDE_ALIASES.get(key, key)
        if canonical not in entries:
            raise InputError(path, f"overrides.{key}", unknown_key_reason(str(canonical),
                                                                          entries))
        entries[canonical] = (_check_value(Document(path), f"overrides.{key}", canonical, value),
                              entries[canonical][1], f"override ({key} = {value!r})")
        applied.append((canonical, value))
    si = _checked_si(doc, entries, {key for key, _value in applied})
    digest = hashlib.sha256(text.encode("utf-8") + repr(applied).encode()).hexdigest()
    return Vehicle(name=name, parameters=parameters.from_si(si),
                   sources={k: s for k, (_v, _u, s) in entries.items()},
                   path=str(path), sha256=digest, overrides=tuple(applied))


# A vehicle file's checked entries per (text, path), parsed once per process: a campaign's
# clamp-load variants are one text with other overrides, and parsing and checking it is
# ~90 % of a load (~5 ms). The overrides and the SI checks still run for every load.
PARSED = Memo(8)


def _parsed_entries(doc: Document, path: Path, text: str) -> tuple[str, dict]:
    """(the vehicle's name, its checked entries {key: (value, unit, source)}) of a file."""
    parsed = parse_toml(text, path)
    return parsed.get("name", path.stem), _entries(doc, parsed)


ENTRY_SPECS = (Spec("value", description="the number (or list of numbers) in `unit`"),
               Spec("unit", "text", description="must be the unit SCHEMA expects"),
               Spec("source", description="where the value comes from"),
               optional("note", "text", description="how a contradiction was resolved"))
TOP_SPECS = (optional("schema", "integer", description="format version, 1 (checked first)"),
             optional("name", "text", description="the vehicle's name"),
             *(Spec(section, "table", required=section not in OPTIONAL_SECTIONS)
               for section in SCHEMA))


def _checked_si(doc: Document, entries: dict, overridden: set) -> dict:
    """The SI values of the entries, checked; a fault in an overridden value names no line
    (the value is not the one at that line of the file)."""
    try:
        si = {k: _to_si(doc, k, v, u) for k, (v, u, _s) in entries.items()}
        _check_physics(doc, si, {k: (v, u) for k, (v, u, _s) in entries.items()})
    except InputError as exc:
        if exc.field in overridden:
            raise InputError(exc.source, exc.field, exc.reason) from None
        raise
    return si


def _entries(doc: Document, parsed: dict) -> dict:
    """Check the document against SCHEMA; return {key: (value, unit, source)}."""
    doc.keys(parsed, (), TOP_SPECS)
    doc.schema(parsed, 1)
    doc.value(parsed, (), TOP_SPECS[1])
    out = {}
    for section, keys in SCHEMA.items():
        if section not in parsed and section in OPTIONAL_SECTIONS:
            out.update(_reference_section(section))
            continue
        table = doc.table(parsed[section], (section,))
        doc.keys(table, (section,), [optional(name, unit=unit) for name, unit in keys.items()])
        for name, unit in keys.items():
            key = f"{section}.{name}"
            if name not in table and key in OPTIONAL_ENTRIES:
                value, _unit, source = OPTIONAL_ENTRIES[key]
                out[key] = (_check_value(doc, (section, name), key, value), unit, source)
                continue
            out[key] = _entry(doc, (section, name), table.get(name), unit)
    return out


@functools.lru_cache(maxsize=None)
def _reference_entries() -> dict:
    """The packaged reference vehicle's entries {key: (value, unit, source)}."""
    path = reference_vehicle_path()
    text = decode_text(read_limited(path), path)
    return _entries(Document(path, text), parse_toml(text, path))


def _reference_section(section: str) -> dict:
    """A section missing from a file, taken from the reference vehicle (its sources marked)."""
    return {key: (value, unit, f"packaged reference vehicle (the file has no [{section}]): "
                                f"{source}")
            for key, (value, unit, source) in _reference_entries().items()
            if key.startswith(section + ".")}


def _entry(doc: Document, where: tuple, entry, unit: str) -> tuple:
    """(value, unit, source) of one ``{ value, unit, source, note? }`` entry."""
    if not isinstance(entry, dict):
        doc.fail(where, "missing entry { value, unit, source }")
    doc.keys(entry, where, [replace(spec, required=False) for spec in ENTRY_SPECS])
    if entry.get("unit") != unit:
        doc.fail(where + ("unit",), f"must be {unit!r}, got {entry.get('unit')!r}"[:160])
    if not isinstance(entry.get("source"), str) or not entry["source"].strip():
        doc.fail(where + ("source",), "every value needs a source")
    doc.value(entry, where, ENTRY_SPECS[3])
    key = ".".join(where)
    return _check_value(doc, where + ("value",), key, entry.get("value")), unit, entry["source"]


def _check_value(doc: Document, where: tuple | str, key: str, value):
    """A scalar, or for a table key a list of at least two numbers, in the file's unit."""
    if key in TABLE_KEYS:
        if not isinstance(value, list) or len(value) < 2:
            doc.fail(where, "must be a list of at least two numbers")
        return doc.numbers(value, where)
    return doc.number(value, where)


def _to_si(doc: Document, key: str, value, unit: str):
    factor = UNIT_TO_SI[unit]
    si = tuple(v * factor for v in value) if isinstance(value, tuple) else value * factor
    if not all(map(math.isfinite, si if isinstance(si, tuple) else (si,))):
        raise doc.error(key, f"too large: overflows when converted from {unit!r} to SI")
    return si


# The rules of each scalar, derived from its declaration (model/parameters.py): every one
# must be positive except these, for which zero is a physical value...
NON_NEGATIVE = frozenset(f"{section}.{name}" for section, name, entry in parameters.entries()
                         if entry.metadata["sign"] == parameters.NON_NEGATIVE)
# ... and these, which take either sign (range-checked below).
ANY_SIGN = frozenset(f"{section}.{name}" for section, name, entry in parameters.entries()
                     if entry.metadata["sign"] == parameters.ANY_SIGN
                     and not entry.metadata["table"])
# Counts: positive whole numbers.
INTEGER_KEYS = tuple(f"{section}.{name}" for section, name, entry in parameters.entries()
                     if entry.metadata["whole"])
# (key, lowest, highest, inclusive upper bound) in SI; the sign rules above apply too.
RANGES = tuple((f"{section}.{name}", *entry.metadata["within"])
               for section, name, entry in parameters.entries()
               if entry.metadata["within"] is not None)


def _check_physics(doc: Document, si: dict, given: dict) -> None:
    """Reject a vehicle the model cannot build or integrate (``given``: file value, unit)."""
    _check_magnitudes(doc, si)
    for key, value in si.items():
        if isinstance(value, tuple) or key in ANY_SIGN:
            continue
        shown = f"{given[key][0]:g} {given[key][1]}".rstrip(" -")
        if key in NON_NEGATIVE and value < 0:
            raise doc.error(key, f"must not be negative, got {shown}")
        if key not in NON_NEGATIVE and value <= 0:
            raise doc.error(key, f"must be positive, got {shown}")
    for key in INTEGER_KEYS:
        if si[key] != int(si[key]):
            raise doc.error(key, f"must be a whole number, got {si[key]:g}")
    for key, low, high, inclusive in RANGES:
        if not low <= si[key] <= high or (si[key] == high and not inclusive):
            bracket = "]" if inclusive else ")"
            raise doc.error(key, f"must lie in [{low:g}, {high:g}{bracket} (SI), "
                                        f"got {si[key]:g}")
    _check_relations(doc, si)
    _check_tables(doc, si)
    _check_forcing(doc, si)


def _check_magnitudes(doc: Document, si: dict) -> None:
    for key, value in si.items():
        for index, number in enumerate(value if isinstance(value, tuple) else (value,)):
            if number and not MIN_MAGNITUDE_SI <= abs(number) <= MAX_MAGNITUDE_SI:
                where = f"{key}[{index}]" if isinstance(value, tuple) else key
                raise doc.error(where, f"{number:g} (SI) is outside the plausible "
                                              f"magnitude [{MIN_MAGNITUDE_SI:g}, "
                                              f"{MAX_MAGNITUDE_SI:g}]: a unit or exponent slip?")


def _check_relations(doc: Document, si: dict) -> None:
    if si["lining.inner_radius"] >= si["lining.outer_radius"]:
        raise doc.error("lining.inner_radius", "must be smaller than outer_radius")
    if si["engine.max_governed_speed"] <= si["engine.idle_speed"]:
        raise doc.error("engine.max_governed_speed", "must exceed idle_speed")
    idle_friction_nm = (si["engine.friction_torque_idle"]
                        + si["engine.friction_torque_slope"] * si["engine.idle_speed"])
    # A full-load curve of zeros is an engine that gives no torque at all (a rig with the
    # engine removed, as the free-vibration checks use); any other engine must out-pull its
    # own friction at idle.
    full_load_nm = max(si["engine.full_load_torque"])
    if full_load_nm > 0.0 and idle_friction_nm >= full_load_nm:
        raise doc.error("engine.friction_torque_idle",
                         f"friction at idle ({idle_friction_nm:g} N m) is not below the largest "
                         "full-load torque: the engine could not run")
    if si["actuation.diaphragm_installed_deflection"] >= si["actuation.diaphragm_cone_height"]:
        raise doc.error("actuation.diaphragm_installed_deflection",
                         "must be smaller than diaphragm_cone_height (the spring would be "
                         "installed past flat)")
    _check_thermal_relations(doc, si)


def _check_thermal_relations(doc: Document, si: dict) -> None:
    """The conduction grid must be the model's layout, graded outwards, inside each part."""
    if si["thermal.face_nodes"] != FACE_NODES:
        raise doc.error("thermal.face_nodes",
                        f"must be {FACE_NODES} (the thermal state layout of model/thermal.py), "
                        f"got {si['thermal.face_nodes']:g}")
    if si["thermal.face_node_growth"] < 1.0:
        raise doc.error("thermal.face_node_growth",
                        f"must be at least 1 (spacings grow from the face), "
                        f"got {si['thermal.face_node_growth']:g}")
    area = math.pi * (si["lining.outer_radius"] ** 2 - si["lining.inner_radius"] ** 2)
    for part in ("flywheel", "pressure_plate"):
        ring_kg = si["thermal.iron_density"] * area * si[f"thermal.{part}_thickness"]
        if si[f"thermal.{part}_mass"] < ring_kg:
            raise doc.error(f"thermal.{part}_mass",
                            f"must be at least the mass of its friction ring ({ring_kg:.3g} kg: "
                            f"iron_density x lining area x {part}_thickness)")


def _check_tables(doc: Document, si: dict) -> None:
    for x_key, y_key in (("actuation.cushion_compression", "actuation.cushion_force"),
                         ("engine.full_load_speed", "engine.full_load_torque")):
        x, y = si[x_key], si[y_key]
        if len(x) != len(y):
            raise doc.error(y_key, f"has {len(y)} points but {x_key} has {len(x)}")
        if x[0] < 0.0:
            raise doc.error(x_key, "must not start below zero")
        if any(b - a <= MIN_TABLE_STEP * max(abs(a), abs(b), 1.0) for a, b in zip(x, x[1:])):
            raise doc.error(x_key, "must be strictly increasing")
        if any(v < 0.0 for v in y):
            raise doc.error(y_key, "must not be negative")
    force = si["actuation.cushion_force"]
    if force[0] != 0.0 or si["actuation.cushion_compression"][0] != 0.0:
        raise doc.error("actuation.cushion_force", "must start at (0 mm, 0 N)")
    if any(b <= a for a, b in zip(force, force[1:])):
        raise doc.error("actuation.cushion_force", "must be strictly increasing (a "
                                                          "cushion spring stiffens as it closes)")
    if si["actuation.clamp_load_nominal"] >= force[-1]:
        raise doc.error("actuation.clamp_load_nominal",
                         "exceeds the cushion curve's last force: the cushion would be solid")


def _check_forcing(doc: Document, si: dict) -> None:
    """The engine-order tables: one amplitude and phase per order, orders > 0, TIR >= 0."""
    orders = si["forcing.engine_orders"]
    for key in ("forcing.engine_order_tir", "forcing.engine_order_phase"):
        if len(si[key]) != len(orders):
            raise doc.error(key, f"has {len(si[key])} points but forcing.engine_orders has "
                                 f"{len(orders)}")
    if any(k <= 0.0 for k in orders):
        raise doc.error("forcing.engine_orders", "must be positive (cycles per crank revolution)")
    if any(a < 0.0 for a in si["forcing.engine_order_tir"]):
        raise doc.error("forcing.engine_order_tir", "must not be negative")
