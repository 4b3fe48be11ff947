"""A run function that kills its own worker process for one run (reliability tests).

It must live in an importable module (not a test function) so that the process pool's
spawn / forkserver workers can unpickle it by name.
"""

from __future__ import annotations

import multiprocessing
import os
import signal

from clutch_judder.pipeline import execute_run

VICTIM_RUN_ID = "paper-mu043-p008__quick__base"


def execute_or_die(spec):
    """``pipeline.execute_run``, except that the worker running ``VICTIM_RUN_ID`` is SIGKILLed.

    Refuses to kill anything but a worker process (it would otherwise take pytest with it).
    """
    if spec.run_id == VICTIM_RUN_ID:
        if multiprocessing.parent_process() is None:
            raise RuntimeError("execute_or_die must run in a worker process")
        os.kill(os.getpid(), signal.SIGKILL)
    return execute_run(spec)
