"""The campaign file's schema: its tables' keys and the value rules of its settings, as the
declarative ``inputs.fields.Spec`` s every file kind is checked with.

The campaign's own tables (``[campaign]``, ``[vehicle]``, ``[[matrix]]``, ...) are declared
here as Spec tuples. The settings tables (``[simulation]``, ``[scoring]``, ``[thresholds]``,
``[execution]``, ``[archive]``, each ``[drivers.<name>]``) take their keys from the fields
of their dataclass (``field_specs``: a new field is picked up), the kind from its type
hint, and the range, limit and unit from ``FIELD_RULES`` by the field's name.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any

from clutch_judder import settings
from clutch_judder.campaign.spec import MAX_LAUNCHES, NAME_PATTERN, RUN_ID_SEPARATOR
from clutch_judder.inputs.fields import (Document, Spec, bound_reason, optional, type_name,
                                         unknown_key_reason)
from clutch_judder.inputs.locate import FieldPath

TOP_SPECS = tuple(optional(name, "table") for name in (
    "campaign", "vehicle", "materials", "drivers", "variants")) + (
    optional("matrix", description="[[matrix]] blocks"),
    *(optional(name, "table") for name in ("simulation", "scoring", "thresholds",
                                           "execution", "robustness", "archive")))
CAMPAIGN_SPECS = (Spec("name", "text", description="filename-safe, ^[a-z0-9][a-z0-9._-]*$"),
                  optional("description", "text"))
VEHICLE_SPECS = (optional("file", "text", description='"reference" or a path from this file'),
                 optional("overrides", "table", description="dotted vehicle keys -> values"))
MATERIALS_SPECS = (optional("database", "text",
                            description="material directory from this file, ../materials"),)
MATRIX_SPECS = (Spec("materials", "array", description='material ids, globs or "all"'),
                Spec("drivers", "array", description="driver names"),
                optional("variants", "array", description="variant names (default: all)"),
                optional("simulation", "table", description="this block's [simulation]"))
ROBUSTNESS_SPECS = (
    Spec("samples", "integer", low=1, description="samples per matrix cell"),
    Spec("seed", "integer", low=0, description="seed of the sampler"),
    optional("method", "text", description='"sobol" (default) or "lhs"'),
    optional("confidence", "number", unit="1", low=0.0, high=1.0, low_open=True,
             high_open=True, description="level of the interval, default 0.9"),
    optional("metric", "text", description="results column, default amplitude_m_s2"),
    optional("threshold", "number", description="limit of the metric, in its unit"),
    optional("p_max", "number", unit="1", low=0.0, high=1.0, low_open=True, high_open=True,
             description="largest acceptable exceedance probability"),
    Spec("parameters", description="distributions by parameter path"))
DISTRIBUTION_SPECS = (Spec("dist", "text", description='"normal" or "uniform"'),
                      *(optional(key, "number", description="in the parameter's unit")
                        for key in ("mean", "sd", "low", "high")))

_POSITIVE = {"low": 0.0, "low_open": True}
_NON_NEGATIVE = {"low": 0.0}
_UNIT_INTERVAL = {"low": 0.0, "high": 1.0, "unit": "1"}
_SECONDS = {"unit": "s"}
# Value rules of known settings fields, by name in whichever table holds them (Spec keyword
# arguments); any other number only has to be finite. A ``limit`` is a ``settings`` function
# giving the reason a value is beyond its bound (settings.py "bounds before work" states
# each limit and why).
FIELD_RULES: dict[str, dict[str, Any]] = {
    "duration_s": {**_POSITIVE, **_SECONDS, "limit": settings.duration_reason},
    "output_rate_hz": {**_POSITIVE, "unit": "Hz", "limit": settings.output_rate_reason},
    "rtol": {**_POSITIVE, "unit": "1"},
    "atol": _POSITIVE,
    "max_amplitude_m_s2": {**_POSITIVE, "unit": "m/s^2"},
    "max_peak_amplitude_m_s2": {**_POSITIVE, "unit": "m/s^2"},
    "judder_floor_m_s2": {**_NON_NEGATIVE, "unit": "m/s^2"},
    "run_timeout_s": {**_POSITIVE, **_SECONDS},
    "pedal_release_s": {**_POSITIVE, **_SECONDS, "limit": settings.transition_reason},
    "throttle_ramp_s": {**_POSITIVE, **_SECONDS, "limit": settings.transition_reason},
    "start_s": {**_NON_NEGATIVE, **_SECONDS, "limit": settings.duration_reason},
    "throttle_start_s": {**_NON_NEGATIVE, **_SECONDS, "limit": settings.duration_reason},
    "dwell_s": {**_NON_NEGATIVE, **_SECONDS, "limit": settings.duration_reason},
    "rest_s": {**_NON_NEGATIVE, **_SECONDS},
    "hill_hold_release_s": {**_NON_NEGATIVE, **_SECONDS},
    "hill_hold_ramp_s": {**_POSITIVE, **_SECONDS},
    "throttle": _UNIT_INTERVAL,
    "dwell_travel": _UNIT_INTERVAL,
    "launches": {"low": 1, "high": MAX_LAUNCHES},
}
# Text settings naming one of a fixed set: field -> the constant of settings.py holding it.
CHOICE_FIELDS = {"solver": "SOLVERS", "timeseries": "TIMESERIES_KEEP"}


def rule_spec(name: str, kind: str = "number") -> Spec:
    """The optional Spec of a settings field ``name`` of ``kind``, with its value rules."""
    return optional(name, kind, **FIELD_RULES.get(name, {}))


def field_reason(name: str, value: float) -> str | None:
    """Why a number is not a value of the settings field ``name`` (None: it is)."""
    return bound_reason(value, rule_spec(name))


def _hint_kind(hint: Any) -> tuple[str, int | None]:
    """(Spec kind, array length) of a dataclass field's type hint; ``any`` for a hint the
    Specs do not name (its value is then any scalar or array, ``plain_value``)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    optional_float = (origin in (typing.Union, types.UnionType)
                      and set(args) == {float, type(None)})  # a limit off unless given
    if hint is float or optional_float:
        return "number", None
    simple = {str: "text", bool: "boolean", int: "integer"}
    if hint in simple:
        return simple[hint], None
    if origin is tuple and args and all(a in (float, Ellipsis) for a in args):
        return "numbers", None if args[-1] is Ellipsis else len(args)
    return "any", None


