"""Reading the campaign's tables other than vehicle, drivers and robustness: the header,
the settings (``[simulation]``, ``[scoring]``, ``[thresholds]``, ``[execution]``,
``[archive]``) and the ``[[matrix]]`` blocks, with the rules between them (the judder band
below the Nyquist rate, every run simulated past its driver's pedal release).

Keys, kinds and ranges are the Specs of ``campaign/schema.py``; the rules here are those a
single value's Spec cannot state. A ``[[matrix]]`` block may carry its own ``simulation``
table, whose keys replace the campaign-wide ones for that block's runs.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from clutch_judder.campaign.schema import (CAMPAIGN_SPECS, MATRIX_SPECS, build, check_name,
                                           settings_values)
from clutch_judder.campaign.spec import MatrixBlock
from clutch_judder.inputs.fields import Document, type_name, unknown_key_reason
from clutch_judder.inputs.locate import FieldPath
from clutch_judder.settings import (ArchiveSettings, ExecutionSettings, ScoringSettings,
                                    SimulationSettings, Thresholds, samples_reason)


def parse_header(ctx: Document, doc: dict) -> tuple[str, str]:
    """The ``[campaign]`` table: (name, description)."""
    if "campaign" not in doc:
        raise ctx.error((), "missing required table [campaign]")
    table = ctx.keys(doc["campaign"], ("campaign",), CAMPAIGN_SPECS)
    name = check_name(ctx, table["name"], ("campaign", "name"), "campaign name")
    description = ctx.value(table, ("campaign",), CAMPAIGN_SPECS[1], "")
    return name, description


def parse_campaign_simulation(ctx: Document, doc: dict) -> SimulationSettings:
    """The campaign-wide ``[simulation]`` table over the defaults."""
    return parse_simulation(ctx, doc.get("simulation", {}), ("simulation",),
                            SimulationSettings())


def parse_simulation(ctx: Document, table: Any, where: FieldPath,
                     base: SimulationSettings) -> SimulationSettings:
    """A ``simulation`` table's keys over ``base``; rtol below 1, and not more output
    samples per run than ``settings.MAX_SAMPLES_PER_RUN``."""
    kwargs = settings_values(ctx, SimulationSettings, table, where)
    settings = build(ctx, functools.partial(dataclasses.replace, base), kwargs, where)
    if settings.rtol >= 1.0:
        raise ctx.error(where + ("rtol",), f"must be below 1, got {settings.rtol:g}")
    too_many = samples_reason(settings.duration_s, settings.output_rate_hz)
    if too_many is not None:
        key = "duration_s" if "duration_s" in kwargs and "output_rate_hz" not in kwargs \
            else "output_rate_hz"
        raise ctx.error(where + (key,), too_many)
    return settings


def parse_scoring(ctx: Document, doc: dict) -> ScoringSettings:
    """``[scoring]``: the judder band [Hz] (see ``settings.ScoringSettings``)."""
    kwargs = settings_values(ctx, ScoringSettings, doc.get("scoring", {}), ("scoring",))
    for key, value in kwargs.items():
        if isinstance(value, str) and not value:
            raise ctx.error(("scoring", key), "must not be empty")
    return build(ctx, ScoringSettings, kwargs, ("scoring",))


def check_band(ctx: Document, scoring: ScoringSettings, simulation: SimulationSettings,
               where: FieldPath) -> None:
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


def parse_thresholds(ctx: Document, doc: dict) -> Thresholds:
    """``[thresholds]``: the pass/fail limits; a damping ratio in (-1, 1), no ``min_X``
    above its ``max_X``."""
    kwargs = settings_values(ctx, Thresholds, doc.get("thresholds", {}), ("thresholds",))
    thresholds = build(ctx, Thresholds, kwargs, ("thresholds",))
    ratio = getattr(thresholds, "min_damping_ratio", None)
    if ratio is not None and not -1.0 < ratio < 1.0:
        raise ctx.error(("thresholds", "min_damping_ratio"),
                        f"must lie in (-1, 1): a ratio of {ratio:g} admits no judder mode")
    _check_min_max_pairs(ctx, thresholds)
    return thresholds


def _check_min_max_pairs(ctx: Document, thresholds: Thresholds) -> None:
    """Any ``min_X`` must not exceed its ``max_X`` (the limits would contradict)."""
    values = dataclasses.asdict(thresholds)
    for key, low in values.items():
        high = values.get("max_" + key[4:]) if key.startswith("min_") else None
        if isinstance(low, float) and isinstance(high, float) and low > high:
            raise ctx.error(("thresholds", key), f"{low:g} exceeds max_{key[4:]} = {high:g}")


def parse_execution(ctx: Document, doc: dict) -> ExecutionSettings:
    """``[execution]``: the run wall-time limit [s] (see ``settings.ExecutionSettings``)."""
    table = doc.get("execution", {})
    return ExecutionSettings(**settings_values(ctx, ExecutionSettings, table, ("execution",)))


def parse_archive(ctx: Document, doc: dict) -> ArchiveSettings:
    """``[archive]``: which runs keep time histories (see ``settings.ArchiveSettings``)."""
    kwargs = settings_values(ctx, ArchiveSettings, doc.get("archive", {}), ("archive",))
    return build(ctx, ArchiveSettings, kwargs, ("archive",))


def _name_list(ctx: Document, value: Any, where: FieldPath, known: dict, what: str
               ) -> tuple[str, ...]:
    """A non-empty array of names, each defined in ``known``."""
    if not isinstance(value, list) or not value:
        raise ctx.error(where, f"must be a non-empty array of {what} names")
    for i, item in enumerate(value):
        name = ctx.text_value(item, where + (i,))
        if name not in known:
            raise ctx.error(where, unknown_key_reason(name, sorted(known), what,
                                                      f"defined {what}s"))
    return tuple(dict.fromkeys(value))


def _parse_block(ctx: Document, index: int, table: Any, drivers: dict, variants: dict,
                 simulation: SimulationSettings) -> MatrixBlock:
    where = ("matrix", index)
    ctx.keys(table, where, MATRIX_SPECS)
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
    block_simulation = parse_simulation(ctx, table.get("simulation", {}),
                                        where + ("simulation",), simulation)
    return MatrixBlock(index, tuple(patterns), block_drivers, block_variants, block_simulation)


def parse_matrix(ctx: Document, doc: dict, drivers: dict, variants: dict,
                 simulation: SimulationSettings) -> list[MatrixBlock]:
    """The ``[[matrix]]`` blocks, in file order (at least one)."""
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


def check_durations(ctx: Document, blocks: list[MatrixBlock], drivers: dict,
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
