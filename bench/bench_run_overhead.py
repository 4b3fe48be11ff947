"""CPU per run of everything in a campaign worker except the integration itself.

One worker's share of the 1,000-run campaign (``big_campaign.campaign_text``: every
``--every``-th run, in campaign order) through ``pipeline.run_gated(execute_task, ...)``
with the archive gate ``--mode`` ("none": what ~98 % of that campaign's runs get). The
integration is replayed: a first pass runs ``fast.integrate`` and keeps its trajectories,
the timed passes get the same ``Trajectory`` back, so they time the vehicle and model
building, the time histories, the scoring and the linear analysis and nothing of the solver.
Every per-process memo is emptied before each pass (a fresh worker's state). Prints the best
of ``--passes`` CPU times of this process [ms per run]; compare two checkouts back to back
(``PYTHONPATH=<checkout>/src python bench/bench_run_overhead.py``).

    OPENBLAS_NUM_THREADS=1 python bench/bench_run_overhead.py [--every 4] [--passes 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from big_campaign import campaign_text  # noqa: E402

from clutch_judder.archive.writer import TimeseriesGate
from clutch_judder.campaign.expand import load_campaign  # noqa: E402
from clutch_judder.materials import material  # noqa: E402
from clutch_judder.model import driveline, vehicle  # noqa: E402
from clutch_judder.run import pipeline
from clutch_judder.simulation.engagement import prepare_solver  # noqa: E402
from clutch_judder.solve import fast  # noqa: E402

MEMOS = ((pipeline, "VEHICLES"), (vehicle, "PARSED"), (driveline, "VEHICLE_PARTS"),
         (driveline, "LAW_PARTS"), (material, "CURVES"))


def replaying(real):
    """``fast.integrate`` that runs once per run id (``replaying.run_id``), then replays."""
    store = {}

    def integrate(model, driver, y0, duration_s, t_out):
        if replaying.run_id not in store:
            store[replaying.run_id] = real(model, driver, y0, duration_s, t_out)
        return store[replaying.run_id]
    return integrate


def forget_memos() -> None:
    """Empty every per-process memo (and the older lru_cache of the vehicles, if any)."""
    if hasattr(pipeline, "_load_vehicle_cached"):
        pipeline._load_vehicle_cached.cache_clear()
    for holder, name in MEMOS:
        if hasattr(holder, name):
            getattr(holder, name).clear()


def one_pass(specs, mode: str) -> float:
    """CPU [ms] per run of one pass from empty memos."""
    forget_memos()
    start = time.process_time()
    for spec in specs:
        replaying.run_id = spec.run_id
        pipeline.run_gated(pipeline.execute_task, (spec, TimeseriesGate(mode, spec.run_id, 0)))
    return (time.process_time() - start) * 1e3 / len(specs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--every", type=int, default=4)
    parser.add_argument("--passes", type=int, default=3)
    parser.add_argument("--mode", default="none", choices=("none", "all"))
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench-1000.toml"
        path.write_text(campaign_text(1000), encoding="utf-8")
        specs = list(load_campaign(path).runs)[::args.every]
    prepare_solver("fast")
    fast.integrate = replaying(fast.integrate)
    one_pass(specs, args.mode)  # runs the integrations
    times = [one_pass(specs, args.mode) for _ in range(args.passes)]
    print(f"{len(specs)} runs, everything but the integration: best {min(times):.2f} ms/run "
          f"(passes: {' '.join(f'{t:.2f}' for t in times)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
