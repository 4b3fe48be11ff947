"""The clutch thermal model against closed-form results, conservation and the other solver.

Closed forms use the model's own functions (``thermal.derivatives`` integrated by scipy to
1e-11): the disc node heated at constant power and cooled by convection, its free cooling;
each iron face under a constant flux against the semi-infinite solid's exact surface rise
``2 q sqrt(t / pi) / e`` (within 5 % at 0.3, 1 and 3 s), with the heat put in equal to the
heat stored in the part's nodes plus the heat convected out; ``after_rest`` (matrix
exponential) against the integrated network, and the heat relaxing into the part over a
rest. Whole engagements: the heat balance (friction loss = stored + lost) in both solvers,
the fast solver's face temperatures beside the reference's, and each run's face rise
against the Duhamel superposition of its own slip power on a semi-infinite iron face.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from clutch_judder.materials.toml_file import load_material
from clutch_judder.model import thermal
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import mean_friction_radius
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.simulation.engagement import SimulationSettings, simulate

MATERIALS_DIR = Path(__file__).resolve().parents[2] / "materials"
NORMAL = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
ODE_TOL = 1e-11
N = thermal.N_NODES


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("reference")


@pytest.fixture(scope="module")
def network(vehicle):
    return thermal.build_network(vehicle.parameters.thermal, vehicle.parameters.lining)


def iron_effusivity(vehicle) -> float:
    """sqrt(k rho c) of the iron [W s^0.5/(m^2 K)]."""
    t = vehicle.parameters.thermal
    return math.sqrt(t.iron_conductivity * t.iron_density * t.iron_specific_heat)


def _integrate(net, temps0, powers_w, t_end_s, t_eval):
    """Node temperatures and the heat lost (last row) under constant face powers [W]."""
    def rates(_t, y):
        dtemp, lost = thermal.derivatives(net, y[:N], *powers_w)
        return dtemp + [lost]
    sol = solve_ivp(rates, (0.0, t_end_s), np.append(np.asarray(temps0, float), 0.0),
                    method="LSODA", rtol=ODE_TOL, atol=ODE_TOL, t_eval=t_eval)
    assert sol.success
    return sol.y


def _disc_only(net, convection_w_k):
    """The network with every heat path cut but the disc's convection, all heat to the disc."""
    convection = [0.0] * len(thermal.CONVECTED)
    convection[thermal.CONVECTED.index(thermal.DISC)] = convection_w_k
    return replace(net, conductance_w_k=(0.0,) * thermal.N_LINKS,
                   convection_w_k=tuple(convection), metal_share=0.0)


def test_one_node_heated_at_constant_power_follows_the_first_order_response(network):
    net, power, ha = _disc_only(network, 1.2), 500.0, 1.2
    c = net.capacity_j_k[thermal.DISC]
    t = np.linspace(0.0, 3.0 * c / ha, 50)
    y = _integrate(net, thermal.initial_temperatures_c(net), (power, 0.0), t[-1], t)
    expected = net.ambient_c + power / ha * (1.0 - np.exp(-t * ha / c))
    np.testing.assert_allclose(y[thermal.DISC], expected, rtol=1e-8)
    assert y[thermal.DISC, -1] - net.ambient_c > 0.9 * power / ha   # near its steady rise


def test_one_node_cools_exponentially_and_after_rest_is_exact(network):
    net, ha = _disc_only(network, 1.2), 1.2
    c = net.capacity_j_k[thermal.DISC]
    temps0 = [net.ambient_c] * N
    temps0[thermal.DISC] = 180.0
    for rest in (0.0, 30.0, 600.0, 5000.0):
        expected = net.ambient_c + (180.0 - net.ambient_c) * math.exp(-rest * ha / c)
        assert thermal.after_rest(net, temps0, rest)[thermal.DISC] == pytest.approx(
            expected, rel=1e-12)
        if rest:
            y = _integrate(net, temps0, (0.0, 0.0), rest, [rest])
            assert y[thermal.DISC, -1] == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize("face", ["flywheel", "plate"])
def test_a_face_under_constant_flux_rises_as_the_semi_infinite_solid(vehicle, network, face):
    """The exact surface rise of a semi-infinite solid under a constant flux q is
    2 q sqrt(t / pi) / e (Carslaw & Jaeger, sec. 2.9); the face node must follow it within
    5 % at 0.3, 1 and 3 s (the spread of slip durations of a launch), and every joule put in
    is stored in the part's nodes or convected from its back node."""
    net = replace(network, metal_share=1.0)        # the whole face power into the iron
    q = 2.0e5                                      # W/m^2: a launch's order of magnitude
    power = q * vehicle.parameters.lining.area_m2
    powers = (power, 0.0) if face == "flywheel" else (0.0, power)
    first = thermal.FLYWHEEL_FACE if face == "flywheel" else thermal.PLATE_FACE
    times = [0.3, 1.0, 3.0]
    y = _integrate(net, thermal.initial_temperatures_c(net), powers, times[-1], times)
    exact = [2.0 * q * math.sqrt(t / math.pi) / iron_effusivity(vehicle) for t in times]
    ratios = (y[first] - net.initial_c) / exact
    print(f"\n{face} face / exact semi-infinite rise at {times} s: {np.round(ratios, 4)}")
    np.testing.assert_allclose(ratios, 1.0, atol=0.05)
    part = slice(first, first + thermal.FACE_NODES)
    stored = np.array(net.capacity_j_k[part]) @ (y[part, -1] - net.initial_c)
    assert stored + y[N, -1] == pytest.approx(power * times[-1], rel=1e-8)
    others = np.delete(np.arange(N), np.arange(N)[part])
    assert np.all(y[others, -1] == net.initial_c)  # no path to the other part or the disc


