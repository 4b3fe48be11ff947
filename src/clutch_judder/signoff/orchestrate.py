"""Sign-off orchestration: resolve the material under test, run the campaign, evaluate.

``run_signoff`` runs the sign-off campaign with the material under test added
(``campaign.expand.with_material``) and evaluates the policy on its archive.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import PLAN_NAME
from clutch_judder.archive.writer import ArchiveWriter
from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.campaign.expand import with_material
from clutch_judder.campaign.sampling import apply_sample
from clutch_judder.campaign.spec import RUN_ID_SEPARATOR, Campaign, planned_row_ids
from clutch_judder.errors import ArchiveError, InputError
from clutch_judder.inputs.fields import Document
from clutch_judder.materials.database import (MATERIAL_SUFFIXES, load_database,
                                              load_material_file, sanitise_id)
from clutch_judder.materials.kinds import KIND_MEASURED
from clutch_judder.materials.material import Material
from clutch_judder.materials.supplier_csv import import_csv
from clutch_judder.run.executor import make_executor
from clutch_judder.run.pipeline import campaign_provenance, run_campaign
from clutch_judder.settings import ArchiveSettings
from clutch_judder.signoff.evaluate import (CriterionResult, evaluate_policy, extrapolation_rows,
                                            overall_verdict)
from clutch_judder.signoff.policy import Policy, check_policy_against_campaign

# --------------------------------------------------------------------------- the material

def resolve_material(spec: str, database_dir: str | Path, material_id: str | None = None,
                     supplier: str = "", kind: str = KIND_MEASURED,
                     read_options: dict | None = None, name: str | None = None) -> Material:
    """The material under test: a ``.csv`` (imported), a material ``.toml``, or a database id.

    A CSV gets the id ``material_id`` or its sanitised file stem, the display ``name`` (default
    ``<stem> (imported from <file>)``) and ``supplier``; it is
    imported as ``kind`` (a rig's measured points by default, ``"exact"`` for a fitted
    table) with the rig-format ``read_options`` of ``rigcsv.read_rig_csv``.
    """
    path = Path(spec)
    if path.suffix.lower() == ".csv":
        return import_csv(path, material_id or sanitise_id(path.stem),
                          name or f"{path.stem} (imported from {path.name})", supplier=supplier,
                          test_conditions="supplier CSV, imported by signoff", kind=kind,
                          **(read_options or {}))
    if path.suffix.lower() in MATERIAL_SUFFIXES or path.exists():
        return load_material_file(path, material_id, supplier, imported_by="signoff")
    database = load_database(database_dir)
    if spec not in database:
        close = difflib.get_close_matches(spec, sorted(database), n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(database_dir, "MATERIAL", f"{spec!r} is not a material id in the "
                                                   f"database, nor a .toml or .csv file{hint}")
    return database[spec]


def _check_not_shadowing(material: Material, campaign: Campaign) -> None:
    """A material under test must not reuse the id of different data in the campaign."""
    for other in campaign.materials:
        if other.id == material.id and other.sha256 != material.sha256:
            raise InputError(material.path or material.id, "id",
                             f"{material.id!r} is already a material of campaign "
                             f"{campaign.name!r} with different data; choose another --id")


# --------------------------------------------------------------------------- orchestration

@dataclass(frozen=True)
class SignoffOutcome:
    """What a sign-off found: its verdict, criteria, extrapolations and its archive."""

    verdict: str
    material: Material
    policy: Policy
    criteria: tuple[CriterionResult, ...]
    extrapolated: tuple[dict, ...]
    archive_dir: Path


def signoff_provenance(campaign: Campaign, material: Material, policy: Policy) -> dict:
    """The campaign's provenance plus the policy and the material under test."""
    return {**campaign_provenance(campaign), "signoff_material": material.id,
            "policy_name": policy.name, "policy_version": policy.version,
            "policy_sha256": policy.sha256, "policy_toml": policy.text}


def prepare_signoff(material: Material, campaign: Campaign, policy: Policy) -> Campaign:
    """The sign-off campaign with the material added, checked against the policy.

    In a robustness campaign (``[robustness]``) the material runs once per sample of every
    driver and variant, with the campaign's own draws (``with_sampled_material``), so that
    a probability criterion judges it over the same scatter as the campaign's materials.
    """
    check_policy_against_campaign(policy, campaign)
    _check_not_shadowing(material, campaign)
    if campaign.robustness is not None:
        return with_sampled_material(campaign, material)
    return with_material(campaign, material)


def with_sampled_material(campaign: Campaign, material: Material) -> Campaign:
    """A robustness campaign with ``material`` run once per sample (ids
    ``<material>__<driver>__<variant>__s0001``), placed first; the samples are the ones the
    campaign drew (``RunSpec.sample``), applied as the campaign applies them."""
    added = with_material(dataclasses.replace(campaign, runs=()), material).runs
    points = {}
    for run in campaign.runs:
        if run.sample:
            points.setdefault(run.run_id.rsplit(RUN_ID_SEPARATOR, 1)[-1], run.sample)
    existing = {run.run_id for run in campaign.runs}
    ctx = Document(campaign.path, campaign.toml_text)
    # sampling.apply_sample is the one place a sample is applied to a run (driver fields,
    # vehicle overrides, mu scale).
    sampled = [apply_sample(ctx, run, point, label) for run in added
               for label, point in sorted(points.items())]
    runs = tuple(r for r in sampled if r.run_id not in existing) + campaign.runs
    used = {m.id: m for m in campaign.materials}
    used.setdefault(material.id, material)
    return dataclasses.replace(campaign, runs=runs,
                               materials=tuple(sorted(used.values(), key=lambda m: m.id)))


