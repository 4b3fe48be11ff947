"""Helpers of the CLI and reliability tests: the test campaigns, invoking the app, comparing
archives. (A module of its own, not conftest.py, so that tests can import it by its full name.)
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from typer.testing import CliRunner

from clutch_judder.cli.main import app
from tests.paths import FAILING, QUICK  # noqa: F401  (re-exported to the tests)

QUICK_RUN_IDS = ["paper-mu043-flat__quick__base", "paper-mu043-n008__quick__base",
                 "paper-mu043-p008__quick__base"]
NONDETERMINISTIC = ["wall_time_s"]


def invoke(*args: str):
    """Run the ``clutch-judder`` app in-process; the result has exit_code, stdout, stderr."""
    return CliRunner().invoke(app, [str(a) for a in args])


def archive_dir_of(stdout: str) -> Path:
    """The archive directory a ``run`` printed (``archive: <dir>``)."""
    lines = [line for line in stdout.splitlines() if line.startswith("archive: ")]
    assert len(lines) == 1, stdout
    return Path(lines[0].removeprefix("archive: "))


def comparable_results(archive_dir: Path) -> pd.DataFrame:
    """``results.parquet`` read with plain pandas, without the non-deterministic columns."""
    return pd.read_parquet(archive_dir / "results.parquet").drop(columns=NONDETERMINISTIC)


def timeseries(archive_dir: Path) -> pd.DataFrame:
    return pd.read_parquet(archive_dir / "timeseries")  # plain pandas, the dataset directory


def assert_same_archive(actual: Path, expected: Path) -> None:
    """Bit-identical results (but wall time) and time series."""
    pd.testing.assert_frame_equal(comparable_results(actual), comparable_results(expected),
                                  check_exact=True)
    pd.testing.assert_frame_equal(timeseries(actual), timeseries(expected), check_exact=True)
