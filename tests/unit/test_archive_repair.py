"""Issue 21 B: archives that check and repair themselves.

Each kept time-series file's SHA-256 is recorded in its run's commit marker and checked on
read; a damaged file, marker, results.parquet, materials.parquet or plan.json is reported
(``Archive.notes`` / ``ArchiveWriter.notes``), rebuilt where it is derived, and its run
redone on resume; a newer schema number is refused by every reader.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from clutch_judder.archive.files import (TIMESERIES_SHA256_KEY, NewerSchemaError, file_sha256,
                                         recorded_timeseries_sha256, run_file,
                                         timeseries_file)
from clutch_judder.archive.provenance import plan_provenance
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import MATERIALS_NAME, PLAN_NAME, RESULTS_NAME
from clutch_judder.archive.writer import ArchiveWriter
from clutch_judder.errors import ArchiveError
from tests.unit.test_archive import PROVENANCE, RUN_IDS, _add, _materials, _uninterrupted

KEPT = RUN_IDS[0]  # an ok run: its time series is stored


def _plan() -> tuple[list[str], dict]:
    """What the pipeline hands a resume to rebuild plan.json from (the campaign's plan)."""
    return list(RUN_IDS), plan_provenance(
        {**PROVENANCE, "created_utc": "2099-01-01T00:00:00Z"})


def _flip_bytes(path: Path, n: int = 64) -> None:
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    for i in range(n):
        data[middle + i] ^= 0xFF
    path.write_bytes(bytes(data))


def _interrupted(directory: Path, n_done: int = 4) -> Path:
    """An archive of the first ``n_done`` runs, never finalized (results.parquet lags)."""
    writer = ArchiveWriter(directory, RUN_IDS, PROVENANCE)
    writer.add_materials(_materials())
    for run_id in RUN_IDS[:n_done]:
        _add(writer, run_id)
    return directory


def _finish(writer: ArchiveWriter) -> Path:
    for run_id in RUN_IDS:
        if run_id not in writer.completed():
            _add(writer, run_id)
    return writer.finalize()


def _frame(directory: Path) -> pd.DataFrame:
    return read_archive(directory).results.drop(columns=["wall_time_s"])


# --- checksums ---------------------------------------------------------------------------

def test_the_marker_records_the_checksum_of_the_time_series_file_it_commits(tmp_path):
    directory = _uninterrupted(tmp_path / "a")
    recorded = recorded_timeseries_sha256(directory, KEPT)
    assert recorded == file_sha256(timeseries_file(directory, KEPT))
    assert recorded_timeseries_sha256(directory, RUN_IDS[3]) is None  # failed: no file


@pytest.mark.parametrize("damage", ["bit-flips", "garbage"])
def test_a_damaged_time_series_file_is_refused_on_read(tmp_path, damage):
    directory = _uninterrupted(tmp_path / "a")
    path = timeseries_file(directory, KEPT)
    good = read_archive(directory).timeseries(KEPT)
    if damage == "bit-flips":
        _flip_bytes(path)
    else:
        path.write_bytes(b"\x00garbage" * 300)
    with pytest.raises(ArchiveError, match="damaged: its SHA-256"):
        read_archive(directory).timeseries(KEPT)
    assert not good.empty
    pd.testing.assert_frame_equal(read_archive(directory).timeseries(RUN_IDS[1]),
                                  read_archive(_uninterrupted(tmp_path / "b"))
                                  .timeseries(RUN_IDS[1]))


@pytest.mark.parametrize("damage", ["bit-flips", "garbage"])
def test_resume_redoes_a_run_whose_time_series_file_is_damaged(tmp_path, damage):
    reference = _uninterrupted(tmp_path / "ref")
    directory = _uninterrupted(tmp_path / "a")
    path = timeseries_file(directory, KEPT)
    _flip_bytes(path) if damage == "bit-flips" else path.write_bytes(b"PAR1 torn")
    writer = ArchiveWriter.resume(directory)
    assert writer.completed() == set(RUN_IDS) - {KEPT}
    assert not run_file(directory, KEPT, "result").exists() and not path.exists()
    assert len(writer.notes) == 1 and "simulated again" in writer.notes[0]
    _finish(writer)
    pd.testing.assert_frame_equal(_frame(directory), _frame(reference), check_exact=True)
    assert path.read_bytes() == timeseries_file(reference, KEPT).read_bytes()


def test_an_archive_without_checksums_is_read_unchecked(tmp_path):
    """Archives written before the checksum was recorded: read (and resumed) as before."""
    directory = _uninterrupted(tmp_path / "a")
    marker = run_file(directory, KEPT, "result")
    table = pq.read_table(marker)
    meta = {k: v for k, v in table.schema.metadata.items()
            if k != TIMESERIES_SHA256_KEY.encode()}
    pq.write_table(table.replace_schema_metadata(meta), marker)
    assert recorded_timeseries_sha256(directory, KEPT) is None
    assert not read_archive(directory).timeseries(KEPT).empty
    assert ArchiveWriter.resume(directory).completed() == set(RUN_IDS)


# --- derived files rebuilt ---------------------------------------------------------------

@pytest.mark.parametrize("damage", ["truncated", "deleted", "garbage"])
def test_a_damaged_results_file_is_rebuilt_from_the_markers(tmp_path, damage):
    reference = _frame(_uninterrupted(tmp_path / "ref"))
    directory = _uninterrupted(tmp_path / "a")
    results = directory / RESULTS_NAME
    if damage == "truncated":
        results.write_bytes(results.read_bytes()[: results.stat().st_size // 2])
    elif damage == "deleted":
        results.unlink()
    else:
        results.write_bytes(b"not parquet at all")
    read = read_archive(directory)
    pd.testing.assert_frame_equal(read.results.drop(columns=["wall_time_s"]), reference,
                                  check_exact=True)
    assert len(read.notes) == 1 and "rebuilt from the run markers" in read.notes[0]
    ArchiveWriter.resume(directory).finalize()  # the resume rewrites it
    assert read_archive(directory).notes == []


@pytest.mark.parametrize("damage", ["deleted", "garbled", "not-a-plan"])
def test_resume_rebuilds_a_damaged_plan_from_the_campaign(tmp_path, damage):
    reference = _uninterrupted(tmp_path / "ref")
    directory = _interrupted(tmp_path / "a")
    plan = directory / PLAN_NAME
    original = plan.read_bytes()
    {"deleted": plan.unlink, "garbled": lambda: plan.write_text('{"planned_run'),
     "not-a-plan": lambda: plan.write_text("[1, 2]")}[damage]()
    with pytest.raises(ArchiveError, match="plan"):
        ArchiveWriter.resume(directory)  # without the campaign: nothing to rebuild from
    writer = ArchiveWriter.resume(directory, _plan)
    assert writer.completed() == set(RUN_IDS[:4])  # every committed run is kept
    assert any("rebuilt from the campaign file (6 planned runs)" in n for n in writer.notes)
    assert plan.read_bytes() == original  # the stored provenance, not the campaign's new one
    _finish(writer)
    pd.testing.assert_frame_equal(_frame(directory), _frame(reference), check_exact=True)


def test_a_plan_is_not_rebuilt_for_a_folder_of_another_campaign(tmp_path):
    directory = _interrupted(tmp_path / "a")
    (directory / PLAN_NAME).unlink()
    other = lambda: (RUN_IDS, {**_plan()[1], "campaign_sha256": "99" * 32})  # noqa: E731
    with pytest.raises(ArchiveError, match="different campaign"):
        ArchiveWriter.resume(directory, other)
    assert not (directory / PLAN_NAME).exists()


def test_a_report_of_an_archive_without_plan_shows_every_committed_run(tmp_path):
    directory = _interrupted(tmp_path / "a")  # results.parquet holds the first run only
    (directory / PLAN_NAME).unlink()
    read = read_archive(directory)
    assert list(read.results["run_id"]) == RUN_IDS[:4]
    assert any("plan.json: missing or unreadable" in n for n in read.notes)


@pytest.mark.parametrize("damage", ["garbage", "deleted"])
def test_a_damaged_materials_file_is_noted_and_rebuilt_on_resume(tmp_path, damage):
    directory = _uninterrupted(tmp_path / "a")
    path = directory / MATERIALS_NAME
    path.write_bytes(b"garbage") if damage == "garbage" else path.unlink()
    read = read_archive(directory)
    assert read.materials().empty
    assert len(read.notes) == (damage == "garbage")
    writer = ArchiveWriter.resume(directory)
    assert len(writer.notes) == 1 and "rebuilt from the campaign's materials" in writer.notes[0]
    writer.add_materials(_materials())  # what the pipeline does next
    writer.finalize()
    assert len(read_archive(directory).materials()) == len(_materials())


def test_a_discarded_marker_is_reported(tmp_path):
    directory = _uninterrupted(tmp_path / "a")
    run_file(directory, RUN_IDS[1], "result").write_bytes(b"PAR1 torn")
    (directory / RESULTS_NAME).unlink()
    read = read_archive(directory)
    assert RUN_IDS[1] not in set(read.results["run_id"])
    assert any(RUN_IDS[1] in n and "left out" in n for n in read.notes)
    writer = ArchiveWriter.resume(directory)
    assert any(RUN_IDS[1] in n and "simulated again" in n for n in writer.notes)


# --- newer schemas refused ---------------------------------------------------------------

def _future(path: Path) -> None:
    table = pq.read_table(path)
    meta = dict(table.schema.metadata)
    stored = json.loads(meta[b"clutch_judder"])
    meta[b"clutch_judder"] = json.dumps({**stored, "schema_version": 99}).encode()
    pq.write_table(table.replace_schema_metadata(meta), path)


def test_a_newer_schema_is_refused_by_every_reader(tmp_path):
    directory = _uninterrupted(tmp_path / "a")
    results = tmp_path / "a-results"
    shutil.copytree(directory, results)
    _future(results / RESULTS_NAME)
    with pytest.raises(ArchiveError, match="archive schema 99, newer than the 2"):
        read_archive(results)

    marker = tmp_path / "a-marker"
    shutil.copytree(directory, marker)
    _future(run_file(marker, KEPT, "result"))
    with pytest.raises(NewerSchemaError, match="archive schema 99"):
        ArchiveWriter.resume(marker)  # refused, not redone
    (marker / RESULTS_NAME).unlink()
    assert any("archive schema 99" in n for n in read_archive(marker).notes)

    plan = tmp_path / "a-plan"
    shutil.copytree(directory, plan)
    doc = json.loads((plan / PLAN_NAME).read_text())
    (plan / PLAN_NAME).write_text(json.dumps({**doc, "schema_version": 99}))
    for read in (read_archive, ArchiveWriter.resume,
                 lambda d: ArchiveWriter.resume(d, _plan)):
        with pytest.raises(ArchiveError, match="archive schema 99"):
            read(plan)
