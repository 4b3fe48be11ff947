"""Property tests: any file either reads into a valid RigCurve or raises one InputError, and a
table written in any of the rig formats reads back to the numbers written."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clutch_judder.inputs.rigcsv import MU_MAX, MU_MIN, RigCurve, read_rig_csv
from tests.loaders import loads_or_one_line_error

PROPERTY_SETTINGS = settings(max_examples=300, deadline=None,
                             suppress_health_check=[HealthCheck.too_slow,
                                                    HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def scratch():
    with tempfile.TemporaryDirectory() as directory:
        yield Path(directory) / "rig.csv"


def assert_valid(curve: RigCurve) -> None:
    """Everything the reader promises about a RigCurve it returns."""
    assert len(curve.speed_m_s) == len(curve.mu) == len(curve.lines) >= 2
    assert all(math.isfinite(v) and 0.0 <= v <= 100.0 for v in curve.speed_m_s)
    assert all(MU_MIN <= mu <= MU_MAX for mu in curve.mu)
    assert all(len(cells) == len(curve.mu) for _, cells in curve.extra)
    assert all(line.lstrip().startswith("#") for line in curve.comments)
    assert curve.delimiter in (",", ";", "\t") and curve.decimal in (".", ",")


def read_or_input_error(path: Path) -> None:
    loads_or_one_line_error(read_rig_csv, path, assert_valid)


CELL = st.one_of(st.text(alphabet="0123456789.,;-+eE# \tnaif", max_size=8),
                 st.sampled_from(["speed [m/s]", "mu [-]", "rpm", "temperature [°C]", "nan",
                                  "0,4", "0.4", "1e3", "-1", '"', "µ"]))


@PROPERTY_SETTINGS
@given(rows=st.lists(st.lists(CELL, min_size=1, max_size=4), max_size=6),
       delimiter=st.sampled_from([",", ";", "\t"]))
def test_any_table_reads_or_raises_one_input_error(scratch, rows, delimiter):
    scratch.write_text("\n".join(delimiter.join(r) for r in rows), encoding="utf-8")
    read_or_input_error(scratch)


@PROPERTY_SETTINGS
@given(data=st.binary(max_size=200))
def test_any_bytes_read_or_raise_one_input_error(scratch, data):
    scratch.write_bytes(data)
    read_or_input_error(scratch)


POINTS = st.lists(st.tuples(st.integers(0, 2000), st.integers(500, 10000)), min_size=2,
                  max_size=30)


@PROPERTY_SETTINGS
@given(points=POINTS, fmt=st.sampled_from([(",", "."), (";", ","), (";", "."), ("\t", "."),
                                           ("\t", ",")]),
       comments=st.lists(st.text(alphabet="abc =:,;0123456789", max_size=20), max_size=3))
def test_points_written_in_any_rig_format_read_back_in_order(scratch, points, fmt, comments):
    delimiter, decimal = fmt
    speeds = [s / 100 for s, _ in points]                  # 0 ... 20 m/s, repeats allowed
    mus = [m / 10000 for _, m in points]                   # 0.05 ... 1.0
    lines = [f"# {c}" for c in comments] + [f"slip speed [m/s]{delimiter}mu [-]"]
    for v, mu in zip(speeds, mus):            # fixed decimals: the separator always shows
        lines.append(f"{v:.2f}{delimiter}{mu:.4f}".replace(".", decimal))
    scratch.write_text("\n".join(lines) + "\n", encoding="utf-8")
    curve = read_rig_csv(scratch)
    assert (curve.delimiter, curve.decimal) == (delimiter, decimal)
    assert curve.speed_m_s == pytest.approx(speeds, abs=1e-12)
    assert curve.mu == pytest.approx(mus, abs=1e-12)
    assert curve.comments == tuple(f"# {c}" for c in comments)
    assert curve.lines == tuple(range(len(comments) + 2, len(lines) + 1))
