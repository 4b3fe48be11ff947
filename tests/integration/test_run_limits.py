"""Issue 9: runs that hang are stopped at the wall-time limit; runs that collide are refused.

Comparisons are bit for bit against the session's serial reference archive of quick.toml.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from clutch_judder.archive.locking import ARCHIVE_LOCK_NAME, archive_lock
from clutch_judder.archive.reader import read_archive
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.errors import ArchiveError
from clutch_judder.run.executor import ExecutionSettings
from clutch_judder.run.pipeline import run_campaign
from tests.integration.cli_support import QUICK, comparable_results, invoke
from tests.integration.killer import VICTIM_RUN_ID, execute_or_hang

REPO = Path(__file__).resolve().parents[2]
LIMIT_S = 8.0      # far above a quick.toml run (~0.5 s), far below the hang
WAIT_S = 120.0     # bound on any wait for a child process
POLL_S = 0.02


def quick_with_limit(limit_s: float):
    """quick.toml's campaign with the run wall-time limit set to ``limit_s`` [s]."""
    return dataclasses.replace(load_campaign(QUICK), execution=ExecutionSettings(limit_s))


@pytest.mark.parametrize("backend, jobs", [("process", 2), ("serial", 1)])
def test_a_run_over_the_wall_time_limit_is_a_failed_row_and_the_others_are_untouched(
        reference_archive, tmp_path, backend, jobs):
    started = time.monotonic()
    result = run_campaign(quick_with_limit(LIMIT_S), tmp_path, jobs=jobs, backend=backend,
                          execute=execute_or_hang)
    assert time.monotonic() - started < 60.0  # stopped, not waited for
    assert (result.n_ok, result.n_failed) == (2, 1)
    results = pd.read_parquet(result.archive_dir / "results.parquet").set_index("run_id")
    assert results.loc[VICTIM_RUN_ID, "status"] == "failed"
    assert results.loc[VICTIM_RUN_ID, "error"] == "exceeded the 8 s wall-time limit"
    survivors = comparable_results(result.archive_dir).set_index("run_id").drop(VICTIM_RUN_ID)
    expected = comparable_results(reference_archive).set_index("run_id").drop(VICTIM_RUN_ID)
    pd.testing.assert_frame_equal(survivors, expected, check_exact=True)
    assert not (result.archive_dir / ARCHIVE_LOCK_NAME).exists()


def _all_materials_campaign(tmp_path: Path) -> Path:
    """quick.toml over every material of the repository (12 runs, several seconds)."""
    text = QUICK.read_text(encoding="utf-8")
    text = text.replace('database = "../../materials"', f'database = "{REPO / "materials"}"')
    text = text.replace('materials = ["paper-mu043-flat", "paper-mu043-p008", '
                        '"paper-mu043-n008"]', 'materials = ["all"]')
    assert 'materials = ["all"]' in text
    path = tmp_path / "quick.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _first_committed_run(child: subprocess.Popen, out: Path) -> Path:
    """The child's archive directory once it has committed its first run."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        found = sorted(out.glob("quick/*/runs/*.result.parquet"))
        if found:
            return found[0].parents[1]
        if child.poll() is not None:
            pytest.fail(f"run ended early ({child.returncode}): {child.communicate()}")
        time.sleep(POLL_S)
    child.kill()
    pytest.fail("no run finished in time")


def test_a_second_run_on_an_archive_being_written_is_refused_and_harms_nothing(tmp_path):
    campaign = _all_materials_campaign(tmp_path)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    child = subprocess.Popen(
        [sys.executable, "-m", "clutch_judder.cli.main", "run", str(campaign), "--jobs", "1",
         "--out", str(out)], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    try:
        archive_dir = _first_committed_run(child, out)
        second = invoke("run", campaign, "--resume", archive_dir, "--jobs", "1")
        still_running = child.poll() is None
    finally:
        stdout, stderr = child.communicate(timeout=WAIT_S)
    assert still_running, "the first run ended before the second tried; make it longer"
    assert second.exit_code == 2, second.output
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {archive_dir}: another "
                                                   "clutch-judder run is writing this archive")
    assert f"(pid {child.pid} on host " in lines[0]
    # the first run was not disturbed: it completed every run, and released its lock
    assert child.returncode == 0, stderr
    results = read_archive(archive_dir).results
    assert len(results) == len(load_campaign(campaign).runs) and (results["status"] == "ok").all()
    assert not (archive_dir / ARCHIVE_LOCK_NAME).exists()


def test_run_campaign_refuses_a_locked_archive_before_writing(reference_archive, tmp_path):
    copy = tmp_path / "archive"
    shutil.copytree(reference_archive, copy)
    before = {p: p.read_bytes() for p in copy.rglob("*") if p.is_file()}
    with archive_lock(copy):
        with pytest.raises(ArchiveError, match="another clutch-judder run"):
            run_campaign(load_campaign(QUICK), tmp_path, jobs=1, resume_dir=copy)
        after = {p: p.read_bytes() for p in copy.rglob("*") if p.is_file()
                 and p.name != ARCHIVE_LOCK_NAME}
    assert after == before
