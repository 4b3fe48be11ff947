"""Wall time of every run of the given campaigns, serially in this process (reference solver).

Used to choose the default run wall-time limit (``executor.DEFAULT_RUN_TIMEOUT_S``): the
limit must sit far above the slowest normal run. Prints one line per run and the slowest.

    python bench/bench_run_times.py campaigns/*.toml
"""

from __future__ import annotations

import sys
import time

from clutch_judder.campaign.expand import load_campaign
from clutch_judder.run.pipeline import execute_run


def main(paths: list[str]) -> None:
    """Run every run of every campaign once; print its wall time [s] and the slowest."""
    slowest = (0.0, "")
    for path in paths:
        for spec in load_campaign(path).runs:
            start = time.perf_counter()
            record, _ = execute_run(spec)
            elapsed_s = time.perf_counter() - start
            print(f"{elapsed_s:8.2f} s  {record['status']:6}  {path}  {spec.run_id}", flush=True)
            slowest = max(slowest, (elapsed_s, spec.run_id))
    print(f"slowest: {slowest[0]:.2f} s ({slowest[1]})")


if __name__ == "__main__":
    main(sys.argv[1:])
