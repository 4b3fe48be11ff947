"""Executors: outcomes, failures as records, dead workers isolated, interrupts propagate."""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import signal
import threading
import time

import pytest

from clutch_judder.errors import ClutchJudderError, InputError
from clutch_judder.run.executor import (DEFAULT_RUN_TIMEOUT_S, ExecutionSettings, Outcome,
                                        ProcessExecutor, SerialExecutor, check_timeout,
                                        describe_exit, make_executor)

# --- tiny task functions: top level so that spawn/forkserver workers can import them ---------


def square_root_sum(n: int) -> float:
    return math.fsum(math.sqrt(k) for k in range(n + 1))


def fail_on_three(n: int) -> int:
    if n == 3:
        raise ValueError("three is\nnot allowed")
    return n


def exit_on_four(n: int) -> int:
    if n == 4:
        os._exit(1)
    return n * 10


def sigkill_on_two(n: int) -> int:
    if n == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    return n * 10


def sleep_unless_zero(n: int) -> int:
    if n:
        time.sleep(60)
    return n


def hang_on_three(n: int) -> int:
    """Task 3 hangs (a run stuck in compiled code looks the same to the parent)."""
    if n == 3:
        time.sleep(600)
    return n * 10


def _collect(executor, fn, tasks) -> dict[int, Outcome]:
    outcomes = dict(executor.map_unordered(fn, tasks))
    assert sorted(outcomes) == list(range(len(tasks)))
    return outcomes


def test_serial_executor_gives_every_result():
    outcomes = _collect(SerialExecutor(), square_root_sum, [0, 1, 4])
    assert [outcomes[i].value for i in range(3)] == [0.0, 1.0, square_root_sum(4)]
    assert all(o.ok and o.error == "" for o in outcomes.values())


@pytest.mark.parametrize("executor", [SerialExecutor(), ProcessExecutor(2)],
                         ids=["serial", "process"])
def test_exception_in_a_task_becomes_a_one_line_failed_outcome(executor):
    outcomes = _collect(executor, fail_on_three, list(range(5)))
    assert outcomes[3] == Outcome(ok=False, value=None, error="ValueError: three is not allowed")
    assert all(outcomes[i] == Outcome(ok=True, value=i) for i in (0, 1, 2, 4))


def test_serial_and_process_executors_give_identical_values():
    tasks = [10, 1000, 7, 123, 0, 55]
    serial = _collect(SerialExecutor(), square_root_sum, tasks)
    pooled = _collect(ProcessExecutor(2), square_root_sum, tasks)
    assert serial == pooled


@pytest.mark.parametrize("fn, culprit, reason", [
    (exit_on_four, 4, "worker process died (exit code 1)"),
    (sigkill_on_two, 2, "worker process died (exit code -9 / signal SIGKILL)"),
])
def test_dead_worker_fails_exactly_its_task(fn, culprit, reason):
    outcomes = _collect(ProcessExecutor(2), fn, list(range(6)))
    assert outcomes[culprit] == Outcome(ok=False, value=None, error=reason)
    others = {i: o for i, o in outcomes.items() if i != culprit}
    assert others == {i: Outcome(ok=True, value=i * 10) for i in others}


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt in this process for the test, whatever it inherited
    (a suite run as a background job of a shell starts with SIGINT ignored)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_keyboard_interrupt_terminates_workers_and_propagates(sigint_raises):
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            for _ in ProcessExecutor(2).map_unordered(sleep_unless_zero, [0, 1, 2, 3]):
                pass
    finally:
        timer.cancel()
    assert time.monotonic() - started < 10  # did not wait for the 60 s tasks
    assert multiprocessing.active_children() == []


def test_closing_the_iterator_early_terminates_workers():
    outcomes = ProcessExecutor(2).map_unordered(sleep_unless_zero, [0, 1, 2])
    started = time.monotonic()
    assert next(outcomes) == (0, Outcome(ok=True, value=0))
    outcomes.close()
    assert time.monotonic() - started < 10
    assert multiprocessing.active_children() == []


def test_describe_exit_names_the_signal():
    assert describe_exit(-15) == "worker process died (exit code -15 / signal SIGTERM)"
    assert describe_exit(3) == "worker process died (exit code 3)"
    assert describe_exit(None) == "worker process died (exit code unknown)"


def test_make_executor_choices():
    assert isinstance(make_executor(1), SerialExecutor)
    assert isinstance(make_executor(4, backend="serial"), SerialExecutor)
    pooled = make_executor(3)
    assert isinstance(pooled, ProcessExecutor) and pooled.jobs == 3
    default = make_executor(None)
    expected_jobs = os.cpu_count() or 1
    assert (isinstance(default, SerialExecutor) if expected_jobs == 1
            else default.jobs == expected_jobs)
    with pytest.raises(InputError, match="jobs"):
        make_executor(0)
    with pytest.raises(InputError, match="unknown executor 'threads'"):
        make_executor(2, backend="threads")


