"""The provenance an archive's files carry: tool version and git revision, the campaign and
its hashes, the judder band the runs were scored in, and what the archive keeps.

Every Parquet file of an archive stores it as JSON under the ``clutch_judder`` key of its
key-value metadata (a run's files only their own part, ``run_provenance``); ``plan.json``
holds it too.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import subprocess
import tomllib
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

import clutch_judder
from clutch_judder.archive.schema import (ARCHIVE_SCHEMA_VERSION, BAND_KEY, DEFAULT_BAND_HZ,
                                          PROVENANCE_KEY)
from clutch_judder.errors import ArchiveError
from clutch_judder.settings import ArchiveSettings


def _git(source_dir: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(source_dir), *args], capture_output=True,
                              text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def git_revision(source_dir: str | Path | None = None) -> str | None:
    """``git rev-parse HEAD`` of the source tree (``-dirty`` if changed); None without git."""
    where = Path(source_dir) if source_dir is not None else Path(clutch_judder.__file__).parent
    head = _git(where, "rev-parse", "HEAD")
    if not head:
        return installed_revision()
    status = _git(where, "status", "--porcelain")
    return head.strip() + ("-dirty" if status and status.strip() else "")


def installed_revision() -> str | None:
    """Outside a checkout: the revision the wheel was built from (setup.py writes it), else
    the installed version, stated as such."""
    built = Path(clutch_judder.__file__).parent / "_revision.txt"
    with contextlib.suppress(OSError, UnicodeDecodeError):
        return built.read_text(encoding="utf-8").strip() or None
    return f"unknown (installed version {clutch_judder.__version__}, not from a checkout)"


def provenance(*, campaign: str, campaign_toml: str = "", campaign_sha256: str | None = None,
               vehicle_sha256: str = "", material_sha256: Mapping[str, str] | None = None,
               source_dir: str | Path | None = None,
               band_hz: tuple[float, float] | None = None) -> dict[str, Any]:
    """The provenance record stored in every archive file (key ``clutch_judder``).

    ``campaign_sha256`` defaults to the SHA-256 of ``campaign_toml`` (UTF-8). ``band_hz``,
    the judder band [Hz] the runs were scored in, is stored under ``scoring_band_hz``.
    """
    if campaign_sha256 is None:
        campaign_sha256 = hashlib.sha256(campaign_toml.encode("utf-8")).hexdigest()
    band = {} if band_hz is None else {BAND_KEY: [float(band_hz[0]), float(band_hz[1])]}
    return {**band, 
        "tool_version": clutch_judder.__version__,
        "git_revision": git_revision(source_dir),
        "campaign": campaign,
        "campaign_sha256": campaign_sha256,
        "campaign_toml": campaign_toml,
        "vehicle_sha256": vehicle_sha256,
        "material_sha256": dict(sorted((material_sha256 or {}).items())),
        "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "schema_version": ARCHIVE_SCHEMA_VERSION,
    }


# Provenance entries that grow with the campaign; a per-run file carries only its own part.
CAMPAIGN_WIDE_KEYS = ("campaign_toml", "material_sha256")


def run_provenance(provenance: Mapping[str, Any], material: str) -> dict[str, Any]:
    """The provenance a per-run file carries: the archive's, without the campaign text and
    with only its own material's hash (the full record is in results.parquet and plan.json;
    at 1,000 runs of 500 materials the full one would be ~40 KB in every run's files)."""
    own = {k: v for k, v in provenance.items() if k not in CAMPAIGN_WIDE_KEYS}
    hashes = provenance.get("material_sha256")
    if isinstance(hashes, Mapping):
        own["material_sha256"] = {material: hashes[material]} if material in hashes else {}
    return own


def scoring_band_hz(provenance: Mapping[str, Any]) -> tuple[float, float]:
    """The judder band [Hz] an archive's runs were scored in.

    Stored under ``scoring_band_hz``; an archive written before the band was stored carries
    it only in its campaign text (``[scoring] band_hz``), read here; else the default band.
    """
    band = provenance.get(BAND_KEY)
    if band is None:
        band = _legacy_band(provenance.get("campaign_toml"))
    try:
        low, high = (float(b) for b in band)
    except (TypeError, ValueError):
        return DEFAULT_BAND_HZ
    return (low, high) if low < high else DEFAULT_BAND_HZ


def _legacy_band(campaign_toml: Any) -> Any:
    """``[scoring] band_hz`` of the campaign text of an archive that predates ``BAND_KEY``."""
    try:
        doc = tomllib.loads(campaign_toml or "")
        return doc.get("scoring", {}).get("band_hz", DEFAULT_BAND_HZ)
    except (tomllib.TOMLDecodeError, TypeError, AttributeError):
        return DEFAULT_BAND_HZ


def metadata_bytes(metadata: Mapping[str, Any] | None) -> dict[bytes, bytes]:
    """The Parquet key-value metadata holding ``metadata`` as JSON under ``clutch_judder``
    ({} for None); ``ArchiveError`` if it is not plain JSON data."""
    if metadata is None:
        return {}
    try:
        text = json.dumps(dict(metadata), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ArchiveError(f"provenance is not plain JSON data: {exc}") from None
    return {PROVENANCE_KEY.encode(): text.encode("utf-8")}


KEEP_KEY = "archive"


def keep_dict(keep: ArchiveSettings) -> dict[str, Any]:
    """The ``[archive]`` settings as the provenance stores them (``KEEP_KEY``)."""
    return {"timeseries": keep.timeseries, "worst_n": keep.worst_n}


def keep_settings(provenance: Mapping[str, Any]) -> ArchiveSettings:
    """The ``[archive]`` settings an archive was written with (schema 1: every run kept)."""
    stored = provenance.get(KEEP_KEY)
    if not isinstance(stored, Mapping):
        return ArchiveSettings(timeseries="all")
    try:
        return ArchiveSettings(**stored)
    except (TypeError, ValueError) as exc:
        raise ArchiveError(f"stored [archive] settings are not valid: {exc}") from None


def plan_provenance(provenance: Mapping[str, Any],
                    keep: ArchiveSettings = ArchiveSettings()) -> dict[str, Any]:
    """The provenance an archive's plan and files carry: ``provenance`` with the schema
    version and what the archive keeps (``[archive]``)."""
    return {**dict(provenance), "schema_version": ARCHIVE_SCHEMA_VERSION,
            KEEP_KEY: keep_dict(keep)}
