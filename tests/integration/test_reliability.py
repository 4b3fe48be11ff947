"""Issue 5: a dying worker, Ctrl-C / SIGKILL and resume, determinism across job counts.

Every comparison is bit for bit (``check_exact``) on all result columns but ``wall_time_s``
and on the whole consolidated time series, against the serial reference archive.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from clutch_judder.archive.locking import ARCHIVE_LOCK_NAME
from clutch_judder.archive.reader import read_archive
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.errors import ArchiveError
from clutch_judder.report.render import render_campaign_report
from clutch_judder.run.pipeline import run_campaign
from tests.integration.cli_support import (QUICK, QUICK_RUN_IDS, archive_dir_of,
                                           assert_same_archive, comparable_results, invoke)
from tests.integration.killer import VICTIM_RUN_ID, execute_or_die
from tests.paths import REPO

START_TIMEOUT_S = 60.0
POLL_S = 0.01


def test_a_worker_that_dies_is_a_failed_row_and_the_others_are_untouched(reference_archive,
                                                                         tmp_path):
    result = run_campaign(load_campaign(QUICK), tmp_path, jobs=2, backend="process",
                          execute=execute_or_die)
    assert (result.n_ok, result.n_failed) == (2, 1)
    results = pd.read_parquet(result.archive_dir / "results.parquet").set_index("run_id")
    victim = results.loc[VICTIM_RUN_ID]
    assert victim["status"] == "failed"
    assert victim["error"] == "worker process died (exit code -9 / signal SIGKILL)"
    survivors = comparable_results(result.archive_dir).set_index("run_id").drop(VICTIM_RUN_ID)
    expected = comparable_results(reference_archive).set_index("run_id").drop(VICTIM_RUN_ID)
    pd.testing.assert_frame_equal(survivors, expected, check_exact=True)
    series = pd.read_parquet(result.archive_dir / "timeseries")
    assert VICTIM_RUN_ID not in set(series["run_id"])
    html = render_campaign_report(result.archive_dir).read_text(encoding="utf-8")
    assert VICTIM_RUN_ID in html and "worker process died" in html


# The interrupt tests pin the reference solver: with the fast one a quick run takes a few
# milliseconds and the campaign would often finish before the signal arrives.
SLOW_SOLVER = ("--solver", "reference")


@pytest.fixture(scope="module")
def reference_solver_archive(tmp_path_factory) -> Path:
    """``run quick.toml --jobs 1 --solver reference`` once: the interrupt tests' oracle."""
    result = invoke("run", QUICK, "--jobs", "1", *SLOW_SOLVER, "--out",
                    tmp_path_factory.mktemp("reference-solver"))
    assert result.exit_code == 0, result.output
    return archive_dir_of(result.stdout)


def _start_run(out: Path) -> subprocess.Popen:
    """``python -m clutch_judder.cli.main run quick.toml --jobs 1`` in the background, with
    SIGINT at its default whatever this process has (a suite run as a background job of a
    shell inherits SIGINT ignored)."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    return subprocess.Popen(
        [sys.executable, "-m", "clutch_judder.cli.main", "run", str(QUICK), "--jobs", "1",
         *SLOW_SOLVER, "--out", str(out)], cwd=out, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _archived_runs(out: Path) -> tuple[Path | None, int]:
    """The archive directory under ``out`` and how many runs its results.parquet holds."""
    found = sorted(out.glob("quick/*/runs/*.result.parquet"))
    if not found:
        return None, 0
    archive_dir = found[0].parents[1]
    try:
        return archive_dir, len(read_archive(archive_dir).results)
    except ArchiveError:  # results.parquet not written yet
        return archive_dir, 0


def _wait_for_first_result(child: subprocess.Popen, out: Path) -> Path:
    """The archive directory, once a finished run is committed and in results.parquet."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        archive_dir, n_rows = _archived_runs(out)
        if n_rows:
            return archive_dir
        if child.poll() is not None:
            pytest.fail(f"run ended early ({child.returncode}): {child.communicate()}")
        time.sleep(POLL_S)
    child.kill()
    pytest.fail("no run finished in time")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGKILL], ids=["sigint", "sigkill"])
def test_interrupted_campaign_keeps_finished_runs_and_resumes_to_the_same_archive(
        reference_solver_archive, tmp_path, signum):
    child = _start_run(tmp_path)
    archive_dir = _wait_for_first_result(child, tmp_path)
    child.send_signal(signum)
    stdout, stderr = child.communicate(timeout=60)
    if signum == signal.SIGINT:
        assert child.returncode == 130, stderr
        assert f"--resume {archive_dir}" in stderr and "Traceback" not in stderr
    else:
        assert child.returncode == -signal.SIGKILL
    assert "archive: " not in stdout  # it did not get to the end
    kept = read_archive(archive_dir).results  # readable as it was left
    assert 1 <= len(kept) < len(QUICK_RUN_IDS) and (kept["status"] == "ok").all()
    committed = {p.name.removesuffix(".result.parquet")
                 for p in (archive_dir / "runs").glob("*.result.parquet")}
    # every row is committed; a commit may be newer than the last results rewrite
    assert set(kept["run_id"]) <= committed < set(QUICK_RUN_IDS)

    # Ctrl-C releases the archive lock; SIGKILL cannot
    assert (archive_dir / ARCHIVE_LOCK_NAME).exists() == (signum == signal.SIGKILL)

    resumed = invoke("run", QUICK, "--resume", archive_dir, "--jobs", "1", *SLOW_SOLVER)
    assert resumed.exit_code == 0, resumed.output
    assert archive_dir_of(resumed.stdout) == archive_dir
    # a killed run leaves its archive lock behind: the resume takes it over and says so
    notes = [line for line in resumed.stderr.splitlines() if line.startswith("note: ")]
    if signum == signal.SIGKILL:
        assert len(notes) == 1 and "took over the stale lock" in notes[0]
        assert f"pid {child.pid} " in notes[0]
    else:
        assert notes == []
    assert not (archive_dir / ARCHIVE_LOCK_NAME).exists()  # released at the end
    # only the missing runs were simulated: "resuming ..." and one line per run
    assert len(resumed.stderr.splitlines()) - len(notes) == (
        1 + len(QUICK_RUN_IDS) - len(committed))
    assert_same_archive(archive_dir, reference_solver_archive)
    kept_rows = kept.set_index("run_id").drop(columns=["wall_time_s"])
    final = read_archive(archive_dir).results.set_index("run_id").drop(columns=["wall_time_s"])
    pd.testing.assert_frame_equal(final.loc[kept_rows.index], kept_rows, check_exact=True)


def test_two_jobs_give_the_same_bits_as_one(reference_archive, tmp_path):
    result = invoke("run", QUICK, "--jobs", "2", "--out", tmp_path)
    assert result.exit_code == 0, result.output
    assert_same_archive(archive_dir_of(result.stdout), reference_archive)


def test_the_dask_backend_gives_the_same_bits_as_the_process_pool(reference_archive, tmp_path):
    """A local dask.distributed cluster (loopback only) runs the same archive."""
    pytest.importorskip("dask.distributed")
    result = invoke("run", QUICK, "--backend", "dask", "--jobs", "2", "--out", tmp_path)
    assert result.exit_code == 0, result.output
    assert_same_archive(archive_dir_of(result.stdout), reference_archive)
