"""The campaign's ``[robustness]`` table and its samples applied to the runs (issue 12).

``parse_robustness`` reads the table (sample count, seed, method, confidence, the metric
and its threshold, the parameter distributions) into ``RobustnessSettings``;
``sampled_runs`` draws the samples (``campaign/robustness.py``), checks every drawn value
against the field it lands in, and runs every matrix cell once per sample with
``apply_sample``, the one place a sample is applied to a run. A parameter is a driver
field (``driver.pedal_release_s`` [s]), a vehicle override key in the vehicle file's unit
(``vehicle.driveline.gear_ratio``) or the material scatter ``material.mu_scale`` [-].
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

import pandas as pd

from clutch_judder.campaign import robustness
from clutch_judder.campaign.robustness import Distribution, Parameter, RobustnessSettings
from clutch_judder.campaign.schema import DISTRIBUTION_SPECS, ROBUSTNESS_SPECS, field_reason
from clutch_judder.campaign.spec import RUN_ID_SEPARATOR, Campaign, RunSpec
from clutch_judder.campaign.vehicles import VEHICLE_PREFIX, vehicle_reason
from clutch_judder.inputs.fields import Document, type_name, unknown_key_reason
from clutch_judder.inputs.locate import FieldPath
from clutch_judder.model.driver import DriverProfile
from clutch_judder.settings import Thresholds

DEFAULT_METRIC = "amplitude_m_s2"
DRIVER_PREFIX = "driver."
MU_SCALE = "material.mu_scale"
_SPECS = {spec.name: spec for spec in ROBUSTNESS_SPECS}
_DISTRIBUTION = {spec.name: spec for spec in DISTRIBUTION_SPECS}


def parse_robustness(ctx: Document, doc: dict, thresholds: Thresholds
                     ) -> RobustnessSettings | None:
    """``[robustness]``: sample count, seed, method, confidence, metric and its threshold
    (default ``[thresholds] max_<metric>``), and the parameter distributions."""
    if "robustness" not in doc:
        return None
    where = ("robustness",)
    table = ctx.keys(doc["robustness"], where, ROBUSTNESS_SPECS)
    samples = ctx.value(table, where, _SPECS["samples"])
    seed = ctx.value(table, where, _SPECS["seed"])
    method = ctx.value(table, where, _SPECS["method"], "sobol")
    if method not in robustness.METHODS:
        raise ctx.error(where + ("method",), unknown_key_reason(
            method, robustness.METHODS, "sampling method", "choose one of"))
    confidence = ctx.value(table, where, _SPECS["confidence"], 0.9)
    metric = ctx.value(table, where, _SPECS["metric"], DEFAULT_METRIC)
    threshold = _robustness_threshold(ctx, table, metric, thresholds)
    parameters = _parse_parameters(ctx, table["parameters"], where + ("parameters",))
    p_max = ctx.value(table, where, _SPECS["p_max"])
    return RobustnessSettings(samples, seed, method, confidence, metric, threshold,
                              tuple(parameters), p_max)


def _robustness_threshold(ctx: Document, table: dict, metric: str,
                          thresholds: Thresholds) -> float:
    """The explicit ``threshold``, else the campaign's ``max_<metric>`` limit."""
    if "threshold" in table:
        return ctx.value(table, ("robustness",), _SPECS["threshold"])
    limit = getattr(thresholds, "max_" + metric, None)
    if not isinstance(limit, float):
        raise ctx.error(("robustness", "metric"), f"[thresholds] has no max_{metric}; "
                                                  "give robustness.threshold")
    return limit


