"""Executors: run a top-level function over tasks, yielding outcomes as they finish.

Every executor turns what goes wrong in a task into a failed ``Outcome`` instead of an
exception, so one bad run never stops a campaign:

- an exception raised by ``fn`` becomes ``Outcome(ok=False, error="<ExcType>: <message>")``;
- (process pool) a worker that dies (SIGKILL, out-of-memory killer, ``os._exit``) becomes
  ``Outcome(ok=False, error="worker process died (exit code -9 / signal SIGKILL)")``.

How ``ProcessExecutor`` finds the task that killed its worker: at most ``jobs`` tasks are in
the pool at any time, so when the pool breaks the suspects are exactly the tasks in flight.
Each suspect is then run again alone in a fresh single-worker pool: the one that breaks
that pool too is recorded as failed with its worker's exit code, the others give their
normal outcome. A fresh pool then continues with the remaining tasks. Tasks must therefore
be pure (safe to run twice), which the engagement runs are.

``KeyboardInterrupt`` (and closing the iterator early) cancels pending tasks, terminates
the workers and lets the interrupt propagate. Workers ignore SIGINT so that Ctrl-C is
handled once, by the parent.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import os
import signal
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Protocol, Sequence, TypeVar

from clutch_judder.errors import ClutchJudderError, InputError

T = TypeVar("T")
BACKENDS = ("process", "serial", "dask")


@dataclass(frozen=True)
class Outcome:
    """What one task gave: ``value`` when ``ok``, else a one-line ``error``."""

    ok: bool
    value: Any = None
    error: str = ""


class Executor(Protocol):
    """Runs ``fn`` (a top-level, picklable function) over ``tasks``."""

    def map_unordered(self, fn: Callable[[T], Any],
                      tasks: Sequence[T]) -> Iterator[tuple[int, Outcome]]:
        """Yield ``(task index, Outcome)`` for every task, in completion order."""
        ...


def describe_exception(exc: BaseException) -> str:
    """``"<ExcType>: <message>"`` on one line (just the type if there is no message)."""
    message = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__


def call_safely(fn: Callable[[T], Any], task: T) -> Outcome:
    """Run ``fn(task)``; an exception becomes a failed Outcome. Runs inside the worker."""
    try:
        return Outcome(ok=True, value=fn(task))
    except Exception as exc:  # noqa: BLE001 - every failure of a run is a record
        return Outcome(ok=False, error=describe_exception(exc))


def describe_exit(exitcode: int | None) -> str:
    """Reason text of a worker that died with ``exitcode`` (negative = killed by signal)."""
    if exitcode is None:
        return "worker process died (exit code unknown)"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"worker process died (exit code {exitcode} / signal {name})"
    return f"worker process died (exit code {exitcode})"


class SerialExecutor:
    """Runs the tasks one after another in this process (a dying task takes the process)."""

    def map_unordered(self, fn: Callable[[T], Any],
                      tasks: Sequence[T]) -> Iterator[tuple[int, Outcome]]:
        for index, task in enumerate(tasks):
            yield index, call_safely(fn, task)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _default_context() -> str:
    methods = multiprocessing.get_all_start_methods()
    return "forkserver" if "forkserver" in methods else "spawn"


class ProcessExecutor:
    """A process pool (``spawn`` / ``forkserver``, never ``fork``) that survives dead workers."""

    def __init__(self, jobs: int, context: str | None = None):
        if jobs < 1:
            raise InputError(None, "jobs", f"must be at least 1, got {jobs}")
        self.jobs = jobs
        self.context = multiprocessing.get_context(context or _default_context())

    def _pool(self, workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=workers, mp_context=self.context,
                                   initializer=_ignore_sigint)

    def map_unordered(self, fn: Callable[[T], Any],
                      tasks: Sequence[T]) -> Iterator[tuple[int, Outcome]]:
        call = functools.partial(call_safely, fn)
        queue = deque(range(len(tasks)))
        while queue:
            suspects = yield from self._run_pool(call, tasks, queue)
            for index in suspects:
                yield index, self._run_isolated(call, tasks[index])

    def _run_pool(self, call, tasks, queue: deque) -> Iterator[tuple[int, Outcome]]:
        """Run tasks from ``queue`` until it is empty or the pool breaks; return the suspects."""
        pool = self._pool(self.jobs)
        in_flight: dict[Future, int] = {}
        suspects: list[int] = []
        try:
            while queue or in_flight:
                while queue and not suspects and len(in_flight) < self.jobs:
                    try:
                        future = pool.submit(call, tasks[queue[0]])
                    except BrokenProcessPool:
                        break  # its in-flight futures report the break below
                    in_flight[future] = queue.popleft()
                if not in_flight:
                    break
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for future in done:
                    index = in_flight.pop(future)
                    if isinstance(future.exception(), BrokenProcessPool):
                        suspects.append(index)
                    else:
                        yield index, _outcome_of(future)
        except BaseException:
            _kill(pool)
            raise
        pool.shutdown(wait=True)
        return sorted(suspects)

    def _run_isolated(self, call, task) -> Outcome:
        """Run one suspect alone; if it breaks this pool too, it is the culprit."""
        pool = self._pool(1)
        try:
            future = pool.submit(call, task)
            workers = list((pool._processes or {}).values())  # spawned by submit (no fork)
            try:
                return _outcome_of(future, wait_result=True)
            except BrokenProcessPool:
                for worker in workers:
                    worker.join(timeout=5)
                return Outcome(ok=False, error=describe_exit(
                    workers[0].exitcode if workers else None))
        except BaseException:
            _kill(pool)
            raise
        finally:
            pool.shutdown(wait=True)


def _outcome_of(future: Future, wait_result: bool = False) -> Outcome:
    """The Outcome of a finished future; errors outside ``fn`` (pickling...) become failures."""
    exc = future.exception()
    if exc is None:
        return future.result()
    if wait_result and isinstance(exc, BrokenProcessPool):
        raise exc
    return Outcome(ok=False, error=describe_exception(exc))


def _kill(pool: ProcessPoolExecutor) -> None:
    """Cancel pending futures and terminate the workers now."""
    workers = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers:
        if worker.is_alive():
            worker.terminate()
    for worker in workers:
        worker.join(timeout=5)


class DaskExecutor:
    """Tasks on a dask.distributed cluster.

    ``address`` None starts a local cluster of ``jobs`` single-threaded worker processes on
    loopback (no dashboard); otherwise the scheduler at ``address`` is used as it is.

    A worker lost mid-task is retried by Dask and, if it keeps dying, reported by Dask as a
    ``KilledWorker`` exception, which becomes a failed Outcome here.
    """

    def __init__(self, address: str | None = None, jobs: int | None = None):
        try:
            from dask import distributed
        except ImportError:
            raise ClutchJudderError("the dask backend needs dask.distributed; install it with "
                                    "`pip install 'clutch-judder[dask]'`") from None
        self._distributed = distributed
        self.address = address
        self.jobs = jobs

    @contextlib.contextmanager
    def _client(self):
        """A client of the given scheduler, or of a local cluster closed with it."""
        if self.address is not None:
            with self._distributed.Client(self.address) as client:
                yield client
            return
        with self._distributed.LocalCluster(
                n_workers=self.jobs or os.cpu_count() or 1, threads_per_worker=1,
                processes=True, host="127.0.0.1", dashboard_address=None) as cluster, \
                self._distributed.Client(cluster) as client:
            yield client

    def map_unordered(self, fn: Callable[[T], Any],
                      tasks: Sequence[T]) -> Iterator[tuple[int, Outcome]]:
        call = functools.partial(call_safely, fn)
        with self._client() as client:
            futures = client.map(call, list(tasks), pure=False)
            index_of = {future.key: i for i, future in enumerate(futures)}
            try:
                for future in self._distributed.as_completed(futures):
                    if future.status == "finished":
                        yield index_of[future.key], future.result()
                    else:
                        yield index_of[future.key], Outcome(
                            ok=False, error=describe_exception(future.exception()))
            except BaseException:
                client.cancel(futures)
                raise


def make_executor(jobs: int | None = None, backend: str = "process",
                  address: str | None = None) -> Executor:
    """The executor for ``backend``; ``jobs`` None = one per CPU, 1 = serial in-process."""
    if backend not in BACKENDS:
        raise InputError(None, "backend", f"unknown executor {backend!r}; "
                         f"choose one of {', '.join(BACKENDS)}")
    if backend == "dask":
        return DaskExecutor(address, jobs)
    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    if jobs < 1:
        raise InputError(None, "jobs", f"must be at least 1, got {jobs}")
    if backend == "serial" or jobs == 1:
        return SerialExecutor()
    return ProcessExecutor(jobs)
