"""Compare two campaign archives bit for bit: every result column and every kept time series.

    python tools/compare_archives.py ARCHIVE_A ARCHIVE_B

Prints one line per differing column (how many rows differ, the largest difference) and
exits 1 when anything differs. Columns that are not deterministic by design (wall time,
timestamps, provenance) are not compared. Used to show that a refactor moves no bit
(issue 17: the 200-run slice).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

# Columns that differ between two runs of the same inputs by design.
NOT_DETERMINISTIC = {"wall_time_s", "started_utc", "finished_utc", "worker", "git_revision"}


def _frames(root: Path) -> tuple[pd.DataFrame, dict[str, pd.DataFrame]]:
    results = pd.read_parquet(root / "results.parquet").set_index("run_id").sort_index()
    series = {p.name.removesuffix(".parquet"): pd.read_parquet(p)
              for p in sorted((root / "timeseries").glob("*.parquet"))}
    return results, series


def column_differences(a: pd.DataFrame, b: pd.DataFrame, where: str) -> list[str]:
    """One line per column of ``a`` and ``b`` whose values are not identical (NaN == NaN)."""
    lines = []
    if list(a.index) != list(b.index):
        return [f"{where}: different rows ({len(a)} vs {len(b)})"]
    for column in sorted(set(a.columns) | set(b.columns)):
        if column in NOT_DETERMINISTIC:
            continue
        if column not in a or column not in b:
            lines.append(f"{where}: column {column} only in {'B' if column in b else 'A'}")
            continue
        x, y = a[column].to_numpy(), b[column].to_numpy()
        if x.dtype.kind == "f" and y.dtype.kind == "f":
            same = (x == y) | (np.isnan(x) & np.isnan(y))
            worst = np.nanmax(np.abs(x - y)[~same]) if (~same).any() else 0.0
        else:
            same = np.array([u == v for u, v in zip(x, y)])
            worst = None
        if not same.all():
            lines.append(f"{where}: {column}: {(~same).sum()} of {len(same)} rows differ"
                         + (f" (largest {worst:.3g})" if worst is not None else ""))
    return lines


def compare(root_a: Path, root_b: Path) -> list[str]:
    """Every difference between the archives ``root_a`` and ``root_b``, one line each."""
    results_a, series_a = _frames(root_a)
    results_b, series_b = _frames(root_b)
    lines = column_differences(results_a, results_b, "results")
    if sorted(series_a) != sorted(series_b):
        lines.append(f"timeseries: different runs kept ({len(series_a)} vs {len(series_b)})")
    for run in sorted(set(series_a) & set(series_b)):
        lines += column_differences(series_a[run], series_b[run], f"timeseries/{run}")
    return lines


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    root_a, root_b = map(Path, argv)
    lines = compare(root_a, root_b)
    rows = len(pd.read_parquet(root_a / "results.parquet"))
    kept = len(list((root_a / "timeseries").glob("*.parquet")))
    print("\n".join(lines) if lines else
          f"identical: {rows} result rows, {kept} kept time series")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
