"""The scalar PCHIP ``Table`` against scipy's ``PchipInterpolator`` (the oracle it copies)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from clutch_judder.model.tables import Table

RNG = np.random.default_rng(20240607)

CASES = {
    "cushion": ([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7],
                [0.0, 120.0, 380.0, 800.0, 1450.0, 2400.0, 3800.0, 5900.0]),
    "full-load": ([0.0, 41.9, 83.8, 125.7, 167.6, 209.4, 261.8, 314.2, 366.5, 418.9, 460.8],
                  [0.0, 70.0, 125.0, 160.0, 180.0, 190.0, 185.0, 175.0, 160.0, 140.0, 0.0]),
    "two points": ([1.0, 3.0], [0.4, 0.3]),
    "non-monotone": ([-2.0, -0.5, 0.0, 0.7, 3.0, 3.1], [1.0, -1.0, 0.5, 0.5, 2.0, -3.0]),
    "random": (np.cumsum(RNG.uniform(0.01, 2.0, 12)), RNG.normal(size=12)),
}


@pytest.mark.parametrize("name", CASES)
def test_value_and_slope_equal_scipy_inside(name):
    x, y = (np.asarray(a, dtype=float) for a in CASES[name])
    table, oracle = Table(x, y), PchipInterpolator(x, y)
    slope = oracle.derivative()
    xq = np.concatenate([RNG.uniform(x[0], x[-1], 400), x[1:-1]])
    scale = max(1.0, float(np.max(np.abs(y))))
    got = np.array([table.value(float(q)) for q in xq])
    got_slope = np.array([table.slope(float(q)) for q in xq])
    # 1e-12 of the table's magnitude: the two evaluate the same cubic in a different order
    np.testing.assert_allclose(got, oracle(xq), rtol=1e-12, atol=1e-12 * scale)
    slope_scale = scale / float(np.min(np.diff(x)))
    np.testing.assert_allclose(got_slope, slope(xq), rtol=1e-12, atol=1e-12 * slope_scale)


@pytest.mark.parametrize("name", CASES)
def test_flat_outside_the_table(name):
    x, y = (np.asarray(a, dtype=float) for a in CASES[name])
    table = Table(x, y)
    span = x[-1] - x[0]
    for q in (x[0] - 1e-9, x[0] - span, x[0] - 1e9):
        assert table.value(float(q)) == y[0]
        assert table.slope(float(q)) == 0.0
    for q in (x[-1] + 1e-9, x[-1] + span, x[-1] + 1e9):
        assert table.value(float(q)) == y[-1]
        assert table.slope(float(q)) == 0.0


@pytest.mark.parametrize("name", CASES)
def test_value_is_continuous_at_the_table_ends(name):
    x, y = (np.asarray(a, dtype=float) for a in CASES[name])
    table = Table(x, y)
    scale = max(1.0, float(np.max(np.abs(y))))
    assert table.value(float(x[0]) + 1e-12) == pytest.approx(y[0], abs=1e-9 * scale)
    assert table.value(float(x[-1]) - 1e-12) == pytest.approx(y[-1], abs=1e-9 * scale)


def test_returns_python_floats():
    table = Table(*CASES["cushion"])
    for q in (-1.0, 0.25, 1.0):
        assert type(table.value(q)) is float
        assert type(table.slope(q)) is float


@pytest.mark.parametrize("x, y", [([0.0, 2.0, 1.0], [0.0, 1.0, 2.0]),
                                  ([0.0, 1.0, 1.0], [0.0, 1.0, 2.0]),
                                  ([0.0], [1.0]),
                                  ([0.0, 1.0, 2.0], [0.0, 1.0])])
def test_bad_tables_are_rejected(x, y):
    with pytest.raises(ValueError):
        Table(x, y)
