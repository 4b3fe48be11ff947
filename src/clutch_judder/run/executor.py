"""Executors: run a top-level function over tasks, yielding outcomes as they finish.

Every executor turns what goes wrong in a task into a failed ``Outcome`` instead of an
exception, so one bad run never stops a campaign:

- an exception raised by ``fn`` becomes ``Outcome(ok=False, error="<ExcType>: <message>")``;
- (process pool) a worker that dies (SIGKILL, out-of-memory killer, ``os._exit``) becomes
  ``Outcome(ok=False, error="worker process died (exit code -9 / signal SIGKILL)")``;
- a task that runs longer than the wall-time limit ``timeout_s`` becomes
  ``Outcome(ok=False, error="exceeded the 60 s wall-time limit")``.

How ``ProcessExecutor`` finds the task that killed its worker: at most ``jobs`` tasks are in
the pool at any time, so when the pool breaks the suspects are exactly the tasks in flight.
Each suspect is then run again alone in a fresh single-worker pool: the one that breaks
that pool too is recorded as failed with its worker's exit code, the others give their
normal outcome. A fresh pool then continues with the remaining tasks. Tasks must therefore
be pure (safe to run twice), which the engagement runs are.

The wall-time limit is enforced from the parent, never inside the worker: compiled solver
code does not return to Python for a signal to interrupt it. A task's clock starts when its
worker begins it: the worker posts its start time (``time.monotonic``, one clock for every
process on the machine) on a pipe the parent reads; on Dask, when the scheduler reports it
processing on a worker. A worker's start-up (its fork, the ``warmup`` it runs first: loading
the compiled solver) is never on a task's clock, so a fresh pool is warm before it is
timed; a task no worker has begun within ``START_ALLOWANCE_S`` of being handed over is
failed as overdue too. An overdue task's worker is killed: the process pool is torn down
(its other tasks in flight go back to the queue and are run again, being pure) and a fresh
one continues; on Dask the task is cancelled and its worker restarted by its nanny. The
serial executor interrupts an overdue task with SIGALRM when it runs in the main thread,
which stops Python code only.

``KeyboardInterrupt`` (and closing the iterator early) cancels pending tasks, terminates
the workers and lets the interrupt propagate. Workers ignore SIGINT so that Ctrl-C is
handled once, by the parent.

Workers and the fork server never outlive the process that started them, however it ends
(kill -9 included): on Linux each asks the kernel for SIGKILL when its parent dies
(``prctl(PR_SET_PDEATHSIG)``: the fork server's parent is the campaign's process, a
worker's the fork server), and each worker also watches the campaign's process and exits
when it is gone (``watch_parent``). The resource tracker then sees its pipe close and ends.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import multiprocessing
import os
import signal
import struct
import sys
import threading
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Protocol, Sequence, TypeVar

from clutch_judder.errors import ClutchJudderError, InputError
from clutch_judder.settings import DEFAULT_RUN_TIMEOUT_S, ExecutionSettings  # noqa: F401

T = TypeVar("T")
BACKENDS = ("process", "serial", "dask")

# Longest a parent waits between looks at its tasks' clocks when no limit is closer [s].
POLL_S = 1.0
# Longest the Dask executor tries to reach a given scheduler before giving up [s].
DASK_CONNECT_S = 10.0
# Longest a task handed to a pool may wait for a worker to begin it (start-up, warm-up)
# before it counts as overdue [s]: far above a warm-up (~3 s), below "hung for good".
START_ALLOWANCE_S = 300.0
# How often a worker looks whether the process that started it is still alive [s].
WATCH_PARENT_S = 0.5
# A worker that exits because the campaign's process is gone exits with this code.
EXIT_ORPHANED = 75
# Linux prctl option: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1
# Set (to the starting process's pid) only while the fork server starts: the fork server
# knows by it that it must die with that process (``_die_with_starter``).
FORKSERVER_PARENT_ENV = "CLUTCH_JUDDER_FORKSERVER_PARENT"
_START = struct.Struct("=qd")  # (task key, monotonic start [s]): one atomic pipe write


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


def timed_out(timeout_s: float) -> Outcome:
    """The failed Outcome of a task stopped at the wall-time limit ``timeout_s`` [s]."""
    return Outcome(ok=False, error=f"exceeded the {timeout_s:g} s wall-time limit")


def check_timeout(timeout_s: float | None) -> float | None:
    """``timeout_s`` [s] if it is None or positive and finite, else an InputError."""
    if timeout_s is not None and not 0.0 < timeout_s < math.inf:
        raise InputError(None, "run_timeout_s", f"must be positive and finite, got {timeout_s}")
    return timeout_s


class _Overdue(BaseException):
    """Raised by SIGALRM in the serial executor (a BaseException: ``call_safely`` lets it by)."""


@contextlib.contextmanager
def _alarm(timeout_s: float | None):
    """Raise ``_Overdue`` in this thread after ``timeout_s`` [s] (main thread only, else no-op)."""
    if timeout_s is None or threading.current_thread() is not threading.main_thread() \
            or not hasattr(signal, "setitimer"):
        yield
        return

    def overdue(signum, frame):
        raise _Overdue

    previous = signal.signal(signal.SIGALRM, overdue)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


class SerialExecutor:
    """Runs the tasks one after another in this process (a dying task takes the process).

    ``timeout_s`` [s] is enforced with SIGALRM, which interrupts Python code only.
    """

    def __init__(self, timeout_s: float | None = None):
        self.timeout_s = check_timeout(timeout_s)

    def map_unordered(self, fn: Callable[[T], Any],
                      tasks: Sequence[T]) -> Iterator[tuple[int, Outcome]]:
        for index, task in enumerate(tasks):
            try:
                with _alarm(self.timeout_s):
                    outcome = call_safely(fn, task)
            except _Overdue:
                outcome = timed_out(self.timeout_s)
            yield index, outcome


def _start_forkserver(context, preload: Sequence[str]) -> None:
    """Start this process's fork server now, importing the modules ``preload`` names.

    Its import (~1.4 s for the pipeline) then runs beside the caller's own start-up, and every
    worker forked from it starts with those modules loaded instead of importing them itself
    (once per worker, and again in every fresh pool after a dead or overdue task). The fork
    server is one per process: if it already runs, it keeps what it preloaded. It imports
    this module first, which makes it die with this process (``_die_with_starter``).
    """
    from multiprocessing import forkserver

    context.set_forkserver_preload([__name__, *preload])
    previous = os.environ.get(FORKSERVER_PARENT_ENV)
    os.environ[FORKSERVER_PARENT_ENV] = str(os.getpid())
    try:
        forkserver.ensure_running()
    finally:
        if previous is None:
            os.environ.pop(FORKSERVER_PARENT_ENV, None)
        else:
            os.environ[FORKSERVER_PARENT_ENV] = previous


def die_with_parent() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``); False where that is not available (other systems)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def process_gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (a zombie waiting to be reaped counts as ended)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] == b"Z"
    except (OSError, IndexError):
        return False


def watch_parent(pid: int, poll_s: float = WATCH_PARENT_S) -> threading.Thread:
    """A daemon thread that ends this process (exit code ``EXIT_ORPHANED``) once process
    ``pid`` is gone: the worker of a campaign killed outright does not live on."""
    def watch() -> None:
        while not process_gone(pid):
            time.sleep(poll_s)
        os._exit(EXIT_ORPHANED)

    thread = threading.Thread(target=watch, name="watch-parent", daemon=True)
    thread.start()
    return thread


def _die_with_starter() -> None:
    """In the fork server ``_start_forkserver`` starts (it imports this module first): die
    with the process that started it, and ignore SIGINT from the start, so that the
    workers it forks ignore it before their initializer runs."""
    starter = os.environ.get(FORKSERVER_PARENT_ENV)
    if starter is None or starter != str(os.getppid()) \
            or multiprocessing.parent_process() is not None:
        return
    die_with_parent()
    if process_gone(int(starter)):
        os._exit(EXIT_ORPHANED)  # the starter died before the request took effect
    signal.signal(signal.SIGINT, signal.SIG_IGN)


_die_with_starter()

# In a pool's worker: where it posts the start of each task (``_start_worker``).
_STARTS = None


def _start_worker(campaign_pid: int, starts, warmup: Callable[[], Any] | None) -> None:
    """A pool worker's initializer: ignore SIGINT (the parent handles Ctrl-C), die with its
    parent and with the campaign's process ``campaign_pid``, run ``warmup`` (outside every
    task's clock), then post task starts on ``starts``."""
    global _STARTS
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    die_with_parent()
    if os.getppid() != parent or process_gone(campaign_pid):
        os._exit(EXIT_ORPHANED)
    watch_parent(campaign_pid)
    if warmup is not None:
        with contextlib.suppress(Exception):  # a warm-up is an optimisation, never a failure
            warmup()
    _STARTS = starts


