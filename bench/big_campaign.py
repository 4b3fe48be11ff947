"""A 1,000-run campaign generated from the shipped materials, drivers and clamp-load variants.

10 materials (the paper's nine linear laws and Maucher's lining) x the sign-off campaign's
four drivers (normal, hasty, slow, dwell) x 25 clamp loads (0.85 ... 1.15 of the nominal
5000 N) = 1000 runs of 9 s at 1 kHz, written to a temporary directory and run end to end
through ``clutch-judder run --jobs N`` (archive and report included). Peak memory is the
largest total resident set of the command's process tree, sampled every ``POLL_S``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MATERIALS = ("paper-mu043-flat", "paper-mu043-p004", "paper-mu043-p008", "paper-mu043-p012",
             "paper-mu043-p016", "paper-mu043-n004", "paper-mu043-n008", "paper-mu043-n012",
             "paper-mu043-n016", "maucher-n0075")
DRIVERS = {
    "normal": 'shape = "linear"\npedal_release_s = 5.0',
    "hasty": 'shape = "hasty"\npedal_release_s = 1.5',
    "slow": 'shape = "slow"\npedal_release_s = 8.0',
    "dwell": 'shape = "dwell"\npedal_release_s = 5.0\ndwell_travel = 0.40\ndwell_s = 1.0',
}
NOMINAL_CLAMP_N = 5000.0
CLAMP_FACTORS = tuple(0.85 + 0.30 * i / 24 for i in range(25))   # the sign-off spread
POLL_S = 0.2


def campaign_text(n_runs: int = 1000) -> str:
    """The campaign TOML; ``n_runs`` < 1000 keeps the first clamp variants (a multiple of 40)."""
    n_variants = max(1, n_runs // (len(MATERIALS) * len(DRIVERS)))
    lines = ['[campaign]', 'name = "bench-1000"',
             f'description = "{len(MATERIALS)} materials x {len(DRIVERS)} drivers x '
             f'{n_variants} clamp loads"', '', '[vehicle]', 'file = "reference"', '',
             '[materials]', f'database = "{REPO / "materials"}"', '']
    for name, body in DRIVERS.items():
        lines += [f'[drivers.{name}]', body, 'throttle = 0.18', 'throttle_ramp_s = 1.0', '']
    variants = []
    for factor in CLAMP_FACTORS[:n_variants]:
        name = f"clamp-{round(100 * factor):03d}" if n_variants < 25 else f"clamp-{factor:.3f}"
        variants.append(name)
        lines += [f'[variants."{name}"]',
                  f'"actuation.clamp_load_nominal_n" = {NOMINAL_CLAMP_N * factor:.1f}', '']
    lines += ['[[matrix]]', f'materials = {list(MATERIALS)}'.replace("'", '"'),
              f'drivers = {list(DRIVERS)}'.replace("'", '"'), '',
              '[simulation]', 'duration_s = 9.0', 'output_rate_hz = 1000.0', '',
              '[scoring]', 'band_hz = [5.0, 20.0]', '']
    return "\n".join(lines)


def _tree_rss_kb(root: int) -> int:
    """Total resident set [kB] of ``root`` and all its descendants (from /proc)."""
    parents, rss = {}, {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            status = (entry / "status").read_text()
        except OSError:
            continue
        parents[int(entry.name)] = int(stat[1])
        rss[int(entry.name)] = next((int(line.split()[1]) for line in status.splitlines()
                                     if line.startswith("VmRSS:")), 0)
    total, frontier = 0, {root}
    while frontier:
        total += sum(rss.get(p, 0) for p in frontier)
        frontier = {p for p, parent in parents.items() if parent in frontier}
    return total


def run_timed(campaign: Path, out: Path, jobs: int) -> tuple[float, float, int]:
    """(wall s, peak tree RSS MB, exit code) of ``clutch-judder run campaign --jobs N``."""
    cmd = [sys.executable, "-m", "clutch_judder.cli.main", "run", str(campaign),
           "--jobs", str(jobs), "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    start = time.perf_counter()
    child = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = 0
    while child.poll() is None:
        peak = max(peak, _tree_rss_kb(child.pid))
        time.sleep(POLL_S)
    wall = time.perf_counter() - start
    if child.returncode:
        sys.stderr.write(child.stderr.read().decode()[-2000:])
    return wall, peak / 1024.0, child.returncode
