"""mu(v, T, p) tables (model/friction_surface.py) and the friction-law interface.

Oracles: a surface whose nodes are all one mu(v) curve is that curve (exactly: the blend is
a + w (b - a)); linear interpolation is exact on data linear in T (and bilinear in T, p);
scipy's PCHIP (through FrictionCurve) for the v direction; finite differences for the
partial derivatives; the end nodes outside the measured range.
"""

from __future__ import annotations

import numpy as np
import pytest

from clutch_judder.model.friction import FrictionCurve, ValidRange
from clutch_judder.model.friction_surface import FrictionSurface, SurfaceTable, axis_weight
from clutch_judder.model.tables import Table

SPEEDS = (0.0, 0.5, 2.0, 5.0, 10.0, 18.0)
MU_V = (0.45, 0.43, 0.41, 0.40, 0.41, 0.39)
TEMPS = (20.0, 120.0, 250.0, 350.0)
PRESSURES = (0.05, 0.3, 1.0)
RNG = np.random.default_rng(12)


def _points(n=400):
    """Random (v, T, p), a third of them outside the measured range on some axis."""
    v = RNG.uniform(-2.0, 25.0, n)
    t = RNG.uniform(-20.0, 420.0, n)
    p = RNG.uniform(0.0, 1.4, n)
    return zip(v, t, p)


def _grid(fn, temps=TEMPS, pressures=PRESSURES):
    return tuple(tuple(tuple(fn(v, i, t, j, p) for v in SPEEDS)
                       for j, p in enumerate(pressures)) for i, t in enumerate(temps))


def test_a_surface_constant_in_t_and_p_is_the_mu_v_law_exactly():
    curve = FrictionCurve(SPEEDS, MU_V)
    surface = FrictionSurface(SPEEDS, TEMPS, PRESSURES, _grid(lambda v, i, t, j, p: MU_V[
        SPEEDS.index(v)]))
    table, plain = SurfaceTable.of(surface), Table(SPEEDS, MU_V)
    for v, t, p in _points():
        assert surface.mu_at(abs(v), t, p) == curve.mu_at(v)
        assert surface.dmu_dv_at(abs(v), t, p) == curve.dmu_dv_at(v)
        assert table.value(v, t, p) == plain.value(v)
        assert surface.dmu_dT_at(abs(v), t, p) == 0.0 == surface.dmu_dp_at(abs(v), t, p)
    assert surface.static_mu_at(300.0, 0.5) == curve.static_mu


def test_linear_in_temperature_is_reproduced_off_grid():
    """mu = mu(v) - 4e-4 T: linear interpolation in T is exact (to rounding)."""
    slope = -4e-4
    surface = FrictionSurface(SPEEDS, TEMPS, (), tuple(
        tuple(m + slope * t for m in MU_V) for t in TEMPS))
    curve = FrictionCurve(SPEEDS, MU_V)
    for v, t, _ in _points():
        inside = min(max(t, TEMPS[0]), TEMPS[-1])   # held at the end node outside
        expected = curve.mu_at(v) + slope * inside
        assert surface.mu_at(abs(v), t, 0.0) == pytest.approx(expected, rel=1e-14, abs=1e-15)
        assert SurfaceTable.of(surface).value(abs(v), t, 123.0) == pytest.approx(
            expected, rel=1e-12)
        if TEMPS[0] <= t < TEMPS[-1]:
            assert surface.dmu_dT_at(abs(v), t, 0.0) == pytest.approx(slope, rel=1e-9)
        else:
            assert surface.dmu_dT_at(abs(v), t, 0.0) == 0.0


def test_bilinear_in_t_and_p_is_reproduced_and_partials_match_differences():
    a, b, c = -3e-4, -0.02, 1e-5
    law = lambda v, t, p: MU_V[SPEEDS.index(v)] + a * t + b * p + c * t * p  # noqa: E731
    surface = FrictionSurface(SPEEDS, TEMPS, PRESSURES,
                              _grid(lambda v, i, t, j, p: law(v, t, p)))
    for v, t, p in _points():
        t_in = min(max(t, TEMPS[0]), TEMPS[-1])
        p_in = min(max(p, PRESSURES[0]), PRESSURES[-1])
        v_ = abs(v)
        expected = FrictionCurve(SPEEDS, MU_V).mu_at(v_) + a * t_in + b * p_in + c * t_in * p_in
        assert surface.mu_at(v_, t, p) == pytest.approx(expected, rel=1e-13)
        if TEMPS[0] <= t < TEMPS[-1] and PRESSURES[0] <= p < PRESSURES[-1]:
            assert surface.dmu_dT_at(v_, t, p) == pytest.approx(a + c * p, rel=1e-8)
            assert surface.dmu_dp_at(v_, t, p) == pytest.approx(b + c * t, rel=1e-8)


