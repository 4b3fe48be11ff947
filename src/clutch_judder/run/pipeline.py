"""The campaign pipeline: run specs -> engagements -> scores -> archive.

``execute_run`` turns one ``RunSpec`` into a result record and its time histories;
``execute_task`` (what the executors send to worker processes by default) turns a spec into
the list of its rows: one, or one per launch of a series (``campaign.spec.LaunchSeries``). Both
load nothing they are not given and never raise for a run that fails (the failure becomes
the record). ``run_campaign`` plans
the archive, runs what is missing and archives each result as it arrives; rendering the
report is the caller's (the CLI calls ``report.render``): the domain draws nothing.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import functools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import pandas as pd
from threadpoolctl import ThreadpoolController

from clutch_judder.archive.locking import archive_lock
from clutch_judder.archive.provenance import plan_provenance, provenance
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import failed_record
from clutch_judder.archive.writer import ArchiveWriter, TimeseriesGate
from clutch_judder.campaign import robustness
from clutch_judder.campaign.sampling import samples_frame
from clutch_judder.campaign.spec import Campaign, RunSpec, launch_row_ids, planned_row_ids
from clutch_judder.errors import ClutchJudderError, InputError
from clutch_judder.inputs.fields import Document
from clutch_judder.model import thermal
from clutch_judder.model.memo import Memo, exact_key
from clutch_judder.model.vehicle import load_vehicle_text
from clutch_judder.run.executor import make_executor
from clutch_judder.scoring.columns import result_column
from clutch_judder.scoring.record import score_take_up
from clutch_judder.simulation.engagement import Engagement, prepare_solver, simulate


@dataclass(frozen=True)
class CampaignResult:
    """Where a campaign's archive went and how its runs ended."""

    archive_dir: Path
    n_ok: int
    n_failed: int


def base_fields(spec: RunSpec, launch: int = 1) -> dict:
    """The inputs that distinguish a run (launch ``launch`` of its series), as record fields."""
    m, d = spec.material, spec.driver
    return {
        "run_id": launch_row_ids(spec)[launch - 1], "series_id": spec.run_id,
        "launch": launch, "campaign": spec.campaign, "material": m.id,
        "material_name": m.name, "material_revision": m.revision, "material_sha256": m.sha256,
        "driver": d.name, "driver_shape": d.shape, "variant": spec.variant,
        "pedal_release_s": d.pedal_release_s, "throttle": d.throttle,
    }


Keep = Callable[[dict], bool]


def execute_run(spec: RunSpec, keep: Keep | None = None) -> tuple[dict, pd.DataFrame | None]:
    """Simulate and score one run; a failure is returned as a failed record.

    Reads no file: the vehicle is built from the text the spec carries, so the run can go
    to a worker on another machine. BLAS is held to one thread so that a run gives the same
    bits in any process. ``keep(record)`` False: the run's time histories will not be kept
    (``TimeseriesGate.wants``), so their DataFrame is not built (None instead).
    """
    start = time.perf_counter()
    with one_blas_thread():
        try:
            vehicle = _vehicle_of(spec)
            law = spec.material.law()
            eng = simulate(vehicle, law, spec.driver, spec.simulation)
            scores = score_engagement(eng, spec)
        except (ClutchJudderError, ValueError, ArithmeticError) as exc:
            error = f"{type(exc).__name__}: {exc}"
            return failed_record(spec.run_id, base_fields(spec), error), None
    record = {**base_fields(spec), **scores, "status": "ok", "error": "",
              "wall_time_s": time.perf_counter() - start}
    return record, _histories(record, eng, keep)


def _histories(record: dict, eng: Engagement, keep: Keep | None) -> pd.DataFrame | None:
    """The run's time histories, or None (never built) when ``keep`` says they are not kept."""
    return eng.timeseries if keep is None or keep(record) else None


Pair = tuple[dict, pd.DataFrame | None]


def execute_task(spec: RunSpec, keep: Keep | None = None) -> list[Pair]:
    """Every row of one spec: ``[execute_run(spec)]``, or a launch series in order.

    A series (``spec.series.launches > 1``) is sequential: launch k starts from the thermal
    nodes launch k-1 ended with, cooled over ``rest_s`` at rest (``thermal.after_rest``), and
    from the driver's initial mechanical state. A launch that fails is a failed row; the
    launches after it are failed rows "not run: launch k failed"; completed ones are kept.
    ``keep`` as for ``execute_run``, asked for every row.
    """
    if spec.series.launches == 1:
        return [execute_run(spec, keep)]
    with one_blas_thread():
        try:
            vehicle = _vehicle_of(spec)
            network = thermal.build_network(vehicle.parameters.thermal,
                                            vehicle.parameters.lining)
        except (ClutchJudderError, ValueError, ArithmeticError) as exc:
            return _failed_launches(spec, 1, f"{type(exc).__name__}: {exc}")
        temps, pairs = None, []
        for launch in range(1, spec.series.launches + 1):
            record, ts, final = _launch(spec, launch, vehicle, temps, keep)
            pairs.append((record, ts))
            if final is None:
                return pairs + _failed_launches(spec, launch + 1,
                                                f"not run: launch {launch} failed")
            temps = thermal.after_rest(network, final, spec.series.rest_s)
    return pairs


