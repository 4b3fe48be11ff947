"""The friction law inside the model: mu(v, T, p) at the interface temperature and the contact
pressure, the static capacity, and the vehicle key that sets the temperature.

Oracles: eq. 1 with mu from the law itself (scipy's PCHIP through FrictionSurface), the
closed-form contact pressure F_n / (pi (Re^2 - Ri^2)), the reference vehicle's values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from clutch_judder.errors import InputError
from clutch_judder.materials.toml_file import load_material
from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.vehicle import load_vehicle, reference_vehicle_path
from clutch_judder.solve import hybrid
from tests.paths import MATERIALS

DRIVER = DriverProfile(pedal_release_s=5.0)


@pytest.fixture(scope="module")
def surface():
    return load_material(MATERIALS / "organic-vtp.toml").law()


def _model(surface, temperature_c: float):
    vehicle = load_vehicle("reference", {"thermal.initial_temperature": temperature_c})
    return dv.build_model(vehicle, surface)


def _slipping_state(lift_m: float, temperature_c: float) -> np.ndarray:
    """A slipping state with every thermal node at ``temperature_c`` [degC]."""
    y = np.zeros(dv.N_STATES)
    y[dv.W:dv.W + 7] = [85.0, 60.0, 59.0, 58.5, 58.0, 57.7, 57.6]
    y[dv.XP] = lift_m
    y[dv.TEMP:dv.TEMP + dv.N_NODES] = temperature_c
    return y


def test_contact_pressure_is_the_clamp_load_over_the_lining_area():
    vehicle = load_vehicle()
    dl = dv.build_driveline(vehicle.parameters)
    lining = vehicle.parameters.lining
    area = math.pi * (lining.outer_radius ** 2 - lining.inner_radius ** 2)
    assert dv.contact_pressure_mpa(3322.0, dl) == pytest.approx(3322.0 / area / 1e6, rel=1e-15)
    assert dv.contact_pressure_mpa(0.0, dl) == 0.0


@pytest.mark.parametrize("temperature_c", [20.0, 175.0, 280.0, 420.0])
def test_slip_torque_is_eq_1_with_mu_of_v_t_p(surface, temperature_c):
    model = _model(surface, temperature_c)
    dl = model.driveline
    for lift_m in (-0.2e-3, -0.5e-3, -0.8e-3):
        y = _slipping_state(lift_m, temperature_c)
        interface_c = dv.interface_temperature_c(y)
        assert interface_c == pytest.approx(temperature_c, rel=1e-14)
        _, sig = dv.evaluate(1.0, y, model, DRIVER, dv.SLIP, 0.0, 1.0)
        v_slip = dl.radius_m * (y[dv.W] - y[dv.W + 1])
        p_mpa = dv.contact_pressure_mpa(sig.clamp_load_n, dl)
        mu = surface.mu_at(v_slip, interface_c, p_mpa)
        assert sig.clamp_load_n > 0.0
        assert sig.clutch_torque_nm == pytest.approx(
            dl.faces * mu * sig.clamp_load_n * dl.radius_m, rel=1e-12)


def test_hot_lining_transmits_less_torque_and_holds_less_when_stuck(surface):
    cold, hot = _model(surface, 20.0), _model(surface, 320.0)
    t_cold = dv.evaluate(1.0, _slipping_state(-0.5e-3, 20.0), cold, DRIVER, dv.SLIP, 0.0,
                         1.0)[1].clutch_torque_nm
    t_hot = dv.evaluate(1.0, _slipping_state(-0.5e-3, 320.0), hot, DRIVER, dv.SLIP, 0.0,
                        1.0)[1].clutch_torque_nm
    assert t_hot < 0.85 * t_cold
    clamp_n = 2500.0
    p_mpa = dv.contact_pressure_mpa(clamp_n, cold.driveline)
    ratio = hybrid.static_capacity_nm(hot, clamp_n, 320.0, 320.0) / \
        hybrid.static_capacity_nm(cold, clamp_n, 20.0, 20.0)
    assert ratio == pytest.approx(surface.mu_at(0.0, 320.0, p_mpa)
                                  / surface.mu_at(0.0, 20.0, p_mpa), rel=1e-12)
    # one hot face: the capacity is the two faces' mean mu_s, eq. 1 with n/2 per face
    mixed = hybrid.static_capacity_nm(cold, clamp_n, 20.0, 320.0) / \
        hybrid.static_capacity_nm(cold, clamp_n, 20.0, 20.0)
    assert mixed == pytest.approx(0.5 * (1.0 + surface.mu_at(0.0, 320.0, p_mpa)
                                         / surface.mu_at(0.0, 20.0, p_mpa)), rel=1e-12)


def test_a_mu_v_curve_ignores_the_temperature():
    curve = FrictionCurve.linear(0.43, -0.004)
    cold = dv.build_model(load_vehicle(), curve)
    at_20 = dv.evaluate(1.0, _slipping_state(-0.5e-3, 20.0), cold, DRIVER, dv.SLIP, 0.0, 1.0)
    at_300 = dv.evaluate(1.0, _slipping_state(-0.5e-3, 300.0), cold, DRIVER, dv.SLIP, 0.0, 1.0)
    # every driveline row and signal alike; only the thermal nodes' own rows differ
    assert at_20[0][:dv.TEMP] == at_300[0][:dv.TEMP] and at_20[1] == at_300[1]
    assert at_20[0][dv.TEMP:] != at_300[0][dv.TEMP:]
    assert not cold.static_from_surface and cold.mu_static == curve.static_mu


def test_a_vehicle_file_without_thermal_loads_with_the_reference_temperature(tmp_path):
    text = reference_vehicle_path().read_text(encoding="utf-8")
    old = tmp_path / "old.toml"
    old.write_text(text[:text.index("[thermal]")], encoding="utf-8")
    vehicle = load_vehicle(old)
    assert vehicle.parameters.thermal == load_vehicle().parameters.thermal
    assert vehicle.sources["thermal.initial_temperature"].startswith("packaged reference")
    warm = load_vehicle(old, {"thermal.initial_temperature": 90.0})
    assert warm.parameters.thermal.initial_temperature == 90.0


@pytest.mark.parametrize("value, reason", [(-100.0, "must lie in"), (900.0, "must lie in"),
                                           ("hot", "must be a number")])
def test_a_bad_initial_temperature_names_the_key(value, reason):
    with pytest.raises(InputError, match=reason) as err:
        load_vehicle("reference", {"thermal.initial_temperature": value})
    assert "thermal.initial_temperature" in str(err.value)
