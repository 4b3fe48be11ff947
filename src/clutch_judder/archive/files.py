"""An archive's files: atomic Parquet writes, run markers, safe paths, checksums and checked
reading.

Every file is written to a temporary file in the same directory, fsync'ed and moved into
place with ``os.replace``, so a reader (or a resume after Ctrl-C / SIGKILL) only ever sees
complete files. A run's time-series file is written before its commit marker
(``runs/<run_id>.result.parquet``), which records the file's SHA-256, checked on read
(``verified_timeseries_file``). Parquet is read and written with pyarrow only; nothing is
pickled. ``read_checked`` reads a file against its schema and fills a column the file
predates from the registry's default (``schema.column_default``); a newer archive schema is
refused (``check_schema_version``).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import stat
from pathlib import Path
from typing import Any, Mapping

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from clutch_judder.archive.provenance import metadata_bytes
from clutch_judder.archive.schema import (ARCHIVE_SCHEMA_VERSION, MARKER_SUFFIX,
                                          PARQUET_COMPRESSION, PROVENANCE_KEY, RUNS_DIR,
                                          TIMESERIES_DIR, column_default, default_column,
                                          marker_schema, one_line, result_schema,
                                          validate_run_id)
from clutch_judder.atomicfile import atomic_file
from clutch_judder.errors import ArchiveError


def _as_table(table_or_df: pa.Table | pd.DataFrame) -> pa.Table:
    if isinstance(table_or_df, pd.DataFrame):
        return pa.Table.from_pandas(table_or_df, preserve_index=False)
    return table_or_df


def _with_metadata(table: pa.Table, metadata: Mapping[str, Any] | None) -> pa.Table:
    # replaces pandas' own metadata too, so the bytes do not depend on how a table was built
    return table.replace_schema_metadata(metadata_bytes(metadata))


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
    table = pa.Table.from_pylist([dict(row)], schema=marker_schema())
    meta = metadata_bytes(metadata)
    if timeseries_sha256 is not None:
        meta[TIMESERIES_SHA256_KEY.encode()] = timeseries_sha256.encode("ascii")
    table = table.replace_schema_metadata(meta)
    with atomic_file(path, sync_dir=False) as handle:  # the writer syncs runs/ in batches
        pq.write_table(table, handle, compression="none", write_statistics=False,
                       use_dictionary=False)
    return Path(path)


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


def plain_child(root: Path, folder: str, name: str) -> Path:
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


def marker_ids(root: Path) -> list[str]:
    """The run ids of the commit markers in ``runs/`` (unchecked names), sorted."""
    runs = root / RUNS_DIR
    if not runs.is_dir():
        return []
    return sorted(name.removesuffix(MARKER_SUFFIX) for name in os.listdir(runs)
                  if name.endswith(MARKER_SUFFIX) and not name.startswith("."))


def read_checked(path: Path, schema: pa.Schema, **kwargs) -> pa.Table:
    """Read a Parquet file and check it has every column of ``schema`` with the right type;
    a column it lacks that the registry gives a default (``schema.column_default``: a file
    written before the column existed) is filled in with it, any other is an error."""
    try:
        actual = pq.read_schema(path)
    except FileNotFoundError:
        raise ArchiveError(f"{path}: file not found") from None
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: not a readable Parquet file ({one_line(exc)})") from None
    later = [n for n in schema.names if n not in actual.names and column_default(n) is not None]
    present = pa.schema([f for f in schema if f.name not in later])
    check_schema(path, actual, present)
    try:
        table = pq.read_table(path, columns=present.names, **kwargs)
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: not a readable Parquet file ({one_line(exc)})") from None
    if not later:
        return table
    columns = {n: table.column(n) for n in present.names}
    for name in later:  # in schema order: a copied column is declared after its source
        columns[name] = default_column(name, schema.field(name).type, table.num_rows, columns)
    return pa.Table.from_arrays([columns[n].cast(schema.field(n).type) for n in schema.names],
                                schema=pa.schema([f.remove_metadata() for f in schema]))


def check_schema(path: Path, actual: pa.Schema, expected: pa.Schema) -> None:
    """``ArchiveError`` unless ``actual`` (the file at ``path``) has every column of
    ``expected`` with its type."""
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
        raise ArchiveError(f"{path}: unreadable provenance ({one_line(exc)})") from None


def lenient_provenance(path: Path) -> dict[str, Any]:
    """A file's provenance, or {} if it has none or it is not a JSON table."""
    try:
        stored = read_provenance(path)
    except ArchiveError:
        return {}
    return stored if isinstance(stored, dict) else {}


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


def recorded_timeseries_sha256(root: Path, run_id: str) -> str | None:
    """The SHA-256 a run's commit marker recorded for its time-series file; None if it
    recorded none (an archive written before checksums, or no marker)."""
    path = run_file(root, run_id, "result")
    try:
        meta = pq.read_schema(path).metadata or {}
    except FileNotFoundError:
        return None
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: not a readable Parquet file ({one_line(exc)})") from None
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
        raise ArchiveError(f"{path}: unreadable ({one_line(exc)})") from None
    if actual != expected:
        raise ArchiveError(f"{path}: damaged: its SHA-256 {actual[:16]}... differs from the "
                           f"{expected[:16]}... recorded when its run was committed")
    return path


def read_marker_checked(root: Path, run_id: str) -> dict[str, Any]:
    """A run's commit marker: its one row, checked (schema, run id, the archive schema of
    its provenance: a newer one is refused)."""
    path = run_file(root, run_id, "result")
    rows = read_checked(path, result_schema()).to_pylist()
    if len(rows) != 1 or rows[0]["run_id"] != run_id:
        raise ArchiveError(f"{path}: does not hold exactly the row of {run_id}")
    check_schema_version(path, lenient_provenance(path))
    return rows[0]
