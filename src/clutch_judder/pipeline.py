"""The campaign pipeline: run specs -> engagements -> scores -> archive.

``execute_run`` turns one ``RunSpec`` into a result record and its time histories; it is the
function the executors send to worker processes, so it loads nothing it is not given and
never raises for a run that fails (the failure becomes the record). ``run_campaign`` plans
the archive, runs what is missing and archives each result as it arrives; rendering the
report is the caller's (the CLI calls ``report.render``): the domain draws nothing.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pandas as pd
from threadpoolctl import threadpool_limits

from clutch_judder import archive
from clutch_judder.campaigns import Campaign, RunSpec
from clutch_judder.engagement import Engagement, simulate
from clutch_judder.errors import ClutchJudderError, InputError
from clutch_judder.executor import make_executor
from clutch_judder.physics.friction import FrictionCurve
from clutch_judder.physics.vehicle import load_vehicle
from clutch_judder.scores import score_take_up


@dataclass(frozen=True)
class CampaignResult:
    """Where a campaign's archive went and how its runs ended."""

    archive_dir: Path
    n_ok: int
    n_failed: int


def base_fields(spec: RunSpec) -> dict:
    """The inputs that distinguish a run, as result-record fields."""
    m, d = spec.material, spec.driver
    return {
        "run_id": spec.run_id, "campaign": spec.campaign, "material": m.id,
        "material_name": m.name, "material_revision": m.revision, "material_sha256": m.sha256,
        "driver": d.name, "driver_shape": d.shape, "variant": spec.variant,
        "pedal_release_s": d.pedal_release_s, "throttle": d.throttle,
    }


def execute_run(spec: RunSpec) -> tuple[dict, pd.DataFrame | None]:
    """Simulate and score one run; a failure is returned as a failed record.

    BLAS is held to one thread so that a run gives the same bits in any process.
    """
    start = time.perf_counter()
    with threadpool_limits(limits=1):
        try:
            vehicle = load_vehicle(spec.vehicle_source, dict(spec.vehicle_overrides))
            curve = spec.material.curve()
            eng = simulate(vehicle, curve, spec.driver, spec.simulation)
            scores = score_engagement(eng, vehicle, curve, spec)
        except (ClutchJudderError, ValueError, ArithmeticError) as exc:
            error = f"{type(exc).__name__}: {exc}"
            return archive.failed_record(spec.run_id, base_fields(spec), error), None
    record = {**base_fields(spec), **scores, "status": "ok", "error": "",
              "wall_time_s": time.perf_counter() - start}
    return record, eng.timeseries


def score_engagement(eng: Engagement, vehicle, curve: FrictionCurve, spec: RunSpec) -> dict:
    """Every score of one engagement (``scores.score_take_up``), with the run's settings."""
    return score_take_up(eng, vehicle, curve, spec.scoring, spec.thresholds)


def materials_frame(campaign: Campaign) -> pd.DataFrame:
    """The mu-v tables of a campaign's materials (archive ``materials.parquet``)."""
    rows = [(m.id, v, mu) for m in campaign.materials for v, mu in zip(m.speed_m_s, m.mu)]
    return pd.DataFrame(rows, columns=["material", "slip_speed_m_s", "mu"])


def campaign_provenance(campaign: Campaign) -> dict:
    """Provenance of a campaign's archive: tool, git revision, input hashes, date."""
    vehicle = load_vehicle(campaign.vehicle_source, dict(campaign.vehicle_overrides))
    return archive.provenance(
        campaign=campaign.name, campaign_toml=campaign.toml_text,
        campaign_sha256=campaign.sha256, vehicle_sha256=vehicle.sha256,
        material_sha256={m.id: m.sha256 for m in campaign.materials},
        band_hz=campaign.scoring.band_hz)


def new_archive_dir(out_root: Path, campaign: Campaign) -> Path:
    """``<out_root>/<campaign>/<UTC stamp>``, unique."""
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    base = out_root / campaign.name / stamp
    path, n = base, 1
    while path.exists():
        path, n = base.with_name(f"{stamp}-{n}"), n + 1
    return path


def open_writer(campaign: Campaign, out_root: Path, resume_dir: Path | None):
    """A new archive writer, or the one of an interrupted archive of the same campaign."""
    planned = [r.run_id for r in campaign.runs]
    if resume_dir is None:
        return archive.ArchiveWriter(new_archive_dir(out_root, campaign), planned,
                                     campaign_provenance(campaign))
    writer = archive.ArchiveWriter.resume(resume_dir)
    if writer.provenance.get("campaign_sha256") != campaign.sha256 \
            or list(writer.planned_run_ids) != planned:
        raise InputError(resume_dir, "campaign",
                         f"the archive was made from a different campaign file than {campaign.path}")
    return writer


ProgressFn = Callable[[int, int, int, dict], None]
StartFn = Callable[[Path, int, int], None]
ExecuteFn = Callable[[RunSpec], tuple[dict, pd.DataFrame | None]]


def run_campaign(campaign: Campaign, out_root: Path = Path("reports"), jobs: int | None = None,
                 resume_dir: Path | None = None, backend: str = "process",
                 progress: ProgressFn | None = None, on_start: StartFn | None = None,
                 address: str | None = None, execute: ExecuteFn = execute_run) -> CampaignResult:
    """Run every missing run of a campaign into its archive (the report is the caller's).

    ``on_start(archive_dir, n_done, total)`` is called once the archive exists (before any
    run), ``progress(done, total, n_failed, record)`` after each archived run. ``address`` is
    the Dask scheduler (backend "dask"). ``execute`` runs one spec in a worker: a top-level
    function like ``execute_run`` (tests swap in one that kills its worker).
    """
    executor = make_executor(jobs, backend, address)  # bad jobs/backend: fail before writing
    writer = open_writer(campaign, Path(out_root), resume_dir)
    writer.add_materials(materials_frame(campaign))
    done = writer.completed()
    pending = [spec for spec in campaign.runs if spec.run_id not in done]
    total, n_done = len(campaign.runs), len(done)
    if on_start:
        on_start(Path(writer.directory), n_done, total)
    with contextlib.closing(executor.map_unordered(execute, pending)) as outcomes:
        for index, outcome in outcomes:
            spec = pending[index]
            if outcome.ok:
                record, ts = outcome.value
            else:
                record, ts = archive.failed_record(spec.run_id, base_fields(spec),
                                                   outcome.error), None
            writer.add(record, ts)
            n_done += 1
            if progress:
                progress(n_done, total, writer.n_failed(), record)
    writer.finalize()
    n_failed = writer.n_failed()
    return CampaignResult(Path(writer.directory), total - n_failed, n_failed)
