"""Campaign archives: atomic Parquet files, incremental results, provenance, checked reading.

Layout of an archive directory (docs/architecture.md "Archive")::

    plan.json                      planned run ids, what to keep, provenance (written first)
    results.parquet                one row per completed run, in planned order
    materials.parquet              material, slip_speed_m_s, mu
    timeseries/<run_id>.parquet    a kept run's time histories (a Parquet dataset, one file
                                   per run, each history stored once), written before ...
    runs/<run_id>.result.parquet   ... the run's result row: the run's commit marker (with
                                   the SHA-256 of that time-series file, checked on read)

Which runs keep time histories is the campaign's ``[archive]`` (``settings.ArchiveSettings``):
"worst" keeps the files of the current ``worst_n`` worst runs while the campaign runs, and
removes a file as soon as its run drops out (a run that is not among the worst when it
arrives can never become so later, so nothing is written twice); ``finalize`` prunes again,
so an interrupted and resumed archive keeps exactly the same files. Signals are stored as
float32 (24-bit mantissa: relative precision 6e-8, e.g. 0.0002 rpm at 3,000 rpm), time as
float64 and ``stuck`` as int8; scores are computed from the float64 signals before storage.

What is damaged is reported, never trusted and never fatal where it can be rebuilt:
``read_archive`` rebuilds results.parquet from the markers and notes what it skipped
(``Archive.notes``); ``ArchiveWriter.resume`` redoes a run whose marker or time-series file
is damaged and rebuilds plan.json (from the campaign's plan) and materials.parquet; a newer
schema number is refused by every reader (``check_schema_version``).

Schema version 1 (a consolidated ``timeseries.parquet`` plus ``runs/<id>.timeseries
.parquet``, float64) is still read by ``read_archive``.

Every file is written to a temporary file in the same directory, fsync'ed and moved into
place with ``os.replace``, so a reader (or a resume after Ctrl-C / SIGKILL) only ever sees
complete files. Rows are ordered by the planned run order, never by completion order, so the
same inputs give the same data whatever the number of jobs and however often interrupted;
``wall_time_s`` is the only column that is not deterministic. Parquet is read and written
with pyarrow only; nothing is pickled.
"""

from __future__ import annotations

import contextlib
import hashlib
import heapq
import io
import json
import math
import os
import re
import stat
import subprocess
import time
import tomllib
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

import clutch_judder
from clutch_judder.scoring import record as scores
from clutch_judder.atomicfile import (atomic_file, atomic_write_text, fsync_dir,  # noqa: F401
                                      remove_stale_temp_files)
from clutch_judder.errors import ArchiveError
from clutch_judder.settings import MAX_RUN_ID_CHARS, ArchiveSettings, ScoringSettings

ARCHIVE_SCHEMA_VERSION = 2
PROVENANCE_KEY = "clutch_judder"
PLAN_NAME = "plan.json"
RESULTS_NAME = "results.parquet"
TIMESERIES_NAME = "timeseries.parquet"  # schema 1 only (consolidated)
TIMESERIES_DIR = "timeseries"
MATERIALS_NAME = "materials.parquet"
RUNS_DIR = "runs"
RUN_ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
PARQUET_COMPRESSION = "zstd"
BAND_KEY = "scoring_band_hz"
DEFAULT_BAND_HZ = tuple(ScoringSettings().band_hz)

_STR, _F64, _I64, _I8 = pa.string(), pa.float64(), pa.int64(), pa.int8()
_F32 = pa.float32()

_ARROW_TYPES = {"string": _STR, "float64": _F64, "int64": _I64, "int8": _I8}


def _arrow_columns(columns) -> dict[str, tuple[pa.DataType, str, str]]:
    """column -> (pyarrow type, unit, description) from ``scores.Column`` entries, in order."""
    return {c.name: (_ARROW_TYPES[c.dtype], c.unit, c.description) for c in columns}


# The registry (``scores``) is the one declaration; the order is the column order on disk.
RESULT_COLUMNS = _arrow_columns(scores.RESULT_COLUMNS)
TIMESERIES_COLUMNS = _arrow_columns(scores.timeseries_columns())

MATERIAL_COLUMNS: dict[str, tuple[pa.DataType, str, str]] = {
    "material": (_STR, "", "material id"),
    "slip_speed_m_s": (_F64, "m/s", "slip speed of a tabulated point"),
    "mu": (_F64, "1", "friction coefficient at that slip speed"),
}


def _schema(columns: Mapping[str, tuple[pa.DataType, str, str]]) -> pa.Schema:
    return pa.schema([
        pa.field(name, typ, nullable=True, metadata={"unit": unit, "description": text})
        for name, (typ, unit, text) in columns.items()
    ])


RESULT_SCHEMA = _schema(RESULT_COLUMNS)
TIMESERIES_SCHEMA = _schema(TIMESERIES_COLUMNS)  # as read back (and schema-1 files)
# As stored from schema 2 on: float32 signals, float64 time, the rest as declared.
STORED_TIMESERIES_SCHEMA = _schema({
    name: (_F32 if typ == _F64 and name != "time_s" else typ, unit, text)
    for name, (typ, unit, text) in TIMESERIES_COLUMNS.items()})
MATERIAL_SCHEMA = _schema(MATERIAL_COLUMNS)


# ---------------------------------------------------------------------------------- provenance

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
_CAMPAIGN_WIDE_KEYS = ("campaign_toml", "material_sha256")


def run_provenance(provenance: Mapping[str, Any], material: str) -> dict[str, Any]:
    """The provenance a per-run file carries: the archive's, without the campaign text and
    with only its own material's hash (the full record is in results.parquet and plan.json;
    at 1,000 runs of 500 materials the full one would be ~40 KB in every run's files)."""
    own = {k: v for k, v in provenance.items() if k not in _CAMPAIGN_WIDE_KEYS}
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