def _launch(spec: RunSpec, launch: int, vehicle, temps_c, keep: Keep | None = None):
    """One launch of a series: (record, timeseries, final node temperatures or None)."""
    start = time.perf_counter()
    try:
        law = spec.material.law()
        eng = simulate(vehicle, law, spec.driver, spec.simulation,
                       initial_temperatures_c=temps_c)
        scores = score_engagement(eng, spec)
    except (ClutchJudderError, ValueError, ArithmeticError) as exc:
        fields = base_fields(spec, launch)
        return failed_record(fields["run_id"], fields,
                             f"{type(exc).__name__}: {exc}"), None, None
    record = {**base_fields(spec, launch), **scores, "status": "ok", "error": "",
              "wall_time_s": time.perf_counter() - start}
    return record, _histories(record, eng, keep), eng.final_temperatures_c


def _failed_launches(spec: RunSpec, first: int, error: str) -> list[Pair]:
    """Failed rows for launches ``first`` .. the last of the series."""
    rows = []
    for launch in range(first, spec.series.launches + 1):
        fields = base_fields(spec, launch)
        rows.append((failed_record(fields["run_id"], fields, error), None))
    return rows


@functools.lru_cache(maxsize=1)
def _blas_controller() -> ThreadpoolController:
    return ThreadpoolController()


def one_blas_thread():
    """A context holding BLAS to one thread: ``threadpool_limits(limits=1)`` without its
    scan of the process's loaded libraries on every call (~3 ms, a tenth of a fast run).

    The controller is made once per process, on first use; numpy's and scipy's BLAS are
    loaded by then (this module imports both, through the engagement and scoring stages).
    """
    return _blas_controller().limit(limits=1)


def _vehicle_of(spec: RunSpec):
    """The spec's vehicle, parsed once per worker for each (text, source, overrides).

    Parsing and checking the vehicle file cost ~5 ms (``vehicle.PARSED`` keeps the parsed
    file per text; the overrides and checks, ~0.4 ms, run per vehicle); a campaign's runs
    share a handful of vehicles. ``load_vehicle_text`` is a pure function of these three, so
    the memoised vehicle is the one it would build again. The key is exact
    (``memo.exact_key``: an override of -0.0 is not one of 0.0); an override that cannot be
    keyed so (a table) is loaded every time.
    """
    key = exact_key((spec.vehicle_text, str(spec.vehicle_source), spec.vehicle_overrides))
    return VEHICLES.get(key, lambda: load_vehicle_text(spec.vehicle_text, spec.vehicle_source,
                                                       dict(spec.vehicle_overrides)))


VEHICLES = Memo(64)


def score_engagement(eng: Engagement, spec: RunSpec) -> dict:
    """Every score of one engagement (``record.score_take_up``: from the model the run
    integrated, ``Engagement.model``), with the run's settings."""
    return score_take_up(eng, spec.scoring, spec.thresholds)


def materials_frame(campaign: Campaign) -> pd.DataFrame:
    """The mu-v tables of a campaign's materials (archive ``materials.parquet``)."""
    rows = [(m.id, v, mu) for m in campaign.materials for v, mu in zip(m.speed_m_s, m.mu)]
    return pd.DataFrame(rows, columns=["material", "slip_speed_m_s", "mu"])


def campaign_provenance(campaign: Campaign) -> dict:
    """Provenance of a campaign's archive: tool, git revision, input hashes, date."""
    vehicle = load_vehicle_text(campaign.vehicle_text, campaign.vehicle_source,
                                dict(campaign.vehicle_overrides))
    return provenance(
        campaign=campaign.name, campaign_toml=campaign.toml_text,
        campaign_sha256=campaign.sha256, vehicle_sha256=vehicle.sha256,
        material_sha256={m.id: m.sha256 for m in campaign.materials},
        band_hz=campaign.scoring.band_hz)


def new_archive_dir(out_root: Path, campaign: Campaign) -> Path:
    """``<out_root>/<campaign>/<UTC stamp>``, created here so that it is this run's alone."""
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    base = out_root / campaign.name / stamp
    path, n = base, 1
    while True:
        base.parent.mkdir(parents=True, exist_ok=True)
        try:
            path.mkdir()
            return path
        except FileExistsError:
            path, n = base.with_name(f"{stamp}-{n}"), n + 1


