"""Rebuilding what an archive derives from its campaign: ``plan.json`` (the planned run ids
and provenance) when it is missing or unreadable in a folder that holds committed runs.

``ArchiveWriter.resume`` calls ``plan_or_rebuilt``; the runs it finds damaged (a marker
that cannot be read, a time-series file that fails its checksum) it redoes itself
(``writer``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Mapping

from clutch_judder.archive.files import check_schema_version, marker_ids
from clutch_judder.archive.provenance import CAMPAIGN_WIDE_KEYS, metadata_bytes
from clutch_judder.archive.reader import stored_provenance
from clutch_judder.archive.schema import (ARCHIVE_SCHEMA_VERSION, PLAN_NAME, RESULTS_NAME,
                                          one_line, validate_run_id)
from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.errors import ArchiveError


def plan_or_rebuilt(directory: Path,
                    rebuild_plan: Callable[[], tuple[list[str], Mapping[str, Any]]] | None,
                    notes: list[str]) -> tuple[list[str], dict[str, Any]]:
    """``read_plan``, or, when ``plan.json`` is missing or unreadable in a folder that holds
    committed runs or results, the plan ``rebuild_plan()`` gives, written back atomically."""
    path = directory / PLAN_NAME
    try:
        return read_plan(path)
    except UnreadablePlanError as exc:
        if rebuild_plan is None or (not marker_ids(directory)
                                    and not (directory / RESULTS_NAME).exists()):
            raise
        problem = exc
    rebuild = rebuild_plan()
    ids, stored = list(rebuild[0]), stored_provenance(directory)
    if stored and stored.get("campaign_sha256") != rebuild[1].get("campaign_sha256"):
        raise ArchiveError(f"{problem}; not rebuilt: the archive's runs were made from a "
                           "different campaign file") from None
    prov = {**dict(rebuild[1]), **stored}
    for key in CAMPAIGN_WIDE_KEYS:  # a marker holds only its own part of these
        prov[key] = rebuild[1].get(key, prov.get(key))
    prov["schema_version"] = ARCHIVE_SCHEMA_VERSION
    plan = {"format": "clutch_judder.plan", "schema_version": ARCHIVE_SCHEMA_VERSION,
            "planned_run_ids": [validate_run_id(r) for r in ids], "provenance": prov}
    metadata_bytes(prov)
    atomic_write_text(path, json.dumps(plan, indent=1, sort_keys=True))
    notes.append(f"{problem}; rebuilt from the campaign file ({len(ids)} planned runs)")
    return ids, prov


class UnreadablePlanError(ArchiveError):
    """``plan.json`` is missing, not JSON, or lacks its entries (a resume may rebuild it)."""


def read_plan(path: Path) -> tuple[list[str], dict[str, Any]]:
    """(planned run ids, provenance) of ``plan.json`` for a resume: ``UnreadablePlanError``
    if it is missing or unreadable, ``ArchiveError`` if another schema wrote it."""
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UnreadablePlanError(f"{path.parent}: no {PLAN_NAME}; "
                                  "not an archive that can be resumed") from None
    except (OSError, ValueError) as exc:
        raise UnreadablePlanError(f"{path}: unreadable plan ({one_line(exc)})") from None
    ids = plan.get("planned_run_ids") if isinstance(plan, dict) else None
    prov = plan.get("provenance") if isinstance(plan, dict) else None
    if not isinstance(ids, list) or not isinstance(prov, dict):
        raise UnreadablePlanError(f"{path}: plan lacks planned_run_ids / provenance")
    check_schema_version(path, plan)
    if plan.get("schema_version") != ARCHIVE_SCHEMA_VERSION:
        raise ArchiveError(f"{path.parent}: written with archive schema "
                           f"{plan.get('schema_version')} (this version writes "
                           f"{ARCHIVE_SCHEMA_VERSION}); it can be reported on but not "
                           "resumed: run the campaign again")
    return [validate_run_id(r) for r in ids], prov
