"""The README documents every archive column of the registry (``scores``), with its unit."""

from pathlib import Path

from clutch_judder.scoring.columns import RESULT_COLUMNS, timeseries_columns

README = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")


def test_every_results_column_is_documented_with_its_unit():
    for column, unit in ((c.name, c.unit) for c in RESULT_COLUMNS):
        rows = [line for line in README.splitlines() if line.startswith(f"| `{column}` |")]
        assert rows, f"README lacks results column {column}"
        assert f"| {unit or '-'} |" in rows[0], f"README gives {column} another unit"


def test_every_timeseries_column_is_documented():
    for column in (c.name for c in timeseries_columns()):
        assert f"`{column}`" in README, f"README lacks time-series column {column}"


def test_readme_gives_the_two_setup_commands():
    assert "python3 -m pip install . && clutch-judder run campaigns/reference.toml" in README
    assert "bash scripts/test" in README
