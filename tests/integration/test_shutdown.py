"""Issue 21: however a campaign ends, it ends cleanly. SIGTERM is handled like Ctrl-C (a
message with the resume command, the lock released, exit 143); a second Ctrl-C while the
first is being handled changes nothing (exit 130, no traceback); kill -9 of the campaign's
process leaves no worker, fork server or resource tracker behind; and all of it the same when
the shell that started the tool ignored SIGINT (a background job).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from clutch_judder.archive.locking import ARCHIVE_LOCK_NAME
from clutch_judder.archive.reader import read_archive
from clutch_judder.errors import ArchiveError
from tests.integration.cli_support import QUICK, archive_dir_of, comparable_results, invoke
from tests.paths import MATERIALS, REPO

START_TIMEOUT_S = 120.0
GONE_TIMEOUT_S = 10.0  # how long the helper processes may take to notice [s]
POLL_S = 0.01


@pytest.fixture(scope="module")
def nine_runs(tmp_path_factory) -> Path:
    """quick.toml over the nine paper-* materials with the reference solver (~0.5 s a run):
    long enough that a signal finds runs in flight."""
    folder = tmp_path_factory.mktemp("nine")
    text = QUICK.read_text(encoding="utf-8")
    text = text.replace('"../../materials"', repr(str(MATERIALS)).replace("'", '"'))
    text = text.replace('materials = ["paper-mu043-flat", "paper-mu043-p008", "paper-mu043-n008"]',
                        'materials = ["paper-*"]')
    text = text.replace("[simulation]\n", '[simulation]\nsolver = "reference"\n')
    campaign = folder / "nine.toml"
    campaign.write_text(text, encoding="utf-8")
    return campaign


def _start(campaign: Path, out: Path, sigint=signal.SIG_DFL) -> subprocess.Popen:
    """``clutch-judder run campaign --jobs 2`` in a child whose SIGINT disposition is
    ``sigint`` whatever this process's is (pytest may run as a background job, where the
    shell ignores SIGINT)."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    return subprocess.Popen(
        [sys.executable, "-m", "clutch_judder.cli.main", "run", str(campaign), "--jobs", "2",
         "--out", str(out)], cwd=out, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, sigint))


def _wait_for_first_result(child: subprocess.Popen, out: Path) -> Path:
    """The archive directory, once a finished run is committed and in results.parquet."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        for archive_dir in out.glob("quick/*"):
            try:
                if len(read_archive(archive_dir).results):
                    return archive_dir
            except ArchiveError:
                pass
        if child.poll() is not None:
            pytest.fail(f"run ended early ({child.returncode}): {child.communicate()}")
        time.sleep(POLL_S)
    child.kill()
    pytest.fail("no run finished in time")


def _helpers(child: subprocess.Popen) -> list[psutil.Process]:
    """The child's processes: workers, fork server, resource tracker (at least 4)."""
    found = psutil.Process(child.pid).children(recursive=True)
    names = " ".join(" ".join(p.cmdline()) for p in found)
    assert "forkserver" in names and "resource_tracker" in names, names
    return found


def _alive(processes: list[psutil.Process]) -> list[psutil.Process]:
    alive = []
    for process in processes:
        try:
            if process.is_running() and process.status() != psutil.STATUS_ZOMBIE:
                alive.append(process)
        except psutil.NoSuchProcess:
            pass
    return alive


def _assert_all_gone(processes: list[psutil.Process]) -> float:
    """Wait until none of ``processes`` is alive; how long that took [s]."""
    start = time.monotonic()
    while _alive(processes) and time.monotonic() - start < GONE_TIMEOUT_S:
        time.sleep(0.05)
    survivors = _alive(processes)
    for process in survivors:  # never leave them behind, even when the test fails
        process.kill()
    assert survivors == [], [" ".join(p.cmdline())[:120] for p in survivors]
    return time.monotonic() - start


def test_kill_9_of_the_campaign_leaves_no_process_behind(nine_runs, tmp_path):
    child = _start(nine_runs, tmp_path)
    _wait_for_first_result(child, tmp_path)
    helpers = _helpers(child)
    assert len(helpers) >= 4  # two workers, the fork server, the resource tracker
    child.kill()
    child.communicate(timeout=60)
    assert child.returncode == -signal.SIGKILL
    _assert_all_gone(helpers)


def test_sigterm_stops_like_ctrl_c_and_the_archive_resumes(nine_runs, tmp_path):
    child = _start(nine_runs, tmp_path, signal.SIG_IGN)  # started as a background job
    archive_dir = _wait_for_first_result(child, tmp_path)
    helpers = _helpers(child)
    child.terminate()
    stdout, stderr = child.communicate(timeout=60)
    assert child.returncode == 143, stderr
    assert "Traceback" not in stderr and "archive: " not in stdout
    assert stderr.splitlines()[-2:] == [
        f"terminated: finished runs are kept in {archive_dir}; resume with",
        f"  clutch-judder run {nine_runs} --resume {archive_dir}"]
    assert not (archive_dir / ARCHIVE_LOCK_NAME).exists()
    _assert_all_gone(helpers)
    kept = read_archive(archive_dir).results
    resumed = invoke("run", nine_runs, "--resume", archive_dir, "--jobs", "1")
    assert resumed.exit_code == 0, resumed.output
    assert archive_dir_of(resumed.stdout) == archive_dir
    assert not [ln for ln in resumed.stderr.splitlines() if ln.startswith("note: ")]
    final = comparable_results(archive_dir).set_index("run_id")
    assert len(final) == 9 and (final["status"] == "ok").all()
    assert final.loc[kept["run_id"]].equals(
        kept.set_index("run_id").drop(columns=["wall_time_s"]))


@pytest.mark.parametrize("sigint", [signal.SIG_DFL, signal.SIG_IGN],
                         ids=["sigint-default", "sigint-ignored-by-the-shell"])
def test_a_double_ctrl_c_ends_quietly_with_no_process_left(nine_runs, tmp_path, sigint):
    child = _start(nine_runs, tmp_path, sigint)
    archive_dir = _wait_for_first_result(child, tmp_path)
    helpers = _helpers(child)
    child.send_signal(signal.SIGINT)
    time.sleep(0.05)  # the second arrives while the first is being handled
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=60)
    assert child.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert stderr.splitlines()[-2] == (f"interrupted: finished runs are kept in {archive_dir}; "
                                       "resume with")
    assert not (archive_dir / ARCHIVE_LOCK_NAME).exists()
    _assert_all_gone(helpers)
