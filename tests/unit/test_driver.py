"""Driver profiles: pedal travel and its rate for every shape, corners, throttle ramp."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from clutch_judder.model.driver import SHAPES, DriverProfile

PROFILES = {
    "linear": DriverProfile(shape="linear", pedal_release_s=5.0, start_s=0.4),
    "hasty": DriverProfile(shape="hasty", pedal_release_s=2.5, start_s=0.2),
    "slow": DriverProfile(shape="slow", pedal_release_s=7.0),
    "dwell": DriverProfile(shape="dwell", pedal_release_s=4.0, start_s=0.5, dwell_travel=0.3,
                           dwell_s=1.2),
    "table": DriverProfile(shape="table", table_time_s=(0.0, 0.5, 1.5, 2.0, 3.5, 4.0),
                           table_travel=(1.0, 1.0, 0.6, 0.55, 0.1, 0.0)),
}


# The corners of each profile above, worked out by hand from the shapes' documented
# definitions (module doc of model/driver.py), not with the implementation's expressions:
# linear 0.4 + 5.0; hasty 0.2 + 2.5; slow 0 + 7; dwell: the linear release from 1 reaches
# 0.3 after 0.7 * 4.0 = 2.8 s (t = 3.3), holds 1.2 s (to 4.5), ends 4.0 + 1.2 after 0.5
# (5.7); table: its own points.
CORNERS_S = {
    "linear": (0.4, 5.4),
    "hasty": (0.2, 2.7),
    "slow": (0.0, 7.0),
    "dwell": (0.5, 3.3, 4.5, 5.7),
    "table": (0.0, 0.5, 1.5, 2.0, 3.5, 4.0),
}
# Of those, where the pedal speed jumps (a kink in the travel): hasty 1 - tau^2 leaves with
# zero speed, slow (1 - tau)^2 arrives with zero speed, so those ends are smooth; the table
# is held at 1.0 from 0 to 0.5 s, so its first point is no kink either.
KINKS_S = {
    "linear": (0.4, 5.4),
    "hasty": (2.7,),
    "slow": (0.0,),
    "dwell": (0.5, 3.3, 4.5, 5.7),
    "table": (0.5, 1.5, 2.0, 3.5, 4.0),
}


def _corners(profile: DriverProfile) -> list[float]:
    return list(CORNERS_S[next(k for k, p in PROFILES.items() if p is profile)])


def _kinks_found_s(p: DriverProfile, h: float = 1e-4) -> list[float]:
    """Where the travel's second difference on an ``h`` grid shows a jump in pedal speed
    of more than 0.01 /s (a smooth quadratic shape gives at most 2 h^2 / T^2)."""
    t = np.arange(-0.5, p.release_end_s + 0.5, h)
    x = np.array([p.pedal_travel(float(v)) for v in t])
    jump = np.abs(x[2:] - 2 * x[1:-1] + x[:-2]) / h
    hits = t[1:-1][jump > 0.01]
    groups = np.split(hits, np.flatnonzero(np.diff(hits) > 3 * h) + 1) if hits.size else []
    return [float(g.mean()) for g in groups]


@pytest.mark.parametrize("name", PROFILES)
def test_the_pedal_history_kinks_exactly_at_the_stated_corners(name):
    found = _kinks_found_s(PROFILES[name])
    assert found == pytest.approx(list(KINKS_S[name]), abs=2e-4)


def test_every_shape_has_a_profile_here():
    assert set(PROFILES) == set(SHAPES)


@pytest.mark.parametrize("name", PROFILES)
def test_pedal_starts_pressed_and_ends_released(name):
    p = PROFILES[name]
    t0 = p.table_time_s[0] if p.shape == "table" else p.start_s
    for t in (t0 - 10.0, t0 - 1e-9, t0):
        assert p.pedal_travel(t) == 1.0
    assert p.pedal_travel(p.release_end_s) == pytest.approx(0.0, abs=1e-15)
    for t in (p.release_end_s + 1e-9, p.release_end_s + 100.0):
        assert p.pedal_travel(t) == 0.0
    assert p.pedal_travel(p.release_end_s - 1e-3) > 0.0


@pytest.mark.parametrize("name", PROFILES)
def test_pedal_travel_never_increases(name):
    p = PROFILES[name]
    t = np.linspace(-1.0, p.release_end_s + 1.0, 4001)
    travel = np.array([p.pedal_travel(float(x)) for x in t])
    assert np.all(np.diff(travel) <= 0.0)
    assert np.all((0.0 <= travel) & (travel <= 1.0))


def test_release_end_of_each_shape():
    assert PROFILES["linear"].release_end_s == pytest.approx(5.4)
    assert PROFILES["hasty"].release_end_s == pytest.approx(2.7)
    assert PROFILES["slow"].release_end_s == pytest.approx(7.0)
    assert PROFILES["dwell"].release_end_s == pytest.approx(0.5 + 4.0 + 1.2)
    assert PROFILES["table"].release_end_s == 4.0


@pytest.mark.parametrize("name", PROFILES)
def test_pedal_rate_is_the_derivative_of_travel_away_from_corners(name):
    p = PROFILES[name]
    corners = _corners(p)
    h = 1e-6
    t_all = np.linspace(-0.5, p.release_end_s + 0.5, 601)
    t_smooth = [float(t) for t in t_all if min(abs(t - c) for c in corners) > 10 * h]
    assert len(t_smooth) > 500
    for t in t_smooth:
        fd = (p.pedal_travel(t + h) - p.pedal_travel(t - h)) / (2 * h)
        assert p.pedal_rate(t) == pytest.approx(fd, rel=1e-6, abs=1e-8), t


@pytest.mark.parametrize("name", PROFILES)
def test_breakpoints_include_every_corner(name):
    p = PROFILES[name]
    points = p.breakpoints_s()
    assert list(points) == sorted(points)
    for c in _corners(p):
        assert any(math.isclose(c, b, abs_tol=1e-12) for b in points), c


def test_dwell_holds_the_pedal_at_the_dwell_travel():
    p = PROFILES["dwell"]
    t_dwell = 3.3                    # CORNERS_S: 0.5 + (1 - 0.3) * 4.0
    for t in np.linspace(t_dwell, t_dwell + p.dwell_s, 11):
        assert p.pedal_travel(float(t)) == pytest.approx(p.dwell_travel, abs=1e-12)
        if t_dwell < t < t_dwell + p.dwell_s:
            assert p.pedal_rate(float(t)) == 0.0


def _time_to_cross_last(p: DriverProfile, fraction: float) -> float:
    """Seconds the pedal spends between ``fraction`` of travel and fully released."""
    t_enter = brentq(lambda t: p.pedal_travel(t) - fraction, p.start_s, p.release_end_s,
                     xtol=1e-12)
    return p.release_end_s - t_enter


def test_hasty_crosses_the_engagement_zone_faster_and_slow_slower():
    kw = dict(pedal_release_s=5.0)
    linear = _time_to_cross_last(DriverProfile(shape="linear", **kw), 0.15)
    hasty = _time_to_cross_last(DriverProfile(shape="hasty", **kw), 0.15)
    slow = _time_to_cross_last(DriverProfile(shape="slow", **kw), 0.15)
    assert linear == pytest.approx(0.15 * 5.0, rel=1e-9)
    assert hasty == pytest.approx(5.0 * (1.0 - math.sqrt(0.85)), rel=1e-9)   # 1 - tau^2
    assert slow == pytest.approx(5.0 * math.sqrt(0.15), rel=1e-9)            # (1 - tau)^2
    assert hasty < linear < slow


def test_hasty_ends_at_twice_the_mean_speed_and_slow_at_rest():
    hasty = DriverProfile(shape="hasty", pedal_release_s=4.0)
    slow = DriverProfile(shape="slow", pedal_release_s=4.0)
    assert hasty.pedal_rate(4.0 - 1e-9) == pytest.approx(-2.0 / 4.0, rel=1e-6)
    assert slow.pedal_rate(4.0 - 1e-9) == pytest.approx(0.0, abs=1e-6)
    assert slow.pedal_rate(0.0) == pytest.approx(-2.0 / 4.0)


def test_throttle_ramps_linearly_from_its_start():
    p = DriverProfile(throttle=0.4, throttle_start_s=1.0, throttle_ramp_s=0.5)
    for t, expected in [(0.0, 0.0), (1.0, 0.0), (1.1, 0.08), (1.25, 0.2), (1.5, 0.4),
                        (9.0, 0.4)]:
        assert p.throttle_at(t) == pytest.approx(expected, abs=1e-12)
    assert {1.0, 1.5} <= set(p.breakpoints_s())


def test_no_throttle_is_zero_throughout():
    p = DriverProfile(throttle=0.0)
    assert all(p.throttle_at(t) == 0.0 for t in (0.0, 1.0, 100.0))


def test_instant_throttle_is_a_step():
    p = DriverProfile(throttle=0.7, throttle_start_s=2.0, throttle_ramp_s=0.0)
    assert p.throttle_at(2.0 - 1e-6) == 0.0
    assert p.throttle_at(2.0 + 1e-6) == 0.7


@pytest.mark.parametrize("kwargs, match", [
    (dict(shape="jerky"), "unknown pedal shape"),
    (dict(shape="Linear"), "unknown pedal shape"),
    (dict(pedal_release_s=0.0), "pedal_release_s"),
    (dict(pedal_release_s=-1.0), "pedal_release_s"),
    (dict(pedal_release_s=math.nan), "pedal_release_s"),
    (dict(pedal_release_s=math.inf), "pedal_release_s"),
    (dict(throttle=-0.1), "throttle"),
    (dict(throttle=1.01), "throttle"),
    (dict(throttle=math.nan), "throttle"),
    (dict(shape="table"), "two points"),
    (dict(shape="table", table_time_s=(0.0,), table_travel=(1.0,)), "two points"),
])
def test_bad_profiles_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DriverProfile(**kwargs)


def test_a_throttle_table_is_interpolated_held_at_its_ends_and_its_corners_are_breakpoints():
    p = DriverProfile(throttle=0.2, throttle_start_s=0.1,
                      throttle_table_time_s=(0.3, 0.5, 0.7, 1.2),
                      throttle_table_value=(0.0, 0.6, 0.2, 0.25))
    for t, expected in [(0.0, 0.0), (0.3, 0.0), (0.4, 0.3), (0.5, 0.6), (0.6, 0.4),
                        (0.95, 0.225), (1.2, 0.25), (9.0, 0.25)]:
        assert p.throttle_at(t) == pytest.approx(expected, abs=1e-12)
    assert {0.3, 0.5, 0.7, 1.2} <= set(p.breakpoints_s())
    # the ramp's corners (throttle_start_s 0.1, + throttle_ramp_s 0.5) are no longer corners
    assert not {0.1, 0.6} & set(p.breakpoints_s())


@pytest.mark.parametrize("kwargs, match", [
    (dict(throttle_table_time_s=(0.0,), throttle_table_value=(0.1,)), "two points"),
    (dict(throttle_table_value=(0.1, 0.2)), "two points"),
    (dict(throttle_table_time_s=(0.0, 1.0), throttle_table_value=(0.1,)), "1 values"),
    (dict(throttle_table_time_s=(0.0, 0.0), throttle_table_value=(0.1, 0.2)), "increase"),
    (dict(throttle_table_time_s=(0.0, 1.0), throttle_table_value=(0.1, 1.2)), r"\[0, 1\]"),
    (dict(throttle_table_time_s=(0.0, 1.0), throttle_table_value=(math.nan, 0.2)),
     r"\[0, 1\]"),
])
def test_bad_throttle_tables_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DriverProfile(**kwargs)
