"""Archive: atomic files, incremental results in planned order, resume, checked reading."""

from __future__ import annotations

import hashlib
import json
import math
import random
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from clutch_judder import atomicfile
from clutch_judder.archive.files import (TIMESERIES_DICTIONARY, atomic_write_parquet,
                                         read_provenance, run_file)
from clutch_judder.archive.provenance import provenance, run_provenance
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import (ARCHIVE_SCHEMA_VERSION, failed_record, result_fields,
                                          stored_timeseries_schema, timeseries_fields,
                                          timeseries_schema, timeseries_table, validate_run_id)
from clutch_judder.archive.writer import ArchiveWriter
from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.errors import ArchiveError

RUN_IDS = [f"mat-{i:02d}__normal__base" for i in range(6)]
PROVENANCE = {"campaign": "unit", "campaign_sha256": "ab" * 32, "campaign_toml": "[campaign]",
              "vehicle_sha256": "cd" * 32, "material_sha256": {"mat-00": "ef" * 32},
              "created_utc": "2024-01-01T00:00:00Z", "tool_version": "0.1.0",
              "git_revision": None}


def _record(run_id: str, wall_time_s: float = 1.0) -> dict:
    """A complete ok result row whose numbers depend on the run id only."""
    seed = RUN_IDS.index(run_id) if run_id in RUN_IDS else 99
    record = {}
    for name, (typ, _, _) in result_fields().items():
        if typ == pa.string():
            record[name] = f"{name}-{seed}"
        elif typ == pa.int64():
            record[name] = 100 + seed
        else:
            record[name] = 0.5 + seed
    record.update(run_id=run_id, status="ok", error="", verdict="pass", lockup_time_s=math.nan,
                  wall_time_s=wall_time_s)
    return record