def test_dask_backend_without_dask_is_a_clear_error(monkeypatch):
    # None in sys.modules makes the import fail as if dask were not installed
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(ClutchJudderError, match="pip install"):
        make_executor(2, backend="dask")


# --- the wall-time limit -------------------------------------------------------------------

LIMIT_S = 3.0


def test_a_task_over_the_limit_is_failed_and_the_others_still_complete_in_the_pool():
    started = time.monotonic()
    outcomes = _collect(ProcessExecutor(2, timeout_s=LIMIT_S), hang_on_three, list(range(7)))
    assert outcomes[3] == Outcome(ok=False, value=None,
                                  error="exceeded the 3 s wall-time limit")
    # the tasks that were in flight beside it were run again in a fresh pool
    assert {i: o for i, o in outcomes.items() if i != 3} == {
        i: Outcome(ok=True, value=i * 10) for i in range(7) if i != 3}
    assert time.monotonic() - started < 60  # did not wait for the 600 s task
    assert multiprocessing.active_children() == []  # the hung worker was killed


def test_the_limit_also_holds_for_a_suspect_run_alone():
    """A pool broken by one task and hung by another: the hung one is isolated and stopped."""
    outcomes = _collect(ProcessExecutor(2, timeout_s=LIMIT_S), hang_or_die, [0, 1, 2])
    assert outcomes[1] == Outcome(ok=False, error="worker process died (exit code 1)")
    assert outcomes[2] == Outcome(ok=False, error="exceeded the 3 s wall-time limit")
    assert outcomes[0] == Outcome(ok=True, value=0)
    assert multiprocessing.active_children() == []


def hang_or_die(n: int) -> int:
    """Task 1 kills its worker once task 2 is hanging beside it; task 2 hangs."""
    if n == 1:
        time.sleep(2.0)
        os._exit(1)
    if n == 2:
        time.sleep(600)
    return n


def test_a_task_over_the_limit_is_failed_in_the_serial_executor():
    previous = signal.getsignal(signal.SIGALRM)
    outcomes = _collect(SerialExecutor(timeout_s=0.5), hang_on_three, [1, 3, 4])
    assert outcomes[1] == Outcome(ok=False, error="exceeded the 0.5 s wall-time limit")
    assert outcomes[0] == Outcome(ok=True, value=10) and outcomes[2] == Outcome(ok=True, value=40)
    assert signal.getsignal(signal.SIGALRM) is previous  # the alarm is put back
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_tasks_within_the_limit_are_untouched():
    tasks = [10, 1000, 7]
    limited = _collect(ProcessExecutor(2, timeout_s=DEFAULT_RUN_TIMEOUT_S), square_root_sum,
                       tasks)
    assert limited == _collect(SerialExecutor(timeout_s=DEFAULT_RUN_TIMEOUT_S),
                               square_root_sum, tasks)
    assert all(o.ok for o in limited.values())


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_a_limit_must_be_positive_and_finite(bad):
    with pytest.raises(InputError, match="run_timeout_s"):
        check_timeout(bad)
    with pytest.raises(InputError, match="run_timeout_s"):
        make_executor(2, timeout_s=bad)


def test_make_executor_passes_the_limit_on():
    assert make_executor(1, timeout_s=5.0).timeout_s == 5.0
    assert make_executor(3, timeout_s=5.0).timeout_s == 5.0
    assert make_executor(3).timeout_s is None
    assert ExecutionSettings().run_timeout_s == DEFAULT_RUN_TIMEOUT_S


# --- the Dask executor's clock (a stand-in client: the real cluster is an integration test) --

class _Key:
    def __init__(self, key: str):
        self.key = key


class _FakeClient:
    """Answers ``processing()`` from ``where`` (key -> worker); records cancels and restarts."""

    def __init__(self):
        self.where, self.cancelled, self.restarted = {}, [], []

    def processing(self):
        by_worker = {}
        for key, worker in self.where.items():
            by_worker.setdefault(worker, []).append(key)
        return by_worker

    def cancel(self, futures, force=False):
        self.cancelled += [f.key for f in futures]

    def restart_workers(self, workers, raise_for_error=True):
        self.restarted += list(workers)