def open_writer(campaign: Campaign, directory: Path, resume: bool):
    """A new archive writer in ``directory``, or (``resume``) the one of an interrupted
    archive of the same campaign there."""
    planned = planned_row_ids(campaign.runs)
    if not resume:
        return ArchiveWriter(directory, planned, campaign_provenance(campaign),
                             campaign.archive)
    def rebuild():  # only if plan.json must be rebuilt: the provenance runs git
        return planned, plan_provenance(campaign_provenance(campaign), campaign.archive)

    writer = ArchiveWriter.resume(directory, rebuild)
    if writer.provenance.get("campaign_sha256") != campaign.sha256 \
            or list(writer.planned_run_ids) != planned:
        raise InputError(directory, "campaign",
                         f"the archive was made from a different campaign file than {campaign.path}")
    return writer


# What a campaign's process-pool workers import before their first run (in the fork server):
# the pipeline, and scipy.signal, which the scoring's band-pass imports on first use (~2 s,
# which a worker's first run would otherwise spend on its wall-time clock).
WORKER_MODULES = ("clutch_judder.run.pipeline", "scipy.signal")


def warm_worker(solvers: Sequence[str]) -> None:
    """What a process-pool worker runs before its first task: load each solver's compiled
    code (``prepare_solver``: ~0.5-3 s from the cache), outside every run's time limit."""
    for solver in solvers:
        prepare_solver(solver)


ProgressFn = Callable[[int, int, int, dict], None]
StartFn = Callable[[Path, int, int], None]
NoteFn = Callable[[str], None]
ExecuteFn = Callable[[RunSpec], "Pair | list[Pair]"]


@contextlib.contextmanager
def locked_archive_dir(campaign: Campaign, out_root: Path, resume_dir: Path | None,
                       notify: NoteFn | None = None):
    """The archive directory (new, or ``resume_dir``), locked for this process.

    A new directory that is still empty when the block fails is removed again, so that bad
    input leaves nothing behind.
    """
    directory = Path(resume_dir) if resume_dir is not None else new_archive_dir(
        Path(out_root), campaign)
    try:
        with archive_lock(directory, notify):
            yield directory
    except BaseException:
        if resume_dir is None:
            with contextlib.suppress(OSError):
                directory.rmdir()  # only if empty
        raise


def run_campaign(campaign: Campaign, out_root: Path = Path("reports"), jobs: int | None = None,
                 resume_dir: Path | None = None, backend: str = "process",
                 progress: ProgressFn | None = None,
                 on_start: StartFn | None = None, address: str | None = None,
                 execute: ExecuteFn = execute_task,
                 notify: NoteFn | None = None) -> CampaignResult:
    """Run every missing run of a campaign into its archive (the report is the caller's).

    ``on_start(archive_dir, n_done, total)`` is called once the archive exists (before any
    run), ``progress(done, total, n_failed, record)`` after each archived run, ``notify``
    with a one-line note (a stale archive lock taken over). ``address`` is the Dask
    scheduler (backend "dask"). ``execute`` runs one spec in a worker: a top-level function
    like ``execute_task`` (its rows) or ``execute_run`` (one row; tests swap in one that kills
    its worker). A series is complete when all its launch rows are committed; a partial one
    (interrupted between two of its rows) runs again whole, its committed rows kept. The archive is locked
    while it is written: a second run on it is refused (``ArchiveError``).
    """
    solvers = tuple(sorted({spec.simulation.solver for spec in campaign.runs}))
    executor = make_executor(jobs, backend, address,  # bad jobs/backend: fail before writing
                             campaign.execution.run_timeout_s, preload=WORKER_MODULES,
                             warmup=functools.partial(warm_worker, solvers))
    check_robustness_metric(campaign)
    with locked_archive_dir(campaign, out_root, resume_dir, notify) as directory:
        writer = open_writer(campaign, directory, resume_dir is not None)
        for note in writer.notes:  # what a resume found damaged, and redid or rebuilt
            if notify:
                notify(note)
        writer.add_materials(materials_frame(campaign))
        done = writer.completed()
        pending = [spec for spec in campaign.runs
                   if not done.issuperset(launch_row_ids(spec))]
        total = len(planned_row_ids(campaign.runs))
        if on_start:
            on_start(Path(writer.directory), len(done), total)
        for solver in sorted({spec.simulation.solver for spec in pending}):
            prepare_solver(solver)  # a compile is not a run: outside every run's time limit
        _run_pending(executor, execute, pending, writer, progress, total)
        writer.finalize()
        write_robustness(campaign, Path(writer.directory))
    n_failed = writer.n_failed()
    return CampaignResult(Path(writer.directory), total - n_failed, n_failed)