def test_after_rest_equals_the_integrated_network(network):
    temps0 = np.random.default_rng(4).uniform(25.0, 180.0, N)
    for rest in (1.0, 30.0, 900.0):
        y = _integrate(network, temps0, (0.0, 0.0), rest, [rest])
        np.testing.assert_allclose(thermal.after_rest(network, temps0, rest), y[:N, -1],
                                   rtol=1e-8)
    assert thermal.after_rest(network, temps0, 0.0) == pytest.approx(tuple(temps0), rel=1e-15)
    with pytest.raises(ValueError):
        thermal.after_rest(network, temps0, -1.0)


def test_the_heat_of_a_slip_relaxes_into_the_part_over_a_rest(vehicle, network):
    """After a 1 s flux the face is far above the back of the ring; 30 s later the heat has
    conducted into the part: the face is within a few per cent of the part's mean rise, and
    the part still holds all but what convection took."""
    net = replace(network, metal_share=1.0)
    power = 2.0e5 * vehicle.parameters.lining.area_m2
    y = _integrate(net, thermal.initial_temperatures_c(net), (0.0, power), 1.0, [1.0])
    hot = y[:N, -1]
    part = slice(thermal.PLATE_FACE, thermal.PLATE_FACE + thermal.FACE_NODES)
    caps = np.array(net.capacity_j_k[part])
    rested = np.array(thermal.after_rest(net, hot, 30.0))
    mean_rise = caps @ (rested[part] - net.ambient_c) / caps.sum()
    assert hot[thermal.PLATE_FACE] - net.ambient_c > 4.0 * mean_rise      # a flash at first
    assert rested[thermal.PLATE_FACE] - net.ambient_c == pytest.approx(mean_rise, rel=0.05)
    kept = caps @ (rested[part] - net.ambient_c) / (caps @ (hot[part] - net.ambient_c))
    assert 0.9 < kept < 1.0                                               # convection: a few %


def test_heat_inputs_split_each_face_power_between_iron_and_lining(network):
    q = thermal.heat_inputs_w(network, 600.0, 400.0)
    assert sum(q) == pytest.approx(1000.0, rel=1e-15)
    assert q[thermal.FLYWHEEL_FACE] == pytest.approx(600.0 * network.metal_share, rel=1e-15)
    assert q[thermal.PLATE_FACE] == pytest.approx(400.0 * network.metal_share, rel=1e-15)
    # effusivity partition: iron sqrt(k rho c) = 13,416 against the lining's 1000
    assert network.metal_share == pytest.approx(13416.4 / 14416.4, rel=1e-5)


def test_the_grid_is_graded_from_the_face_and_holds_the_parts_mass(vehicle, network):
    t = vehicle.parameters.thermal
    for thickness, mass, first in ((t.flywheel_thickness, t.flywheel_mass, thermal.FLYWHEEL_FACE),
                                   (t.pressure_plate_thickness, t.pressure_plate_mass,
                                    thermal.PLATE_FACE)):
        depths = thermal.node_depths_m(thickness, t.face_node_growth)
        spacing = np.diff(depths)
        np.testing.assert_allclose(spacing[1:] / spacing[:-1], t.face_node_growth)
        assert depths[-1] == pytest.approx(thickness, rel=1e-12)
        caps = network.capacity_j_k[first:first + thermal.FACE_NODES]
        assert sum(caps) == pytest.approx(mass * t.iron_specific_heat, rel=1e-12)


@pytest.fixture(scope="module")
def launches(vehicle):
    curve = load_material(MATERIALS_DIR / "paper-mu043-n008.toml").curve()
    return {solver: simulate(vehicle, curve, NORMAL, SimulationSettings(solver=solver))
            for solver in ("reference", "fast")}, thermal.build_network(vehicle.parameters.thermal,
                                                         vehicle.parameters.lining)


@pytest.mark.parametrize("solver", ["reference", "fast"])
def test_friction_loss_is_heat_stored_plus_heat_lost(launches, solver):
    eng = launches[0][solver]
    e = eng.energy_j
    assert e["clutch_friction_j"] > 1e3 and e["heat_to_ambient_j"] > 0.0
    assert abs(e["heat_relative_residual"]) < 1e-6
    assert e["heat_stored_j"] + e["heat_to_ambient_j"] == pytest.approx(
        e["clutch_friction_j"], rel=1e-6)
    assert abs(e["relative_residual"]) < 1e-3        # the mechanical balance as before


