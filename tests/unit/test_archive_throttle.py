"""Archive writing at campaign speed (issue 8): results.parquet rewritten at most every
``RESULTS_REWRITE_S`` with every committed run still read back, small commit markers, and the
time-series gate that lets a worker keep back histories the archive will not keep."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from clutch_judder.archive.files import read_provenance, run_file
from clutch_judder.archive.provenance import run_provenance
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.writer import ArchiveWriter, TimeseriesGate, kept_run_ids
from clutch_judder.settings import ArchiveSettings
from tests.unit.test_archive import PROVENANCE, RUN_IDS, _add, _materials, _uninterrupted

NEVER_S = 3600.0  # a rewrite interval no test reaches: only the first run and finalize write


def _plain_results(directory: Path) -> list[str]:
    """The run ids results.parquet itself holds (plain pandas, no merging)."""
    return list(pd.read_parquet(directory / "results.parquet")["run_id"])


def test_the_first_run_always_rewrites_results_then_at_most_every_interval(tmp_path,
                                                                          monkeypatch):
    monkeypatch.setattr("clutch_judder.archive.writer.RESULTS_REWRITE_S", NEVER_S)
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    order = [RUN_IDS[4], RUN_IDS[1], RUN_IDS[3], RUN_IDS[0]]
    for i, run_id in enumerate(order):
        _add(writer, run_id)
        assert _plain_results(tmp_path / "a") == [RUN_IDS[4]]  # the first one, at once
        # ... and the reader shows every committed run, in planned order
        assert list(read_archive(tmp_path / "a").results["run_id"]) == \
            [r for r in RUN_IDS if r in order[: i + 1]]
    monkeypatch.setattr("clutch_judder.archive.writer.RESULTS_REWRITE_S", 0.0)
    _add(writer, RUN_IDS[2])
    assert _plain_results(tmp_path / "a") == [r for r in RUN_IDS if r != RUN_IDS[5]]


def test_a_lagging_results_file_reads_the_same_as_a_finalized_one(tmp_path, monkeypatch):
    reference = read_archive(_uninterrupted(tmp_path / "ref"))
    monkeypatch.setattr("clutch_judder.archive.writer.RESULTS_REWRITE_S", NEVER_S)
    writer = ArchiveWriter(tmp_path / "live", RUN_IDS, PROVENANCE)
    writer.add_materials(_materials())
    for run_id in random.Random(3).sample(RUN_IDS, len(RUN_IDS)):
        _add(writer, run_id)
    live = read_archive(tmp_path / "live")  # not finalized: results.parquet holds one run
    assert len(_plain_results(tmp_path / "live")) == 1
    columns = [c for c in reference.results.columns if c != "wall_time_s"]
    pd.testing.assert_frame_equal(live.results[columns], reference.results[columns],
                                  check_exact=True)
    pd.testing.assert_frame_equal(live.timeseries(), reference.timeseries())


_KILLED_BETWEEN_REWRITES = """
import os, signal, sys
sys.path.insert(0, sys.argv[1])
import clutch_judder.archive.writer
from test_archive import ArchiveWriter, PROVENANCE, RUN_IDS, _add, _materials
clutch_judder.archive.writer.RESULTS_REWRITE_S = 3600.0
writer = ArchiveWriter(sys.argv[2], RUN_IDS, PROVENANCE)
writer.add_materials(_materials())
for run_id in list(reversed(RUN_IDS))[: int(sys.argv[3])]:
    _add(writer, run_id, wall_time_s=5.0)
os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.parametrize("n_committed", [1, 4])
def test_a_kill_between_results_rewrites_loses_no_committed_run(tmp_path, n_committed):
    directory = tmp_path / "killed"
    done = subprocess.run([sys.executable, "-c", _KILLED_BETWEEN_REWRITES,
                           str(Path(__file__).parent), str(directory), str(n_committed)],
                          timeout=60, check=False)
    assert done.returncode == -signal.SIGKILL
    committed = list(reversed(RUN_IDS))[:n_committed]
    assert _plain_results(directory) == [committed[0]]  # only the first run's rewrite
    survived = read_archive(directory)  # readable as it was left, every committed run in it
    assert list(survived.results["run_id"]) == [r for r in RUN_IDS if r in committed]
    resumed = ArchiveWriter.resume(directory)
    assert resumed.completed() == set(committed)  # none lost, so none run twice
    for run_id in RUN_IDS:
        if run_id not in resumed.completed():
            _add(resumed, run_id)
    got = read_archive(resumed.finalize())
    reference = read_archive(_uninterrupted(tmp_path / "ref"))
    columns = [c for c in reference.results.columns if c != "wall_time_s"]
    pd.testing.assert_frame_equal(got.results[columns], reference.results[columns])
    pd.testing.assert_frame_equal(got.timeseries(), reference.timeseries())


