"""Campaign files: load, validate, and expand into ``RunSpec``s with stable run ids.

A campaign file (docs/architecture.md, "Campaign file") names a vehicle, a material
database, driver profiles, an optional variant axis of vehicle overrides, one or more
``[[matrix]]`` blocks (materials x drivers x variants, unioned) and the simulation, scoring
and threshold settings. Every fault in a file becomes one ``InputError`` naming the file,
the dotted field (``drivers.hasty.pedal_release_s``, ``matrix[1].materials``; matrix
blocks count from 0), the line where it can be found, and the reason. The loader raises
nothing but ``InputError`` for any file content.

``load_campaign`` reads the tables in turn (``parse``, ``drivers``, ``vehicles``,
``database``, ``sampling``; keys and value rules in ``schema``), then expands the matrix
here; ``with_material`` adds a material under test across the campaign (sign-off).

Extension over the architecture's example: a ``[[matrix]]`` block may carry a
``simulation`` table of ``SimulationSettings`` keys that replace the campaign-wide ones for
that block's runs (the paper's half-speed runs need a longer simulated time than its
normal-speed ones).
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import TYPE_CHECKING

from clutch_judder.campaign import database, drivers, parse, sampling, vehicles
from clutch_judder.campaign.robustness import RobustnessSettings
from clutch_judder.campaign.schema import TOP_SPECS
from clutch_judder.campaign.spec import (Campaign, LaunchSeries, MatrixBlock, RunSpec,
                                         launch_row_ids, run_id)
from clutch_judder.inputs.fields import Document
from clutch_judder.inputs.files import read_toml
from clutch_judder.settings import MAX_CAMPAIGN_ROWS, MAX_RUN_ID_CHARS, ScoringSettings, Thresholds

if TYPE_CHECKING:  # pragma: no cover
    from clutch_judder.materials.material import Material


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
    ctx.keys(doc, (), TOP_SPECS)
    name, description = parse.parse_header(ctx, doc)
    vehicle_source, base_overrides = vehicles.parse_vehicle(ctx, doc)
    profiles = drivers.parse_drivers(ctx, doc)
    series = drivers.parse_all_series(ctx, doc)
    variants = vehicles.parse_variants(ctx, doc)
    simulation = parse.parse_campaign_simulation(ctx, doc)
    scoring = parse.parse_scoring(ctx, doc)
    thresholds = parse.parse_thresholds(ctx, doc)
    blocks = parse.parse_matrix(ctx, doc, profiles, variants, simulation)
    parse.check_band(ctx, scoring, simulation, ("simulation",))
    for block in blocks:
        parse.check_band(ctx, scoring, block.simulation, ("matrix", block.index, "simulation"))
    parse.check_durations(ctx, blocks, profiles, {i: b.get("simulation", {})
                                                  for i, b in enumerate(doc["matrix"])})
    vehicles.validate_vehicle(ctx, vehicle_source, base_overrides, variants)
    vehicle_text = vehicles.vehicle_file_text(ctx, vehicle_source)
    execution = parse.parse_execution(ctx, doc)
    db = database.load_database(ctx, database.database_dir(ctx, doc, database_dir))
    materials = {b.index: database.resolve_block_materials(ctx, b, db) for b in blocks}
    robustness = sampling.parse_robustness(ctx, doc, thresholds)
    _check_campaign_size(ctx, blocks, materials, series, robustness, allow_large)
    runs = _expand(name, blocks, materials, profiles, variants, (vehicle_source, vehicle_text),
                   base_overrides, scoring, thresholds, series)
    if robustness is not None:
        runs = sampling.sampled_runs(ctx, runs, robustness, vehicle_source)
    _check_run_id_lengths(ctx, runs)
    used = sorted({r.material.id: r.material for r in runs}.values(), key=lambda m: m.id)
    return Campaign(name, description, path, hashlib.sha256(data).hexdigest(), text,
                    vehicle_source, vehicle_text, base_overrides, profiles, variants,
                    simulation, scoring, thresholds, runs, tuple(used), execution, robustness,
                    parse.parse_archive(ctx, doc), series)


def _expand(name: str, blocks: list[MatrixBlock], materials: dict[int, list], profiles: dict,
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
                    runs[rid] = RunSpec(rid, name, material, profiles[driver_name], variant,
                                        *vehicle, overrides, block.simulation,
                                        scoring, thresholds, series=series[driver_name])
    return tuple(runs.values())


def _block_rows(block: MatrixBlock, materials: dict[int, list],
                series: dict[str, LaunchSeries]) -> int:
    """How many result rows one matrix block plans (materials x variants x launches of its
    drivers), before robustness samples."""
    launches = sum(series[d].launches for d in block.drivers)
    return len(materials[block.index]) * len(block.variants) * launches


def _check_campaign_size(ctx: Document, blocks: list[MatrixBlock], materials: dict[int, list],
                         series: dict[str, LaunchSeries],
                         robustness: RobustnessSettings | None, allow_large: bool) -> None:
    """Refuse a campaign of more than ``settings.MAX_CAMPAIGN_ROWS`` result rows (cells x
    launches x samples) unless ``allow_large``, counted without building a ``RunSpec``.

    The blocks' union is at least its largest block: a block over the limit is refused at
    once; otherwise the union holds at most one limit's cells per block, cheap to list.
    """
    limit = MAX_CAMPAIGN_ROWS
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
    limit = MAX_RUN_ID_CHARS
    for spec in runs:
        longest = max(launch_row_ids(spec), key=len)
        if len(longest) > limit:
            raise ctx.error(("drivers", spec.driver.name),
                            f"run id {longest[:48]!r}... is {len(longest)} characters, more "
                            f"than the {limit} an archive file name allows; shorten the "
                            f"material id {spec.material.id!r}, the driver name or the "
                            f"variant name {spec.variant!r}")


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