def test_the_dask_clock_runs_only_while_a_task_is_processing_on_one_worker():
    from clutch_judder.run.executor import _DaskMap

    client = _FakeClient()
    run = _DaskMap(client, call=None, tasks=[0, 1, 2], timeout_s=5.0)
    running, moved, queued = _Key("a"), _Key("b"), _Key("c")
    run.in_flight = {running: 0, moved: 1, queued: 2}
    client.where = {"a": "w1", "b": "w1"}
    assert list(run._stop_overdue()) == [] and set(run.clock) == {"a", "b"}
    long_ago = time.monotonic() - 6.0
    run.clock = {"a": ("w1", long_ago), "b": ("w1", long_ago), "c": ("w3", long_ago)}
    client.where = {"a": "w1", "b": "w2"}  # b's worker died and Dask moved it; c is queued
    assert list(run._stop_overdue()) == [(0, Outcome(ok=False,
                                                     error="exceeded the 5 s wall-time limit"))]
    assert client.cancelled == ["a"] and client.restarted == ["w1"]
    assert run.clock["b"][0] == "w2" and run.clock["b"][1] > long_ago  # restarted its clock
    assert "c" not in run.clock and list(run.in_flight.values()) == [1, 2]


def preloaded(name: str) -> bool:
    """Task: whether module ``name`` was loaded in this worker before the task arrived."""
    return name in sys.modules


_PRELOAD_CHILD = """
import sys
sys.path.insert(0, sys.argv[1])
from clutch_judder.run.executor import ProcessExecutor
from tests.unit.test_executor import preloaded
executor = ProcessExecutor(2, preload=["clutch_judder.run.pipeline"])
print(sorted(o.value for _, o in executor.map_unordered(preloaded, ["clutch_judder.run.pipeline",
                                                                    "clutch_judder.report"])))
"""


def test_a_pool_with_preload_starts_its_workers_with_those_modules_loaded():
    import subprocess
    from tests.paths import REPO

    # a fresh process: its fork server is started by this executor, not by an earlier test
    done = subprocess.run([sys.executable, "-c", _PRELOAD_CHILD, str(REPO)], timeout=120,
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[False, True]"  # pipeline preloaded, the report not


# --- issue 21: the clock counts the run, not the start-up; workers die with their parent ----

WARMUP_S = 2.0


def slow_warmup() -> None:
    """A worker's warm-up that takes longer than the limit (like loading the solver cache)."""
    time.sleep(WARMUP_S)


def nap(n: int) -> int:
    time.sleep(0.1)
    return n


def test_a_slow_warm_up_does_not_count_against_the_limit():
    """Start-up and warm-up (2 s per worker, in every fresh pool) are outside a task's 1 s
    clock: every 0.1 s task passes. Timed from the hand-over, the first two would fail."""
    executor = ProcessExecutor(2, timeout_s=1.0, warmup=slow_warmup)
    outcomes = _collect(executor, nap, list(range(6)))
    assert outcomes == {i: Outcome(ok=True, value=i) for i in range(6)}


def test_a_hung_task_is_stopped_by_its_own_clock_after_a_slow_warm_up():
    started = time.monotonic()
    outcomes = _collect(ProcessExecutor(2, timeout_s=1.0, warmup=slow_warmup), hang_on_three,
                        list(range(5)))
    assert outcomes[3] == Outcome(ok=False, error="exceeded the 1 s wall-time limit")
    assert {i: o for i, o in outcomes.items() if i != 3} == {
        i: Outcome(ok=True, value=i * 10) for i in range(5) if i != 3}
    assert time.monotonic() - started < 60
    assert multiprocessing.active_children() == []


def test_process_gone_tells_a_live_process_from_an_ended_or_zombie_one():
    from clutch_judder.run.executor import process_gone

    assert not process_gone(os.getpid())
    child = multiprocessing.get_context("spawn").Process(target=time.sleep, args=(0,))
    child.start()
    deadline = time.monotonic() + 30
    while not process_gone(child.pid) and time.monotonic() < deadline:
        time.sleep(0.05)  # exited but not reaped yet: a zombie counts as gone
    assert process_gone(child.pid)
    child.join()
    assert process_gone(child.pid)


def test_a_worker_exits_when_the_campaign_process_is_gone():
    """``watch_parent`` in a child: once the process it watches has ended, it exits with
    ``EXIT_ORPHANED`` on its own."""
    import subprocess

    from clutch_judder.run.executor import EXIT_ORPHANED

    watched = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(1.0)"])
    code = ("import sys, time; from clutch_judder.run.executor import watch_parent; "
            f"watch_parent({watched.pid}, 0.05); time.sleep(60)")
    watcher = subprocess.Popen([sys.executable, "-c", code])
    watched.wait(timeout=30)
    assert watcher.wait(timeout=30) == EXIT_ORPHANED