def test_a_damaged_marker_is_left_out_by_the_reader(tmp_path, monkeypatch):
    monkeypatch.setattr("clutch_judder.archive.writer.RESULTS_REWRITE_S", NEVER_S)
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    for run_id in RUN_IDS[:3]:
        _add(writer, run_id)
    run_file(tmp_path / "a", RUN_IDS[2], "result").write_bytes(b"PAR1 torn")
    assert list(read_archive(tmp_path / "a").results["run_id"]) == RUN_IDS[:2]


def test_a_commit_marker_is_one_small_row_with_the_run_provenance(tmp_path):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE)
    _add(writer, RUN_IDS[0])
    path = run_file(tmp_path / "a", RUN_IDS[0], "result")
    # No per-column field metadata (a marker carried the registry's descriptions once, ~17 KB
    # at 60 columns); its size then grows with the column count only (the Parquet footer,
    # ~200 B a column, 13.6 KB at 61 columns with the checksum and provenance).
    assert all(not field.metadata for field in pq.read_schema(path))
    assert path.stat().st_size < 250 * len(pq.read_schema(path).names) + 2_000
    marker = pq.read_table(path).to_pandas()
    pd.testing.assert_frame_equal(marker, read_archive(tmp_path / "a").results,
                                  check_exact=True)
    assert read_provenance(path) == run_provenance(writer.provenance,
                                                   marker["material"][0])


# --- the time-series gate ------------------------------------------------------------------

def _scored(run_id: str, rng: random.Random) -> dict:
    from tests.unit.test_archive import _record

    verdict = rng.choice(["pass", "pass", "fail"])
    return {**_record(run_id), "amplitude_m_s2": rng.choice([0.1, 0.2, 0.3, float("nan")]),
            "verdict": verdict, "status": rng.choice(["ok"] * 5 + ["failed"])}


@pytest.mark.parametrize("keep", [ArchiveSettings("worst", worst_n=3),
                                  ArchiveSettings("worst", worst_n=1),
                                  ArchiveSettings("failing"), ArchiveSettings("all"),
                                  ArchiveSettings("none")])
@pytest.mark.parametrize("seed", range(4))
def test_the_gate_never_holds_back_a_history_the_archive_keeps(tmp_path, keep, seed):
    """Gates made when a run is handed out (two workers, finishing in random order) only say
    no to runs that the archive, deciding with every row, does not keep."""
    rng = random.Random(seed)
    ids = [f"mat-{i:02d}__normal__base" for i in range(12)]
    records = {run_id: _scored(run_id, rng) for run_id in ids}
    writer = ArchiveWriter(tmp_path / "a", ids, PROVENANCE, keep)
    waiting, in_flight, refused = rng.sample(ids, len(ids)), {}, set()
    while waiting or in_flight:
        while waiting and len(in_flight) < 2:  # two workers: hand out, gate made now
            run_id = waiting.pop()
            in_flight[run_id] = writer.timeseries_gate(run_id)
        run_id = rng.choice(sorted(in_flight))  # one of them finishes first
        if not in_flight.pop(run_id).wants(records[run_id]):
            refused.add(run_id)
        writer.add(records[run_id])
    order_index = {run_id: i for i, run_id in enumerate(ids)}
    kept = kept_run_ids(records.values(), keep, order_index)
    assert not refused & kept
    if keep.timeseries == "worst":  # and it does hold back most of the others
        assert len(refused) >= (len(ids) - len(kept)) // 2
    if keep.timeseries in ("all", "none", "failing"):  # decided by the run alone: exact
        assert refused == set(ids) - kept


def test_the_gate_lets_a_series_other_launches_through():
    gate = TimeseriesGate("none", "a__normal__base", 0)
    assert gate.wants({"run_id": "a__normal__base__l02", "status": "ok"})
    assert not gate.wants({"run_id": "a__normal__base", "status": "ok"})
