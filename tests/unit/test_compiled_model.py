"""The compiled right-hand side equals the Python one (the definition) to rounding.

Random states over the whole range a take-up visits (plate lifted, on the cushion, beyond the
cushion table; slipping either way and stuck; tyres in their linear range and sliding; the
hill-hold brake applied, releasing and off), random times over the release, every pedal
shape, and random thermal networks with the two faces at different temperatures across (and
beyond) a mu(v, T, p) surface's nodes: derivatives, signals, pedal inputs and the switching
functions must agree within
1e-12 relative (with an absolute floor of 1e-12 of each quantity's scale across the draws).
The parameters are drawn too (grade, ripple, clamp-load forcing, road grip, slip stiffness,
brake data, the driver's hill-hold), since a slot read from the wrong parameter agrees at
the reference vehicle's values only by luck.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from clutch_judder.materials.toml_file import load_material
from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import SHAPES, DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.thermal import N_LINKS, ThermalNetwork
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.solve import compiled_model as cm
from clutch_judder.solve import hybrid
from clutch_judder.solve.packed import P, pack_model
from tests.paths import MATERIALS

REL = 1e-12
N_DRAWS = 200
CURVE = FrictionCurve((0.0, 0.5, 2.0, 8.0, 20.0), (0.45, 0.43, 0.40, 0.41, 0.38), 0.47)
DRIVERS = {
    "linear": DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0),
    "hasty": DriverProfile(shape="hasty", pedal_release_s=1.5, throttle=0.3, start_s=0.2),
    "slow": DriverProfile(shape="slow", pedal_release_s=8.0),
    "dwell": DriverProfile(shape="dwell", pedal_release_s=5.0, dwell_travel=0.4, dwell_s=1.0,
                           throttle=0.18),
    "table": DriverProfile(shape="table", table_time_s=(0.0, 1.0, 2.5, 4.0),
                           table_travel=(1.0, 0.6, 0.5, 0.0), throttle=0.1),
}


# A mu(v, T, p) material read between temperature nodes (its static mu from the surface).
SURFACE_TEMPERATURE_C = 270.0


@pytest.fixture(scope="module")
def surface_model():
    law = load_material(MATERIALS / "organic-vtp.toml").law()
    vehicle = load_vehicle("reference", {"thermal.initial_temperature": SURFACE_TEMPERATURE_C})
    return dv.build_model(vehicle, law)


@pytest.fixture(scope="module", params=["curve", "surface"])
def model(request, surface_model):
    """Every agreement test runs on a mu(v) curve and on a mu(v, T, p) surface."""
    if request.param == "surface":
        return surface_model
    return dv.build_model(load_vehicle("reference"), CURVE)


def _random_state(model, rng) -> np.ndarray:
    y = np.zeros(dv.N_STATES)
    y[dv.TH:dv.TH + 7] = rng.uniform(-0.5, 0.5, 7)
    y[dv.W:dv.W + 7] = rng.uniform(-20.0, 160.0, 7)
    chain = model.chain
    y[dv.XP] = rng.uniform(-1.3 * chain.c_max, 1e-3)
    y[dv.YB] = y[dv.XP] + rng.uniform(-2e-3, 8e-3)
    y[dv.XC] = chain.x_c_inst + rng.uniform(-1e-5, 1e-5)
    y[dv.VB], y[dv.VP], y[dv.VC] = rng.uniform(-0.2, 0.2, 3)
    y[dv.UF] = rng.uniform(0.0, 1.0)
    # tread deflection out to 4 x the grip's knee (both branches of the slip curve), the
    # brake's release from applied to past released
    grip = model.driveline.grip
    knee_rad = 0.5 * grip.grip_nm / model.driveline.shaft_k[3]
    y[dv.TYRE] = rng.uniform(-4.0, 4.0) * knee_rad
    y[dv.HOLD] = rng.uniform(-0.1, 1.4)
    y[dv.E_ENG:dv.N_CORE] = rng.uniform(0.0, 1e4, dv.N_CORE - dv.E_ENG)
    y[dv.TEMP:dv.TEMP + dv.N_NODES] = rng.uniform(-30.0, 350.0, dv.N_NODES)
    y[dv.E_AMB] = rng.uniform(0.0, 1e4)
    return y


def _draws(model, shape):
    rng = np.random.default_rng(SHAPES.index(shape) + 11)
    driver = DRIVERS[shape]
    for _ in range(N_DRAWS):
        y = _random_state(model, rng)
        t = rng.uniform(0.0, driver.release_end_s + 1.0)
        mode = int(rng.integers(0, 2))
        yield t, y, mode, rng.uniform(-0.1, 0.1), float(rng.choice([-1.0, 1.0]))


@pytest.mark.parametrize("shape", SHAPES)
def test_compiled_rhs_and_signals_equal_the_python_model(model, shape):
    driver = DRIVERS[shape]
    packed = pack_model(model, driver)
    python, compiled = [], []
    dydt, sig = np.empty(dv.N_STATES), np.empty(cm.N_OUTPUT_SIGNALS)
    for t, y, mode, offset, direction in _draws(model, shape):
        ref, ref_sig = dv.evaluate(t, y, model, driver, mode, offset, direction)
        cm.evaluate(t, y, packed, mode, offset, direction, dydt, sig)
        python.append(list(ref) + list(ref_sig) + [driver.pedal_travel(t), driver.throttle_at(t),
                                                   driver.pedal_rate(t)])
        compiled.append(list(dydt) + list(sig[:cm.N_SIGNALS])
                        + [cm.pedal_travel(packed, t), cm.throttle_at(packed, t),
                           cm.pedal_rate(packed, t)])
    python, compiled = np.array(python), np.array(compiled)
    floor = REL * np.max(np.abs(python), axis=0)
    np.testing.assert_array_less(np.abs(compiled - python), REL * np.abs(python) + floor + 1e-300)
    # the draws reached every regime that has its own branch
    assert {mode for _, _, mode, _, _ in _draws(model, shape)} == {dv.SLIP, dv.STUCK}
    assert (python[:, dv.N_STATES + 3] == 0.0).any() and (python[:, dv.N_STATES + 3] > 0.0).any()


@pytest.mark.parametrize("forcing", [False, True], ids=["plain", "forced"])
def test_signals_alone_are_evaluates_signals_bit_for_bit(model, forcing):
    """``cm.signals`` (an output sample's signals without dy/dt) is the same arithmetic as
    ``cm.evaluate``'s: the output grid's signals must not move by a bit."""
    if forcing:
        model = dv.build_model(load_vehicle(overrides=FORCED), CURVE)
    for shape in SHAPES:
        packed = pack_model(model, DRIVERS[shape])
        dydt, sig, alone = (np.empty(dv.N_STATES), np.empty(cm.N_OUTPUT_SIGNALS),
                            np.full(cm.N_OUTPUT_SIGNALS, np.nan))
        for t, y, mode, offset, direction in _draws(model, shape):
            cm.evaluate(t, y, packed, mode, offset, direction, dydt, sig)
            cm.signals(t, y, packed, mode, offset, direction, alone)
            assert alone[:cm.N_SIGNALS].tobytes() == sig[:cm.N_SIGNALS].tobytes()


@pytest.mark.parametrize("mode", [dv.SLIP, dv.STUCK])
def test_compiled_switching_function_equals_the_hybrid_definition(model, mode):
    driver = DRIVERS["linear"]
    packed = pack_model(model, driver)
    sig = np.empty(cm.N_OUTPUT_SIGNALS)
    for t, y, _, offset, direction in _draws(model, "linear"):
        phase = hybrid.Phase()
        phase.mode, phase.offset, phase.direction = mode, offset, direction
        expected = hybrid.switching_function(model, driver, phase)(t, y)
        got = cm.switching_value(t, y, packed, mode, offset, direction, sig)
        assert got == pytest.approx(expected, rel=REL, abs=1e-9)


def _assert_twin_agrees(model, driver, packed) -> np.ndarray:
    """dy/dt and signals of both models over the draws agree within REL (and a floor of REL
    of each column's scale); returns the Python model's rows."""
    dydt, sig = np.empty(dv.N_STATES), np.empty(cm.N_OUTPUT_SIGNALS)
    python, compiled = [], []
    for t, y, mode, offset, direction in _draws(model, driver.shape):
        ref, ref_sig = dv.evaluate(t, y, model, driver, mode, offset, direction)
        cm.evaluate(t, y, packed, mode, offset, direction, dydt, sig)
        python.append(list(ref) + list(ref_sig))
        compiled.append(list(dydt) + list(sig[:cm.N_SIGNALS]))
    python, compiled = np.array(python), np.array(compiled)
    floor = REL * np.max(np.abs(python), axis=0)
    np.testing.assert_array_less(np.abs(compiled - python), REL * np.abs(python) + floor + 1e-300)
    return python


FORCED = {"forcing.runout_tir": 0.1, "forcing.runout_phase": 30.0,
          "forcing.engine_orders": [1.0, 2.0], "forcing.engine_order_tir": [0.05, 0.03],
          "forcing.engine_order_phase": [-40.0, 75.0]}


@pytest.mark.parametrize("shape", SHAPES)
def test_compiled_rhs_equals_the_python_model_with_clamp_load_forcing(shape):
    """model/forcing.py's modulation (runout + two engine orders) in both models."""
    forced = dv.build_model(load_vehicle(overrides=FORCED), CURVE)
    assert forced.forcing.active
    driver = DRIVERS[shape]
    python = _assert_twin_agrees(forced, driver, pack_model(forced, driver))
    # the forcing changed the clamp load of the draws (it is not silently off in either model)
    plain = dv.build_model(load_vehicle(), CURVE)
    unforced = [dv.evaluate(t, y, plain, driver, m, o, d)[1].clamp_load_n
                for t, y, m, o, d in _draws(plain, shape)]
    assert np.max(np.abs(python[:, dv.N_STATES + 3] - unforced)) > 10.0


def test_compiled_surface_equals_the_python_table_over_random_conditions(surface_model):
    """mu(v, T, p) inside and outside the measured range (v, T and p each beyond its ends)."""
    packed = pack_model(surface_model, DRIVERS["linear"])
    at = int(packed[P.surface_at])
    rng = np.random.default_rng(7)
    for _ in range(2000):
        v, t, p = rng.uniform(-3.0, 25.0), rng.uniform(-40.0, 450.0), rng.uniform(0.0, 1.5)
        expected = surface_model.mu.value(v, t, p)
        assert cm.surface_value(packed, at, v, t, p) == pytest.approx(expected, rel=REL,
                                                                      abs=1e-15)
    for t in surface_model.mu.temperature_c:       # exactly on the nodes too
        for p in surface_model.mu.pressure_mpa:
            assert cm.surface_value(packed, at, 3.0, t, p) == surface_model.mu.value(3.0, t, p)


def test_compiled_static_mu_and_conditions_follow_the_python_model(surface_model):
    packed = pack_model(surface_model, DRIVERS["linear"])
    for clamp in (0.0, 500.0, 2000.0, 9000.0, 60000.0):
        assert cm.contact_pressure_mpa(packed, clamp) == dv.contact_pressure_mpa(
            clamp, surface_model.driveline)
        assert cm.static_mu(packed, SURFACE_TEMPERATURE_C, clamp) == pytest.approx(
            dv.static_mu(surface_model, SURFACE_TEMPERATURE_C, clamp), rel=REL)
    assert surface_model.static_from_surface and packed[P.static_from_surface] == 1.0


def test_thermal_rows_are_heated_by_the_slip_power_only_while_slipping(model):
    """The draws above compare the rows; here their physics: stuck, no heat is made."""
    packed = pack_model(model, DRIVERS["linear"])
    dydt, sig = np.empty(dv.N_STATES), np.empty(cm.N_OUTPUT_SIGNALS)
    y = _random_state(model, np.random.default_rng(3))
    y[dv.TEMP:dv.TEMP + dv.N_NODES] = model.thermal.ambient_c   # no conduction, no convection
    cm.evaluate(1.0, y, packed, dv.STUCK, 0.0, 1.0, dydt, sig)
    assert np.all(dydt[dv.TEMP:dv.TEMP + dv.N_NODES] == 0.0) and dydt[dv.E_AMB] == 0.0
    cm.evaluate(1.0, y, packed, dv.SLIP, 0.0, 1.0, dydt, sig)
    heat_rate = np.dot(dydt[dv.TEMP:dv.TEMP + dv.N_NODES], model.thermal.capacity_j_k)
    assert heat_rate == pytest.approx(dydt[dv.E_FRIC], rel=1e-12)


def _random_parameters(rng) -> tuple[dict, DriverProfile]:
    """Vehicle overrides and a driver drawn over the parameters the road block, the engine's
    ripple and the forcing read (a slot packed from the wrong field shows up here)."""
    overrides = {
        "vehicle.grade": rng.uniform(-0.3, 0.3),
        "vehicle.rolling_resistance_coefficient": rng.uniform(0.005, 0.02),
        "engine.ripple_amplitude": rng.uniform(0.0, 40.0),
        "road.friction_coefficient": rng.uniform(0.08, 1.1),
        "tyre.driven_axle_load_share": rng.uniform(0.3, 1.0),
        "tyre.slip_stiffness": rng.uniform(8.0, 35.0),
        "brake.hold_torque": rng.uniform(500.0, 6000.0),
        "brake.hold_speed": rng.uniform(1e-4, 1e-2),
        "brake.release_band": rng.uniform(0.02, 0.5),
        "stiffness.tyres": rng.uniform(300.0, 1200.0),
    }
    if rng.uniform() < 0.5:
        overrides.update({"forcing.runout_tir": rng.uniform(0.0, 0.15),
                          "forcing.runout_phase": rng.uniform(-180.0, 180.0)})
    hold = str(rng.choice(["auto", "off", "torque", "schedule"]))
    shape = str(rng.choice(SHAPES))
    driver = DRIVERS[shape]
    extra = {"hill_hold_release_s": rng.uniform(0.0, 3.0)} if hold == "schedule" else {}
    return overrides, replace(driver, hill_hold=hold,
                                          hill_hold_ramp_s=rng.uniform(0.05, 1.0), **extra)


def test_compiled_rhs_equals_the_python_model_for_random_parameters():
    rng = np.random.default_rng(19)
    holds = set()
    for _ in range(24):
        overrides, driver = _random_parameters(rng)
        model = dv.build_model(load_vehicle(overrides=overrides), CURVE)
        packed = pack_model(model, driver)
        holds.add(int(packed[P.hold_mode]))
        _assert_twin_agrees(model, driver, packed)
    assert holds == {0, 1, 2}     # the brake off, released on the torque and on the schedule


def test_random_tyre_states_reach_both_branches_and_the_brake_acts():
    """The draws above visit the slip curve's linear and saturated branches and a brake that
    holds: the comparison covers the road block's every branch, not one."""
    model = dv.build_model(load_vehicle(overrides={"vehicle.grade": 0.12}), CURVE)
    driver = DRIVERS["linear"]
    k, grip = model.driveline.shaft_k[3], model.driveline.grip
    branches, brake = set(), []
    for t, y, mode, offset, direction in _draws(model, "linear"):
        branches.add(k * abs(y[dv.TYRE]) > 0.5 * grip.grip_nm)
        ref = dv.evaluate(t, y, model, driver, mode, offset, direction)[0]
        held = dv.evaluate(t, y, model, replace(driver, hill_hold="off"), mode,
                           offset, direction)[0]
        brake.append(ref[dv.W + 5] != held[dv.W + 5])
    assert branches == {False, True} and any(brake) and not all(brake)


def _random_network(model, rng) -> ThermalNetwork:
    """A thermal network with every parameter drawn afresh (capacities, link conductances,
    convection, the iron's share, ambient): the twin must read each from its slot."""
    n = dv.N_NODES
    return replace(model.thermal, capacity_j_k=tuple(rng.uniform(5.0, 6000.0, n)),
                   conductance_w_k=tuple(rng.uniform(50.0, 4000.0, N_LINKS)),
                   convection_w_k=tuple(rng.uniform(0.0, 10.0, len(dv.CONVECTED))),
                   metal_share=float(rng.uniform(0.5, 0.99)),
                   ambient_c=float(rng.uniform(-20.0, 80.0)))


def _face_temperatures(model, rng, y) -> None:
    """Each face at its own temperature: anywhere from below the surface's first temperature
    node to beyond its last, and sometimes both faces equal (the share of 0.5)."""
    nodes = model.mu.temperature_c
    low, high = nodes[0] - 40.0, nodes[-1] + 60.0
    y[dv.FACE_FW], y[dv.FACE_PP] = rng.uniform(low, high, 2)
    if rng.uniform() < 0.2:
        y[dv.FACE_PP] = y[dv.FACE_FW]


@pytest.mark.parametrize("shape", SHAPES)
def test_compiled_rhs_equals_the_python_model_with_random_thermal_networks(model, shape):
    """Thermal parameters, per-face temperatures and (through the plate lift) the contact
    pressure all drawn at random with the states: derivatives, signals and the switching
    function of both modes agree (each draw packs its own network)."""
    rng = np.random.default_rng(SHAPES.index(shape) + 101)
    driver = DRIVERS[shape]
    python, compiled, g_py, g_cm = [], [], [], []
    dydt, sig = np.empty(dv.N_STATES), np.empty(cm.N_OUTPUT_SIGNALS)
    shares = []
    for t, y, mode, offset, direction in list(_draws(model, shape))[:60]:
        heated = replace(model, thermal=_random_network(model, rng))
        _face_temperatures(model, rng, y)
        packed = pack_model(heated, driver)
        ref, ref_sig = dv.evaluate(t, y, heated, driver, mode, offset, direction)
        cm.evaluate(t, y, packed, mode, offset, direction, dydt, sig)
        python.append(list(ref) + list(ref_sig))
        compiled.append(list(dydt) + list(sig[:cm.N_SIGNALS]))
        phase = hybrid.Phase()
        phase.mode, phase.offset, phase.direction = mode, offset, direction
        g_py.append(hybrid.switching_function(heated, driver, phase)(t, y))
        g_cm.append(cm.switching_value(t, y, packed, mode, offset, direction, sig))
        if mode == dv.SLIP and ref[dv.E_FRIC] != 0.0:
            heat = np.dot(ref[dv.TEMP:dv.TEMP + dv.N_NODES], heated.thermal.capacity_j_k)
            shares.append(ref[dv.E_FRIC] - heat - ref[dv.E_AMB])   # conduction moves heat only
    python, compiled = np.array(python), np.array(compiled)
    floor = REL * np.max(np.abs(python), axis=0)
    np.testing.assert_array_less(np.abs(compiled - python), REL * np.abs(python) + floor + 1e-300)
    np.testing.assert_allclose(g_cm, g_py, rtol=REL, atol=1e-9)
    assert shares and np.max(np.abs(shares)) < 1e-9 * np.max(np.abs(python[:, dv.E_FRIC]))


def test_each_face_reads_its_own_temperature(surface_model):
    """A mu(v, T, p) surface: with the faces at different temperatures the friction torque is
    (n/2) F_n R [mu(T_fw) + mu(T_pp)], not n mu at either face or at their mean, and the
    hotter face is the interface temperature."""
    law = surface_model.mu
    rng = np.random.default_rng(5)
    y = _random_state(surface_model, rng)
    y[dv.XP] = -0.5 * surface_model.chain.c_max      # on the cushion: clamp load > 0
    y[dv.W], y[dv.W + 1] = 150.0, 60.0
    cold, hot = law.temperature_c[0] + 10.0, law.temperature_c[-1] - 10.0
    y[dv.FACE_FW], y[dv.FACE_PP] = cold, hot
    driver = DRIVERS["linear"]
    _dydt, sig = dv.evaluate(1.0, y, surface_model, driver, dv.SLIP, 0.0, 1.0)
    dl = surface_model.driveline
    v = dl.radius_m * 90.0
    p_mpa = dv.contact_pressure_mpa(sig.clamp_load_n, dl)
    per_face = 0.5 * dl.faces * sig.clamp_load_n * dl.radius_m
    expected = per_face * (law.value(v, cold, p_mpa) + law.value(v, hot, p_mpa))
    assert sig.clutch_torque_nm == pytest.approx(expected, rel=1e-12)
    assert abs(law.value(v, cold, p_mpa) - law.value(v, hot, p_mpa)) > 0.01   # they differ
    assert dv.interface_temperature_c(y) == hot


def test_the_compile_cache_digest_covers_every_module_the_compiled_code_reads():
    """numba bakes module-level constants into cached machine code and keys the cache by
    the function's own file only: every solver module with cached compiled functions, every
    clutch_judder module one of them imports from (and model/thermal.py, where driveline's
    state layout comes from) must be in the one list of the digest that flushes the caches
    (``compile_cache.BAKED_MODULES``), and each such module must check its cache on import."""
    import ast
    import importlib.util
    import sys
    from pathlib import Path

    from clutch_judder.solve import compile_cache

    solve_dir = Path(cm.__file__).parent
    compiled = sorted(f"clutch_judder.solve.{path.stem}" for path in solve_dir.glob("*.py")
                      if "njit(cache=True" in path.read_text(encoding="utf-8"))
    assert {"clutch_judder.solve.compiled_model", "clutch_judder.solve.radau"} <= set(compiled)
    imported = {"clutch_judder.model.thermal"} | set(compiled)
    for name in compiled:
        source = Path(importlib.import_module(name).__file__).read_text(encoding="utf-8")
        assert "drop_stale_cache(sys.modules[__name__]" in source, name
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.ImportFrom) and node.module.startswith("clutch_judder"):
                names = [f"{node.module}.{a.name}" for a in node.names]
                imported |= {n for n in names if n in sys.modules} or {node.module}
    imported.discard("clutch_judder.solve.compile_cache")   # holds no compiled code
    assert imported <= set(compile_cache.BAKED_MODULES), \
        imported - set(compile_cache.BAKED_MODULES)
    for name in compile_cache.BAKED_MODULES:     # each name is a module (found without import)
        assert importlib.util.find_spec(name) is not None, name


def _random_throttle_table(rng) -> DriverProfile:
    n = int(rng.integers(2, 9))
    times = np.cumsum(rng.uniform(0.01, 0.8, n)) + rng.uniform(0.0, 0.5)
    values = rng.uniform(0.0, 1.0, n)
    return DriverProfile(shape="table", table_time_s=(0.0, 1.0, 2.5, 4.0),
                         table_travel=(1.0, 0.6, 0.5, 0.0), throttle=float(values[-1]),
                         throttle_table_time_s=tuple(float(x) for x in times),
                         throttle_table_value=tuple(float(v) for v in values))


def test_compiled_throttle_table_equals_the_python_profile_over_random_tables(model):
    """Random throttle tables (2-8 knots), read before, inside and after them: the twin's
    throttle equals ``DriverProfile.throttle_at``, and so does the whole right-hand side."""
    rng = np.random.default_rng(2201)
    dydt, sig = np.empty(dv.N_STATES), np.empty(cm.N_OUTPUT_SIGNALS)
    for _ in range(30):
        driver = _random_throttle_table(rng)
        packed = pack_model(model, driver)
        times = np.concatenate([rng.uniform(-0.5, driver.throttle_table_time_s[-1] + 1.0, 40),
                                driver.throttle_table_time_s])
        for t in times:
            assert cm.throttle_at(packed, t) == pytest.approx(driver.throttle_at(t),
                                                              rel=1e-14, abs=1e-15)
        t = float(rng.uniform(0.0, driver.throttle_table_time_s[-1]))
        y = _random_state(model, rng)
        ref, ref_sig = dv.evaluate(t, y, model, driver, dv.SLIP, 0.0, 1.0)
        cm.evaluate(t, y, packed, dv.SLIP, 0.0, 1.0, dydt, sig)
        np.testing.assert_allclose(dydt, ref, rtol=REL, atol=REL * np.max(np.abs(ref)))
    # a profile without a table still ramps in the twin
    plain = DRIVERS["linear"]
    assert cm.throttle_at(pack_model(model, plain), 0.5) == plain.throttle_at(0.5) > 0.0