def field_specs(cls: type, exclude: tuple[str, ...] = ()) -> list[Spec]:
    """One optional Spec per field of the settings dataclass ``cls`` (read when called,
    so a new field is picked up): kind from its type hint, rules from ``FIELD_RULES``."""
    hints = typing.get_type_hints(cls)
    specs = []
    for f in dataclasses.fields(cls):
        if f.name not in exclude:
            kind, length = _hint_kind(hints[f.name])
            specs.append(dataclasses.replace(rule_spec(f.name, kind), length=length))
    return specs


def settings_values(ctx: Document, cls: type, table: Any, where: FieldPath,
                    exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    """The checked values of ``table`` against the fields of ``cls``, in file order."""
    specs = {spec.name: spec for spec in field_specs(cls, exclude)}
    ctx.keys(table, where, specs.values())
    values = {}
    for key in table:
        value = ctx.value(table, where, specs[key])
        if specs[key].kind == "any":
            value = plain_value(ctx, value, where + (key,))
        check_choice(ctx, key, value, where + (key,))
        values[key] = value
    return values


def check_choice(ctx: Document, name: str, value: Any, where: FieldPath) -> None:
    """A setting that names one of a fixed set (``solver = "fast"``) must name one of it;
    the set is declared beside the code that uses it (``settings.SOLVERS``; none declared:
    the dataclass checks the value itself)."""
    if name not in CHOICE_FIELDS:
        return
    choices = tuple(getattr(settings, CHOICE_FIELDS[name], ()))
    if choices and value not in choices:
        raise ctx.error(where, unknown_key_reason(value, choices, name, "choose one of"))


def plain_value(ctx: Document, value: Any, where: FieldPath) -> Any:
    """A scalar or array of scalars, arrays as tuples (hashable, picklable)."""
    if isinstance(value, list):
        return tuple(plain_value(ctx, item, where + (i,)) for i, item in enumerate(value))
    if isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        ctx.number(value, where)
        return value
    raise ctx.error(where, f"must be a number, string, boolean or array, got {type_name(value)}")


def check_name(ctx: Document, value: Any, where: FieldPath, what: str) -> str:
    """A filename-safe name: ``[a-z0-9][a-z0-9._-]{0,63}`` without the run-id separator."""
    name = ctx.text_value(value, where)
    if not NAME_PATTERN.fullmatch(name):
        raise ctx.error(where, f"{what} {name!r} must match ^{NAME_PATTERN.pattern}$")
    if RUN_ID_SEPARATOR in name:
        raise ctx.error(where, f"{what} {name!r} must not contain {RUN_ID_SEPARATOR!r} "
                               "(it separates the parts of a run id)")
    return name


def build(ctx: Document, make: typing.Callable[..., Any], kwargs: dict,
          where: FieldPath) -> Any:
    """``make(**kwargs)``; a value the dataclass itself rejects names its field."""
    try:
        return make(**kwargs)
    except (ValueError, TypeError) as exc:
        culprit = next((k for k in sorted(kwargs, key=len, reverse=True) if k in str(exc)), None)
        raise ctx.error(where + ((culprit,) if culprit else ()), str(exc)) from None
