"""Run functions that misbehave for one run: kill their worker, hang (reliability tests).

They must live in an importable module (not a test function) so that the process pool's
spawn / forkserver workers, and Dask workers, can unpickle them by name.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from pathlib import Path

from clutch_judder.run.pipeline import execute_run

VICTIM_RUN_ID = "paper-mu043-p008__quick__base"
# Longer than any test waits: a hanging run must be stopped, never waited for [s].
HANG_S = 600.0


def execute_or_die(spec):
    """``pipeline.execute_run``, except that the worker running ``VICTIM_RUN_ID`` is SIGKILLed.

    Refuses to kill anything but a worker process (it would otherwise take pytest with it).
    """
    if spec.run_id == VICTIM_RUN_ID:
        if multiprocessing.parent_process() is None:
            raise RuntimeError("execute_or_die must run in a worker process")
        os.kill(os.getpid(), signal.SIGKILL)
    return execute_run(spec)


def execute_or_hang(spec):
    """``pipeline.execute_run``, except that ``VICTIM_RUN_ID`` hangs for ``HANG_S``."""
    if spec.run_id == VICTIM_RUN_ID:
        time.sleep(HANG_S)
    return execute_run(spec)


def execute_or_wait_to_be_killed(pid_file: Path, spec):
    """``pipeline.execute_run``, except that the first attempt at ``VICTIM_RUN_ID`` writes
    its worker's pid to ``pid_file`` and waits to be killed; a retry runs normally."""
    if spec.run_id == VICTIM_RUN_ID and not pid_file.exists():
        partial = pid_file.with_name(pid_file.name + ".part")
        partial.write_text(str(os.getpid()))
        partial.replace(pid_file)
        time.sleep(HANG_S)
        raise RuntimeError("the victim's worker was not killed")
    return execute_run(spec)