def _timed_call(call: Callable[[Any], Outcome], key: int, task) -> Outcome:
    """``call(task)`` in a worker, after posting ``(key, start)`` to the parent's clock."""
    if _STARTS is not None:
        with contextlib.suppress(OSError):
            _STARTS.send_bytes(_START.pack(key, time.monotonic()))
    return call(task)


def _default_context() -> str:
    methods = multiprocessing.get_all_start_methods()
    return "forkserver" if "forkserver" in methods else "spawn"


class _Clock:
    """When each task handed to one pool began in its worker (posted by ``_timed_call`` on
    a pipe: each post is one write of 16 bytes, atomic, so workers need no lock), and when
    it was handed over. A task's deadline is its start plus the limit, or (not begun yet)
    its hand-over plus ``START_ALLOWANCE_S``."""

    def __init__(self, context, timeout_s: float | None):
        self.reader, self.writer = context.Pipe(duplex=False)
        self.timeout_s = timeout_s
        self.handed: dict[int, float] = {}
        self.started: dict[int, float] = {}

    def hand(self, key: int) -> None:
        self.handed[key] = time.monotonic()

    def read(self) -> None:
        """Take in the starts posted so far (never waits)."""
        while self.reader.poll():
            key, start = _START.unpack(self.reader.recv_bytes())
            self.started[key] = start

    def deadline(self, key: int) -> float:
        """Monotonic time [s] by which task ``key`` must be done (inf: no limit)."""
        if self.timeout_s is None:
            return math.inf
        if key in self.started:
            return self.started[key] + self.timeout_s
        return self.handed[key] + self.timeout_s + START_ALLOWANCE_S

    def wait_s(self, keys) -> float | None:
        """How long the parent may wait for a task to finish before it must look again:
        until the soonest deadline, and (while a task has not begun) ``POLL_S`` / 10."""
        if self.timeout_s is None or not keys:
            return None
        self.read()
        until = min(self.deadline(key) for key in keys) - time.monotonic()
        if any(key not in self.started for key in keys):
            until = min(until, POLL_S / 10)
        return max(0.0, until)

    def overdue(self, keys) -> list[int]:
        self.read()
        now = time.monotonic()
        return [key for key in keys if self.deadline(key) <= now]

    def close(self) -> None:
        self.reader.close()
        self.writer.close()


