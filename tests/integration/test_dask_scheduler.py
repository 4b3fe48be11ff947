"""Issue 9: the Dask backend on a real scheduler, as an existing cluster would be used.

A scheduler and two workers are started as separate processes with Dask's own command line
(``dask scheduler`` / ``dask worker``, the project's interpreter, loopback only, free ports,
one thread each, no dashboard), once for this module, and always torn down. Every wait is
bounded. Archives are compared bit for bit (``wall_time_s`` aside) with the session's
serial reference archive of quick.toml, i.e. with what the process pool gives
(``test_reliability.test_two_jobs_give_the_same_bits_as_one``).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from clutch_judder.campaign.expand import load_campaign
from clutch_judder.run import executor
from clutch_judder.run.executor import ExecutionSettings
from clutch_judder.run.pipeline import run_campaign
from tests.integration.cli_support import (QUICK, archive_dir_of, assert_same_archive,
                                           comparable_results, invoke)
from tests.integration.killer import (VICTIM_RUN_ID, execute_or_die, execute_or_hang,
                                      execute_or_wait_to_be_killed)

distributed = pytest.importorskip("dask.distributed")

REPO = Path(__file__).resolve().parents[2]
SIGNOFF_QUICK = REPO / "tests" / "data" / "signoff-quick.toml"
N_WORKERS = 2
START_S = 90.0       # bound on the cluster coming up (a loaded 2-core machine)
STOP_S = 30.0        # bound on each process ending after SIGTERM
LIMIT_S = 10.0       # wall-time limit of the hang test: far above a run, far below the hang


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _dask(*args: str, log: Path, env: dict) -> subprocess.Popen:
    """``dask ARGS`` (Dask's own command line) run by this interpreter, in its own session."""
    return subprocess.Popen([sys.executable, "-m", "dask", *args], cwd=REPO, env=env,
                            stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(process: subprocess.Popen) -> None:
    """SIGTERM the process group we started (nanny and its worker), then SIGKILL if need be."""
    if process.poll() is None:
        with_group(process, signal.SIGTERM)
        try:
            process.wait(timeout=STOP_S)
        except subprocess.TimeoutExpired:
            with_group(process, signal.SIGKILL)
            process.wait(timeout=STOP_S)


def with_group(process: subprocess.Popen, signum: int) -> None:
    try:
        os.killpg(process.pid, signum)  # its own session: the group id is its pid
    except ProcessLookupError:
        pass


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """The address of a scheduler with two single-threaded workers (with nannies)."""
    logs = tmp_path_factory.mktemp("dask-logs")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(REPO / "src")]),
           # one retry after a dead worker, then KilledWorker (keeps the kill tests short)
           "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    address = f"tcp://127.0.0.1:{_free_port()}"
    processes = [_dask("scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                       "--no-dashboard", log=logs / "scheduler.log", env=env)]
    try:
        for i in range(N_WORKERS):
            processes.append(_dask(
                "worker", address, "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1",
                "--no-dashboard", "--local-directory", str(logs / f"worker-{i}"),
                "--name", f"worker-{i}", log=logs / f"worker-{i}.log", env=env))
        _wait_for_workers(address, processes)
        yield address
    finally:
        for process in reversed(processes):
            _stop(process)


def _wait_for_workers(address: str, processes: list, n: int = N_WORKERS) -> None:
    """Bounded wait until ``n`` workers are connected (fails fast if a process died)."""
    deadline = time.monotonic() + START_S
    while time.monotonic() < deadline:
        dead = [p.args for p in processes if p.poll() is not None]
        assert not dead, f"dask process ended early: {dead}"
        try:
            with distributed.Client(address, timeout=5) as client:
                client.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))
                return
        except (OSError, TimeoutError):
            time.sleep(0.5)
    pytest.fail(f"the Dask cluster at {address} did not come up in {START_S} s")


@pytest.fixture
def cluster(scheduler):
    """The scheduler's address, once both workers are back (a test may have killed one)."""
    _wait_for_workers(scheduler, [])
    return scheduler


def test_run_on_a_real_scheduler_gives_the_process_pools_archive(cluster, reference_archive,
                                                                   tmp_path):
    result = invoke("run", QUICK, "--backend", "dask", "--dask-address", cluster,
                    "--out", tmp_path)
    assert result.exit_code == 0, result.output
    assert_same_archive(archive_dir_of(result.stdout), reference_archive)