def _timeseries(run_id: str, n: int = 50) -> pd.DataFrame:
    seed = RUN_IDS.index(run_id)
    t = np.arange(n) / 1000.0
    frame = {name: np.sin(t * (k + 1)) + seed for k, name in enumerate(timeseries_fields())
             if name not in ("run_id", "stuck")}
    frame["time_s"] = t
    frame["stuck"] = (t > t[n // 2]).astype(int)
    return pd.DataFrame(frame)


def _materials() -> pd.DataFrame:
    return pd.DataFrame({"material": ["mat-01", "mat-01", "mat-00", "mat-00"],
                         "slip_speed_m_s": [0.0, 10.0, 0.0, 10.0], "mu": [0.4, 0.38, 0.43, 0.41]})


def _add(writer: ArchiveWriter, run_id: str, wall_time_s: float = 1.0) -> None:
    if run_id == RUN_IDS[3]:  # one failed run, without time series
        writer.add(failed_record(run_id, {"campaign": "unit", "wall_time_s": wall_time_s},
                                 "SimulationError: step\nsize underflow"), None)
    else:
        writer.add(_record(run_id, wall_time_s), _timeseries(run_id))


def _temp_files(directory: Path) -> list[Path]:
    return [p for p in directory.rglob("*") if p.name.endswith(".tmp")]


# --- atomic writing ------------------------------------------------------------------------

def test_failed_parquet_write_keeps_previous_file_and_leaves_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "t.parquet"
    atomic_write_parquet(pa.table({"x": [1.0, 2.0]}), path, {"a": 1})
    before = path.read_bytes()

    def torn_write(table, sink, **kwargs):
        sink.write(b"PAR1 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", torn_write)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_parquet(pa.table({"x": [3.0]}), path)
    assert path.read_bytes() == before
    assert _temp_files(tmp_path) == []
    assert pq.read_table(path).column("x").to_pylist() == [1.0, 2.0]


def test_interrupted_text_write_keeps_previous_file_and_leaves_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "plan.json"
    atomic_write_text(path, "old")

    def interrupted_fsync(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomicfile.os, "fsync", interrupted_fsync)  # the one writer
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(path, "new")
    assert path.read_text() == "old"
    assert _temp_files(tmp_path) == []


def test_dataframe_write_carries_only_our_metadata(tmp_path):
    path = atomic_write_parquet(pd.DataFrame({"x": [1.0]}), tmp_path / "d.parquet", {"k": "v"})
    assert set(pq.read_schema(path).metadata) == {b"clutch_judder"}
    assert read_provenance(path) == {"k": "v"}


# --- writer: order, resume, determinism ----------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_results_rows_follow_the_plan_whatever_the_completion_order(tmp_path, seed):
    order = RUN_IDS.copy()
    random.Random(seed).shuffle(order)
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    for i, run_id in enumerate(order):
        _add(writer, run_id)
        done = read_archive(tmp_path / "a").results
        assert list(done["run_id"]) == [r for r in RUN_IDS if r in order[: i + 1]]
    assert writer.completed() == set(RUN_IDS)


def _uninterrupted(directory: Path) -> Path:
    writer = ArchiveWriter(directory, RUN_IDS, PROVENANCE)
    writer.add_materials(_materials())
    for run_id in RUN_IDS:
        _add(writer, run_id, wall_time_s=1.0)
    return writer.finalize()


def test_resume_completes_only_missing_runs_and_equals_uninterrupted(tmp_path):
    reference = read_archive(_uninterrupted(tmp_path / "ref"))

    first = ArchiveWriter(tmp_path / "cut", RUN_IDS, PROVENANCE)
    first.add_materials(_materials())
    for run_id in (RUN_IDS[4], RUN_IDS[0], RUN_IDS[3]):
        _add(first, run_id, wall_time_s=2.0)
    del first  # "killed": no finalize; a write in progress left its temp file behind
    (tmp_path / "cut" / "runs" / f".{RUN_IDS[1]}.result.parquet.0123.tmp").write_bytes(b"PAR1")

    resumed = ArchiveWriter.resume(tmp_path / "cut")
    assert resumed.completed() == {RUN_IDS[0], RUN_IDS[3], RUN_IDS[4]}
    assert _temp_files(tmp_path / "cut") == []
    for run_id in RUN_IDS:
        if run_id not in resumed.completed():
            _add(resumed, run_id, wall_time_s=3.0)
    again = read_archive(resumed.finalize())

    pd.testing.assert_frame_equal(again.results.drop(columns="wall_time_s"),
                                  reference.results.drop(columns="wall_time_s"))
    pd.testing.assert_frame_equal(again.timeseries(), reference.timeseries())
    pd.testing.assert_frame_equal(again.materials(), reference.materials())
    assert again.provenance == reference.provenance
    names = ["materials.parquet", "results.parquet"] + sorted(  # same bytes, not just values
        f"timeseries/{p.name}" for p in (tmp_path / "ref" / "timeseries").iterdir())
    assert len(names) == 2 + len(RUN_IDS) - 1
    assert sorted(p.name for p in (tmp_path / "cut" / "timeseries").iterdir()) == \
        sorted(p.name for p in (tmp_path / "ref" / "timeseries").iterdir())
    for name in names:
        if name != "results.parquet":  # results differ in wall_time_s
            assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "ref" / name).read_bytes()


def test_every_file_carries_the_provenance(tmp_path):
    directory = _uninterrupted(tmp_path / "a")
    expected = {**PROVENANCE, "schema_version": ARCHIVE_SCHEMA_VERSION,
                "archive": {"timeseries": "worst", "worst_n": 20}}
    files = sorted(directory.rglob("*.parquet"))
    # results + materials, a result per run, a time series per ok run (each stored once)
    assert len(files) == 2 + len(RUN_IDS) + len(RUN_IDS) - 1  # failed run: no time series
    assert not (directory / "timeseries.parquet").exists()
    per_run = [p for p in files if p.parent.name in ("runs", "timeseries")]
    assert len(per_run) == len(RUN_IDS) + len(RUN_IDS) - 1
    for path in files:
        if path in per_run:  # its own part: no campaign text, only its own material's hash
            assert read_provenance(path) == run_provenance(expected, "") != {}
        else:
            assert read_provenance(path) == expected


def test_a_run_file_carries_only_its_own_part_of_the_provenance():
    own = run_provenance(PROVENANCE, "mat-00")
    assert own["material_sha256"] == {"mat-00": "ef" * 32} and "campaign_toml" not in own
    assert {k: v for k, v in own.items() if k != "material_sha256"} == {
        k: v for k, v in PROVENANCE.items() if k not in ("campaign_toml", "material_sha256")}
    assert run_provenance(PROVENANCE, "other")["material_sha256"] == {}


def test_failed_record_is_a_row_with_its_reason(tmp_path):
    archive = read_archive(_uninterrupted(tmp_path / "a"))
    row = archive.results.set_index("run_id").loc[RUN_IDS[3]]
    assert (row["status"], row["error"], row["verdict"]) == (
        "failed", "SimulationError: step size underflow", "")
    assert math.isnan(row["amplitude_m_s2"]) and row["n_steps"] == 0 and row["material"] == ""
    assert row["wall_time_s"] == 1.0
    assert archive.timeseries(RUN_IDS[3]).empty


def test_timeseries_reads_one_run_before_and_after_finalize(tmp_path):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    for run_id in RUN_IDS[:3]:
        _add(writer, run_id)
    partial = read_archive(tmp_path / "a").timeseries(RUN_IDS[1])  # while running
    writer.finalize()
    final = read_archive(tmp_path / "a").timeseries(RUN_IDS[1])  # its one file, finalized
    pd.testing.assert_frame_equal(partial, final)
    assert set(final["run_id"]) == {RUN_IDS[1]} and len(final) == 50
    assert final["stuck"].dtype == np.int8 and final["time_s"].dtype == np.float64
    assert final["clamp_load_n"].dtype == np.float64  # stored float32, read back as float64
    written = _timeseries(RUN_IDS[1])
    np.testing.assert_array_equal(final["time_s"], written["time_s"])  # time kept exactly
    np.testing.assert_array_equal(final["clamp_load_n"],
                                  written["clamp_load_n"].astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(final["clamp_load_n"], written["clamp_load_n"], rtol=2.0 ** -24)
    with pytest.raises(ArchiveError, match="no run"):
        read_archive(tmp_path / "a").timeseries(RUN_IDS[5])


def test_materials_are_sorted_and_replaced_per_material(tmp_path):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    writer.add_materials(_materials())
    writer.add_materials(pd.DataFrame({"material": ["mat-00"], "slip_speed_m_s": [0.0],
                                       "mu": [0.5]}))
    got = read_archive(tmp_path / "a").materials()
    assert got.to_dict("list") == {"material": ["mat-00", "mat-01", "mat-01"],
                                   "slip_speed_m_s": [0.0, 0.0, 10.0], "mu": [0.5, 0.4, 0.38]}


def test_new_archive_is_readable_before_any_run(tmp_path):
    ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    archive = read_archive(tmp_path / "a")
    assert archive.results.empty and list(archive.results.columns) == list(result_fields())
    assert json.loads((tmp_path / "a" / "plan.json").read_text())["planned_run_ids"] == RUN_IDS


def test_writer_refuses_existing_archive_and_resume_refuses_missing_plan(tmp_path):
    ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    with pytest.raises(ArchiveError, match="resume it instead"):
        ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ArchiveError, match="no plan.json"):
        ArchiveWriter.resume(tmp_path / "empty")


@pytest.mark.parametrize("change, message", [
    (lambda r: r.pop("amplitude_m_s2"), "missing columns \\['amplitude_m_s2'\\]"),
    (lambda r: r.update(colour="red"), "unknown columns \\['colour'\\]"),
    (lambda r: r.update(status="maybe"), "status 'maybe'"),
    (lambda r: r.update(n_steps=1.5), "expected an integer"),
    (lambda r: r.update(amplitude_m_s2="big"), "expected a number"),
    (lambda r: r.update(run_id="not-planned"), "not in the plan"),
])
def test_add_rejects_malformed_records(tmp_path, change, message):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    record = _record(RUN_IDS[0])
    change(record)
    with pytest.raises(ArchiveError, match=message):
        writer.add(record, None)
    assert writer.completed() == set()


# --- checked reading -----------------------------------------------------------------------

def _without_runs(directory: Path) -> Path:
    """The archive without its run markers: results.parquet is all there is to read."""
    import shutil

    shutil.rmtree(directory / "runs")
    return directory


def test_read_archive_rejects_a_truncated_results_file(tmp_path):
    directory = _without_runs(_uninterrupted(tmp_path / "a"))
    results = directory / "results.parquet"
    results.write_bytes(results.read_bytes()[: results.stat().st_size // 2])
    with pytest.raises(ArchiveError, match="not a readable Parquet file") as info:
        read_archive(directory)
    assert "\n" not in str(info.value)


def test_read_archive_rejects_a_missing_column_and_a_wrong_type(tmp_path):
    directory = _without_runs(_uninterrupted(tmp_path / "a"))
    results = directory / "results.parquet"
    table = pq.read_table(results)
    atomic_write_parquet(table.drop_columns(["verdict"]), results, PROVENANCE)
    with pytest.raises(ArchiveError, match=r"missing columns \['verdict'\]"):
        read_archive(directory)
    index = table.schema.get_field_index("n_steps")
    retyped = table.set_column(index, "n_steps", table.column("n_steps").cast(pa.float64()))
    atomic_write_parquet(retyped, results, PROVENANCE)
    with pytest.raises(ArchiveError, match="n_steps is double, expected int64"):
        read_archive(directory)


def test_read_archive_requires_provenance_and_a_directory(tmp_path):
    directory = _without_runs(_uninterrupted(tmp_path / "a"))
    atomic_write_parquet(pq.read_table(directory / "results.parquet"),
                         directory / "results.parquet", None)
    with pytest.raises(ArchiveError, match="provenance"):
        read_archive(directory)
    with pytest.raises(ArchiveError, match="not found"):
        read_archive(tmp_path / "nowhere")


def test_resume_redoes_a_run_whose_file_is_damaged(tmp_path):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    _add(writer, RUN_IDS[0])
    _add(writer, RUN_IDS[1])
    run_file(tmp_path / "a", RUN_IDS[1], "result").write_bytes(b"not parquet")
    resumed = ArchiveWriter.resume(tmp_path / "a")
    assert resumed.completed() == {RUN_IDS[0]}
    assert sum(note.endswith("the run is simulated again") for note in resumed.notes) == 1
    assert list(read_archive(tmp_path / "a").results["run_id"]) == [RUN_IDS[0]]


# --- paths never escape the output folder --------------------------------------------------

@pytest.mark.parametrize("bad", ["../x", "/etc/passwd", "", ".hidden", "a/b", "a\\b", "x" * 201,
                                 None])
def test_unsafe_run_ids_are_refused(tmp_path, bad):
    with pytest.raises(ArchiveError):
        validate_run_id(bad)
    with pytest.raises(ArchiveError):
        ArchiveWriter(tmp_path / "a", [bad], PROVENANCE)
    assert not (tmp_path / "a").exists()


def test_add_refuses_an_escaping_run_id(tmp_path):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    with pytest.raises(ArchiveError, match="not a safe file name"):
        writer.add(_record("../x"), None)
    with pytest.raises(ArchiveError, match="not a safe file name"):
        read_archive(tmp_path / "a").timeseries("../../x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]


def test_a_runs_folder_linked_outside_is_refused(tmp_path):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    (tmp_path / "a" / "runs").rmdir()
    (tmp_path / "outside").mkdir()
    (tmp_path / "a" / "runs").symlink_to(tmp_path / "outside")
    with pytest.raises(ArchiveError, match="escapes the output folder"):
        _add(writer, RUN_IDS[0])
    assert list((tmp_path / "outside").iterdir()) == []


# --- provenance helper ---------------------------------------------------------------------

def test_provenance_helper_fields(tmp_path):
    prov = provenance(campaign="c", campaign_toml="x = 1\n", vehicle_sha256="v",
                      material_sha256={"b": "2", "a": "1"})
    assert set(prov) == {"tool_version", "git_revision", "campaign", "campaign_sha256",
                         "campaign_toml", "vehicle_sha256", "material_sha256", "created_utc",
                         "schema_version"}
    assert prov["campaign_sha256"] == hashlib.sha256(b"x = 1\n").hexdigest()
    assert list(prov["material_sha256"]) == ["a", "b"]
    assert prov["created_utc"].endswith("Z")
    no_git = provenance(campaign="c", source_dir=tmp_path)
    # outside a checkout (issue 11: empty after the README's own install): stated, not empty
    assert no_git["git_revision"] == "unknown (installed version 0.1.0, not from a checkout)"


def test_an_installed_wheel_reports_the_revision_it_was_built_from(tmp_path, monkeypatch):
    import clutch_judder
    from clutch_judder.archive.provenance import git_revision

    package = tmp_path / "site-packages" / "clutch_judder"
    package.mkdir(parents=True)
    (package / "_revision.txt").write_text("0123abcd-dirty\n", encoding="utf-8")
    monkeypatch.setattr(clutch_judder, "__file__", str(package / "__init__.py"))
    assert git_revision() == "0123abcd-dirty"


_KILLED_WRITER = """
import sys, time
sys.path.insert(0, sys.argv[1])
from test_archive import ArchiveWriter, PROVENANCE, RUN_IDS, _add, _materials
writer = ArchiveWriter(sys.argv[2], RUN_IDS, PROVENANCE)
writer.add_materials(_materials())
for run_id in reversed(RUN_IDS):
    _add(writer, run_id, wall_time_s=5.0)
    time.sleep(0.3)
"""


def test_campaign_killed_with_sigkill_resumes_to_the_same_archive(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    directory = tmp_path / "killed"
    child = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER, str(Path(__file__).parent),
                              str(directory)])
    try:
        deadline = time.monotonic() + 20
        while len(list((directory / "runs").glob("*.result.parquet"))) < 2:
            assert child.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    survived = set(read_archive(directory).results["run_id"])  # readable right after the kill
    resumed = ArchiveWriter.resume(directory)
    # the kill may land between a run's commit file and the results rewrite: runs/ wins
    assert survived <= resumed.completed() and 2 <= len(resumed.completed()) < len(RUN_IDS)
    for run_id in RUN_IDS:
        if run_id not in resumed.completed():
            _add(resumed, run_id)
    got = read_archive(resumed.finalize())
    reference = read_archive(_uninterrupted(tmp_path / "ref"))
    pd.testing.assert_frame_equal(got.results.drop(columns="wall_time_s"),
                                  reference.results.drop(columns="wall_time_s"))
    pd.testing.assert_frame_equal(got.timeseries(), reference.timeseries())


def test_reading_a_file_as_an_archive_says_it_is_not_a_directory(tmp_path):
    from clutch_judder.errors import ArchiveError

    path = tmp_path / "results.parquet"
    path.write_bytes(b"x")
    with pytest.raises(ArchiveError, match="not a directory"):
        read_archive(path)
    with pytest.raises(ArchiveError, match="archive directory not found"):
        read_archive(tmp_path / "absent")


def test_stored_time_histories_are_arrows_cast_of_the_frame_bit_for_bit(tmp_path):
    # timeseries_table converts in numpy; Arrow's own float64 -> float32 cast is the oracle
    # (round to nearest, NaN, -0.0, overflow to inf), and the file reads back as the table.
    frame = _timeseries(RUN_IDS[0], n=400)
    frame["clamp_load_n"] = np.linspace(-1e39, 1e39, 400)          # beyond float32: +-inf
    frame["throttle"] = np.where(np.arange(400) % 7 == 0, np.nan, -0.0)
    frame["plate_lift_mm"] = np.arange(400) * 123456789            # integers, rounded
    table = timeseries_table(RUN_IDS[0], frame)
    assert table.schema.equals(stored_timeseries_schema(), check_metadata=True)
    for field in stored_timeseries_schema():
        if field.name == "run_id":
            assert table.column("run_id").to_pylist() == [RUN_IDS[0]] * 400
            continue
        declared = timeseries_schema().field(field.name).type
        oracle = pa.array(np.asarray(frame[field.name]).astype(declared.to_pandas_dtype()),
                          declared).cast(field.type)
        assert table.column(field.name).to_numpy().tobytes() == oracle.to_numpy().tobytes()
    path = atomic_write_parquet(table, tmp_path / "ts.parquet", PROVENANCE,
                                    dictionary=TIMESERIES_DICTIONARY)
    back = pq.read_table(path)
    assert back.schema.remove_metadata().equals(table.schema.remove_metadata())
    assert back.column("run_id").to_pylist() == table.column("run_id").to_pylist()
    for name in table.column_names[1:]:
        assert back.column(name).to_numpy().tobytes() == table.column(name).to_numpy().tobytes()