class ProcessExecutor:
    """A process pool (``spawn`` / ``forkserver``, never ``fork``) that survives dead workers
    and stops tasks that exceed ``timeout_s`` [s] (None: no limit) from when their worker
    begins them. ``warmup`` (a picklable function of no argument) runs in every worker
    before its first task: what a first run would otherwise load on its clock."""

    def __init__(self, jobs: int, context: str | None = None, timeout_s: float | None = None,
                 preload: Sequence[str] = (), warmup: Callable[[], Any] | None = None):
        if jobs < 1:
            raise InputError(None, "jobs", f"must be at least 1, got {jobs}")
        self.jobs = jobs
        self.context = multiprocessing.get_context(context or _default_context())
        self.timeout_s = check_timeout(timeout_s)
        self.warmup = warmup
        self.preload = tuple(preload)
        if self.preload:  # now: its imports overlap the caller's own start-up
            self._ensure_forkserver()

    def _ensure_forkserver(self) -> None:
        """Start the fork server (once per process) the way ``_start_forkserver`` does, so
        that it dies with this process; a pool would otherwise start it without that."""
        if self.context.get_start_method() == "forkserver" \
                and threading.current_thread() is threading.main_thread():
            _start_forkserver(self.context, self.preload)

    def _pool(self, workers: int) -> tuple[ProcessPoolExecutor, _Clock]:
        self._ensure_forkserver()
        clock = _Clock(self.context, self.timeout_s)
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=self.context,
                                   initializer=_start_worker,
                                   initargs=(os.getpid(), clock.writer, self.warmup))
        return pool, clock

    def map_unordered(self, fn: Callable[[T], Any],
                      tasks: Sequence[T]) -> Iterator[tuple[int, Outcome]]:
        call = functools.partial(call_safely, fn)
        queue = deque(range(len(tasks)))
        while queue:
            suspects = yield from self._run_pool(call, tasks, queue)
            for index in suspects:
                yield index, self._run_isolated(call, tasks[index])

    def _run_pool(self, call, tasks, queue: deque) -> Iterator[tuple[int, Outcome]]:
        """Run tasks from ``queue`` until it is empty, the pool breaks (return the suspects)
        or a task is overdue (fail it, put the others in flight back in ``queue``)."""
        pool, clock = self._pool(self.jobs)
        in_flight: dict[Future, int] = {}  # future: task index
        suspects: list[int] = []
        try:
            while queue or in_flight:
                self._fill(pool, clock, call, tasks, queue, in_flight, suspects)
                if not in_flight:
                    break
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED,
                               timeout=clock.wait_s(in_flight.values()))
                finished = []
                for future in done:
                    index = in_flight.pop(future)
                    if isinstance(future.exception(), BrokenProcessPool):
                        suspects.append(index)
                    else:
                        finished.append((index, future))
                # Refill before handing outcomes on: the caller archives each one, and a
                # worker would sit idle for that long if it got its next task after.
                self._fill(pool, clock, call, tasks, queue, in_flight, suspects)
                for index, future in finished:
                    yield index, _outcome_of(future)
                overdue = set(clock.overdue(in_flight.values()))
                if overdue and not done:
                    yield from self._stop_overdue(pool, overdue, in_flight, queue)
                    return sorted(suspects)
        except BaseException:
            _kill(pool)
            raise
        finally:
            pool.shutdown(wait=True)
            clock.close()
        return sorted(suspects)

    def _fill(self, pool, clock: _Clock, call, tasks, queue: deque, in_flight: dict,
              suspects: list) -> None:
        """Hand tasks from ``queue`` to ``pool`` until every worker has one."""
        while queue and not suspects and len(in_flight) < self.jobs:
            index = queue[0]
            try:
                future = pool.submit(_timed_call, call, index, tasks[index])
            except BrokenProcessPool:
                return  # its in-flight futures report the break
            in_flight[future] = queue.popleft()
            clock.hand(index)

    def _stop_overdue(self, pool, overdue: set, in_flight: dict,
                      queue: deque) -> Iterator[tuple[int, Outcome]]:
        """Kill the pool; fail the overdue tasks; queue the others in flight to run again."""
        _kill(pool)
        for index in sorted(overdue):
            yield index, timed_out(self.timeout_s)
        queue.extendleft(sorted((i for i in in_flight.values() if i not in overdue),
                                reverse=True))
        in_flight.clear()

    def _run_isolated(self, call, task) -> Outcome:
        """Run one suspect alone; if it breaks this pool too, it is the culprit."""
        pool, clock = self._pool(1)
        try:
            future = pool.submit(_timed_call, call, 0, task)
            clock.hand(0)
            workers = list((pool._processes or {}).values())  # spawned by submit (no fork)
            while True:
                try:
                    return _outcome_of(future, wait_result=True, timeout_s=clock.wait_s([0]))
                except BrokenProcessPool:
                    # The pool's manager thread joins the dead worker itself; joining it here
                    # at the same time raced it for the exit status (the fork server sends it
                    # once: the loser read EOF and reported "exit code 255"). Wait for it.
                    pool.shutdown(wait=True)
                    for worker in workers:
                        worker.join(timeout=5)
                    return Outcome(ok=False, error=describe_exit(
                        workers[0].exitcode if workers else None))
                except FutureTimeout:
                    if clock.overdue([0]):
                        _kill(pool)
                        return timed_out(self.timeout_s)
        except BaseException:
            _kill(pool)
            raise
        finally:
            pool.shutdown(wait=True)
            clock.close()