def test_fast_solver_face_temperatures_agree_with_the_reference(launches):
    ref, fast = launches[0]["reference"], launches[0]["fast"]
    for column in ("flywheel_face_temperature_c", "plate_face_temperature_c",
                   "interface_temperature_c"):
        t_ref, t_fast = ref.timeseries[column].to_numpy(), fast.timeseries[column].to_numpy()
        rise = t_ref.max() - t_ref[0]
        assert rise > 1.0
        assert np.max(np.abs(t_fast - t_ref)) < 1e-3 * rise
    rise = ref.timeseries["interface_temperature_c"].max() - ref.timeseries[
        "interface_temperature_c"].iloc[0]
    np.testing.assert_allclose(fast.final_temperatures_c, ref.final_temperatures_c,
                               rtol=0.0, atol=1e-3 * rise)


def duhamel_face_rise_k(time_s, face_power_w, vehicle) -> np.ndarray:
    """Surface rise [K] of a semi-infinite iron face under the iron's share gamma of a face's
    slip power (Blok partition), by Duhamel's superposition of the constant-flux solution
    over the samples (the power held over each output interval):
    ``T(t_n) = 2 / (e sqrt(pi)) sum_k q_k (sqrt(t_n - t_k) - sqrt(t_n - t_k+1))``."""
    e_iron = iron_effusivity(vehicle)
    gamma = e_iron / (e_iron + vehicle.parameters.thermal.lining_effusivity)
    flux = gamma * np.asarray(face_power_w)[:-1] / vehicle.parameters.lining.area_m2
    t = np.asarray(time_s)
    rise = np.zeros(len(t))
    for n in range(1, len(t)):
        kernel = np.sqrt(t[n] - t[:n]) - np.sqrt(np.maximum(t[n] - t[1:n + 1], 0.0))
        rise[n] = 2.0 / (e_iron * math.sqrt(math.pi)) * (flux[:n] @ kernel)
    return rise


# The level launch (the paper's 5 s release), a hasty 1.5 s take-up and a 12 % hill start.
RUNS = {
    "level": ({}, NORMAL, 6.0),
    "hasty": ({}, DriverProfile(shape="hasty", pedal_release_s=1.5, throttle=0.18,
                                throttle_ramp_s=1.0), 6.0),
    "hill": ({"vehicle.grade": 0.12}, DriverProfile(pedal_release_s=5.0, throttle=0.25,
                                                    throttle_ramp_s=1.0), 7.0),
}
# Tolerance on the peak face rise against the Duhamel superposition: the grid's own error
# under a constant flux (<= 3.4 % from 0.3 s on, the test above) plus the finite parts
# (the back of the 14 mm plate turns the heat back after a few seconds, the semi-infinite
# solid does not) and convection; the grid errs most on the shortest slip (the hasty take-up,
# ~4 % low); 6 %.
DUHAMEL_TOLERANCE = 0.06


@pytest.mark.parametrize("run", RUNS)
def test_face_rise_follows_the_duhamel_superposition_of_the_runs_slip_power(vehicle, run):
    overrides, driver, duration = RUNS[run]
    veh = load_vehicle("reference", overrides)
    curve = load_material(MATERIALS_DIR / "paper-mu043-n008.toml").curve()
    eng = simulate(veh, curve, driver, SimulationSettings(duration_s=duration))
    ts = eng.timeseries
    lining = veh.parameters.lining
    radius = mean_friction_radius(lining.outer_radius, lining.inner_radius)
    power = ts["friction_torque_nm"].to_numpy() * ts["slip_speed_m_s"].to_numpy() / radius
    exact = duhamel_face_rise_k(ts["time_s"].to_numpy(), 0.5 * power, veh)   # mu(v): halves
    start = veh.parameters.thermal.initial_temperature
    for column in ("flywheel_face_temperature_c", "plate_face_temperature_c"):
        model = ts[column].max() - start
        print(f"\n{run}: slip energy {eng.energy_j['clutch_friction_j'] / 1e3:.1f} kJ, "
              f"{column} rise {model:.2f} K, Duhamel {exact.max():.2f} K")
        assert model == pytest.approx(exact.max(), rel=DUHAMEL_TOLERANCE)


def test_a_hotter_start_carries_through_the_launch(launches, vehicle):
    curve = load_material(MATERIALS_DIR / "paper-mu043-n008.toml").curve()
    cold = launches[0]["fast"]
    hot = simulate(vehicle, curve, NORMAL, SimulationSettings(),
                   initial_temperatures_c=cold.final_temperatures_c)
    assert hot.timeseries["interface_temperature_c"].iloc[0] == pytest.approx(
        float(thermal.interface_temperature_c(cold.final_temperatures_c)), rel=1e-12)
    assert (hot.timeseries["interface_temperature_c"].max()
            > cold.timeseries["interface_temperature_c"].max())
    assert hot.energy_j["heat_relative_residual"] == pytest.approx(0.0, abs=1e-6)
