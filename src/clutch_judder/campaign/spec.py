"""What a campaign expands to: ``RunSpec`` (one engagement), ``LaunchSeries``, ``Campaign``,
the matrix block between parsing and expansion, and the run ids that name them.

A run id is ``<material>__<driver>__<variant>`` (``run_id``), a sampled run's adds
``__s0001`` (``campaign/sampling.py``), and a launch series' rows add ``__L01`` ..
(``launch_row_ids``). The names joined are filename-safe (``NAME_PATTERN``) and never hold
the separator, so an id splits back into its parts.
"""

from __future__ import annotations

import dataclasses
import re
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clutch_judder.campaign.robustness import RobustnessSettings
from clutch_judder.model.driver import DriverProfile
from clutch_judder.settings import (ArchiveSettings, ExecutionSettings, ScoringSettings,
                                    SimulationSettings, Thresholds)

if TYPE_CHECKING:  # pragma: no cover
    from clutch_judder.materials.material import Material

NAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]{0,63}")
RUN_ID_SEPARATOR = "__"
LAUNCH_PREFIX = "L"          # row ids of a series: <run id>__L01, __L02, ...
MAX_LAUNCHES = 1000


@dataclass(frozen=True)
class LaunchSeries:
    """A driver's repeated launches (keys of a ``[drivers.<name>]`` table beside its
    ``DriverProfile`` fields): how many engagements, and the rest before each next one [s].

    One series is one task: the launches run in order, the thermal nodes carried from one
    to the next and cooled over each rest (``model.thermal.after_rest``); the mechanical
    state restarts from the driver's initial state every launch (vehicle at rest, pedal
    pressed: a hill start or a queue), a modelling choice recorded in the README.
    """

    launches: int = 1
    rest_s: float = 0.0


SERIES_KEYS = tuple(f.name for f in dataclasses.fields(LaunchSeries))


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


def run_id(material_id: str, driver_name: str, variant: str) -> str:
    """``<material>__<driver>__<variant>``."""
    return RUN_ID_SEPARATOR.join((material_id, driver_name, variant))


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
class MatrixBlock:
    """One ``[[matrix]]`` block, validated but not yet expanded: its index in the file
    (from 0), its material patterns (ids, globs or ``"all"``), driver and variant names,
    and the simulation settings of its runs (the campaign's, with the block's own table)."""

    index: int
    patterns: tuple[str, ...]
    drivers: tuple[str, ...]
    variants: tuple[str, ...]
    simulation: SimulationSettings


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