def _outcome_of(future: Future, wait_result: bool = False,
                timeout_s: float | None = None) -> Outcome:
    """The Outcome of a finished future; errors outside ``fn`` (pickling...) become failures.

    ``wait_result``: wait up to ``timeout_s`` [s] (None: no limit) for the future, and let a
    broken pool (``BrokenProcessPool``) and running out of time (``TimeoutError``) through.
    """
    exc = future.exception(timeout=timeout_s if wait_result else None)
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
    """Tasks on a dask.distributed cluster, with the wall-time limit ``timeout_s`` [s].

    ``address`` None starts a local cluster of ``jobs`` single-threaded worker processes on
    loopback (no dashboard); otherwise the scheduler at ``address`` is used as it is. Each
    task is self-contained (pickled with the function, which workers import by name), so
    workers need the same clutch-judder installed, nothing else.

    A worker lost mid-task is retried by Dask on another worker and, if it keeps dying,
    reported by Dask as a ``KilledWorker`` exception, which becomes a failed Outcome here.
    """

    def __init__(self, address: str | None = None, jobs: int | None = None,
                 timeout_s: float | None = None):
        try:
            from dask import distributed
        except ImportError:
            raise ClutchJudderError("the dask backend needs dask.distributed; install it with "
                                    "`pip install 'clutch-judder[dask]'`") from None
        self._distributed = distributed
        self.address = address
        self.jobs = jobs
        self.timeout_s = check_timeout(timeout_s)
        if address is not None:
            self._probe()

    def _probe(self) -> None:
        """Reach the scheduler now, so that a wrong address fails before anything is written."""
        try:
            with self._distributed.Client(self.address, timeout=DASK_CONNECT_S):
                pass
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise InputError(None, "--dask-address", f"cannot reach a Dask scheduler at "
                             f"{self.address!r}: {describe_exception(exc)}") from None

    @contextlib.contextmanager
    def _client(self):
        """A client of the given scheduler, or of a local cluster closed with it."""
        if self.address is not None:
            with self._distributed.Client(self.address, timeout=DASK_CONNECT_S) as client:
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
            yield from _DaskMap(client, call, tasks, self.timeout_s).outcomes()


