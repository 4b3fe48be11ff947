"""Archive bytes per run and report size / render time at 10, 100 and 1,000 runs.

Writes synthetic campaigns through the real ``ArchiveWriter`` (default ``[archive]``: the
worst 20 keep histories; histories of the fixture shape, 6 s at ``--rate-hz``), measures the
archive's bytes per run, then renders each archive's report and prints the render time as a
ratio to the 10-run report rendered in the same process (and in seconds, for the record).

    python bench/bench_archive_report.py                 # 10, 100, 1,000 runs at 1 kHz
    python bench/bench_archive_report.py --sizes 10 100 --jobs 1
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from clutch_judder.archive.writer import ArchiveWriter
from clutch_judder.report.render import render_campaign_report  # noqa: E402
from tests import fixtures_archive as fx  # noqa: E402


def write_campaign(directory: Path, n_runs: int, seed: int = 1) -> Path:
    """A synthetic campaign of ``n_runs`` through ``ArchiveWriter``; amplitudes spread
    log-uniformly over 0.01-1 m/s^2 so that verdicts and 'worst' are mixed."""
    rng = random.Random(seed)
    runs = fx._run_table(n_runs)
    material_ids = sorted({run[1] for run in runs})
    provenance = fx.synthetic_provenance(material_ids, layout=2)
    writer = ArchiveWriter(directory, [run[0] for run in runs], provenance)
    writer.add_materials(fx._materials(material_ids))
    for i, run in enumerate(runs):
        failed = i == n_runs - 1
        row = fx._result_row(run, i, "Synthetic lining", failed, fx.FAILURE_REASON)
        if not failed:
            amplitude = 10 ** rng.uniform(-2, 0)
            row.update(amplitude_m_s2=amplitude, damping_ratio=rng.uniform(-0.05, 0.1),
                       verdict="pass" if amplitude <= 0.3 else "fail")
        series = None if failed else fx._timeseries(run[0], i % 5).drop(columns="run_id")
        writer.add(row, series)
    return writer.finalize()


def bytes_of(directory: Path, skip: str = "report.html") -> int:
    """Bytes of every file under ``directory`` but ``skip``."""
    return sum(p.stat().st_size for p in directory.rglob("*") if p.is_file() and p.name != skip)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--rate-hz", type=float, default=1000.0)
    args = parser.parse_args()
    fx.SAMPLE_RATE_HZ = args.rate_hz
    with tempfile.TemporaryDirectory() as tmp:
        rows, reference_s = [], None
        for n_runs in sorted(set(args.sizes) | {10}):
            directory = write_campaign(Path(tmp) / str(n_runs), n_runs)
            start = time.perf_counter()
            report = render_campaign_report(directory, jobs=args.jobs)
            seconds = time.perf_counter() - start
            reference_s = reference_s or seconds
            rows.append((n_runs, bytes_of(directory) / n_runs, report.stat().st_size, seconds))
        print(f"{'runs':>6} {'archive B/run':>14} {'report MB':>10} {'render s':>9} {'x 10-run':>9}")
        for n_runs, per_run, size, seconds in rows:
            print(f"{n_runs:>6} {per_run:>14,.0f} {size / 1e6:>10.2f} {seconds:>9.1f} "
                  f"{seconds / reference_s:>9.2f}")


if __name__ == "__main__":
    main()
