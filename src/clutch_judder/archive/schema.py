"""The archive's tables: file names, the Arrow schemas derived from the column registry, and
the checked rows and time-series tables that go into them.

The registry (``scoring.columns``) is the one declaration of every results and time-series
column; the schemas here are derived from it when asked (``result_schema`` and the others,
cached per ``columns.registry_version``), so a column registered at run time
(``columns.register_column``) is in the next schema. The registry also declares what an
archive written before a column existed reads in it (``Column.default``, ``column_default``;
``files.read_checked`` fills it in); a missing column without a default is an error.
Signals are stored as float32 (24-bit mantissa: relative precision 6e-8, e.g. 0.0002 rpm at
3,000 rpm), time as float64 and ``stuck`` as int8.
"""

from __future__ import annotations

import math
import re
from typing import Any, Callable, Mapping

import numpy as np
import pandas as pd
import pyarrow as pa

from clutch_judder.errors import ArchiveError
from clutch_judder.scoring import columns as registry
from clutch_judder.scoring.columns import CopyOf
from clutch_judder.settings import MAX_RUN_ID_CHARS, ScoringSettings

ARCHIVE_SCHEMA_VERSION = 2
PROVENANCE_KEY = "clutch_judder"
PLAN_NAME = "plan.json"
RESULTS_NAME = "results.parquet"
TIMESERIES_NAME = "timeseries.parquet"  # schema 1 only (consolidated)
TIMESERIES_DIR = "timeseries"
MATERIALS_NAME = "materials.parquet"
RUNS_DIR = "runs"
MARKER_SUFFIX = ".result.parquet"
RUN_ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
PARQUET_COMPRESSION = "zstd"
BAND_KEY = "scoring_band_hz"
DEFAULT_BAND_HZ = tuple(ScoringSettings().band_hz)

STRING, FLOAT64, INT64, INT8 = pa.string(), pa.float64(), pa.int64(), pa.int8()
FLOAT32 = pa.float32()

ARROW_TYPES = {"string": STRING, "float64": FLOAT64, "int64": INT64, "int8": INT8}

# column -> (pyarrow type, unit, description)
Fields = dict[str, tuple[pa.DataType, str, str]]


def arrow_columns(columns) -> Fields:
    """column -> (pyarrow type, unit, description) from ``columns.Column`` entries, in order."""
    return {c.name: (ARROW_TYPES[c.dtype], c.unit, c.description) for c in columns}


MATERIAL_COLUMNS: Fields = {
    "material": (STRING, "", "material id"),
    "slip_speed_m_s": (FLOAT64, "m/s", "slip speed of a tabulated point"),
    "mu": (FLOAT64, "1", "friction coefficient at that slip speed"),
}


def arrow_schema(columns: Mapping[str, tuple[pa.DataType, str, str]]) -> pa.Schema:
    """The Arrow schema of ``columns``, each field with its unit and description."""
    return pa.schema([
        pa.field(name, typ, nullable=True, metadata={"unit": unit, "description": text})
        for name, (typ, unit, text) in columns.items()
    ])


MATERIAL_SCHEMA = arrow_schema(MATERIAL_COLUMNS)

# What is derived from the registry: name -> (registry version, value).
_DERIVED: dict[str, tuple[int, Any]] = {}


def _derived(name: str, build: Callable[[], Any]) -> Any:
    """``build()``, kept until the registry changes (``columns.registry_version``)."""
    version = registry.registry_version()
    hit = _DERIVED.get(name)
    if hit is None or hit[0] != version:
        hit = _DERIVED[name] = (version, build())
    return hit[1]


def result_fields() -> Fields:
    """Every results column (``columns.RESULT_COLUMNS``, the on-disk order) with its Arrow
    type, unit and description."""
    return _derived("result_fields", lambda: arrow_columns(registry.RESULT_COLUMNS))


def timeseries_fields() -> Fields:
    """Every time-series column (``columns.timeseries_columns``) with its Arrow type, unit
    and description."""
    return _derived("timeseries_fields", lambda: arrow_columns(registry.timeseries_columns()))


def result_schema() -> pa.Schema:
    """The schema of results.parquet and of a run's commit marker's row."""
    return _derived("result_schema", lambda: arrow_schema(result_fields()))


def timeseries_schema() -> pa.Schema:
    """The time histories as read back (float64 signals; the schema of schema-1 files)."""
    return _derived("timeseries_schema", lambda: arrow_schema(timeseries_fields()))


def stored_timeseries_schema() -> pa.Schema:
    """The time histories as stored from schema 2 on: float32 signals, float64 time, the
    rest as declared."""
    return _derived("stored_timeseries_schema", lambda: arrow_schema({
        name: (FLOAT32 if typ == FLOAT64 and name != "time_s" else typ, unit, text)
        for name, (typ, unit, text) in timeseries_fields().items()}))


def marker_schema() -> pa.Schema:
    """A run's commit marker (``runs/<id>.result.parquet``): its one row and its provenance,
    without the registry's field metadata (units and descriptions are in results.parquet),
    written uncompressed, without statistics or dictionaries: ~8 KB and ~1.1 ms to write
    instead of ~17 KB and ~1.9 ms (``files.write_run_marker``)."""
    return _derived("marker_schema",
                    lambda: pa.schema([pa.field(f.name, f.type) for f in result_schema()]))


def column_default(name: str) -> Any:
    """What an archive written before the column ``name`` existed reads in it: the
    registry's ``Column.default`` of that results or time-series column (a value, or a
    ``CopyOf`` rule); None if the column is required (or not a registry column)."""
    return _derived("defaults", _declared_defaults).get(name)