class _DaskMap:
    """One map over a Dask cluster: no more tasks submitted than the cluster has threads,
    so that a submitted task starts at once; each task's clock starts when the scheduler
    reports it processing on a worker (again if it moves to another after a worker died)."""

    def __init__(self, client, call: Callable, tasks: Sequence, timeout_s: float | None):
        self.client, self.call, self.tasks, self.timeout_s = client, call, tasks, timeout_s
        self.queue = deque(range(len(tasks)))
        self.in_flight: dict[Any, int] = {}            # future: task index
        self.clock: dict[Any, tuple[str, float]] = {}  # key: (worker, monotonic start [s])

    def outcomes(self) -> Iterator[tuple[int, Outcome]]:
        try:
            while self.queue or self.in_flight:
                self._fill()
                finished = [(self.in_flight.pop(future), future) for future in self._wait()]
                for _, future in finished:
                    self.clock.pop(future.key, None)
                self._fill()  # before the caller archives the outcomes: no idle worker
                for index, future in finished:
                    yield index, _dask_outcome(future)
                yield from self._stop_overdue()
        except BaseException:
            self.client.cancel(list(self.in_flight))
            raise

    def _fill(self) -> None:
        capacity = max(1, sum(self.client.nthreads().values()))
        while self.queue and len(self.in_flight) < capacity:
            index = self.queue.popleft()
            self.in_flight[self.client.submit(self.call, self.tasks[index], pure=False)] = index

    def _wait(self) -> list:
        """The futures in flight that are done, after waiting at most ``POLL_S`` for one."""
        from dask.distributed import wait as dask_wait

        try:
            dask_wait(list(self.in_flight), timeout=POLL_S, return_when="FIRST_COMPLETED")
        except Exception:  # noqa: BLE001 - a timeout, or a cancelled future: judged below
            pass
        return [future for future in self.in_flight if future.done()]

    def _stop_overdue(self) -> Iterator[tuple[int, Outcome]]:
        """Cancel the tasks over the limit, restart their workers, fail them."""
        if self.timeout_s is None or not self.in_flight:
            return
        where = {key: worker for worker, keys in self.client.processing().items()
                 for key in keys}
        now, overdue = time.monotonic(), {}
        for future in self.in_flight:
            worker = where.get(future.key)
            if worker is None:  # not started yet, or between workers after one died
                self.clock.pop(future.key, None)
            elif self.clock.get(future.key, ("",))[0] != worker:
                self.clock[future.key] = (worker, now)
            elif now - self.clock[future.key][1] > self.timeout_s:
                overdue[future] = worker
        if not overdue:
            return
        self.client.cancel(list(overdue), force=True)  # first, or Dask would retry them
        with contextlib.suppress(Exception):  # a worker without a nanny cannot be restarted
            self.client.restart_workers(sorted(set(overdue.values())), raise_for_error=False)
        for future in overdue:
            self.clock.pop(future.key, None)
            yield self.in_flight.pop(future), timed_out(self.timeout_s)