def _kill_when_written(pid_file: Path, stop: threading.Event) -> None:
    """SIGKILL the worker process whose pid appears in ``pid_file`` (bounded wait)."""
    deadline = time.monotonic() + START_S
    while not stop.is_set() and time.monotonic() < deadline:
        if pid_file.exists():
            os.kill(int(pid_file.read_text()), signal.SIGKILL)
            return
        time.sleep(0.02)


def test_a_worker_killed_mid_run_has_its_run_retried_and_nothing_lost(cluster,
                                                                       reference_archive,
                                                                       tmp_path):
    pid_file, stop = tmp_path / "victim.pid", threading.Event()
    killer = threading.Thread(target=_kill_when_written, args=(pid_file, stop))
    killer.start()
    try:
        result = run_campaign(load_campaign(QUICK), tmp_path / "out", backend="dask",
                              address=cluster,
                              execute=functools.partial(execute_or_wait_to_be_killed, pid_file))
    finally:
        stop.set()
        killer.join(timeout=STOP_S)
    assert pid_file.exists()  # the victim's worker really was killed mid-run
    assert (result.n_ok, result.n_failed) == (3, 0)
    assert_same_archive(result.archive_dir, reference_archive)


def test_a_run_that_keeps_killing_its_workers_is_a_failed_row(cluster, reference_archive,
                                                             tmp_path):
    result = run_campaign(load_campaign(QUICK), tmp_path, backend="dask", address=cluster,
                          execute=execute_or_die)
    assert (result.n_ok, result.n_failed) == (2, 1)
    results = pd.read_parquet(result.archive_dir / "results.parquet").set_index("run_id")
    assert results.loc[VICTIM_RUN_ID, "status"] == "failed"
    assert results.loc[VICTIM_RUN_ID, "error"].startswith("KilledWorker: ")
    _assert_survivors_match(result.archive_dir, reference_archive)


def test_a_hung_run_on_dask_is_stopped_at_the_limit_and_its_worker_restarted(
        cluster, reference_archive, tmp_path):
    campaign = dataclasses.replace(load_campaign(QUICK), execution=ExecutionSettings(LIMIT_S))
    started = time.monotonic()
    result = run_campaign(campaign, tmp_path, backend="dask", address=cluster,
                          execute=execute_or_hang)
    assert time.monotonic() - started < 90.0  # stopped, not waited for
    assert (result.n_ok, result.n_failed) == (2, 1)
    results = pd.read_parquet(result.archive_dir / "results.parquet").set_index("run_id")
    assert results.loc[VICTIM_RUN_ID, "error"] == "exceeded the 10 s wall-time limit"
    _assert_survivors_match(result.archive_dir, reference_archive)
    _wait_for_workers(cluster, [])  # the hung worker was restarted: two idle workers again
    with distributed.Client(cluster, timeout=5) as client:
        assert all(not keys for keys in client.processing().values())


def _assert_survivors_match(archive_dir: Path, reference_archive: Path) -> None:
    survivors = comparable_results(archive_dir).set_index("run_id").drop(VICTIM_RUN_ID)
    expected = comparable_results(reference_archive).set_index("run_id").drop(VICTIM_RUN_ID)
    pd.testing.assert_frame_equal(survivors, expected, check_exact=True)


def test_regress_runs_on_the_scheduler_and_holds(cluster, tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)  # regress's defaults: campaigns/regression.toml, tests/baseline/
    result = invoke("regress", "--backend", "dask", "--dask-address", cluster,
                    "--out", tmp_path)
    assert result.exit_code == 0, result.output
    assert "ok: all 8 runs hold against tests/baseline/regression.parquet" in result.stdout


@pytest.mark.parametrize("command", [
    ["run", str(QUICK)],
    ["signoff", "paper-mu043-p008", "--campaign", str(SIGNOFF_QUICK)],
    ["regress"],
])
def test_an_unreachable_scheduler_is_bad_input_and_nothing_is_written(command, tmp_path,
                                                                      monkeypatch):
    monkeypatch.chdir(REPO)
    monkeypatch.setattr(executor, "DASK_CONNECT_S", 2.0)  # the default 10 s is for real use
    out = tmp_path / "out"
    nobody = f"tcp://127.0.0.1:{_free_port()}"  # closed again: nothing listens there
    result = invoke(*command, "--backend", "dask", "--dask-address", nobody, "--out", out)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"error: --dask-address: cannot reach a Dask scheduler at '{nobody}'")
    assert not out.exists()