def _declared_defaults() -> dict[str, Any]:
    """name -> default of every registry column that declares one; a name declared with two
    different defaults (a results and a time-series column) is an error."""
    found: dict[str, Any] = {}
    for column in (*registry.RESULT_COLUMNS, *registry.timeseries_columns()):
        if column.name in found and repr(found[column.name]) != repr(column.default):
            raise ValueError(f"column {column.name!r} is declared with two defaults")
        found[column.name] = column.default
    return {name: default for name, default in found.items() if default is not None}


def default_column(name: str, typ: pa.DataType, num_rows: int,
                   columns: Mapping[str, Any]) -> Any:
    """The column ``name`` (Arrow type ``typ``) of a table of ``num_rows`` rows that lacks it,
    from its declared default (``column_default``); ``columns``: the table's columns by
    name (a ``CopyOf`` rule copies one of them)."""
    default = column_default(name)
    if isinstance(default, CopyOf):
        return columns[default.source]
    return pa.repeat(pa.scalar(default, typ), num_rows)


def validate_run_id(run_id: Any) -> str:
    """Return ``run_id`` if it is safe to use in a file name, else raise ArchiveError."""
    if not isinstance(run_id, str) or not RUN_ID_PATTERN.match(run_id):
        raise ArchiveError(f"run id {run_id!r} is not a safe file name "
                           f"(expected {RUN_ID_PATTERN.pattern})")
    if len(run_id) > MAX_RUN_ID_CHARS:
        raise ArchiveError(f"run id {run_id[:40]!r}... is longer than "
                           f"{MAX_RUN_ID_CHARS} characters")
    return run_id


def one_line(text: str) -> str:
    """``text`` on one line (every run of white space one blank), for a message."""
    return " ".join(str(text).split())


def _coerce(column: str, typ: pa.DataType, value: Any) -> Any:
    """``value`` as the results column ``column`` of Arrow type ``typ`` holds it."""
    if typ == STRING:
        if not isinstance(value, str):
            raise ArchiveError(f"result column {column!r}: expected text, got {value!r}")
        return value
    if typ == INT64:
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


def check_record(record: Mapping[str, Any]) -> dict[str, Any]:
    """A result record as a row of ``result_schema`` (every column, each of its type, run id,
    status and verdict checked); ``ArchiveError`` for anything else."""
    fields = result_fields()
    missing = [c for c in fields if c not in record]
    unknown = [c for c in record if c not in fields]
    if missing or unknown:
        raise ArchiveError(f"result record {record.get('run_id')!r}: missing columns {missing}, "
                           f"unknown columns {unknown}")
    row = {c: _coerce(c, typ, record[c]) for c, (typ, _, _) in fields.items()}
    validate_run_id(row["run_id"])
    if row["status"] not in ("ok", "failed"):
        raise ArchiveError(f"result {row['run_id']}: status {row['status']!r} is not ok/failed")
    if row["verdict"] not in ("pass", "fail", ""):
        raise ArchiveError(f"result {row['run_id']}: verdict {row['verdict']!r} "
                           "is not pass/fail/''")
    return row


def failed_record(run_id: str, base_fields: Mapping[str, Any], error: str) -> dict[str, Any]:
    """A result row of a run that failed: NaN / 0 / '' for everything it could not compute.

    ``base_fields`` supplies what is known anyway (campaign, material, driver, wall_time_s...).
    """
    unknown = [c for c in base_fields if c not in result_fields()]
    if unknown:
        raise ArchiveError(f"failed record {run_id!r}: unknown columns {unknown}")
    empty = {STRING: "", FLOAT64: math.nan, INT64: 0}
    record = {c: empty[typ] for c, (typ, _, _) in result_fields().items()}
    record.update(base_fields)
    record.update(run_id=run_id, status="failed", error=one_line(error) or "unknown error",
                  verdict="")
    return record


def results_table(rows: list[dict[str, Any]]) -> pa.Table:
    """Checked result rows as a table of ``result_schema``."""
    return pa.Table.from_pylist(rows, schema=result_schema())


def timeseries_table(run_id: str, frame: pd.DataFrame) -> pa.Table:
    """One run's time histories as stored (``stored_timeseries_schema()``), columns checked.

    Each signal is converted to its declared type and then to its stored one (float32) in
    numpy, the same round-to-nearest as Arrow's cast (overflow to inf included); the run id
    column is one repeated value (~2 ms less than building and casting the table in Arrow).
    """
    _check_timeseries_frame(run_id, frame)
    arrays = []
    with np.errstate(over="ignore"):  # as Arrow's float64 -> float32 cast: inf, no warning
        for field, (typ, _, _) in zip(stored_timeseries_schema(), timeseries_fields().values()):
            if field.name == "run_id":
                arrays.append(pa.repeat(pa.scalar(run_id, STRING), len(frame)))
                continue
            declared = np.asarray(frame[field.name]).astype(typ.to_pandas_dtype())
            arrays.append(pa.array(declared.astype(field.type.to_pandas_dtype(), copy=False),
                                   field.type))
    return pa.Table.from_arrays(arrays, schema=stored_timeseries_schema())


def _check_timeseries_frame(run_id: str, frame: pd.DataFrame) -> None:
    expected = [c for c in timeseries_fields() if c != "run_id"]
    missing = [c for c in expected if c not in frame.columns]
    unknown = [c for c in frame.columns if c not in timeseries_fields() or c == "run_id"]
    if missing or unknown:
        raise ArchiveError(f"time series of {run_id}: missing columns {missing}, "
                           f"unknown columns {unknown}")
    stuck = np.asarray(frame["stuck"])
    if not np.isin(stuck, (0, 1)).all():
        raise ArchiveError(f"time series of {run_id}: 'stuck' holds values other than 0/1")