def _dask_outcome(future) -> Outcome:
    """The Outcome of a done Dask future; a task error (KilledWorker...) becomes a failure."""
    if future.status == "finished":
        return future.result()
    if future.cancelled():
        return Outcome(ok=False, error="cancelled by the Dask cluster")
    return Outcome(ok=False, error=describe_exception(future.exception()))


def make_executor(jobs: int | None = None, backend: str = "process",
                  address: str | None = None, timeout_s: float | None = None,
                  preload: Sequence[str] = (),
                  warmup: Callable[[], Any] | None = None) -> Executor:
    """The executor for ``backend``; ``jobs`` None = one per CPU, 1 = serial in-process.

    ``timeout_s`` [s] is the wall-time limit of one task (None: no limit); ``preload`` names
    modules a process pool's workers start with, ``warmup`` what each runs before its first
    task (``ProcessExecutor``).
    """
    if backend not in BACKENDS:
        raise InputError(None, "backend", f"unknown executor {backend!r}; "
                         f"choose one of {', '.join(BACKENDS)}")
    if backend == "dask":
        return DaskExecutor(address, jobs, timeout_s)
    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    if jobs < 1:
        raise InputError(None, "jobs", f"must be at least 1, got {jobs}")
    if backend == "serial" or jobs == 1:
        return SerialExecutor(timeout_s)
    return ProcessExecutor(jobs, timeout_s=timeout_s, preload=preload, warmup=warmup)