def _metadata_bytes(metadata: Mapping[str, Any] | None) -> dict[bytes, bytes]:
    if metadata is None:
        return {}
    try:
        text = json.dumps(dict(metadata), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ArchiveError(f"provenance is not plain JSON data: {exc}") from None
    return {PROVENANCE_KEY.encode(): text.encode("utf-8")}


# ------------------------------------------------------------------------------ atomic writing

def _as_table(table_or_df: pa.Table | pd.DataFrame) -> pa.Table:
    if isinstance(table_or_df, pd.DataFrame):
        return pa.Table.from_pandas(table_or_df, preserve_index=False)
    return table_or_df


def _with_metadata(table: pa.Table, metadata: Mapping[str, Any] | None) -> pa.Table:
    # replaces pandas' own metadata too, so the bytes do not depend on how a table was built
    return table.replace_schema_metadata(_metadata_bytes(metadata))


def atomic_write_parquet(table_or_df: pa.Table | pd.DataFrame, path: str | Path,
                         metadata: Mapping[str, Any] | None = None,
                         dictionary: bool | list[str] = True) -> Path:
    """Write a table (or DataFrame, index dropped) to ``path`` atomically.

    ``metadata`` (plain JSON data) is stored as the ``clutch_judder`` key-value metadata;
    ``dictionary``: the columns Parquet may dictionary-encode (True: all; an encoding, the
    values read back the same).
    """
    table = _with_metadata(_as_table(table_or_df), metadata)
    with atomic_file(path) as handle:
        pq.write_table(table, handle, compression=PARQUET_COMPRESSION, use_dictionary=dictionary)
    return Path(path)


def write_timeseries_file(table: pa.Table, path: Path,
                          metadata: Mapping[str, Any] | None) -> str:
    """Write one run's stored time histories atomically (``atomic_write_parquet``'s bytes);
    returns the SHA-256 (hex) of the file as written, which its commit marker records."""
    buffer = io.BytesIO()
    pq.write_table(_with_metadata(table, metadata), buffer, compression=PARQUET_COMPRESSION,
                   use_dictionary=TIMESERIES_DICTIONARY)
    data = buffer.getvalue()
    with atomic_file(path) as handle:
        handle.write(data)
    return hashlib.sha256(data).hexdigest()


def file_sha256(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# A run's time histories are dictionary-encoded in their run_id column only: the signals
# are ~9,000 distinct floats each, whose dictionary pages Parquet builds and then abandons;
# without them a 9 s run writes in ~3 ms instead of ~7.5 ms and takes ~30 % less space.
TIMESERIES_DICTIONARY = ["run_id"]


# A run's commit marker (``runs/<id>.result.parquet``): its one row and its provenance,
# without the registry's field metadata (units and descriptions are in results.parquet),
# uncompressed, without statistics or dictionaries: ~8 KB and ~1.1 ms to write instead of
# ~17 KB and ~1.9 ms. Read back with ``_read_checked`` like any results file.
MARKER_SCHEMA = pa.schema([pa.field(f.name, f.type) for f in RESULT_SCHEMA])


# The marker's key-value entry holding the SHA-256 (hex) of the run's time-series file, when
# the run kept one as it was committed; beside the provenance, not in it (the provenance is
# the archive's, the same for every run).
TIMESERIES_SHA256_KEY = "timeseries_sha256"


def write_run_marker(path: Path, row: Mapping[str, Any],
                     metadata: Mapping[str, Any] | None,
                     timeseries_sha256: str | None = None) -> Path:
    """Write one checked result row as a run's commit marker, atomically; the fsync of the
    ``runs/`` folder is the caller's (``ArchiveWriter`` does one per results rewrite).
    ``timeseries_sha256``: the checksum of the time-series file written just before."""
    table = pa.Table.from_pylist([dict(row)], schema=MARKER_SCHEMA)
    meta = _metadata_bytes(metadata)
    if timeseries_sha256 is not None:
        meta[TIMESERIES_SHA256_KEY.encode()] = timeseries_sha256.encode("ascii")
    table = table.replace_schema_metadata(meta)
    with atomic_file(path, sync_dir=False) as handle:  # the writer syncs runs/ in batches
        pq.write_table(table, handle, compression="none", write_statistics=False,
                       use_dictionary=False)
    return Path(path)


def validate_run_id(run_id: Any) -> str:
    """Return ``run_id`` if it is safe to use in a file name, else raise ArchiveError."""
    if not isinstance(run_id, str) or not RUN_ID_PATTERN.match(run_id):
        raise ArchiveError(f"run id {run_id!r} is not a safe file name "
                           f"(expected {RUN_ID_PATTERN.pattern})")
    if len(run_id) > MAX_RUN_ID_CHARS:
        raise ArchiveError(f"run id {run_id[:40]!r}... is longer than "
                           f"{MAX_RUN_ID_CHARS} characters")
    return run_id


def safe_child(directory: str | Path, name: str) -> Path:
    """``directory / name``, refusing any result that resolves outside ``directory``."""
    root = Path(directory).resolve()
    target = (root / name).resolve()
    if target == root or not target.is_relative_to(root):
        raise ArchiveError(f"path {name!r} escapes the output folder {root}")
    return target


def run_file(directory: str | Path, run_id: str, kind: str) -> Path:
    """``<directory>/runs/<run_id>.<kind>.parquet`` (kind: 'result' or 'timeseries'), checked."""
    if kind not in ("result", "timeseries"):
        raise ValueError(f"unknown run file kind {kind!r}")
    runs = safe_child(directory, RUNS_DIR)
    return safe_child(runs, f"{validate_run_id(run_id)}.{kind}.parquet")


def timeseries_file(directory: str | Path, run_id: str) -> Path:
    """``<directory>/timeseries/<run_id>.parquet``: one run's stored time histories, checked."""
    folder = safe_child(directory, TIMESERIES_DIR)
    return safe_child(folder, f"{validate_run_id(run_id)}.parquet")


def _plain_child(root: Path, folder: str, name: str) -> Path:
    """``safe_child(safe_child(root, folder), name)`` for a resolved ``root`` and a checked
    file name (``validate_run_id``: no separator, no leading dot), with two ``lstat`` calls
    instead of resolving four paths (~0.2 ms, per run): when neither the folder nor the file
    is a symbolic link, the file is ``root/folder/name``, inside ``root``; anything else
    (a link, a missing folder) takes the full check."""
    parent = root / folder
    target = parent / name
    try:
        if stat.S_ISDIR(os.lstat(parent).st_mode):
            try:
                if not stat.S_ISLNK(os.lstat(target).st_mode):
                    return target
            except FileNotFoundError:
                return target
    except OSError:
        pass
    return safe_child(safe_child(root, folder), name)


def _coerce(column: str, value: Any) -> Any:
    typ = RESULT_COLUMNS[column][0]
    if typ == _STR:
        if not isinstance(value, str):
            raise ArchiveError(f"result column {column!r}: expected text, got {value!r}")
        return value
    if typ == _I64:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise ArchiveError(f"result column {column!r}: expected an integer, got {value!r}")
        return int(value)
    if value is None:
        return math.nan
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ArchiveError(f"result column {column!r}: expected a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ArchiveError(f"result column {column!r}: expected a number, got {value!r}") from None


def _check_record(record: Mapping[str, Any]) -> dict[str, Any]:
    missing = [c for c in RESULT_COLUMNS if c not in record]
    unknown = [c for c in record if c not in RESULT_COLUMNS]
    if missing or unknown:
        raise ArchiveError(f"result record {record.get('run_id')!r}: missing columns {missing}, "
                           f"unknown columns {unknown}")
    row = {c: _coerce(c, record[c]) for c in RESULT_COLUMNS}
    validate_run_id(row["run_id"])
    if row["status"] not in ("ok", "failed"):
        raise ArchiveError(f"result {row['run_id']}: status {row['status']!r} is not ok/failed")
    if row["verdict"] not in ("pass", "fail", ""):
        raise ArchiveError(f"result {row['run_id']}: verdict {row['verdict']!r} "
                           "is not pass/fail/''")
    return row


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def failed_record(run_id: str, base_fields: Mapping[str, Any], error: str) -> dict[str, Any]:
    """A result row of a run that failed: NaN / 0 / '' for everything it could not compute.

    ``base_fields`` supplies what is known anyway (campaign, material, driver, wall_time_s...).
    """
    unknown = [c for c in base_fields if c not in RESULT_COLUMNS]
    if unknown:
        raise ArchiveError(f"failed record {run_id!r}: unknown columns {unknown}")
    empty = {_STR: "", _F64: math.nan, _I64: 0}
    record = {c: empty[typ] for c, (typ, _, _) in RESULT_COLUMNS.items()}
    record.update(base_fields)
    record.update(run_id=run_id, status="failed", error=_one_line(error) or "unknown error",
                  verdict="")
    return record


def _results_table(rows: list[dict[str, Any]]) -> pa.Table:
    return pa.Table.from_pylist(rows, schema=RESULT_SCHEMA)


def timeseries_table(run_id: str, frame: pd.DataFrame) -> pa.Table:
    """One run's time histories as stored (``STORED_TIMESERIES_SCHEMA``), columns checked.

    Each signal is converted to its declared type and then to its stored one (float32) in
    numpy, the same round-to-nearest as Arrow's cast (overflow to inf included); the run id
    column is one repeated value (~2 ms less than building and casting the table in Arrow).
    """
    _check_timeseries_frame(run_id, frame)
    arrays = []
    with np.errstate(over="ignore"):  # as Arrow's float64 -> float32 cast: inf, no warning
        for field, (typ, _, _) in zip(STORED_TIMESERIES_SCHEMA, TIMESERIES_COLUMNS.values()):
            if field.name == "run_id":
                arrays.append(pa.repeat(pa.scalar(run_id, _STR), len(frame)))
                continue
            declared = np.asarray(frame[field.name]).astype(typ.to_pandas_dtype())
            arrays.append(pa.array(declared.astype(field.type.to_pandas_dtype(), copy=False),
                                   field.type))
    return pa.Table.from_arrays(arrays, schema=STORED_TIMESERIES_SCHEMA)


def _check_timeseries_frame(run_id: str, frame: pd.DataFrame) -> None:
    expected = [c for c in TIMESERIES_COLUMNS if c != "run_id"]
    missing = [c for c in expected if c not in frame.columns]
    unknown = [c for c in frame.columns if c not in TIMESERIES_COLUMNS or c == "run_id"]
    if missing or unknown:
        raise ArchiveError(f"time series of {run_id}: missing columns {missing}, "
                           f"unknown columns {unknown}")
    stuck = np.asarray(frame["stuck"])
    if not np.isin(stuck, (0, 1)).all():
        raise ArchiveError(f"time series of {run_id}: 'stuck' holds values other than 0/1")


# ---------------------------------------------------------------------------------- reading

# Columns added to the results and the time series after archive schema 2 was first
# written (issue 12): an archive written before them lacks them and reads back with these
# values (one launch per series, no temperature, no forcing, inside the friction data, no
# stored fail reason: the report recomputes it from the scores), so its report still renders; any other missing column is an error.
LATER_COLUMNS = {
    "launch": lambda t: pa.array(np.ones(t.num_rows, dtype=np.int64)),
    "series_id": lambda t: t.column("run_id"),
    "judder_kind": lambda t: pa.array([""] * t.num_rows, _STR),
    "fail_reason": lambda t: pa.array([""] * t.num_rows, _STR),
    **{name: (lambda t: pa.array(np.full(t.num_rows, np.nan)))
       for name in ("interface_temperature_max_c", "forced_amplitude_m_s2", "slip_window_s",
                    "temperature_beyond_data_c", "pressure_beyond_data_mpa",
                    "interface_temperature_c", "flywheel_face_temperature_c",
                    "plate_face_temperature_c", "linear_growth_rate_1_s",
                    "least_stable_critical_dmu_dv_s_m",
                    "least_stable_slip_speed_m_s", "least_stable_dmu_dv_s_m",
                    "least_stable_temperature_c", "least_stable_pressure_mpa",
                    "self_excited_s", "self_excited_slip_min_m_s", "self_excited_slip_max_m_s",
                    "linear_buildup_np",
                    "interface_temperature_min_c",
                    "contact_pressure_max_mpa")},
    # before issue 18 damping_ratio was the mean-slope figure; the stability columns of the
    # take-up (scoring/stability.py) are unknown there
    "mean_slope_damping_ratio": lambda t: t.column("damping_ratio"),
    **{name: (lambda t: pa.array([""] * t.num_rows, _STR))
       for name in ("stability_agreement", "stability_explanation")},
}


def _read_checked(path: Path, schema: pa.Schema, **kwargs) -> pa.Table:
    """Read a Parquet file and check it has every column of ``schema`` with the right type
    (a ``LATER_COLUMNS`` column it lacks is filled in)."""
    try:
        actual = pq.read_schema(path)
    except FileNotFoundError:
        raise ArchiveError(f"{path}: file not found") from None
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: not a readable Parquet file ({_one_line(exc)})") from None
    later = [n for n in schema.names if n not in actual.names and n in LATER_COLUMNS]
    present = pa.schema([f for f in schema if f.name not in later])
    _check_schema(path, actual, present)
    try:
        table = pq.read_table(path, columns=present.names, **kwargs)
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: not a readable Parquet file ({_one_line(exc)})") from None
    if not later:
        return table
    columns = {n: table.column(n) for n in present.names}
    columns.update({n: LATER_COLUMNS[n](table) for n in later})
    return pa.Table.from_arrays([columns[n].cast(schema.field(n).type) for n in schema.names],
                                schema=pa.schema([f.remove_metadata() for f in schema]))


def _check_schema(path: Path, actual: pa.Schema, expected: pa.Schema) -> None:
    missing = [f.name for f in expected if f.name not in actual.names]
    if missing:
        raise ArchiveError(f"{path}: missing columns {missing}")
    wrong = [f"{f.name} is {actual.field(f.name).type}, expected {f.type}"
             for f in expected if actual.field(f.name).type != f.type]
    if wrong:
        raise ArchiveError(f"{path}: wrong column types: {'; '.join(wrong)}")


def read_provenance(path: str | Path) -> dict[str, Any]:
    """The ``clutch_judder`` provenance JSON of one Parquet file."""
    path = Path(path)
    try:
        meta = pq.read_schema(path).metadata or {}
        return json.loads(meta[PROVENANCE_KEY.encode()])
    except KeyError:
        raise ArchiveError(f"{path}: no '{PROVENANCE_KEY}' provenance metadata") from None
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: unreadable provenance ({_one_line(exc)})") from None


@dataclass
class Archive:
    """A campaign archive read back: the results table, its provenance and its location."""

    results: pd.DataFrame
    provenance: dict[str, Any]
    path: Path
    # What reading skipped or rebuilt, one line each (the CLI prints them as notes), and
    # the runs whose time histories could not be read: run id -> why.
    notes: list[str] = field(default_factory=list)
    unreadable: dict[str, str] = field(default_factory=dict)

    def skip_unreadable(self, run_id: str, reason: str) -> None:
        """Record that ``run_id``'s time histories are left out of a report, and why."""
        self.unreadable[run_id] = reason
        self.notes.append(f"{reason}; its figures are left out (run --resume simulates it "
                          "again)")

    @property
    def schema_version(self) -> int:
        """The archive layout's version (1: consolidated ``timeseries.parquet``)."""
        try:
            return int(self.provenance.get("schema_version", 1))
        except (TypeError, ValueError):
            return 1

    def _check_run(self, run_id: str) -> None:
        validate_run_id(run_id)
        if run_id not in set(self.results["run_id"]):
            raise ArchiveError(f"{self.path}: no run {run_id!r} in the results")

    def timeseries_run_ids(self) -> list[str]:
        """The runs (planned order) whose time histories the archive holds."""
        ids = list(self.results["run_id"])
        if self.schema_version < 2:
            return _legacy_timeseries_ids(self.path, ids)
        folder = safe_child(self.path, TIMESERIES_DIR)
        held = {p.name.removesuffix(".parquet") for p in folder.glob("*.parquet")} \
            if folder.is_dir() else set()  # one listing, not one lookup per run
        return [run_id for run_id in ids if run_id in held]

    def timeseries(self, run_id: str | None = None) -> pd.DataFrame:
        """Time histories of one run (or of every run that kept them), as float64, read lazily.

        Empty (with every column) for a run whose histories were not kept.
        """
        if run_id is not None:
            self._check_run(run_id)
        ids = list(self.results["run_id"]) if run_id is None else [run_id]
        if self.schema_version < 2:
            return _legacy_timeseries(self.path, ids, run_id)
        tables = [_read_checked(verified_timeseries_file(self.path, i),
                                STORED_TIMESERIES_SCHEMA)
                  for i in ids if timeseries_file(self.path, i).exists()]
        stored = pa.concat_tables([STORED_TIMESERIES_SCHEMA.empty_table(), *tables])
        return stored.cast(TIMESERIES_SCHEMA).to_pandas()

    def materials(self) -> pd.DataFrame:
        """The mu-v tables of the materials used (empty if none were stored)."""
        path = self.path / MATERIALS_NAME
        if not path.exists():
            return MATERIAL_SCHEMA.empty_table().to_pandas()
        try:
            return _read_checked(path, MATERIAL_SCHEMA).to_pandas()
        except ArchiveError as exc:  # derived from the campaign: a resume rewrites it
            self.notes.append(f"{exc}; the friction curves are left out (run --resume "
                              "with the campaign file rebuilds it)")
            return MATERIAL_SCHEMA.empty_table().to_pandas()


def _legacy_timeseries(root: Path, ids: list[str], run_id: str | None) -> pd.DataFrame:
    """Schema 1: the consolidated ``timeseries.parquet`` (row-group filter on run_id) of a
    finished campaign, else the ``runs/<id>.timeseries.parquet`` of an interrupted one."""
    consolidated = root / TIMESERIES_NAME
    if consolidated.exists():
        filters = None if run_id is None else [("run_id", "==", run_id)]
        return _read_checked(consolidated, TIMESERIES_SCHEMA, filters=filters).to_pandas()
    tables = [_read_checked(p, TIMESERIES_SCHEMA) for p in
              (run_file(root, i, "timeseries") for i in ids) if p.exists()]
    return pa.concat_tables([TIMESERIES_SCHEMA.empty_table(), *tables]).to_pandas()


def _legacy_timeseries_ids(root: Path, ids: list[str]) -> list[str]:
    """Schema 1: the runs with rows in ``timeseries.parquet`` (or a per-run file)."""
    consolidated = root / TIMESERIES_NAME
    if consolidated.exists():
        held = set(_read_checked(consolidated, pa.schema([TIMESERIES_SCHEMA.field("run_id")]))
                   .column("run_id").to_pylist())
        return [i for i in ids if i in held]
    return [i for i in ids if run_file(root, i, "timeseries").exists()]


def read_archive(directory: str | Path) -> Archive:
    """Open an archive directory, checking ``results.parquet`` against the expected schema."""
    root = Path(directory)
    if not root.is_dir():
        raise ArchiveError(f"{root}: " + ("not a directory; give the archive directory"
                                          if root.exists() else "archive directory not found"))
    path = root / RESULTS_NAME
    if not path.exists() and not (root / PLAN_NAME).exists() and not _marker_ids(root):
        raise ArchiveError(not_an_archive(root))
    notes: list[str] = []
    plan = _readable_plan(root, notes)
    try:
        table, prov = _read_checked(path, RESULT_SCHEMA), read_provenance(path)
    except ArchiveError as exc:
        prov = plan[1] if plan is not None else _stored_provenance(root)
        if not prov or not _marker_ids(root):
            raise
        table = _results_table([])
        notes.append(f"{exc}; rebuilt from the run markers in {RUNS_DIR}/ "
                     "(run --resume with the campaign file rewrites it)")
    check_schema_version(path, prov)
    table = _with_committed_runs(root, table, plan[0] if plan else None, notes)
    return Archive(results=table.to_pandas(), provenance=prov, path=root, notes=notes)


def not_an_archive(root: Path) -> str:
    """The message for a directory that holds no archive (no results.parquet, no plan): it
    names up to three archives found one or two levels below (the campaign folder and its
    time stamps), the folder one probably meant."""
    below = sorted(p.parent for pattern in ("*/" + RESULTS_NAME, "*/*/" + RESULTS_NAME)
                   for p in root.glob(pattern))
    hint = (f"; archives below it: {', '.join(str(p) for p in below[-3:])}" if below
            else "; give a folder that 'clutch-judder run' wrote (<out>/<campaign>/<stamp>)")
    return f"{root}: not a clutch-judder archive (no {RESULTS_NAME}){hint}"


MARKER_SUFFIX = ".result.parquet"


class NewerSchemaError(ArchiveError):
    """A file written by a newer archive schema than this version reads."""


def check_schema_version(path: Path, provenance: Mapping[str, Any]) -> None:
    """Refuse a file written by a newer archive schema than this version reads: its layout
    or columns may mean something else (an older one is read as documented)."""
    version = provenance.get("schema_version", 1)
    if isinstance(version, bool) or not isinstance(version, int):
        raise ArchiveError(f"{path}: schema_version {version!r} is not a whole number")
    if version > ARCHIVE_SCHEMA_VERSION:
        raise NewerSchemaError(f"{path}: written with archive schema {version}, newer than the "
                           f"{ARCHIVE_SCHEMA_VERSION} this version of clutch-judder reads; "
                           "use a newer version")


def _marker_ids(root: Path) -> list[str]:
    """The run ids of the commit markers in ``runs/`` (unchecked names), sorted."""
    runs = root / RUNS_DIR
    if not runs.is_dir():
        return []
    return sorted(name.removesuffix(MARKER_SUFFIX) for name in os.listdir(runs)
                  if name.endswith(MARKER_SUFFIX) and not name.startswith("."))


def _with_committed_runs(root: Path, table: pa.Table, planned: list[str] | None,
                         notes: list[str]) -> pa.Table:
    """``results.parquet`` plus the committed runs it does not hold yet, in planned order.

    While a campaign runs, the writer rewrites results.parquet at most every
    ``RESULTS_REWRITE_S`` (and at the end), but commits each run at once with its marker
    ``runs/<id>.result.parquet``: a live or interrupted archive read here shows every
    committed run. A marker that cannot be read is left out with a note (a resume runs it
    again). Without a readable plan (``planned`` None) the markers follow results.parquet's
    rows in run-id order, with a note.
    """
    markers = _marker_ids(root)
    if not markers:
        return table
    listed = table.column("run_id").to_pylist()
    have = set(listed)
    if planned is None:
        order = {run_id: i for i, run_id in enumerate(listed)}
        order.update({r: len(order) + i for i, r in enumerate(markers) if r not in have})
    else:
        order = {run_id: i for i, run_id in enumerate(planned)}
    missing = sorted((r for r in markers if r in order and r not in have), key=order.get)
    extra = [row for row in (_read_marker(root, r, notes) for r in missing) if row is not None]
    if planned is None and extra:
        notes.append(f"{root / PLAN_NAME}: missing or unreadable; {len(extra)} committed runs "
                     "not in results.parquet follow it in run-id order (run --resume with "
                     "the campaign file rebuilds the plan)")
    if not extra:
        return table
    rows = sorted(table.to_pylist() + extra, key=lambda r: order.get(r["run_id"], len(order)))
    return _results_table(rows)


def _readable_plan(root: Path, notes: list[str]) -> tuple[list[str], dict[str, Any]] | None:
    """(planned run ids, provenance) of ``plan.json``; None (with a note if the file exists)
    when it is missing or unreadable; an ``ArchiveError`` for a newer schema's plan."""
    path = root / PLAN_NAME
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
        ids = [str(run_id) for run_id in plan["planned_run_ids"]]
        prov = plan["provenance"]
        if not isinstance(prov, dict):
            raise TypeError("provenance is not a table")
    except FileNotFoundError:
        return None
    except (OSError, ValueError, TypeError, KeyError) as exc:
        notes.append(f"{path}: unreadable plan ({_one_line(exc)})")
        return None
    check_schema_version(path, plan)
    return ids, prov


def _read_marker(root: Path, run_id: str, notes: list[str]) -> dict[str, Any] | None:
    """The result row a run's commit marker holds; None (with a note) if it is damaged."""
    try:
        return _read_marker_checked(root, run_id)
    except ArchiveError as exc:
        notes.append(f"{exc}; the run is left out (run --resume simulates it again)")
        return None


def recorded_timeseries_sha256(root: Path, run_id: str) -> str | None:
    """The SHA-256 a run's commit marker recorded for its time-series file; None if it
    recorded none (an archive written before checksums, or no marker)."""
    path = run_file(root, run_id, "result")
    try:
        meta = pq.read_schema(path).metadata or {}
    except FileNotFoundError:
        return None
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: not a readable Parquet file ({_one_line(exc)})") from None
    value = meta.get(TIMESERIES_SHA256_KEY.encode())
    return value.decode("ascii", "replace") if value else None


def verified_timeseries_file(root: Path, run_id: str) -> Path:
    """A run's time-series file, its bytes checked against the SHA-256 its commit marker
    recorded; ``ArchiveError`` if they differ (a damaged file: flipped bits decode to wrong
    numbers). A file whose run recorded no checksum is returned unchecked."""
    path = timeseries_file(root, run_id)
    expected = recorded_timeseries_sha256(root, run_id)
    if expected is None:
        return path
    try:
        actual = file_sha256(path)
    except OSError as exc:
        raise ArchiveError(f"{path}: unreadable ({_one_line(exc)})") from None
    if actual != expected:
        raise ArchiveError(f"{path}: damaged: its SHA-256 {actual[:16]}... differs from the "
                           f"{expected[:16]}... recorded when its run was committed")
    return path


def _read_marker_checked(root: Path, run_id: str) -> dict[str, Any]:
    """A run's commit marker: its one row, checked (schema, run id, the archive schema of
    its provenance: a newer one is refused)."""
    path = run_file(root, run_id, "result")
    rows = _read_checked(path, RESULT_SCHEMA).to_pylist()
    if len(rows) != 1 or rows[0]["run_id"] != run_id:
        raise ArchiveError(f"{path}: does not hold exactly the row of {run_id}")
    check_schema_version(path, _lenient_provenance(path))
    return rows[0]


def _lenient_provenance(path: Path) -> dict[str, Any]:
    """A file's provenance, or {} if it has none or it is not a JSON table."""
    try:
        stored = read_provenance(path)
    except ArchiveError:
        return {}
    return stored if isinstance(stored, dict) else {}


# ---------------------------------------------------------------------------------- writing

# Longest results.parquet lags behind the committed runs while a campaign runs [s]. Each
# rewrite holds every row so far (~5 ms at 1,000 rows): after every run that made a campaign
# O(n^2). ``read_archive`` adds the committed runs a lagging results.parquet lacks.
RESULTS_REWRITE_S = 2.0


def plan_provenance(provenance: Mapping[str, Any],
                    keep: ArchiveSettings = ArchiveSettings()) -> dict[str, Any]:
    """The provenance an archive's plan and files carry: ``provenance`` with the schema
    version and what the archive keeps (``[archive]``)."""
    return {**dict(provenance), "schema_version": ARCHIVE_SCHEMA_VERSION,
            KEEP_KEY: _keep_dict(keep)}


class ArchiveWriter:
    """Writes a campaign archive incrementally, one completed run at a time.

    ``add`` makes the run durable (``timeseries/<id>.parquet`` if the run keeps its time
    histories, then ``runs/<id>.result.parquet``, the commit marker) and drops the histories
    of a run that is no longer among those kept; ``results.parquet`` (every completed run in
    planned order) is rewritten after the first run, then at most every
    ``RESULTS_REWRITE_S``, and by ``finalize``. ``resume`` reopens the archive from
    ``plan.json`` and ``runs/``; the finished archive is then the same as that of an
    uninterrupted campaign. ``keep`` (``settings.ArchiveSettings``) says which runs keep time
    histories. One writer per directory at a time.
    """

    def __init__(self, directory: str | Path, planned_run_ids: list[str],
                 provenance: Mapping[str, Any], keep: ArchiveSettings = ArchiveSettings()):
        directory = Path(directory)
        if (directory / PLAN_NAME).exists():
            raise ArchiveError(f"{directory}: already holds an archive; resume it instead")
        ids = [validate_run_id(r) for r in planned_run_ids]
        if len(set(ids)) != len(ids):
            raise ArchiveError(f"{directory}: planned run ids are not unique")
        prov = plan_provenance(provenance, keep)
        _metadata_bytes(prov)  # fail now, before anything is written, if not plain JSON
        (directory / RUNS_DIR).mkdir(parents=True, exist_ok=True)
        (directory / TIMESERIES_DIR).mkdir(exist_ok=True)
        plan = {"format": "clutch_judder.plan", "schema_version": ARCHIVE_SCHEMA_VERSION,
                "planned_run_ids": ids, "provenance": prov}
        atomic_write_text(directory / PLAN_NAME, json.dumps(plan, indent=1, sort_keys=True))
        self._attach(directory, ids, prov)
        self._write_results()

    def _attach(self, directory: Path, ids: list[str], prov: dict[str, Any]) -> None:
        self.directory = directory
        self._root = directory.resolve()
        self.planned_run_ids = list(ids)
        self.provenance = prov
        self.keep = keep_settings(prov)
        self._order = {run_id: i for i, run_id in enumerate(ids)}
        self._rows: dict[str, dict[str, Any]] = {}
        self._kept: set[str] = set()    # runs that keep their histories, of those in _rows
        self._stored: set[str] = set()  # runs with a time-series file on disk
        self._n_failed = 0
        self._results_at = -math.inf    # monotonic time of the last rewrite after an add
        self._materials = MATERIAL_SCHEMA.empty_table()
        self.notes: list[str] = []      # what a resume found damaged and redid or rebuilt

    @classmethod
    def resume(cls, directory: str | Path,
               rebuild_plan: Callable[[], tuple[list[str], Mapping[str, Any]]] | None = None
               ) -> ArchiveWriter:
        """Reopen an archive written by an interrupted campaign; refuse if it holds no plan.

        ``rebuild_plan()`` gives (planned run ids, ``plan_provenance``) of the campaign being
        resumed: a missing or unreadable ``plan.json`` of an archive that holds
        committed runs is rebuilt from it (with the stored provenance of a readable results
        file or marker, so the archive reads as before). A run whose commit marker cannot be
        read, or whose time-series file fails its checksum, is redone: its files are removed
        and the reason is in ``notes``, as is every file rebuilt.
        """
        directory = Path(directory)
        notes: list[str] = []
        ids, prov = _plan_or_rebuilt(directory, rebuild_plan, notes)
        writer = cls.__new__(cls)
        writer._attach(directory, ids, prov)
        writer.notes = notes
        for folder in (directory / RUNS_DIR, directory / TIMESERIES_DIR):
            folder.mkdir(exist_ok=True)
        for folder in (directory, directory / RUNS_DIR, directory / TIMESERIES_DIR):
            remove_stale_temp_files(folder)
        for run_id in ids:
            writer._load_run(run_id)
        writer._stored = {i for i in ids if timeseries_file(directory, i).exists()}
        for run_id in sorted(writer._stored & set(writer._rows), key=writer._order.get):
            writer._check_stored(run_id)
        writer._kept = kept_run_ids(writer._rows.values(), writer.keep, writer._order)
        writer._materials = writer._stored_materials()
        writer._write_results()
        return writer

    def _load_run(self, run_id: str) -> None:
        if not run_file(self.directory, run_id, "result").exists():
            return
        try:
            row = _read_marker_checked(self.directory, run_id)
        except NewerSchemaError:
            raise  # not damage: a newer version's run, never to be redone by this one
        except ArchiveError as exc:
            self.notes.append(f"{exc}; the run is simulated again")
            return
        self._rows[run_id] = row
        self._n_failed += row["status"] == "failed"

    def _check_stored(self, run_id: str) -> None:
        """Redo a committed run whose time-series file is damaged (checksum, or unreadable
        where no checksum was recorded): its marker goes first (the run is then not
        committed, whatever happens next), then the file."""
        try:
            path = verified_timeseries_file(self.directory, run_id)
            if recorded_timeseries_sha256(self.directory, run_id) is None:
                _read_checked(path, STORED_TIMESERIES_SCHEMA)  # no checksum: readable at least
        except ArchiveError as exc:
            run_file(self.directory, run_id, "result").unlink(missing_ok=True)
            fsync_dir(self.directory / RUNS_DIR)
            timeseries_file(self.directory, run_id).unlink(missing_ok=True)
            self._stored.discard(run_id)
            row = self._rows.pop(run_id)
            self._n_failed -= row["status"] == "failed"
            self.notes.append(f"{exc}; the run is simulated again")

    def _stored_materials(self) -> pa.Table:
        """``materials.parquet`` as stored; empty (to be rewritten from the campaign by
        ``add_materials``) if it is unreadable, with a note."""
        path = self.directory / MATERIALS_NAME
        if not path.exists():
            if self._rows:
                self.notes.append(f"{path}: missing; rebuilt from the campaign's materials")
            return MATERIAL_SCHEMA.empty_table()
        try:
            return _read_checked(path, MATERIAL_SCHEMA)
        except ArchiveError as exc:
            self.notes.append(f"{exc}; rebuilt from the campaign's materials")
            return MATERIAL_SCHEMA.empty_table()

    def completed(self) -> set[str]:
        """Run ids whose result row is in the archive (ok or failed)."""
        return set(self._rows)

    def n_failed(self) -> int:
        """How many archived runs failed."""
        return self._n_failed

    def timeseries_gate(self, run_id: str) -> TimeseriesGate:
        """What a worker about to run ``run_id`` needs to know to send back its time
        histories only if they can still be kept (``TimeseriesGate.wants``). A launch
        series' id is not a planned row (its rows are ``<id>__L01`` ..): its gate keeps
        everything and the parent decides per row."""
        if run_id not in self._order:
            return TimeseriesGate("all", run_id, -1)
        threshold = None
        if self.keep.timeseries == "worst" and len(self._kept) >= self.keep.worst_n:
            threshold = max(severity_key(self._rows[i], self._order) for i in self._kept)
        return TimeseriesGate(self.keep.timeseries, run_id, self._order[run_id], threshold)

    def add(self, record: Mapping[str, Any], timeseries: pd.DataFrame | None = None) -> None:
        """Make one completed run durable (its commit marker last)."""
        row = _check_record(record)
        run_id = row["run_id"]
        if run_id not in self._order:
            raise ArchiveError(f"{self.directory}: run {run_id!r} is not in the plan")
        kept = self._kept_with(row)
        provenance = run_provenance(self.provenance, row["material"])
        digest = None
        if timeseries is not None and run_id in kept:
            table = timeseries_table(run_id, timeseries)
            digest = write_timeseries_file(table, self._file(TIMESERIES_DIR, run_id, ""),
                                           provenance)
            self._stored.add(run_id)
        write_run_marker(self._file(RUNS_DIR, run_id, ".result"), row, provenance, digest)
        previous = self._rows.get(run_id)
        self._n_failed += (row["status"] == "failed") - (
            previous is not None and previous["status"] == "failed")
        self._rows[run_id] = row
        self._kept = kept
        self._prune(kept)  # a re-run without time series must not keep a stale one either
        if time.monotonic() - self._results_at >= RESULTS_REWRITE_S:
            self._write_results()
            self._results_at = time.monotonic()


    def _file(self, folder: str, run_id: str, kind: str) -> Path:
        """``run_file`` (folder ``runs``, kind ".result") or ``timeseries_file`` (folder
        ``timeseries``, kind ""), checked the same way, without resolving every path."""
        name = f"{validate_run_id(run_id)}{kind}.parquet"
        return _plain_child(self._root, folder, name)

    def _kept_with(self, row: dict[str, Any]) -> set[str]:
        """The runs that keep their histories once ``row`` is added.

        Each rule is a filter or the worst N of a total order, so the kept runs of the rows
        so far plus the new row are those of the old kept set plus the new row: O(N) per
        run, not O(runs). A run added again (a resume's redo) is ranked among all rows.
        """
        if row["run_id"] in self._rows:
            rows = {**self._rows, row["run_id"]: row}.values()
        else:
            rows = [*(self._rows[i] for i in self._kept), row]
        return kept_run_ids(rows, self.keep, self._order)

    def _prune(self, kept: set[str]) -> None:
        """Remove the time-series files of runs that are not (or no longer) kept."""
        for run_id in sorted(self._stored - kept):
            self._file(TIMESERIES_DIR, run_id, "").unlink(missing_ok=True)
            self._stored.discard(run_id)

    def add_materials(self, frame: pd.DataFrame) -> None:
        """Store mu-v tables (columns material, slip_speed_m_s, mu); replaces same materials."""
        missing = [c for c in MATERIAL_COLUMNS if c not in frame.columns]
        if missing:
            raise ArchiveError(f"materials table: missing columns {missing}")
        new = pa.Table.from_arrays(
            [pa.array([str(m) for m in frame["material"]], _STR),
             pa.array(np.asarray(frame["slip_speed_m_s"], dtype=np.float64), _F64),
             pa.array(np.asarray(frame["mu"], dtype=np.float64), _F64)], schema=MATERIAL_SCHEMA)
        replaced = set(new.column("material").to_pylist())
        kept = [i for i, m in enumerate(self._materials.column("material").to_pylist())
                if m not in replaced]
        merged = pa.concat_tables([self._materials.take(pa.array(kept, pa.int64())), new])
        names = merged.column("material").to_pylist()
        order = sorted(range(len(names)), key=lambda i: (names[i], i))  # stable per material
        self._materials = merged.take(pa.array(order, pa.int64()))
        atomic_write_parquet(self._materials, self.directory / MATERIALS_NAME, self.provenance)

    def _write_results(self) -> None:
        """Rewrite results.parquet, after one fsync of ``runs/`` for the markers since the last
        rewrite (their renames; each marker's data was fsync'ed before its rename)."""
        fsync_dir(self.directory / RUNS_DIR)
        rows = sorted(self._rows.values(), key=lambda r: self._order[r["run_id"]])
        atomic_write_parquet(_results_table(rows), self.directory / RESULTS_NAME, self.provenance)

    def finalize(self) -> Path:
        """Prune the time histories to the kept runs, write ``materials.parquet`` and
        ``results.parquet``; returns the archive directory."""
        self._prune(kept_run_ids(self._rows.values(), self.keep, self._order))
        fsync_dir(self.directory / TIMESERIES_DIR)
        atomic_write_parquet(self._materials, self.directory / MATERIALS_NAME, self.provenance)
        self._write_results()
        return self.directory


# ------------------------------------------------------------------------- what is kept

KEEP_KEY = "archive"


def _keep_dict(keep: ArchiveSettings) -> dict[str, Any]:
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


def severity_key(row: Mapping[str, Any], order: Mapping[str, int]) -> tuple:
    """Sort key, worst run first: verdict 'fail' first, then by judder amplitude [m/s^2]
    (largest first, NaN last), then planned order; a total order, so 'the worst N' is one
    set whatever order the runs complete in."""
    amplitude = float(row["amplitude_m_s2"])
    return (row["verdict"] != "fail", -amplitude if math.isfinite(amplitude) else math.inf,
            order[row["run_id"]])


def kept_run_ids(rows, keep: ArchiveSettings, order: Mapping[str, int]) -> set[str]:
    """The completed runs (status ok) among ``rows`` that keep their time histories."""
    ok = [row for row in rows if row["status"] == "ok"]
    if keep.timeseries == "all":
        return {row["run_id"] for row in ok}
    if keep.timeseries == "failing":
        return {row["run_id"] for row in ok if row["verdict"] == "fail"}
    if keep.timeseries == "none":
        return set()
    worst = heapq.nsmallest(keep.worst_n, ok, key=lambda row: severity_key(row, order))
    return {row["run_id"] for row in worst}


@dataclass(frozen=True)
class TimeseriesGate:
    """Whether a run's time histories can still be kept, decided where the run executes.

    A worker that knows its run will not keep its histories need not send ~1 MB back to
    the parent (``pipeline`` drops them in the worker). Made by
    ``ArchiveWriter.timeseries_gate`` when the run is handed out: ``mode`` is the archive's
    ``[archive] timeseries``; ``threshold`` (mode "worst") the ``severity_key`` of the
    ``worst_n``-th worst run archived by then (None while fewer are archived). Runs only
    ever join the archive, so that run can only move up: a run that does not rank before it
    now cannot be among the worst N when it arrives, nor later. The parent decides again
    with every row (``ArchiveWriter.add``); the gate only skips what it would drop.
    """

    mode: str
    run_id: str
    index: int                      # the run's planned position
    threshold: tuple | None = None

    def wants(self, record: Mapping[str, Any]) -> bool:
        """True unless ``record`` (this gate's run) certainly will not keep its histories."""
        if record.get("run_id") != self.run_id:
            return True  # not the run this gate was made for (a series' other launch)
        if record.get("status") != "ok" or self.mode == "none":
            return False
        if self.mode == "failing":
            return record.get("verdict") == "fail"
        if self.mode != "worst" or self.threshold is None:
            return True
        try:
            return severity_key(record, {self.run_id: self.index}) < self.threshold
        except (TypeError, ValueError, KeyError):
            return True  # let the parent's checks judge a malformed record


def _plan_or_rebuilt(directory: Path,
                     rebuild_plan: Callable[[], tuple[list[str], Mapping[str, Any]]] | None,
                     notes: list[str]) -> tuple[list[str], dict[str, Any]]:
    """``_read_plan``, or, when ``plan.json`` is missing or unreadable in a folder that holds
    committed runs or results, the plan ``rebuild_plan()`` gives, written back atomically."""
    path = directory / PLAN_NAME
    try:
        return _read_plan(path)
    except UnreadablePlanError as exc:
        if rebuild_plan is None or (not _marker_ids(directory)
                                    and not (directory / RESULTS_NAME).exists()):
            raise
        problem = exc
    rebuild = rebuild_plan()
    ids, stored = list(rebuild[0]), _stored_provenance(directory)
    if stored and stored.get("campaign_sha256") != rebuild[1].get("campaign_sha256"):
        raise ArchiveError(f"{problem}; not rebuilt: the archive's runs were made from a "
                           "different campaign file") from None
    prov = {**dict(rebuild[1]), **stored}
    for key in _CAMPAIGN_WIDE_KEYS:  # a marker holds only its own part of these
        prov[key] = rebuild[1].get(key, prov.get(key))
    prov["schema_version"] = ARCHIVE_SCHEMA_VERSION
    plan = {"format": "clutch_judder.plan", "schema_version": ARCHIVE_SCHEMA_VERSION,
            "planned_run_ids": [validate_run_id(r) for r in ids], "provenance": prov}
    _metadata_bytes(prov)
    atomic_write_text(path, json.dumps(plan, indent=1, sort_keys=True))
    notes.append(f"{problem}; rebuilt from the campaign file ({len(ids)} planned runs)")
    return ids, prov


def _stored_provenance(directory: Path) -> dict[str, Any]:
    """The archive's provenance as its files hold it: results.parquet's, else the first
    readable commit marker's (its own part); {} if none is readable."""
    candidates = [directory / RESULTS_NAME] + [
        directory / RUNS_DIR / f"{r}{MARKER_SUFFIX}" for r in _marker_ids(directory)]
    for path in candidates:
        found = _lenient_provenance(path) if path.exists() else {}
        if found:
            return found
    return {}


class UnreadablePlanError(ArchiveError):
    """``plan.json`` is missing, not JSON, or lacks its entries (a resume may rebuild it)."""


def _read_plan(path: Path) -> tuple[list[str], dict[str, Any]]:
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UnreadablePlanError(f"{path.parent}: no {PLAN_NAME}; "
                                  "not an archive that can be resumed") from None
    except (OSError, ValueError) as exc:
        raise UnreadablePlanError(f"{path}: unreadable plan ({_one_line(exc)})") from None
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
