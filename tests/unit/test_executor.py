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
from clutch_judder.executor import (
    Outcome, ProcessExecutor, SerialExecutor, describe_exit, make_executor,
)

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


def test_keyboard_interrupt_terminates_workers_and_propagates():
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
