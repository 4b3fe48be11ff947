"""Campaign files: load, validate, and expand into ``RunSpec``s with stable run ids.

A campaign file (docs/architecture.md, "Campaign file") names a vehicle, a material
database, driver profiles, an optional variant axis of vehicle overrides, one or more
``[[matrix]]`` blocks (materials x drivers x variants, unioned) and the simulation, scoring
and threshold settings. Every fault in a file becomes one ``InputError`` naming the file,
the dotted field (``drivers.hasty.pedal_release_s``, ``matrix[1].materials``; matrix
blocks count from 0), the line where it can be found, and the reason. The loader raises
nothing but ``InputError`` for any file content.

Extension over the architecture's example: a ``[[matrix]]`` block may carry a
``simulation`` table of ``SimulationSettings`` keys that replace the campaign-wide ones for
that block's runs (the paper's half-speed runs need a longer simulated time than its
normal-speed ones).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from clutch_judder.campaign import robustness as robustness_module
from clutch_judder import settings as settings_module
from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, Spec, type_name, unknown_key_reason
from clutch_judder.inputs.files import path_fault, read_toml
from clutch_judder.inputs.locate import locate_line, render_field
from clutch_judder.model.driver import SHAPES, DriverProfile
from clutch_judder.model.tyre import HOLD_MODES
from clutch_judder.model.vehicle import load_vehicle, read_vehicle_text
from clutch_judder.campaign.robustness import Distribution, Parameter, RobustnessSettings
from clutch_judder.settings import (ArchiveSettings, ExecutionSettings, ScoringSettings,
                                    SimulationSettings, Thresholds)

if TYPE_CHECKING:  # pragma: no cover
    from clutch_judder.materials.material import Material

NAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]{0,63}")
RUN_ID_SEPARATOR = "__"
REFERENCE_VEHICLE = "reference"
DEFAULT_DATABASE = "../materials"
DEFAULT_VARIANT = "base"

TOP_LEVEL_KEYS = ("campaign", "vehicle", "materials", "drivers", "variants", "matrix",
                  "simulation", "scoring", "thresholds", "execution", "robustness",
                  "archive")
CAMPAIGN_KEYS = ("name", "description")
VEHICLE_KEYS = ("file", "overrides")
MATERIALS_KEYS = ("database",)
MATRIX_KEYS = ("materials", "drivers", "variants", "simulation")
ROBUSTNESS_KEYS = ("samples", "seed", "method", "confidence", "metric", "threshold",
                   "p_max", "parameters")
DISTRIBUTION_KEYS = ("dist", "mean", "sd", "low", "high")
DEFAULT_METRIC = "amplitude_m_s2"

# Value rules of known settings fields; any other number only has to be finite.
POSITIVE_FIELDS = frozenset({"pedal_release_s", "throttle_ramp_s", "duration_s",
                             "output_rate_hz", "rtol", "atol", "max_amplitude_m_s2",
                             "max_peak_amplitude_m_s2", "run_timeout_s", "hill_hold_ramp_s"})
NON_NEGATIVE_FIELDS = frozenset({"start_s", "throttle_start_s", "dwell_s", "judder_floor_m_s2",
                                 "rest_s", "hill_hold_release_s"})
UNIT_INTERVAL_FIELDS = frozenset({"throttle", "dwell_travel"})
DWELL_ONLY_FIELDS = ("dwell_s", "dwell_travel")
TABLE_ONLY_FIELDS = ("table_time_s", "table_travel")
# Text settings naming one of a fixed set: field -> the constant of settings.py holding it.
CHOICE_FIELDS = {"solver": "SOLVERS", "timeseries": "TIMESERIES_KEEP"}
# Upper (and lower) bounds of known fields, each a ``settings`` function giving the reason a
# value is out of its bound (settings.py "bounds before work" states each limit and why).
BOUNDED_FIELDS = {
    "duration_s": settings_module.duration_reason,
    "start_s": settings_module.duration_reason,
    "throttle_start_s": settings_module.duration_reason,
    "dwell_s": settings_module.duration_reason,
    "pedal_release_s": settings_module.transition_reason,
    "throttle_ramp_s": settings_module.transition_reason,
    "output_rate_hz": settings_module.output_rate_reason,
}

Field = tuple  # dotted field as parts: str keys, int array indices
LAUNCH_PREFIX = "L"          # row ids of a series: <run id>__L01, __L02, ...
MAX_LAUNCHES = 1000


@dataclass(frozen=True)
class LaunchSeries:
    """A driver's repeated launches (keys of a ``[drivers.<name>]`` table beside its
    ``DriverProfile`` fields): how many engagements, and the rest before each next one [s].

    One series is one task: the launches run in order, the thermal nodes carried from one
    to the next and cooled over each rest (``physics.thermal.after_rest``); the mechanical
    state restarts from the driver's initial state every launch (vehicle at rest, pedal
    pressed: a hill start or a queue), a modelling choice recorded in the README.
    """

    launches: int = 1
    rest_s: float = 0.0


@dataclass(frozen=True)
class RunSpec:
    """One engagement to simulate: everything a worker needs, small and picklable.

    Self-contained: a worker on another machine reads no file. ``vehicle_source`` is
    ``"reference"`` or the absolute path of the vehicle file, kept only to name it in errors
    and provenance; ``vehicle_text`` is that file's text, which the worker loads
    (``load_vehicle_text``); ``vehicle_overrides`` are (dotted key, value) pairs: the
    campaign's, then the variant's.
    """

    run_id: str
    campaign: str
    material: Material
    driver: DriverProfile
    variant: str
    vehicle_source: str
    vehicle_text: str
    vehicle_overrides: tuple[tuple[str, Any], ...]
    simulation: SimulationSettings
    scoring: ScoringSettings
    thresholds: Thresholds
    sample: tuple[tuple[str, float], ...] = ()
    series: LaunchSeries = LaunchSeries()


def launch_row_ids(spec: RunSpec) -> list[str]:
    """The result rows a spec makes: its run id, or one ``<run id>__L01`` .. per launch."""
    n = spec.series.launches
    if n == 1:
        return [spec.run_id]
    width = max(2, len(str(n)))
    return [f"{spec.run_id}{RUN_ID_SEPARATOR}{LAUNCH_PREFIX}{k:0{width}d}"
            for k in range(1, n + 1)]


def planned_row_ids(runs: typing.Iterable[RunSpec]) -> list[str]:
    """Every result row of ``runs``, in run order (the archive's plan)."""
    return [row for spec in runs for row in launch_row_ids(spec)]


@dataclass(frozen=True)
class Campaign:
    """A loaded, validated campaign file and its expanded runs.

    ``sha256`` is the digest of the file's bytes, ``toml_text`` its text (for provenance).
    ``vehicle_text`` is the vehicle file's text (what the runs carry to their workers).
    ``variants`` holds each variant's own overrides (without the campaign-wide ones).
    ``materials`` are the distinct materials the runs use, sorted by id.
    ``execution`` holds how runs are executed (the run wall-time limit), not what they compute.
    ``robustness`` is the ``[robustness]`` table or None; when given, every matrix cell is
    run once per sample (``RunSpec.sample`` holds the drawn values).
    """

    name: str
    description: str
    path: Path
    sha256: str
    toml_text: str
    vehicle_source: str
    vehicle_text: str
    vehicle_overrides: tuple[tuple[str, Any], ...]
    drivers: dict[str, DriverProfile]
    variants: dict[str, tuple[tuple[str, Any], ...]]
    simulation: SimulationSettings
    scoring: ScoringSettings
    thresholds: Thresholds
    runs: tuple[RunSpec, ...]
    materials: tuple[Material, ...]
    execution: ExecutionSettings = ExecutionSettings()
    robustness: RobustnessSettings | None = None
    archive: ArchiveSettings = ArchiveSettings()
    series: dict[str, LaunchSeries] = dataclasses.field(default_factory=dict)


@dataclass(frozen=True)
class _Block:
    """One ``[[matrix]]`` block, validated but not yet expanded."""

    index: int
    patterns: tuple[str, ...]
    drivers: tuple[str, ...]
    variants: tuple[str, ...]
    simulation: SimulationSettings


# --------------------------------------------------------------------------- errors

def _check_keys(ctx: Document, table: Any, where: Field, allowed: typing.Iterable[str],
                required: typing.Iterable[str] = ()) -> dict:
    """Require ``table`` to be a table holding only ``allowed`` keys and all ``required``."""
    required = tuple(required)
    return ctx.keys(table, where, [Spec(key, required=key in required) for key in allowed])


# --------------------------------------------------------------------------- values

def _name(ctx: Document, value: Any, where: Field, what: str) -> str:
    """A filename-safe name: ``[a-z0-9][a-z0-9._-]{0,63}`` without the run-id separator."""
    name = ctx.text_value(value, where)
    if not NAME_PATTERN.fullmatch(name):
        raise ctx.error(where, f"{what} {name!r} must match ^{NAME_PATTERN.pattern}$")
    if RUN_ID_SEPARATOR in name:
        raise ctx.error(where, f"{what} {name!r} must not contain {RUN_ID_SEPARATOR!r} "
                               "(it separates the parts of a run id)")
    return name


def _coerce(ctx: Document, value: Any, hint: Any, where: Field) -> Any:
    """Check ``value`` against a dataclass field's type hint and convert it."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is float or _optional_float(origin, args):
        return ctx.number(value, where)
    if hint is str:
        return ctx.text_value(value, where)
    if hint is bool:
        return ctx.boolean(value, where)
    if hint is int:
        return ctx.integer(value, where)
    if origin is tuple:
        ctx.array(value, where)
        variadic = len(args) == 2 and args[1] is Ellipsis
        if not variadic and len(value) != len(args):
            raise ctx.error(where, f"must be an array of {len(args)} values, got {len(value)}")
        item_hints = [args[0]] * len(value) if variadic else list(args)
        return tuple(_coerce(ctx, item, h, where + (i,))
                     for i, (item, h) in enumerate(zip(value, item_hints)))
    return _plain_value(ctx, value, where)


def _optional_float(origin: Any, args: tuple) -> bool:
    """``float | None``: a setting that is off unless given (``Thresholds``' optional
    limits); given, it is a number like any float setting."""
    return origin in (typing.Union, types.UnionType) and set(args) == {float, type(None)}


def _plain_value(ctx: Document, value: Any, where: Field) -> Any:
    """A scalar or array of scalars, arrays as tuples (hashable, picklable)."""
    if isinstance(value, list):
        return tuple(_plain_value(ctx, item, where + (i,)) for i, item in enumerate(value))
    if isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        ctx.number(value, where)
        return value
    raise ctx.error(where, f"must be a number, string, boolean or array, got {type_name(value)}")


def _check_range(ctx: Document, name: str, value: Any, where: Field) -> None:
    """Apply the value rules of the known settings fields."""
    if not isinstance(value, float):
        return
    if name in POSITIVE_FIELDS and value <= 0:
        raise ctx.error(where, f"must be positive, got {value:g}")
    if name in NON_NEGATIVE_FIELDS and value < 0:
        raise ctx.error(where, f"must not be negative, got {value:g}")
    if name in UNIT_INTERVAL_FIELDS and not 0.0 <= value <= 1.0:
        raise ctx.error(where, f"must lie in [0, 1], got {value:g}")
    reason = BOUNDED_FIELDS[name](value) if name in BOUNDED_FIELDS else None
    if reason is not None:
        raise ctx.error(where, reason)


def _dataclass_kwargs(ctx: Document, cls: type, table: Any, where: Field,
                      exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    """Validate ``table`` against the fields of ``cls`` (new fields are picked up)."""
    hints = typing.get_type_hints(cls)
    allowed = [f.name for f in dataclasses.fields(cls) if f.name not in exclude]
    _check_keys(ctx, table, where, allowed)
    kwargs = {}
    for key, value in table.items():
        kwargs[key] = _coerce(ctx, value, hints[key], where + (key,))
        _check_range(ctx, key, kwargs[key], where + (key,))
        _check_choice(ctx, key, kwargs[key], where + (key,))
    return kwargs


def _choices(name: str) -> tuple[str, ...]:
    """The allowed values of a text setting, declared beside the code that uses it
    (empty while that code declares none: the dataclass then checks the value itself)."""
    return tuple(getattr(settings_module, CHOICE_FIELDS[name], ()))


def _check_choice(ctx: Document, name: str, value: Any, where: Field) -> None:
    """A setting that names one of a fixed set (``solver = "fast"``) must name one of it."""
    if name not in CHOICE_FIELDS:
        return
    choices = _choices(name)
    if choices and value not in choices:
        raise ctx.error(where, unknown_key_reason(value, choices, name, "choose one of"))


def _build(ctx: Document, make: typing.Callable[..., Any], kwargs: dict, where: Field) -> Any:
    """``make(**kwargs)``; a value the dataclass itself rejects names its field."""
    try:
        return make(**kwargs)
    except (ValueError, TypeError) as exc:
        culprit = next((k for k in sorted(kwargs, key=len, reverse=True) if k in str(exc)), None)
        raise ctx.error(where + ((culprit,) if culprit else ()), str(exc)) from None


# --------------------------------------------------------------------------- reading

# --------------------------------------------------------------------------- sections

def _parse_header(ctx: Document, doc: dict) -> tuple[str, str]:
    if "campaign" not in doc:
        raise ctx.error((), "missing required table [campaign]")
    table = _check_keys(ctx, doc["campaign"], ("campaign",), CAMPAIGN_KEYS, ("name",))
    name = _name(ctx, table["name"], ("campaign", "name"), "campaign name")
    description = ctx.text_value(table.get("description", ""), ("campaign", "description"))
    return name, description


def _flatten_overrides(ctx: Document, table: Any, where: Field, prefix: str = ""
                       ) -> list[tuple[str, Any]]:
    """Overrides as (dotted key, value); unquoted dotted keys (nested tables) are joined."""
    if not isinstance(table, dict):
        raise ctx.error(where, f"must be a table of overrides, got {type_name(table)}")
    items: list[tuple[str, Any]] = []
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if not key or any(not part for part in dotted.split(".")):
            raise ctx.error(where + (key,), "override keys must be dotted names like "
                                            "'driveline.gear_ratio'")
        if isinstance(value, dict):
            items += _flatten_overrides(ctx, value, where + (key,), dotted + ".")
        else:
            items.append((dotted, _plain_value(ctx, value, where + (key,))))
    return items


def _parse_vehicle(ctx: Document, doc: dict) -> tuple[str, tuple[tuple[str, Any], ...]]:
    """(vehicle source, campaign-wide overrides); a path is resolved against the file."""
    table = _check_keys(ctx, doc.get("vehicle", {}), ("vehicle",), VEHICLE_KEYS)
    source = ctx.text_value(table.get("file", REFERENCE_VEHICLE), ("vehicle", "file"))
    if source != REFERENCE_VEHICLE:
        if not source or "\x00" in source:
            raise ctx.error(("vehicle", "file"), "must be 'reference' or a path")
        fault = path_fault(Path(ctx.source).parent / source)
        if fault is not None:
            raise ctx.error(("vehicle", "file"), f"vehicle file {source!r}: {fault}")
        resolved = (Path(ctx.source).parent / source).resolve()
        if not resolved.is_file():
            raise ctx.error(("vehicle", "file"), f"vehicle file {source!r} not found "
                                                 f"(looked for {resolved})")
        source = str(resolved)
    overrides = _flatten_overrides(ctx, table.get("overrides", {}), ("vehicle", "overrides"))
    return source, tuple(overrides)


def _parse_variants(ctx: Document, doc: dict) -> dict[str, tuple[tuple[str, Any], ...]]:
    """Variant name -> its vehicle overrides; ``{"base": ()}`` when there is no axis."""
    if "variants" not in doc:
        return {DEFAULT_VARIANT: ()}
    table = doc["variants"]
    if not isinstance(table, dict):
        raise ctx.error(("variants",), f"must be a table of variants, got {type_name(table)}")
    if not table:
        raise ctx.error(("variants",), "no variants defined; define one or leave out [variants]")
    variants = {}
    for name, overrides in table.items():
        _name(ctx, name, ("variants", name), "variant name")
        variants[name] = tuple(_flatten_overrides(ctx, overrides, ("variants", name)))
    return variants


def _check_driver_rules(ctx: Document, kwargs: dict, where: Field) -> None:
    """Rules between a driver's fields that the field types cannot express."""
    shape = kwargs.get("shape", DriverProfile.shape)
    if shape not in SHAPES:
        raise ctx.error(where + ("shape",), f"unknown pedal shape {shape!r}; "
                                            f"known shapes: {', '.join(SHAPES)}")
    for key in DWELL_ONLY_FIELDS if shape != "dwell" else ():
        if key in kwargs:
            raise ctx.error(where + (key,), f"only used with shape = 'dwell', not {shape!r}")
    for key in TABLE_ONLY_FIELDS if shape != "table" else ():
        if key in kwargs:
            raise ctx.error(where + (key,), f"only used with shape = 'table', not {shape!r}")
    if shape == "dwell" and kwargs.get("dwell_s", 0.0) <= 0.0:
        raise ctx.error(where + ("dwell_s",), "a 'dwell' driver needs a positive dwell_s")
    if shape == "table":
        _check_table_profile(ctx, kwargs, where)
    if "throttle_table_time_s" in kwargs or "throttle_table_value" in kwargs:
        _check_throttle_table(ctx, kwargs, where)
    hold = kwargs.get("hill_hold", DriverProfile.hill_hold)
    if hold not in HOLD_MODES:
        raise ctx.error(where + ("hill_hold",), unknown_key_reason(hold, HOLD_MODES, "hill_hold",
                                                                   "choose one of"))
    if "hill_hold_release_s" in kwargs and hold != "schedule":
        raise ctx.error(where + ("hill_hold_release_s",),
                        f"only used with hill_hold = 'schedule', not {hold!r}")


def _check_table_profile(ctx: Document, kwargs: dict, where: Field) -> None:
    _check_knot_table(ctx, kwargs, where, ("table_time_s", "table_travel"),
                      ("a 'table' driver", "pedal travel"))


def _check_throttle_table(ctx: Document, kwargs: dict, where: Field) -> None:
    """The throttle table's rules: those of the pedal table (``_check_table_profile``)."""
    _check_knot_table(ctx, kwargs, where, ("throttle_table_time_s", "throttle_table_value"),
                      ("a throttle table", "throttle"))


def _check_knot_table(ctx: Document, kwargs: dict, where: Field, keys: tuple[str, str],
                      names: tuple[str, str]) -> None:
    """A driver's table (``keys``: its times [s], its values [-]): two or more points, one
    value a time, times from >= 0 s strictly increasing, values in [0, 1]; ``names``: what
    the table and its values are called in the errors."""
    (time_key, value_key), (table, quantity) = keys, names
    times, values = kwargs.get(time_key, ()), kwargs.get(value_key, ())
    if len(times) < 2:
        raise ctx.error(where + (time_key,), f"{table} needs at least two points")
    if len(values) != len(times):
        raise ctx.error(where + (value_key,), f"has {len(values)} values for "
                                              f"{len(times)} times in {time_key}")
    if times[0] < 0 or any(b <= a for a, b in zip(times, times[1:])):
        raise ctx.error(where + (time_key,), "times must start at >= 0 s and increase "
                                             "strictly")
    if any(not 0.0 <= x <= 1.0 for x in values):
        raise ctx.error(where + (value_key,), f"{quantity} must lie in [0, 1]")


SERIES_KEYS = tuple(f.name for f in dataclasses.fields(LaunchSeries))


def _parse_driver(ctx: Document, name: str, table: Any) -> DriverProfile:
    where = ("drivers", name)
    _name(ctx, name, where, "driver name")
    profile_keys = [f.name for f in dataclasses.fields(DriverProfile) if f.name != "name"]
    _check_keys(ctx, table, where, profile_keys + list(SERIES_KEYS))
    kwargs = _dataclass_kwargs(ctx, DriverProfile,
                               {k: v for k, v in table.items() if k not in SERIES_KEYS},
                               where, exclude=("name",))
    _check_driver_rules(ctx, kwargs, where)
    return _build(ctx, functools.partial(DriverProfile, name=name), kwargs, where)


def _parse_series(ctx: Document, name: str, table: dict) -> LaunchSeries:
    """The ``launches`` / ``rest_s`` of a driver table (defaults: one launch, no rest)."""
    where = ("drivers", name)
    kwargs = _dataclass_kwargs(ctx, LaunchSeries,
                               {k: v for k, v in table.items() if k in SERIES_KEYS}, where)
    launches = kwargs.get("launches", 1)
    if not 1 <= launches <= MAX_LAUNCHES:
        raise ctx.error(where + ("launches",), f"must be a whole number in [1, {MAX_LAUNCHES}]"
                                               f", got {launches}")
    if "rest_s" in kwargs and launches == 1:
        raise ctx.error(where + ("rest_s",), "only used with launches > 1")
    return LaunchSeries(**kwargs)


def _parse_drivers(ctx: Document, doc: dict) -> dict[str, DriverProfile]:
    table = doc.get("drivers")
    if table is None:
        raise ctx.error((), "missing required table [drivers]")
    if not isinstance(table, dict):
        raise ctx.error(("drivers",), f"must be a table of drivers, got {type_name(table)}")
    if not table:
        raise ctx.error(("drivers",), "no drivers defined")
    return {name: _parse_driver(ctx, name, value) for name, value in table.items()}


def _parse_all_series(ctx: Document, doc: dict) -> dict[str, LaunchSeries]:
    """Each driver's launch series (drivers already checked by ``_parse_drivers``)."""
    return {name: _parse_series(ctx, name, table) for name, table in doc["drivers"].items()}


def _parse_simulation(ctx: Document, table: Any, where: Field,
                      base: SimulationSettings) -> SimulationSettings:
    kwargs = _dataclass_kwargs(ctx, SimulationSettings, table, where)
    settings = _build(ctx, functools.partial(dataclasses.replace, base), kwargs, where)
    if settings.rtol >= 1.0:
        raise ctx.error(where + ("rtol",), f"must be below 1, got {settings.rtol:g}")
    too_many = settings_module.samples_reason(settings.duration_s, settings.output_rate_hz)
    if too_many is not None:
        key = "duration_s" if "duration_s" in kwargs and "output_rate_hz" not in kwargs \
            else "output_rate_hz"
        raise ctx.error(where + (key,), too_many)
    return settings


def _parse_scoring(ctx: Document, doc: dict) -> ScoringSettings:
    kwargs = _dataclass_kwargs(ctx, ScoringSettings, doc.get("scoring", {}), ("scoring",))
    for key, value in kwargs.items():
        if isinstance(value, str) and not value:
            raise ctx.error(("scoring", key), "must not be empty")
    return _build(ctx, ScoringSettings, kwargs, ("scoring",))


def _check_band(ctx: Document, scoring: ScoringSettings, simulation: SimulationSettings,
                where: Field) -> None:
    """The judder band must be ordered and resolvable at the output rate (no aliasing)."""
    low_hz, high_hz = scoring.band_hz
    nyquist_hz = simulation.output_rate_hz / 2.0
    if low_hz <= 0.0 or low_hz >= high_hz:
        raise ctx.error(("scoring", "band_hz"), f"need 0 < low < high, got [{low_hz:g}, "
                                                f"{high_hz:g}] Hz")
    if high_hz >= nyquist_hz:
        raise ctx.error(where + ("output_rate_hz",),
                        f"{simulation.output_rate_hz:g} Hz does not exceed 2 x the judder "
                        f"band's upper edge ({high_hz:g} Hz): the band would alias; "
                        "band_hz must lie in (0, output_rate_hz/2)")


def _parse_thresholds(ctx: Document, doc: dict) -> Thresholds:
    kwargs = _dataclass_kwargs(ctx, Thresholds, doc.get("thresholds", {}), ("thresholds",))
    thresholds = _build(ctx, Thresholds, kwargs, ("thresholds",))
    ratio = getattr(thresholds, "min_damping_ratio", None)
    if ratio is not None and not -1.0 < ratio < 1.0:
        raise ctx.error(("thresholds", "min_damping_ratio"),
                        f"must lie in (-1, 1): a ratio of {ratio:g} admits no judder mode")
    _check_min_max_pairs(ctx, thresholds)
    return thresholds


def _parse_execution(ctx: Document, doc: dict) -> ExecutionSettings:
    """``[execution]``: the run wall-time limit [s] (see ``settings.ExecutionSettings``)."""
    table = doc.get("execution", {})
    return ExecutionSettings(**_dataclass_kwargs(ctx, ExecutionSettings, table, ("execution",)))


def _parse_archive(ctx: Document, doc: dict) -> ArchiveSettings:
    """``[archive]``: which runs keep time histories (see ``settings.ArchiveSettings``)."""
    kwargs = _dataclass_kwargs(ctx, ArchiveSettings, doc.get("archive", {}), ("archive",))
    return _build(ctx, ArchiveSettings, kwargs, ("archive",))


def _check_min_max_pairs(ctx: Document, thresholds: Thresholds) -> None:
    """Any ``min_X`` must not exceed its ``max_X`` (the limits would contradict)."""
    values = dataclasses.asdict(thresholds)
    for key, low in values.items():
        high = values.get("max_" + key[4:]) if key.startswith("min_") else None
        if isinstance(low, float) and isinstance(high, float) and low > high:
            raise ctx.error(("thresholds", key), f"{low:g} exceeds max_{key[4:]} = {high:g}")


def _name_list(ctx: Document, value: Any, where: Field, known: dict, what: str
               ) -> tuple[str, ...]:
    """A non-empty array of names, each defined in ``known``."""
    if not isinstance(value, list) or not value:
        raise ctx.error(where, f"must be a non-empty array of {what} names")
    for i, item in enumerate(value):
        name = ctx.text_value(item, where + (i,))
        if name not in known:
            raise ctx.error(where, unknown_key_reason(name, sorted(known), what, f"defined {what}s"))
    return tuple(dict.fromkeys(value))


def _parse_block(ctx: Document, index: int, table: Any, drivers: dict, variants: dict,
                 simulation: SimulationSettings) -> _Block:
    where = ("matrix", index)
    _check_keys(ctx, table, where, MATRIX_KEYS, ("materials", "drivers"))
    patterns = table["materials"]
    if not isinstance(patterns, list) or not patterns:
        raise ctx.error(where + ("materials",), "must be a non-empty array of material ids, "
                                                "globs or \"all\"")
    for i, pattern in enumerate(patterns):
        if not ctx.text_value(pattern, where + ("materials", i)):
            raise ctx.error(where + ("materials", i), "empty material pattern")
    block_drivers = _name_list(ctx, table["drivers"], where + ("drivers",), drivers, "driver")
    block_variants = _name_list(ctx, table.get("variants", sorted(variants)),
                                where + ("variants",), variants, "variant")
    block_simulation = _parse_simulation(ctx, table.get("simulation", {}),
                                         where + ("simulation",), simulation)
    return _Block(index, tuple(patterns), block_drivers, block_variants, block_simulation)


def _parse_matrix(ctx: Document, doc: dict, drivers: dict, variants: dict,
                  simulation: SimulationSettings) -> list[_Block]:
    blocks = doc.get("matrix")
    if blocks is None:
        raise ctx.error((), "no [[matrix]] blocks: the campaign has zero runs")
    if not isinstance(blocks, list):
        raise ctx.error(("matrix",), "must be [[matrix]] blocks (an array of tables), "
                                     f"got {type_name(blocks)}")
    if not blocks:
        raise ctx.error(("matrix",), "no [[matrix]] blocks: the campaign has zero runs")
    return [_parse_block(ctx, i, block, drivers, variants, simulation)
            for i, block in enumerate(blocks)]


def _check_durations(ctx: Document, blocks: list[_Block], drivers: dict,
                     simulation_in_file: dict) -> None:
    """Every run must simulate past the end of its driver's pedal release."""
    for block in blocks:
        latest = max((drivers[name] for name in block.drivers), key=lambda d: d.release_end_s)
        if block.simulation.duration_s < latest.release_end_s:
            where = (("matrix", block.index, "simulation", "duration_s")
                     if "duration_s" in simulation_in_file.get(block.index, {})
                     else ("simulation", "duration_s"))
            raise ctx.error(where, f"{block.simulation.duration_s:g} s ends before driver "
                                   f"{latest.name!r} releases the pedal at "
                                   f"{latest.release_end_s:g} s (matrix[{block.index}])")


# --------------------------------------------------------------------------- vehicle

def _validate_vehicle(ctx: Document, source: str, base: tuple, variants: dict) -> None:
    """Load the vehicle with the campaign's overrides, then with each variant's on top."""
    checks = [(("vehicle", "overrides") if base else ("vehicle",), base, base)]
    checks += [(("variants", name), base + own, own) for name, own in variants.items() if own]
    for where, overrides, own in checks:
        try:
            load_vehicle(source, dict(overrides) or None)
        except InputError as exc:
            culprit = _override_key(exc.field, own)
            detail = f"{exc.field}: {exc.reason}" if exc.field else exc.reason
            at = f"{source}:{exc.line}" if exc.line is not None else source
            raise ctx.error(where + culprit, f"vehicle {at}: {detail}") from None
        except (ValueError, TypeError, KeyError, OSError) as exc:
            raise ctx.error(where, f"vehicle {source!r}: {exc}") from None


def _read_vehicle_text(ctx: Document, source: str) -> str:
    """The vehicle file's text, which every run carries to its worker."""
    try:
        return read_vehicle_text(source)
    except InputError as exc:
        raise ctx.error(("vehicle", "file"), f"vehicle {source}: {exc.reason}") from None


def _override_key(field: str | None, overrides: tuple) -> tuple[str, ...]:
    """The override key a vehicle-loader error names, as a one-part field, if any."""
    for key, _ in overrides:
        if field and (field == key or field.endswith("." + key)):
            return (key,)
    return ()


# --------------------------------------------------------------------------- materials

def _database_dir(ctx: Document, doc: dict, database_dir: str | Path | None) -> Path:
    table = _check_keys(ctx, doc.get("materials", {}), ("materials",), MATERIALS_KEYS)
    if database_dir is not None:
        directory = Path(database_dir)
    else:
        relative = ctx.text_value(table.get("database", DEFAULT_DATABASE),
                           ("materials", "database"))
        if not relative or "\x00" in relative:
            raise ctx.error(("materials", "database"), "must be a directory path")
        directory = Path(ctx.source).parent / relative
    fault = path_fault(directory)
    if fault is not None:
        raise ctx.error(("materials", "database"), f"material database {directory}: {fault}")
    if not directory.is_dir():
        raise ctx.error(("materials", "database"), f"material database {directory} is not a "
                                                   "directory")
    return directory


def campaign_database_dir(path: str | Path) -> Path:
    """The material database directory a campaign file names (``[materials] database``,
    resolved against the file), read and checked like the whole file would be there."""
    path = Path(path)
    _data, text, doc = read_toml(path)
    ctx = Document(path, text)
    _check_keys(ctx, doc, (), TOP_LEVEL_KEYS)
    return _database_dir(ctx, doc, None)


def _resolve_block_materials(ctx: Document, block: _Block, database: dict) -> list:
    """The block's materials sorted by id (the materials module resolves ids and globs)."""
    from clutch_judder.materials.database import resolve_materials

    where = ("matrix", block.index, "materials")
    try:
        found = resolve_materials(list(block.patterns), database, Path(ctx.source), render_field(where))
    except InputError as exc:
        if exc.source != str(ctx.source):  # a selected material's own file is bad
            raise
        line = exc.line if exc.line is not None else locate_line(ctx.text, where)
        raise InputError(exc.source, exc.field, exc.reason, line=line) from None
    for material in found:
        if RUN_ID_SEPARATOR in material.id:
            raise ctx.error(where, f"material id {material.id!r} contains "
                                   f"{RUN_ID_SEPARATOR!r}, which separates run-id parts")
    return sorted({m.id: m for m in found}.values(), key=lambda m: m.id)


# --------------------------------------------------------------------------- robustness

def _parse_robustness(ctx: Document, doc: dict, thresholds: Thresholds
                      ) -> RobustnessSettings | None:
    """``[robustness]``: sample count, seed, method, confidence, metric and its threshold
    (default ``[thresholds] max_<metric>``), and the parameter distributions."""
    if "robustness" not in doc:
        return None
    where = ("robustness",)
    table = _check_keys(ctx, doc["robustness"], where, ROBUSTNESS_KEYS,
                        ("samples", "seed", "parameters"))
    samples = ctx.integer(table["samples"], where + ("samples",))
    if samples < 1:
        raise ctx.error(where + ("samples",), f"must be at least 1, got {samples}")
    seed = ctx.integer(table["seed"], where + ("seed",))
    if seed < 0:
        raise ctx.error(where + ("seed",), f"must not be negative, got {seed}")
    method = ctx.text_value(table.get("method", "sobol"), where + ("method",))
    if method not in robustness_module.METHODS:
        raise ctx.error(where + ("method",), unknown_key_reason(
            method, robustness_module.METHODS, "sampling method", "choose one of"))
    confidence = ctx.number(table.get("confidence", 0.9), where + ("confidence",))
    if not 0.0 < confidence < 1.0:
        raise ctx.error(where + ("confidence",), f"must lie in (0, 1), got {confidence:g}")
    metric = ctx.text_value(table.get("metric", DEFAULT_METRIC), where + ("metric",))
    threshold = _robustness_threshold(ctx, table, metric, thresholds)
    parameters = _parse_parameters(ctx, table["parameters"], where + ("parameters",))
    p_max = None
    if "p_max" in table:
        p_max = ctx.number(table["p_max"], where + ("p_max",))
        if not 0.0 < p_max < 1.0:
            raise ctx.error(where + ("p_max",), f"must lie in (0, 1), got {p_max:g}")
    return RobustnessSettings(samples, seed, method, confidence, metric, threshold,
                              tuple(parameters), p_max)


def _robustness_threshold(ctx: Document, table: dict, metric: str,
                          thresholds: Thresholds) -> float:
    """The explicit ``threshold``, else the campaign's ``max_<metric>`` limit."""
    if "threshold" in table:
        return ctx.number(table["threshold"], ("robustness", "threshold"))
    limit = getattr(thresholds, "max_" + metric, None)
    if not isinstance(limit, float):
        raise ctx.error(("robustness", "metric"), f"[thresholds] has no max_{metric}; "
                                                  "give robustness.threshold")
    return limit


def _parameter_tables(ctx: Document, table: Any, where: Field, prefix: str = ""
                      ) -> list[tuple[str, dict]]:
    """(dotted path, distribution table); unquoted dotted keys (nested tables) are joined."""
    if not isinstance(table, dict):
        raise ctx.error(where, f"must be a table of distributions, got {type_name(table)}")
    found: list[tuple[str, dict]] = []
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and "dist" not in value and value:
            found += _parameter_tables(ctx, value, where, path + ".")
        else:
            found.append((path, value))
    return found


def _parse_parameters(ctx: Document, table: Any, where: Field) -> list[Parameter]:
    """Each parameter's path checked by kind and its distribution by ``distribution_problem``."""
    found = _parameter_tables(ctx, table, where)
    if not found:
        raise ctx.error(where, "no parameters to sample")
    parameters = []
    for path, value in found:
        at = where + (path,)
        _check_parameter_path(ctx, path, at)
        spec = _check_keys(ctx, value, at, DISTRIBUTION_KEYS, ("dist",))
        numbers = {k: ctx.number(v, at + (k,)) for k, v in spec.items() if k != "dist"}
        dist = Distribution(ctx.text_value(spec["dist"], at + ("dist",)), **numbers)
        problem = robustness_module.distribution_problem(dist)
        if problem:
            raise ctx.error(at + (problem[0],), problem[1])
        parameters.append(Parameter(path, dist))
    return parameters


def _check_parameter_path(ctx: Document, path: str, where: Field) -> None:
    """``driver.<number field>``, ``vehicle.<override key>`` or ``material.mu_scale``."""
    kind, _, rest = path.partition(".")
    hints = typing.get_type_hints(DriverProfile)
    drivers = sorted(k for k, hint in hints.items() if hint is float)
    if kind == "driver" and rest not in drivers:
        raise ctx.error(where, unknown_key_reason(rest, drivers, "driver parameter",
                                                  "sampled driver parameters"))
    if kind == "material" and path not in robustness_module.MATERIAL_PARAMETERS:
        raise ctx.error(where, f"unknown material parameter {rest!r}; known: "
                               + ", ".join(robustness_module.MATERIAL_PARAMETERS))
    if kind not in ("driver", "material", "vehicle") or not rest:
        raise ctx.error(where, "a parameter path starts with one of "
                               + ", ".join(robustness_module.PARAMETER_PREFIXES)
                               + f" and names a field, got {path!r}")


def _check_drawn(ctx: Document, settings: RobustnessSettings, values, vehicle_source: str,
                 base_overrides: tuple) -> None:
    """Every drawn value must be one its field accepts (checked at each column's extremes,
    the other parameters at their centres); a vehicle key first on its own, at its centre."""
    centre = {p.path: p.distribution.centre() for p in settings.parameters}
    for param in settings.parameters:
        if param.path.startswith("vehicle."):
            reason = _vehicle_reason(vehicle_source, base_overrides,
                                     {param.path: centre[param.path]})
            if reason:
                raise ctx.error(("robustness", "parameters", param.path), reason)
    for j, param in enumerate(settings.parameters):
        where = ("robustness", "parameters", param.path)
        for drawn in (float(values[:, j].min()), float(values[:, j].max())):
            reason = _drawn_reason(param.path, drawn, vehicle_source,
                                   base_overrides, {**centre, param.path: drawn})
            if reason:
                raise ctx.error(where, f"draws {drawn:g}, which {reason}; bound the "
                                       "distribution with low/high")


def _drawn_reason(path: str, value: float, vehicle_source: str, base_overrides: tuple,
                  point: dict[str, float]) -> str | None:
    """Why one drawn value is not acceptable, or None."""
    kind, _, name = path.partition(".")
    if kind == "material":
        return None if value > 0.0 else "is not a positive scale"
    if kind == "driver":
        try:
            _check_range(Document(None, None), name, value, ())
        except InputError as exc:
            return exc.reason
        return None
    return _vehicle_reason(vehicle_source, base_overrides, point)


def _vehicle_reason(vehicle_source: str, base_overrides: tuple,
                    point: dict[str, float]) -> str | None:
    """Why the vehicle refuses the ``vehicle.*`` values of ``point`` on top of the
    campaign's overrides, or None."""
    overrides = dict(base_overrides)
    overrides.update({p[len("vehicle."):]: v for p, v in point.items() if p.startswith("vehicle.")})
    try:
        load_vehicle(vehicle_source, overrides)
    except InputError as exc:
        return f"the vehicle rejects it ({exc.field}: {exc.reason})" if exc.field else exc.reason
    except (ValueError, TypeError, KeyError) as exc:
        return f"the vehicle rejects it ({exc})"
    return None


def _sampled_runs(ctx: Document, runs: tuple[RunSpec, ...], settings: RobustnessSettings,
                  vehicle_source: str) -> tuple[RunSpec, ...]:
    """Every matrix run once per sample (the same draws in every cell), ids ``<id>__s0001``."""
    values = robustness_module.draw(settings)
    base = runs[0].vehicle_overrides if runs else ()
    _check_drawn(ctx, settings, values, vehicle_source, base)
    sampled = []
    for run in runs:
        for i, row in enumerate(values):
            point = tuple((p.path, float(v)) for p, v in zip(settings.parameters, row))
            label = robustness_module.sample_label(i, settings.samples)
            sampled.append(_apply_sample(ctx, run, point, label))
    return tuple(sampled)


def _apply_sample(ctx: Document, run: RunSpec, point: tuple[tuple[str, float], ...],
                  label: str) -> RunSpec:
    """``run`` with one sample's values applied to its driver, vehicle and material."""
    values = dict(point)
    driver_values = {p[len("driver."):]: v for p, v in values.items() if p.startswith("driver.")}
    vehicle = tuple((p[len("vehicle."):], v) for p, v in point if p.startswith("vehicle."))
    try:
        driver = dataclasses.replace(run.driver, **driver_values)
    except (ValueError, TypeError) as exc:
        raise ctx.error(("robustness", "parameters"), f"sample {label}: {exc}") from None
    if driver.release_end_s > run.simulation.duration_s:
        raise ctx.error(("robustness", "parameters"),
                        f"sample {label}: driver {driver.name!r} releases the pedal at "
                        f"{driver.release_end_s:g} s, after the simulated "
                        f"{run.simulation.duration_s:g} s; bound the distribution")
    material = run.material
    scale = values.get("material.mu_scale")
    if scale is not None:
        material = material.scaled_mu(scale)
    overrides = tuple(dict(run.vehicle_overrides + vehicle).items())
    return dataclasses.replace(run, run_id=f"{run.run_id}{RUN_ID_SEPARATOR}{label}",
                               driver=driver, material=material, vehicle_overrides=overrides,
                               sample=point)


def samples_frame(campaign: Campaign) -> pd.DataFrame:
    """One row per sampled run: run_id, sample label, then each parameter's drawn value."""
    names = [p.path for p in campaign.robustness.parameters] if campaign.robustness else []
    rows = [{"run_id": r.run_id, "sample": r.run_id.rsplit(RUN_ID_SEPARATOR, 1)[-1],
             **dict(r.sample)} for r in campaign.runs if r.sample]
    return pd.DataFrame(rows, columns=["run_id", "sample", *names])


# --------------------------------------------------------------------------- expansion

def run_id(material_id: str, driver_name: str, variant: str) -> str:
    """``<material>__<driver>__<variant>``."""
    return RUN_ID_SEPARATOR.join((material_id, driver_name, variant))


def _expand(name: str, blocks: list[_Block], materials: dict[int, list], drivers: dict,
            variants: dict, vehicle: tuple[str, str], base_overrides: tuple,
            scoring: ScoringSettings, thresholds: Thresholds,
            series: dict[str, LaunchSeries]) -> tuple[RunSpec, ...]:
    """Runs in block order, then material id, driver name, variant name; no duplicates.

    ``vehicle`` is (source, text) of the vehicle file.
    """
    runs: dict[str, RunSpec] = {}
    for block in blocks:
        for material in materials[block.index]:
            for driver_name in sorted(block.drivers):
                for variant in sorted(block.variants):
                    rid = run_id(material.id, driver_name, variant)
                    if rid in runs:
                        continue
                    overrides = tuple(dict(base_overrides + variants[variant]).items())
                    runs[rid] = RunSpec(rid, name, material, drivers[driver_name], variant,
                                        *vehicle, overrides, block.simulation,
                                        scoring, thresholds, series=series[driver_name])
    return tuple(runs.values())


def load_campaign(path: str | Path, database_dir: str | Path | None = None,
                  allow_large: bool = False) -> Campaign:
    """Load, validate and expand a campaign file.

    ``database_dir`` replaces the file's ``[materials] database`` (default ``../materials``
    relative to the campaign file). Raises ``InputError`` (and nothing else) for any fault
    in the file, naming the file, the dotted field, the line where known, and the reason.
    A campaign of more than ``settings.MAX_CAMPAIGN_ROWS`` result rows is refused (before
    its runs are expanded) unless ``allow_large``; every row id is checked against
    ``settings.MAX_RUN_ID_CHARS`` here, so ``run --dry-run`` refuses what ``run`` would.
    """
    path = Path(path)
    data, text, doc = read_toml(path)
    ctx = Document(path, text)
    _check_keys(ctx, doc, (), TOP_LEVEL_KEYS)
    name, description = _parse_header(ctx, doc)
    vehicle_source, base_overrides = _parse_vehicle(ctx, doc)
    drivers = _parse_drivers(ctx, doc)
    series = _parse_all_series(ctx, doc)
    variants = _parse_variants(ctx, doc)
    simulation = _parse_simulation(ctx, doc.get("simulation", {}), ("simulation",),
                                   SimulationSettings())
    scoring = _parse_scoring(ctx, doc)
    thresholds = _parse_thresholds(ctx, doc)
    blocks = _parse_matrix(ctx, doc, drivers, variants, simulation)
    _check_band(ctx, scoring, simulation, ("simulation",))
    for block in blocks:
        _check_band(ctx, scoring, block.simulation, ("matrix", block.index, "simulation"))
    _check_durations(ctx, blocks, drivers, {i: b.get("simulation", {})
                                            for i, b in enumerate(doc["matrix"])})
    _validate_vehicle(ctx, vehicle_source, base_overrides, variants)
    vehicle_text = _read_vehicle_text(ctx, vehicle_source)
    execution = _parse_execution(ctx, doc)
    database = _load_database(ctx, _database_dir(ctx, doc, database_dir))
    materials = {b.index: _resolve_block_materials(ctx, b, database) for b in blocks}
    robustness = _parse_robustness(ctx, doc, thresholds)
    _check_campaign_size(ctx, blocks, materials, series, robustness, allow_large)
    runs = _expand(name, blocks, materials, drivers, variants, (vehicle_source, vehicle_text),
                   base_overrides, scoring, thresholds, series)
    if robustness is not None:
        runs = _sampled_runs(ctx, runs, robustness, vehicle_source)
    _check_run_id_lengths(ctx, runs)
    used = sorted({r.material.id: r.material for r in runs}.values(), key=lambda m: m.id)
    return Campaign(name, description, path, hashlib.sha256(data).hexdigest(), text,
                    vehicle_source, vehicle_text, base_overrides, drivers, variants,
                    simulation, scoring, thresholds, runs, tuple(used), execution, robustness,
                    _parse_archive(ctx, doc), series)


def _block_rows(block: _Block, materials: dict[int, list],
                series: dict[str, LaunchSeries]) -> int:
    """How many result rows one matrix block plans (materials x variants x launches of its
    drivers), before robustness samples."""
    launches = sum(series[d].launches for d in block.drivers)
    return len(materials[block.index]) * len(block.variants) * launches


def _check_campaign_size(ctx: Document, blocks: list[_Block], materials: dict[int, list],
                         series: dict[str, LaunchSeries],
                         robustness: RobustnessSettings | None, allow_large: bool) -> None:
    """Refuse a campaign of more than ``settings.MAX_CAMPAIGN_ROWS`` result rows (cells x
    launches x samples) unless ``allow_large``, counted without building a ``RunSpec``.

    The blocks' union is at least its largest block: a block over the limit is refused at
    once; otherwise the union holds at most one limit's cells per block, cheap to list.
    """
    limit = settings_module.MAX_CAMPAIGN_ROWS
    if allow_large or not blocks:
        return
    samples = robustness.samples if robustness is not None else 1
    largest = max(blocks, key=lambda b: _block_rows(b, materials, series))
    rows = _block_rows(largest, materials, series) * samples
    if rows <= limit:
        cells = {(m.id, d, v): series[d].launches for b in blocks
                 for m in materials[b.index] for d in b.drivers for v in b.variants}
        rows = sum(cells.values()) * samples
    if rows > limit:
        raise ctx.error(("matrix", largest.index),
                        f"the campaign plans {rows:,} result rows, more than the "
                        f"{limit:,} run without confirmation (ten times the largest measured "
                        "campaign); check the matrix, or pass --allow-large to run it")


def _check_run_id_lengths(ctx: Document, runs: tuple[RunSpec, ...]) -> None:
    """Every result row id fits ``settings.MAX_RUN_ID_CHARS`` (its archive file names)."""
    limit = settings_module.MAX_RUN_ID_CHARS
    for spec in runs:
        longest = max(launch_row_ids(spec), key=len)
        if len(longest) > limit:
            raise ctx.error(("drivers", spec.driver.name),
                            f"run id {longest[:48]!r}... is {len(longest)} characters, more "
                            f"than the {limit} an archive file name allows; shorten the "
                            f"material id {spec.material.id!r}, the driver name or the "
                            f"variant name {spec.variant!r}")


def _load_database(ctx: Document, directory: Path) -> dict:
    from clutch_judder.materials.database import open_database

    try:
        return open_database(directory)  # a file is read when the matrix selects it
    except InputError:
        raise
    except (ValueError, TypeError, KeyError, OSError) as exc:
        raise ctx.error(("materials", "database"), f"cannot load {directory}: {exc}") from None


def with_material(campaign: Campaign, material: Material) -> Campaign:
    """The campaign with ``material`` added across every driver and variant (sign-off).

    Its runs come first, in driver then variant order, using the campaign-wide simulation
    settings; runs already in the campaign are kept and not repeated.
    """
    existing = {run.run_id for run in campaign.runs}
    added = []
    for driver_name in sorted(campaign.drivers):
        for variant in sorted(campaign.variants):
            rid = run_id(material.id, driver_name, variant)
            if rid in existing:
                continue
            overrides = tuple(dict(campaign.vehicle_overrides
                                   + campaign.variants[variant]).items())
            added.append(RunSpec(rid, campaign.name, material, campaign.drivers[driver_name],
                                 variant, campaign.vehicle_source, campaign.vehicle_text,
                                 overrides, campaign.simulation, campaign.scoring,
                                 campaign.thresholds,
                                 series=campaign.series.get(driver_name, LaunchSeries())))
    runs = tuple(added) + campaign.runs
    used = {m.id: m for m in campaign.materials}
    used.setdefault(material.id, material)
    return dataclasses.replace(campaign, runs=runs,
                               materials=tuple(sorted(used.values(), key=lambda m: m.id)))


# --------------------------------------------------------------------------- records

def campaign_dry_run_table(campaign: Campaign) -> list[dict]:
    """One row per run for ``run --dry-run``: what would be simulated, in run order."""
    return [{"run_id": r.run_id, "material": r.material.id, "driver": r.driver.name,
             "shape": r.driver.shape, "pedal_release_s": r.driver.pedal_release_s,
             "throttle": r.driver.throttle, "variant": r.variant} for r in campaign.runs]


def _plain(value: Any) -> Any:
    """Tuples to lists, recursively (JSON-ready)."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def settings_to_dict(settings: Any) -> dict[str, Any]:
    """Any settings dataclass (simulation, scoring, thresholds, driver) as a JSON-ready dict."""
    return {f.name: _plain(getattr(settings, f.name)) for f in dataclasses.fields(settings)}
