"""The ``[drivers.<name>]`` tables: each a ``DriverProfile`` (pedal and throttle) and its
``LaunchSeries`` (launches, rest between them [s]).

The keys, kinds and ranges come from the dataclasses' fields (``schema.field_specs``); what
the field types cannot express is checked here: the pedal shape and the keys only it uses,
the pedal and throttle tables (times [s] increasing from >= 0, values in [0, 1]), the hill
hold mode, and a rest only between launches.
"""

from __future__ import annotations

import functools
from typing import Any

from clutch_judder.campaign.schema import build, check_name, field_specs, settings_values
from clutch_judder.campaign.spec import SERIES_KEYS, LaunchSeries
from clutch_judder.inputs.fields import Document, type_name, unknown_key_reason
from clutch_judder.inputs.locate import FieldPath
from clutch_judder.model.driver import SHAPES, DriverProfile
from clutch_judder.model.tyre import HOLD_MODES

DWELL_ONLY_FIELDS = ("dwell_s", "dwell_travel")
TABLE_ONLY_FIELDS = ("table_time_s", "table_travel")


def parse_drivers(ctx: Document, doc: dict) -> dict[str, DriverProfile]:
    """Driver name -> its profile; the ``[drivers]`` table is required and not empty."""
    table = doc.get("drivers")
    if table is None:
        raise ctx.error((), "missing required table [drivers]")
    if not isinstance(table, dict):
        raise ctx.error(("drivers",), f"must be a table of drivers, got {type_name(table)}")
    if not table:
        raise ctx.error(("drivers",), "no drivers defined")
    return {name: _parse_driver(ctx, name, value) for name, value in table.items()}


def parse_all_series(ctx: Document, doc: dict) -> dict[str, LaunchSeries]:
    """Each driver's launch series (drivers already checked by ``parse_drivers``)."""
    return {name: _parse_series(ctx, name, table) for name, table in doc["drivers"].items()}


def _parse_driver(ctx: Document, name: str, table: Any) -> DriverProfile:
    where = ("drivers", name)
    check_name(ctx, name, where, "driver name")
    ctx.keys(table, where, [*field_specs(DriverProfile, ("name",)), *field_specs(LaunchSeries)])
    kwargs = settings_values(ctx, DriverProfile,
                             {k: v for k, v in table.items() if k not in SERIES_KEYS},
                             where, exclude=("name",))
    _check_driver_rules(ctx, kwargs, where)
    return build(ctx, functools.partial(DriverProfile, name=name), kwargs, where)


def _parse_series(ctx: Document, name: str, table: dict) -> LaunchSeries:
    """The ``launches`` / ``rest_s`` of a driver table (defaults: one launch, no rest)."""
    where = ("drivers", name)
    kwargs = settings_values(ctx, LaunchSeries,
                             {k: v for k, v in table.items() if k in SERIES_KEYS}, where)
    if "rest_s" in kwargs and kwargs.get("launches", 1) == 1:
        raise ctx.error(where + ("rest_s",), "only used with launches > 1")
    return LaunchSeries(**kwargs)


def _check_driver_rules(ctx: Document, kwargs: dict, where: FieldPath) -> None:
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
        _check_knot_table(ctx, kwargs, where, ("table_time_s", "table_travel"),
                          ("a 'table' driver", "pedal travel"))
    if "throttle_table_time_s" in kwargs or "throttle_table_value" in kwargs:
        _check_knot_table(ctx, kwargs, where, ("throttle_table_time_s", "throttle_table_value"),
                          ("a throttle table", "throttle"))
    hold = kwargs.get("hill_hold", DriverProfile.hill_hold)
    if hold not in HOLD_MODES:
        raise ctx.error(where + ("hill_hold",), unknown_key_reason(hold, HOLD_MODES, "hill_hold",
                                                                   "choose one of"))
    if "hill_hold_release_s" in kwargs and hold != "schedule":
        raise ctx.error(where + ("hill_hold_release_s",),
                        f"only used with hill_hold = 'schedule', not {hold!r}")


def _check_knot_table(ctx: Document, kwargs: dict, where: FieldPath, keys: tuple[str, str],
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
