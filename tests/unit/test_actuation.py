"""The axial actuation chain: Almen-Laszlo shape, compilation, and the static states.

Figures from the paper (Section 4): the full release moves the plate 4.5 mm, and torque is
transmitted only over the last 0.7 mm of plate travel (the cushion's compression range).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq, minimize_scalar

from clutch_judder.model.actuation import almen_laszlo_shape, build_axial_chain
from clutch_judder.model.vehicle import load_vehicle

PLATE_TRAVEL_M = 4.5e-3          # Section 4
TORQUE_ZONE_M = 0.7e-3           # Section 4
PEDAL_FRACTIONS = np.linspace(0.0, 1.0, 81)


@pytest.fixture(scope="module")
def chain(vehicle):
    return build_axial_chain(vehicle.parameters.actuation)


def _static(chain, pedal_fraction, torque_nm=0.0):
    """(y_b, x_p, x_c, clamp load) at a held pedal."""
    y_b, x_p, x_c = chain.static_state(pedal_fraction * chain.stroke_m, torque_nm)
    return y_b, x_p, x_c, chain.clamp_load(x_p, 0.0)


# --- Almen-Laszlo -------------------------------------------------------------------------

def _almen_laszlo_load_n(s_m, d_outer_m, d_inner_m, h_m, t_m, e_pa, nu):
    """Almen-Laszlo (DIN 2092) load of a Belleville spring without contact flats [N]."""
    a = d_outer_m / d_inner_m
    k1 = ((a - 1.0) / a) ** 2 / ((a + 1.0) / (a - 1.0) - 2.0 / math.log(a)) / math.pi
    factor = 4.0 * e_pa / ((1.0 - nu**2) * k1 * d_outer_m**2)
    return factor * s_m * ((h_m - s_m) * (h_m - s_m / 2.0) * t_m + t_m**3), factor


@pytest.mark.parametrize("s_m", [0.0, 0.2e-3, 0.675e-3, 0.9e-3, 1.5e-3])
def test_almen_laszlo_shape_is_the_formula_without_its_constant(s_m):
    # DIN 2093 series A, 40 x 20.4 x 2.25 mm, cone height 0.9 mm, spring steel
    load, factor = _almen_laszlo_load_n(s_m, 40e-3, 20.4e-3, 0.9e-3, 2.25e-3, 206e9, 0.3)
    assert factor * almen_laszlo_shape(s_m, 0.9e-3, 2.25e-3) == pytest.approx(
        load, rel=1e-12, abs=1e-12)


def test_almen_laszlo_shape_as_a_cubic_polynomial():
    h, t = 5.5e-3, 2.5e-3
    s = np.linspace(-1e-3, 12e-3, 53)
    polynomial = t * (0.5 * s**3 - 1.5 * h * s**2 + h**2 * s) + t**3 * s
    got = np.array([almen_laszlo_shape(float(x), h, t) for x in s])
    np.testing.assert_allclose(got, polynomial, rtol=1e-12, atol=1e-12 * h**3 * t)


def test_almen_laszlo_at_the_flat_position_is_h_t_cubed():
    h, t = 5.5e-3, 2.5e-3
    assert almen_laszlo_shape(h, h, t) == pytest.approx(h * t**3, rel=1e-12)


def test_almen_laszlo_is_flat_at_s_equal_h_for_h_over_t_root_two():
    t = 2.0e-3
    h = math.sqrt(2.0) * t
    step = 1e-8
    slope = (almen_laszlo_shape(h + step, h, t) - almen_laszlo_shape(h - step, h, t)) / (2 * step)
    reference_slope = almen_laszlo_shape(h, h, t) / h
    assert abs(slope) < 1e-6 * reference_slope


def test_almen_laszlo_maximum_for_h_over_t_2_2():
    t = 2.5e-3
    h = 2.2 * t
    # dP/ds = t (h^2 - 3 h s + 3/2 s^2) + t^3 = 0; the smaller root is the force peak
    s_peak_analytic = h - math.sqrt((h**2 - 2.0 * t**2) / 3.0)
    found = minimize_scalar(lambda s: -almen_laszlo_shape(s, h, t), bounds=(0.0, h),
                            method="bounded", options={"xatol": 1e-12})
    assert found.x == pytest.approx(s_peak_analytic, rel=1e-6)
    # degressive: the curve falls after the peak, then rises again past the valley
    s_valley = h + math.sqrt((h**2 - 2.0 * t**2) / 3.0)
    assert almen_laszlo_shape(s_valley, h, t) < almen_laszlo_shape(s_peak_analytic, h, t)


# --- compilation ----------------------------------------------------------------------------

def test_compiled_chain_refers_pedal_and_cable_to_the_bearing(vehicle, chain):
    a = lambda key: getattr(vehicle.parameters.actuation, key)  # noqa: E731
    assert chain.stroke_m == pytest.approx(
        a("pedal_travel") / (a("pedal_ratio") * a("lever_ratio")))
    assert chain.k_cable == pytest.approx(a("cable_stiffness") * a("lever_ratio") ** 2)
    assert chain.strap_gain == pytest.approx(
        a("strap_torque_sign") * math.tan(a("strap_angle")) / a("strap_radius"))


def test_installed_plate_position_compresses_the_cushion_to_the_nominal_load(vehicle, chain):
    cushion = PchipInterpolator(vehicle.parameters.actuation.cushion_compression,
                                vehicle.parameters.actuation.cushion_force)
    nominal = vehicle.parameters.actuation.clamp_load_nominal
    c_top = vehicle.parameters.actuation.cushion_compression[-1]
    c_nom = brentq(lambda c: cushion(c) - nominal, 0.0, c_top)
    assert chain.x_p_inst == pytest.approx(-c_nom, rel=1e-9)


def test_cushion_force_is_continuous_where_the_cushion_goes_solid(chain):
    below = chain.cushion_force(-(chain.c_max - 1e-12))[0]
    above = chain.cushion_force(-(chain.c_max + 1e-12))[0]
    assert below == pytest.approx(above, abs=1e-3)
    assert chain.cushion_force(-(chain.c_max + 1e-5))[1] == chain.k_solid


def test_clamp_load_is_zero_off_the_cushion_and_never_negative(chain):
    assert chain.clamp_load(1e-4, 0.0) == 0.0
    assert chain.clamp_load(0.0, 0.0) == 0.0
    assert chain.clamp_load(-0.3e-3, 10.0) == 0.0   # plate lifting fast: damping, not pull
    assert chain.clamp_load(-0.3e-3, -0.01) > chain.clamp_load(-0.3e-3, 0.0)


# --- static states of the reference vehicle ----------------------------------------------

def test_released_pedal_gives_the_nominal_clamp_load(vehicle, chain):
    *_, clamp = _static(chain, 0.0)
    assert clamp == pytest.approx(vehicle.parameters.actuation.clamp_load_nominal, abs=1e-6)


def test_pressed_pedal_lifts_the_plate_off_the_disc(chain):
    _, x_p, _, clamp = _static(chain, 1.0)
    assert clamp == 0.0
    assert x_p > 0.0


@pytest.mark.calibration
def test_calibration_full_release_moves_the_plate_4_5_mm(chain):
    """Calibration check: ``pedal_travel`` was fitted to this 4.5 mm (Section 4)."""
    travel = _static(chain, 1.0)[1] - _static(chain, 0.0)[1]
    assert travel == pytest.approx(PLATE_TRAVEL_M, abs=0.01e-3)


@pytest.mark.parametrize("pedal_fraction", [0.0, 0.15, 0.3, 0.42, 0.5, 0.75, 1.0])
@pytest.mark.parametrize("torque_nm", [0.0, 150.0])
def test_static_state_has_no_net_force(chain, pedal_fraction, torque_nm):
    y_b, x_p, x_c, clamp = _static(chain, pedal_fraction, torque_nm)
    accel = chain.accelerations(pedal_fraction * chain.stroke_m, 0.0, y_b, 0.0, x_p, x_c, 0.0,
                                clamp, torque_nm)
    # 1e-6 m/s^2 on a ~1 kg mass is a micro-newton out of the ~5 kN loads in the chain
    assert np.all(np.abs(accel) < 1e-6)


def test_static_clamp_load_falls_monotonically_with_pedal_travel(chain):
    states = [_static(chain, float(f)) for f in PEDAL_FRACTIONS]
    clamp = np.array([s[3] for s in states])
    lift = np.array([s[1] for s in states])
    assert np.all(np.diff(lift) > 0.0)
    assert np.all(np.diff(clamp) <= 0.0)
    engaged = clamp > 0.0
    assert np.all(np.diff(clamp[engaged]) < 0.0)
    assert engaged[0] and not engaged[-1]


def test_torque_flows_only_in_the_last_0_7_mm_of_plate_travel(chain):
    x_released = _static(chain, 0.0)[1]
    for f in PEDAL_FRACTIONS:
        _, x_p, _, clamp = _static(chain, float(f))
        from_released = x_p - x_released
        if clamp > 0.0:
            assert from_released < TORQUE_ZONE_M
            assert x_p < 0.0                       # the cushion is compressed
        else:
            assert x_p >= 0.0
    # the zone is the cushion's compression at the nominal load, within the 0.7 mm table
    assert 0.0 < -x_released <= TORQUE_ZONE_M


def _part_released_clamp(overrides, torque_nm):
    chain = build_axial_chain(load_vehicle(overrides=overrides).parameters.actuation)
    return _static(chain, 0.3, torque_nm)[3]


def test_drive_torque_through_tensioned_straps_lowers_the_clamp_load(vehicle):
    without = _part_released_clamp({}, 0.0)
    assert 0.0 < without < vehicle.parameters.actuation.clamp_load_nominal     # part released
    assert _part_released_clamp({}, 200.0) < without
    assert _part_released_clamp({"actuation.strap_torque_sign": -1.0}, 200.0) > without
    assert _part_released_clamp({"actuation.strap_angle": 0.0}, 200.0) == pytest.approx(
        without, rel=1e-12)