def _parameter_tables(ctx: Document, table: Any, where: FieldPath, prefix: str = ""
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


def _parse_parameters(ctx: Document, table: Any, where: FieldPath) -> list[Parameter]:
    """Each parameter's path checked by kind and its distribution by ``distribution_problem``."""
    found = _parameter_tables(ctx, table, where)
    if not found:
        raise ctx.error(where, "no parameters to sample")
    parameters = []
    for path, value in found:
        at = where + (path,)
        _check_parameter_path(ctx, path, at)
        spec = ctx.keys(value, at, DISTRIBUTION_SPECS)
        numbers = {k: ctx.value(spec, at, _DISTRIBUTION[k]) for k in spec if k != "dist"}
        dist = Distribution(ctx.value(spec, at, _DISTRIBUTION["dist"]), **numbers)
        problem = robustness.distribution_problem(dist)
        if problem:
            raise ctx.error(at + (problem[0],), problem[1])
        parameters.append(Parameter(path, dist))
    return parameters


def _check_parameter_path(ctx: Document, path: str, where: FieldPath) -> None:
    """``driver.<number field>``, ``vehicle.<override key>`` or ``material.mu_scale``."""
    kind, _, rest = path.partition(".")
    hints = typing.get_type_hints(DriverProfile)
    drivers = sorted(k for k, hint in hints.items() if hint is float)
    if kind == "driver" and rest not in drivers:
        raise ctx.error(where, unknown_key_reason(rest, drivers, "driver parameter",
                                                  "sampled driver parameters"))
    if kind == "material" and path not in robustness.MATERIAL_PARAMETERS:
        raise ctx.error(where, f"unknown material parameter {rest!r}; known: "
                               + ", ".join(robustness.MATERIAL_PARAMETERS))
    if kind not in ("driver", "material", "vehicle") or not rest:
        raise ctx.error(where, "a parameter path starts with one of "
                               + ", ".join(robustness.PARAMETER_PREFIXES)
                               + f" and names a field, got {path!r}")


def _check_drawn(ctx: Document, settings: RobustnessSettings, values, vehicle_source: str,
                 base_overrides: tuple) -> None:
    """Every drawn value must be one its field accepts (checked at each column's extremes,
    the other parameters at their centres); a vehicle key first on its own, at its centre."""
    centre = {p.path: p.distribution.centre() for p in settings.parameters}
    for param in settings.parameters:
        if param.path.startswith(VEHICLE_PREFIX):
            reason = vehicle_reason(vehicle_source, base_overrides,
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
        return field_reason(name, value)
    return vehicle_reason(vehicle_source, base_overrides, point)


def sampled_runs(ctx: Document, runs: tuple[RunSpec, ...], settings: RobustnessSettings,
                 vehicle_source: str) -> tuple[RunSpec, ...]:
    """Every matrix run once per sample (the same draws in every cell), ids ``<id>__s0001``."""
    values = robustness.draw(settings)
    base = runs[0].vehicle_overrides if runs else ()
    _check_drawn(ctx, settings, values, vehicle_source, base)
    sampled = []
    for run in runs:
        for i, row in enumerate(values):
            point = tuple((p.path, float(v)) for p, v in zip(settings.parameters, row))
            label = robustness.sample_label(i, settings.samples)
            sampled.append(apply_sample(ctx, run, point, label))
    return tuple(sampled)


def apply_sample(ctx: Document, run: RunSpec, point: tuple[tuple[str, float], ...],
                 label: str) -> RunSpec:
    """``run`` with one sample applied: the run id gains ``__<label>`` (``s0001``), the
    ``driver.*`` values replace the driver's fields (in their units, [s] or [-]), the
    ``vehicle.*`` values are appended to the vehicle overrides (in the vehicle file's
    units), ``material.mu_scale`` [-] scales the material's mu; ``RunSpec.sample`` keeps
    ``point``, the (parameter path, value) pairs.

    Raises the ``InputError`` of ``ctx`` (the campaign file, ``robustness.parameters``)
    when the driver refuses a value or releases the pedal after the simulated time.
    Sign-off applies the campaign's own samples to the material under test with it.
    """
    values = dict(point)
    driver_values = {p[len(DRIVER_PREFIX):]: v for p, v in values.items()
                     if p.startswith(DRIVER_PREFIX)}
    vehicle = tuple((p[len(VEHICLE_PREFIX):], v) for p, v in point
                    if p.startswith(VEHICLE_PREFIX))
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
    scale = values.get(MU_SCALE)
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