def check_resumable(archive_dir: Path, material: Material, policy: Policy) -> None:
    """An archive to resume must be a sign-off of the same material data and policy."""
    plan_path = Path(archive_dir) / PLAN_NAME
    try:
        provenance = json.loads(plan_path.read_text(encoding="utf-8"))["provenance"]
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(archive_dir, "--resume", "not an archive an interrupted sign-off "
                                                  "left (no readable plan.json)") from None
    stated = {"signoff_material": material.id, "policy_sha256": policy.sha256}
    for key, wanted in stated.items():
        if provenance.get(key) != wanted:
            raise InputError(archive_dir, "--resume", f"the archive's {key} is "
                             f"{provenance.get(key)!r}, not {wanted!r} of this sign-off")
    if (provenance.get("material_sha256") or {}).get(material.id) != material.sha256:
        raise InputError(archive_dir, "--resume", f"the archive signed off other data for "
                                                  f"{material.id!r} (material sha256 differs)")


def _done_rows(archive_dir: Path) -> set[str]:
    """The run ids an archive holds already (results.parquet and committed runs)."""
    try:
        return set(read_archive(archive_dir).results["run_id"])
    except ArchiveError:  # interrupted before its first results: nothing is done
        return set()


def run_signoff(material: Material, campaign: Campaign, policy: Policy, archive_dir: Path,
                jobs: int | None = None, progress: Callable | None = None,
                backend: str = "process", address: str | None = None,
                notify: Callable[[str], None] | None = None,
                resume: bool = False) -> SignoffOutcome:
    """Run the prepared campaign into ``archive_dir``, evaluate the policy, write signoff.json.

    ``backend``, ``address`` and ``notify`` are those of ``pipeline.run_campaign``. With
    ``resume`` the archive is one an interrupted sign-off of the same material and policy
    left: only its missing runs are run (the finished archive is the same bit for bit).

    The archive is created here with the sign-off provenance and then completed by
    ``pipeline.run_campaign`` (as a resume of it), so it is an ordinary campaign archive.
    The report is the caller's (``report.signoff.render_signoff_report``).
    """
    archive_dir = Path(archive_dir)
    # bad jobs / backend / unreachable scheduler: fail before the archive is created
    make_executor(jobs, backend, address, campaign.execution.run_timeout_s)
    if resume:
        check_resumable(archive_dir, material, policy)
        planned = planned_row_ids(campaign.runs)
        done = _done_rows(archive_dir)
        if notify is not None:
            notify(f"nothing to run: all {len(planned)} runs of {archive_dir} are done; "
                   "judging the archive again" if done >= set(planned) else
                   f"resuming {archive_dir}: {len(done & set(planned))}/{len(planned)} runs "
                   "already done")
    else:
        # every history kept: the sign-off report draws the candidate's worst run, which need
        # not be among the campaign's worst N
        ArchiveWriter(archive_dir, planned_row_ids(campaign.runs),
                      signoff_provenance(campaign, material, policy),
                      ArchiveSettings(timeseries="all"))
    run_campaign(campaign, archive_dir.parent, jobs=jobs, resume_dir=archive_dir,
                 backend=backend, progress=progress, address=address, notify=notify)
    results = read_archive(archive_dir).results
    curve = material.curve()
    table_range = (curve.v_min_m_s, curve.v_max_m_s)
    criteria = evaluate_policy(results, policy, material.id, table_range,
                               curve=material.smoothed(), valid_range=material.law().valid_range,
                               law=material.law())
    outcome = SignoffOutcome(overall_verdict(criteria), material, policy, tuple(criteria),
                             tuple(extrapolation_rows(results, material.id, table_range)),
                             archive_dir)
    atomic_write_text(archive_dir / "signoff.json", outcome_json(outcome))
    return outcome


def outcome_json(outcome: SignoffOutcome) -> str:
    """The verdict and criteria as JSON (for CI pipelines reading the archive)."""
    m = outcome.material
    doc = {"verdict": outcome.verdict, "material": {
        "id": m.id, "name": m.name, "revision": m.revision, "sha256": m.sha256,
        "supplier": m.supplier, "path": str(m.path) if m.path else None},
        "policy": {"name": outcome.policy.name, "version": outcome.policy.version,
                   "sha256": outcome.policy.sha256},
        "criteria": [{**asdict(c), "verdict": c.verdict,
                      "measured": c.measured if math.isfinite(c.measured) else None,
                      "probability": _json_ready(c.probability)}
                     for c in outcome.criteria],
        "extrapolated": list(outcome.extrapolated)}
    return json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n"


def _json_ready(value):
    """Non-finite floats (a probability over no run) to None, recursively."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