def test_dmu_dv_is_the_derivative_of_mu_and_the_rhs_table_agrees():
    surface = FrictionSurface(SPEEDS, TEMPS, PRESSURES, _grid(
        lambda v, i, t, j, p: 0.42 - 0.004 * np.tanh(v) * (1 + i) + 0.003 * j + 1e-4 * v))
    table = SurfaceTable.of(surface)
    h = 1e-6
    for v, t, p in _points(200):
        v = abs(v)
        assert table.value(v, t, p) == pytest.approx(surface.mu_at(v, t, p), rel=1e-12)
        if SPEEDS[0] + h < v < SPEEDS[-1] - h and all(abs(v - s) > h for s in SPEEDS):
            numeric = (surface.mu_at(v + h, t, p) - surface.mu_at(v - h, t, p)) / (2 * h)
            assert surface.dmu_dv_at(v, t, p) == pytest.approx(numeric, rel=1e-5, abs=1e-9)


def test_outside_the_measured_range_mu_is_the_end_node_and_the_range_says_how_far():
    surface = FrictionSurface(SPEEDS, TEMPS, PRESSURES, _grid(
        lambda v, i, t, j, p: 0.40 - 0.02 * i - 0.01 * j - 0.001 * v))
    assert surface.mu_at(3.0, 500.0, 2.0) == surface.mu_at(3.0, TEMPS[-1], PRESSURES[-1])
    assert surface.mu_at(3.0, -30.0, 0.0) == surface.mu_at(3.0, TEMPS[0], PRESSURES[0])
    assert surface.valid_range == ValidRange((0.0, 18.0), (20.0, 350.0), (0.05, 1.0))
    assert surface.valid_range.beyond(20.0, 400.0, 0.01) == pytest.approx((2.0, 50.0, 0.04))
    assert surface.valid_range.beyond(5.0, 100.0, 0.5) == (0.0, 0.0, 0.0)


def test_static_mu_is_mu_at_zero_slip_at_those_conditions_unless_given():
    grid = _grid(lambda v, i, t, j, p: 0.42 - 0.03 * i - 0.001 * v)
    surface = FrictionSurface(SPEEDS, TEMPS, PRESSURES, grid)
    assert surface.static_mu_at(250.0, 0.3) == surface.mu_at(0.0, 250.0, 0.3) == \
        pytest.approx(0.42 - 0.06)
    assert FrictionSurface(SPEEDS, TEMPS, PRESSURES, grid, 0.47).static_mu_at(300, 1) == 0.47


def test_the_slice_at_fixed_conditions_is_a_mu_v_law():
    surface = FrictionSurface(SPEEDS, TEMPS, (), tuple(
        tuple(m - 2e-4 * t * (1 + v / 10) for m, v in zip(MU_V, SPEEDS)) for t in TEMPS))
    cut = surface.at(180.0, 0.2)
    v = np.linspace(0.0, 18.0, 37)
    assert np.array_equal(cut.mu_at(v), surface.mu_at(v, 180.0, 0.2))
    assert np.array_equal(cut.dmu_dv_at(v), surface.dmu_dv_at(v, 180.0, 0.2))
    assert cut.mean_gradient(1.0, 9.0) == pytest.approx(
        (surface.mu_at(9.0, 180.0, 0.2) - surface.mu_at(1.0, 180.0, 0.2)) / 8.0)
    assert (cut.v_min_m_s, cut.v_max_m_s) == (0.0, 18.0)


def test_a_mu_v_curve_is_a_law_independent_of_temperature_and_pressure():
    curve = FrictionCurve(SPEEDS, MU_V, 0.47)
    assert curve.at(300.0, 0.5) is curve and not curve.depends_on_conditions
    assert curve.mu_at(3.0, 300.0, 0.5) == curve.mu_at(3.0)
    assert curve.dmu_dT_at(3.0) == 0.0 and curve.dmu_dp_at(np.ones(3)).tolist() == [0.0] * 3
    assert curve.static_mu_at(300.0, 0.5) == 0.47
    assert curve.valid_range == ValidRange((0.0, 18.0)) and \
        curve.valid_range.beyond(20.0, 900.0, 5.0) == (2.0, 0.0, 0.0)


@pytest.mark.parametrize("temps, pressures, reason", [
    ((), (), "temperature or a pressure axis"),
    ((20.0,), (), "two or more"),
    ((20.0, 20.0), (), "strictly increasing"),
    ((), (0.5, 0.1), "strictly increasing"),
])
def test_a_bad_grid_is_refused(temps, pressures, reason):
    n = max(len(temps), 1) * max(len(pressures), 1)
    with pytest.raises(ValueError, match=reason):
        FrictionSurface(SPEEDS, temps, pressures, tuple(MU_V for _ in range(n)))


def test_axis_weight_holds_the_ends_and_never_reads_past_the_last_node():
    nodes = [0.0, 1.0, 3.0]
    assert axis_weight(nodes, -1.0) == (0, 0.0) and axis_weight(nodes, 3.0) == (2, 0.0)
    assert axis_weight(nodes, 2.0) == (1, 0.5) and axis_weight([5.0], 7.0) == (0, 0.0)
