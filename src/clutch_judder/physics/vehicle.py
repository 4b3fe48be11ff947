"""Vehicle parameter files: every value with its unit and source, converted to SI.

A vehicle file is TOML whose tables hold entries ``{ value, unit, source, note? }``. The
loader checks each entry's unit against the unit the model expects for that key, converts it
to SI, and applies campaign overrides given as dotted keys (``"actuation.clamp_load_nominal"``),
whose values are in the file's unit for that key.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from clutch_judder.errors import InputError

MAX_FILE_BYTES = 1 << 20

# Factor from each accepted unit to SI.
UNIT_TO_SI = {
    "-": 1.0, "kg": 1.0, "kg m^2": 1.0, "m": 1.0, "mm": 1e-3, "m^2": 1.0, "kg/m^3": 1.0,
    "m/s": 1.0, "m/s^2": 1.0, "N": 1.0, "N m": 1.0, "N/mm": 1e3, "N s/m": 1.0, "s": 1.0,
    "Hz": 1.0, "deg": math.pi / 180.0, "rad/s": 1.0, "rpm": math.pi / 30.0,
    "N m/deg": 180.0 / math.pi, "N m/rpm": 30.0 / math.pi,
}

# Expected unit of every key the model reads: a file must state exactly these.
SCHEMA: dict[str, dict[str, str]] = {
    "driveline": {"gear_ratio": "-", "final_drive_ratio": "-"},
    "inertia": {k: "kg m^2" for k in (
        "crankshaft", "flywheel", "cover", "pressure_plate", "friction_disc", "hub",
        "input_shaft", "gearbox", "differential", "wheels", "vehicle")},
    "vehicle": {"mass": "kg", "rolling_resistance_coefficient": "-",
                "rolling_resistance_speed": "m/s", "grade": "-", "drag_area": "m^2",
                "air_density": "kg/m^3", "gravity": "m/s^2"},
    "stiffness": {k: "N m/deg" for k in ("gearbox", "driveshaft", "half_shafts", "tyres")},
    "calibration": {"post_gearbox_stiffness_factor": "-"},
    "damping": {"modal_damping_ratio": "-", "reference_frequency": "Hz"},
    "lining": {"outer_radius": "m", "inner_radius": "m", "friction_faces": "-"},
    "damper": {"k1_positive": "N m/deg", "k2_positive": "N m/deg", "knee_positive": "deg",
               "k1_negative": "N m/deg", "k2_negative": "N m/deg", "knee_negative": "deg",
               "hysteresis_torque": "N m", "hysteresis_speed": "rad/s"},
    "actuation": {
        "pedal_travel": "mm", "pedal_ratio": "-", "cable_stiffness": "N/mm",
        "cable_damping": "N s/m", "lever_ratio": "-", "bearing_mass": "kg",
        "bearing_preload": "N", "finger_ratio": "-", "finger_stiffness": "N/mm",
        "diaphragm_thickness": "mm", "diaphragm_cone_height": "mm",
        "diaphragm_installed_deflection": "mm", "clamp_load_nominal": "N",
        "plate_mass": "kg", "strap_stiffness": "N/mm", "strap_free_lift": "mm",
        "strap_angle": "deg", "strap_radius": "m", "strap_torque_sign": "-",
        "cover_stiffness": "N/mm", "cover_mass": "kg", "cover_damping": "N s/m",
        "cushion_damping": "N s/m", "bearing_damping": "N s/m",
        "cushion_solid_stiffness": "N/mm", "cushion_compression": "mm", "cushion_force": "N"},
    "engine": {
        "idle_speed": "rpm", "max_governed_speed": "rpm", "governor_gain": "-",
        "governor_time_constant": "s", "full_load_speed": "rpm", "full_load_torque": "N m",
        "friction_torque_idle": "N m", "friction_torque_slope": "N m/rpm",
        "friction_speed": "rpm", "ripple_amplitude": "N m", "cylinders": "-"},
}

# Keys whose value is a table (list of numbers) rather than a scalar.
TABLE_KEYS = {"actuation.cushion_compression", "actuation.cushion_force",
              "engine.full_load_speed", "engine.full_load_torque"}

# Aliases accepted in overrides: the SI-suffixed names campaign authors tend to write.
_OVERRIDE_ALIASES = {"actuation.clamp_load_nominal_n": "actuation.clamp_load_nominal"}


@dataclass(frozen=True)
class Vehicle:
    """A vehicle's parameters in SI units, keyed ``"section.name"``.

    ``si`` holds scalars (float) and tables (tuple of float); ``sources`` the cited source of
    each. ``name``, ``path`` and ``sha256`` identify the file (and overrides) it came from.
    """

    name: str
    si: dict
    sources: dict
    path: str
    sha256: str
    overrides: tuple = field(default_factory=tuple)

    def __getitem__(self, key: str):
        return self.si[key]

    @property
    def wheel_radius_m(self) -> float:
        """Rolling radius implied by Table 1: J_vehicle = m r^2 [m]."""
        return math.sqrt(self.si["inertia.vehicle"] / self.si["vehicle.mass"])

    @property
    def overall_ratio(self) -> float:
        """Gear ratio times final drive ratio, input shaft to wheels [-]."""
        return self.si["driveline.gear_ratio"] * self.si["driveline.final_drive_ratio"]


def reference_vehicle_path() -> Path:
    """Path of the packaged reference vehicle file."""
    return Path(str(resources.files("clutch_judder") / "data" / "vehicles" / "reference.toml"))


def load_vehicle(source: str | Path = "reference", overrides: dict | None = None) -> Vehicle:
    """Load a vehicle file (``"reference"`` or a path) and apply dotted-key overrides."""
    path = reference_vehicle_path() if str(source) == "reference" else Path(source)
    raw_bytes = _read_bytes(path)
    doc = _parse(path, raw_bytes)
    entries = _entries(path, doc)
    applied = []
    for key, value in sorted((overrides or {}).items()):
        canonical = _OVERRIDE_ALIASES.get(key, key)
        if canonical not in entries:
            raise InputError(path, f"overrides.{key}", _unknown_key_reason(canonical, entries))
        entries[canonical] = (_check_value(path, f"overrides.{key}", canonical, value),
                              entries[canonical][1], f"override ({key} = {value!r})")
        applied.append((canonical, value))
    si = {k: _to_si(v, u) for k, (v, u, _s) in entries.items()}
    _check_physics(path, si)
    digest = hashlib.sha256(raw_bytes + repr(applied).encode()).hexdigest()
    name = doc.get("name", path.stem)
    return Vehicle(name=str(name), si=si, sources={k: s for k, (_v, _u, s) in entries.items()},
                   path=str(path), sha256=digest, overrides=tuple(applied))


def _read_bytes(path: Path) -> bytes:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError(path, None, f"cannot read vehicle file ({exc.strerror})") from None
    if size > MAX_FILE_BYTES:
        raise InputError(path, None, f"file is {size} bytes; the limit is {MAX_FILE_BYTES}")
    return path.read_bytes()


def _parse(path: Path, raw: bytes) -> dict:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, None, f"not UTF-8 text (byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)
        raise InputError(path, None, f"TOML syntax: {str(exc).split(' (at')[0]}",
                         line=line) from None


def _entries(path: Path, doc: dict) -> dict:
    """Check the document against SCHEMA; return {key: (value, unit, source)}."""
    if doc.get("schema") != 1:
        raise InputError(path, "schema", "must be 1")
    out = {}
    for section, keys in SCHEMA.items():
        table = doc.get(section)
        if not isinstance(table, dict):
            raise InputError(path, section, "missing table")
        for name in table:
            if name not in keys:
                raise InputError(path, f"{section}.{name}", _unknown_key_reason(name, keys))
        for name, unit in keys.items():
            key = f"{section}.{name}"
            entry = table.get(name)
            if not isinstance(entry, dict):
                raise InputError(path, key, "missing entry { value, unit, source }")
            extra = set(entry) - {"value", "unit", "source", "note"}
            if extra:
                raise InputError(path, key, f"unknown field {sorted(extra)[0]!r}")
            if entry.get("unit") != unit:
                raise InputError(path, f"{key}.unit", f"must be {unit!r}, got {entry.get('unit')!r}")
            if not isinstance(entry.get("source"), str) or not entry["source"].strip():
                raise InputError(path, f"{key}.source", "every value needs a source")
            out[key] = (_check_value(path, f"{key}.value", key, entry.get("value")), unit,
                        entry["source"])
    for section in doc:
        if section not in SCHEMA and section not in ("schema", "name"):
            raise InputError(path, section, _unknown_key_reason(section, SCHEMA))
    return out


def _check_value(path: Path, field_name: str, key: str, value):
    if key in TABLE_KEYS:
        if not isinstance(value, list) or len(value) < 2:
            raise InputError(path, field_name, "must be a list of at least two numbers")
        return tuple(_number(path, f"{field_name}[{i}]", v) for i, v in enumerate(value))
    return _number(path, field_name, value)


def _number(path: Path, field_name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(path, field_name, f"must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise InputError(path, field_name, "must be finite")
    return float(value)


def _to_si(value, unit: str):
    factor = UNIT_TO_SI[unit]
    if isinstance(value, tuple):
        return tuple(v * factor for v in value)
    return value * factor


def _unknown_key_reason(name: str, known) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"unknown key {name!r}{hint}"


_POSITIVE = ("inertia.", "stiffness.", "driveline.", "vehicle.mass", "lining.",
             "actuation.plate_mass", "actuation.clamp_load_nominal", "actuation.pedal_travel")


def _check_physics(path: Path, si: dict) -> None:
    for key, value in si.items():
        if isinstance(value, tuple):
            continue
        if key.startswith(_POSITIVE) and value <= 0 and key != "inertia.hub":
            raise InputError(path, key, f"must be positive, got {value:g} (SI)")
    if si["lining.inner_radius"] >= si["lining.outer_radius"]:
        raise InputError(path, "lining.inner_radius", "must be smaller than outer_radius")
    for a, b in (("actuation.cushion_compression", "actuation.cushion_force"),
                 ("engine.full_load_speed", "engine.full_load_torque")):
        if len(si[a]) != len(si[b]):
            raise InputError(path, b, f"has {len(si[b])} points but {a} has {len(si[a])}")
        if any(y <= x for x, y in zip(si[a], si[a][1:])):
            raise InputError(path, a, "must be strictly increasing")
    if si["actuation.cushion_force"][0] != 0.0 or si["actuation.cushion_compression"][0] != 0.0:
        raise InputError(path, "actuation.cushion_force", "must start at (0 mm, 0 N)")
    if si["actuation.clamp_load_nominal"] >= si["actuation.cushion_force"][-1]:
        raise InputError(path, "actuation.clamp_load_nominal",
                         "exceeds the cushion curve's last force: the cushion would be solid")