def check_robustness_metric(campaign: Campaign) -> None:
    """A ``[robustness]`` metric must be a number column of the results registry (which the
    campaign loader sits upstream of); else a one-line ``InputError`` on the file."""
    settings = campaign.robustness
    if settings is None:
        return
    try:
        numeric = result_column(settings.metric).dtype in ("float64", "int64")
    except KeyError:
        numeric = False
    if not numeric:
        raise Document(campaign.path, campaign.toml_text).error(
            ("robustness", "metric"), f"{settings.metric!r} is not a number column of "
                                      "results.parquet (README, 'Results columns')")


def write_robustness(campaign: Campaign, directory: Path) -> None:
    """``robustness.json`` and ``samples.parquet`` of a finished campaign with
    ``[robustness]`` (robustness.write_outputs), from its archived results."""
    if campaign.robustness is None:
        return
    results = series_worst(read_archive(directory).results, campaign.robustness.metric)
    units = robustness.parameter_units([p.path for p in campaign.robustness.parameters],
                                       campaign.vehicle_text)
    robustness.write_outputs(directory, campaign.robustness, samples_frame(campaign), results,
                             units)


def series_worst(results: pd.DataFrame, metric: str) -> pd.DataFrame:
    """One row per series (run_id = series_id): its launch with the largest ``metric``, or
    its first failed launch (a sample of a series is the whole series, judged by its worst
    launch). Single engagements pass unchanged."""
    if (results["launch"] == 1).all() and (results["run_id"] == results["series_id"]).all():
        return results
    failed = results[results["status"] != "ok"].groupby("series_id", sort=False).head(1)
    ok = results[(results["status"] == "ok")
                 & ~results["series_id"].isin(failed["series_id"])]
    worst = ok.sort_values(metric, ascending=False, kind="stable").groupby(
        "series_id", sort=False).head(1)
    rows = pd.concat([failed, worst]).assign(run_id=lambda f: f["series_id"])
    return rows.reset_index(drop=True)


class _GatedTasks(Sequence):
    """The pending specs as the executor hands them out, each with the archive's
    ``TimeseriesGate`` made at that moment (``tasks[i]`` is read when task i is submitted)."""

    def __init__(self, specs: list[RunSpec], writer):
        self.specs, self.writer = specs, writer

    def __len__(self) -> int:
        return len(self.specs)

    def __getitem__(self, index: int):
        spec = self.specs[index]
        return spec, self.writer.timeseries_gate(spec.run_id)


def run_gated(execute: ExecuteFn, task: tuple[RunSpec, TimeseriesGate]):
    """``execute(spec)`` in a worker, without the time histories the archive cannot keep
    (``TimeseriesGate``): most runs of a "worst" archive send back their scores only.
    The outcome keeps its shape: one (record, timeseries) pair or a list of pairs."""
    spec, gate = task
    # the package's own tasks skip building the frames the gate would drop
    outcome = execute(spec, gate.wants) if execute in KEEP_AWARE else execute(spec)
    if isinstance(outcome, list):
        return [_gated(pair, gate) for pair in outcome]
    return _gated(outcome, gate)


# Task functions that take ``keep`` (the gate's ``wants``) as their second argument.
KEEP_AWARE = (execute_task, execute_run)


def _gated(pair, gate: TimeseriesGate):
    record, ts = pair
    return record, ts if ts is not None and gate.wants(record) else None


def _run_pending(executor, execute: ExecuteFn, pending: list[RunSpec], writer,
                 progress: ProgressFn | None, total: int) -> None:
    """Run ``pending`` on ``executor``, archiving each outcome (a failure as a failed row).

    A task's outcome is one (record, timeseries) pair or a list of them (a launch series);
    each pair is archived and reported, except rows already committed (a partial series
    that ran again gives them the same bits).
    """
    done = writer.completed()
    n_done = len(done)
    tasks = _GatedTasks(pending, writer)
    with contextlib.closing(executor.map_unordered(functools.partial(run_gated, execute),
                                                   tasks)) as outcomes:
        for index, outcome in outcomes:
            for record, ts in _outcome_rows(pending[index], outcome):
                if record["run_id"] in done:  # a partial series ran again: same bits
                    continue
                writer.add(record, ts)
                n_done += 1
                if progress:
                    progress(n_done, total, writer.n_failed(), record)


def _outcome_rows(spec: RunSpec, outcome) -> list[Pair]:
    """The rows of one executor outcome: a pair, a list of pairs, or failed rows for every
    row of the spec (its worker died or ran out of time)."""
    if not outcome.ok:
        return [(failed_record(row_id, base_fields(spec, launch), outcome.error), None)
                for launch, row_id in enumerate(launch_row_ids(spec), start=1)]
    return outcome.value if isinstance(outcome.value, list) else [outcome.value]
