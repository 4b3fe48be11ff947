"""The fast solver against the reference solver (the oracle), side by side.

Issue 8's agreement targets on a negative, a flat and a positive lining with the normal and
the hasty driver (the benchmark checks the whole agreement set): amplitude within 1 %,
dominant frequency within 0.05 Hz, lock-up within 1 ms, growth rate within 5 %, the same
verdict; and for the fast path alone an energy balance below 1e-3 relative and an exact
lock-up (slip exactly 0.0 from the lock on, the instant located by root finding, not on the grid).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from clutch_judder.campaign.spec import RunSpec
from clutch_judder.materials.toml_file import load_material
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.vehicle import load_vehicle, read_vehicle_text
from clutch_judder.run.pipeline import score_engagement
from clutch_judder.settings import ScoringSettings, Thresholds
from clutch_judder.simulation.engagement import SimulationSettings, simulate

MATERIALS_DIR = Path(__file__).resolve().parents[2] / "materials"
NORMAL = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
HASTY = replace(NORMAL, name="hasty", shape="hasty", pedal_release_s=1.5)
AMPLITUDE_REL, FREQUENCY_HZ, LOCKUP_S, GROWTH_REL, ENERGY_REL = 0.01, 0.05, 1e-3, 0.05, 1e-3
# A throttle table (a logged trace, issue 22): the normal ramp, then a blip to 0.4 and a
# lift to 0.12 inside the take-up, so its corners fall where the clutch slips.
BLIP = replace(NORMAL, name="throttle-blip",
               throttle_table_time_s=(0.0, 1.0, 2.0, 2.2, 2.6, 3.0, 3.4),
               throttle_table_value=(0.0, 0.18, 0.18, 0.4, 0.4, 0.12, 0.18))
CASES = [("maucher-n0075", NORMAL), ("paper-mu043-flat", HASTY), ("paper-mu043-p008", NORMAL),
         ("maucher-n0075", BLIP)]


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("reference")


def _run(vehicle, material_id: str, driver: DriverProfile, solver: str):
    material = load_material(MATERIALS_DIR / f"{material_id}.toml")
    settings = SimulationSettings(solver=solver)
    eng = simulate(vehicle, material.curve(), driver, settings)
    spec = RunSpec(run_id=f"fast__{material_id}", campaign="fast", material=material,
                   driver=driver, variant="base", vehicle_source="reference",
                   vehicle_text=read_vehicle_text("reference"), vehicle_overrides=(), simulation=settings, scoring=ScoringSettings(),
                   thresholds=Thresholds())
    return eng, score_engagement(eng, spec)


@pytest.mark.slow
@pytest.mark.parametrize("material_id, driver", CASES, ids=[f"{m}-{d.name}" for m, d in CASES])
def test_fast_solver_scores_agree_with_the_reference(vehicle, material_id, driver):
    ref_eng, ref = _run(vehicle, material_id, driver, "reference")
    fast_eng, fast = _run(vehicle, material_id, driver, "fast")
    assert math.isfinite(ref["lockup_time_s"])
    # the hasty take-up spins the wheels and locks within 0.25 s since the tyres' grip
    # (issue 19): too short a window for the judder fit, so both solvers give NaN there
    assert ref["amplitude_m_s2"] > 0.0 or driver is HASTY
    assert fast["amplitude_m_s2"] == pytest.approx(ref["amplitude_m_s2"], rel=AMPLITUDE_REL,
                                                   nan_ok=True)
    assert fast["dominant_frequency_hz"] == pytest.approx(ref["dominant_frequency_hz"],
                                                          abs=FREQUENCY_HZ, nan_ok=True)
    assert fast["lockup_time_s"] == pytest.approx(ref["lockup_time_s"], abs=LOCKUP_S)
    assert fast_eng.final_lock_s == pytest.approx(ref_eng.final_lock_s, abs=LOCKUP_S)
    assert fast["growth_rate_1_s"] == pytest.approx(ref["growth_rate_1_s"], rel=GROWTH_REL,
                                                    nan_ok=True)
    assert fast["peak_amplitude_m_s2"] == pytest.approx(ref["peak_amplitude_m_s2"],
                                                        rel=AMPLITUDE_REL)
    assert fast["verdict"] == ref["verdict"]
    assert [kind for _, kind in fast_eng.switches] == [kind for _, kind in ref_eng.switches]
    assert abs(fast_eng.energy_j["relative_residual"]) < ENERGY_REL
    # the same time histories, not only the same scores
    for column in ("clamp_load_n", "slip_speed_m_s", "vehicle_accel_m_s2"):
        scale = np.abs(ref_eng.timeseries[column]).max()
        assert np.abs(fast_eng.timeseries[column] - ref_eng.timeseries[column]).max() \
            < 1e-3 * scale


def test_a_throttle_table_equal_to_the_ramp_replays_the_ramp(vehicle):
    """The table (0 at the ramp's start, the level at its end) is the ramp: the same corners,
    the same throttle to rounding, so the same fast engagement to 1e-12 of each signal's
    scale. (The reference's scipy step control amplifies that last-bit difference to ~4e-8
    of the engine speed, a step-size decision, so the oracle is compared in the agreement
    test instead.)"""
    ramp = replace(HASTY, throttle_start_s=0.1, throttle_ramp_s=0.4)
    table = replace(ramp, throttle_table_time_s=(0.1, 0.5), throttle_table_value=(0.0, 0.18))
    assert table.breakpoints_s() == ramp.breakpoints_s()
    material = load_material(MATERIALS_DIR / "paper-mu043-flat.toml")
    settings = SimulationSettings(solver="fast", duration_s=2.0)
    a, b = (simulate(vehicle, material.curve(), d, settings) for d in (ramp, table))
    tol = 1e-12
    for column in ("throttle", "engine_speed_rpm", "clamp_load_n", "slip_speed_m_s",
                   "vehicle_accel_m_s2"):
        scale = max(np.abs(a.timeseries[column]).max(), 1e-300)
        np.testing.assert_allclose(b.timeseries[column], a.timeseries[column], rtol=0,
                                   atol=tol * scale, err_msg=column)
    assert b.final_lock_s == pytest.approx(a.final_lock_s, abs=1e-9)


def test_fast_lockup_is_exact_and_located_inside_a_step(vehicle):
    """After the final lock the slip is exactly 0.0 and the disc turns with the engine."""
    eng = simulate(vehicle, FrictionCurve.linear(0.43, -0.008), NORMAL,
                   SimulationSettings(solver="fast"))
    ts = eng.timeseries
    t_lock = eng.final_lock_s
    assert eng.switches[-1][1] == "lock" and 1.0 < t_lock < 5.0
    after = ts["time_s"] > t_lock
    assert (ts.loc[after, "slip_speed_m_s"] == 0.0).all()
    assert (ts.loc[after, "engine_speed_rpm"] == ts.loc[after, "disc_speed_rpm"]).all()
    assert (ts.loc[after, "stuck"] == 1).all() and (ts.loc[~after, "stuck"] == 0).all()
    # located by root finding, not rounded to the 1 ms output grid
    assert abs(t_lock * 1e3 - round(t_lock * 1e3)) > 1e-9
    assert (ts.loc[~after, "slip_speed_m_s"].to_numpy()[-50:] > 0.0).all()


def test_fast_solver_breaks_away_when_the_pedal_is_pressed_again(vehicle):
    """Stuck -> slipping when the needed torque exceeds the capacity, in both solvers alike."""
    re_press = DriverProfile(shape="table", throttle=0.18, throttle_ramp_s=0.5,
                             table_time_s=(0.0, 1.5, 2.5, 2.7, 4.0),
                             table_travel=(1.0, 0.0, 0.0, 0.46, 0.46))
    curve = FrictionCurve.linear(0.43, 0.0)
    runs = {s: simulate(vehicle, curve, re_press, SimulationSettings(duration_s=4.0, solver=s))
            for s in ("reference", "fast")}
    kinds = {s: [kind for _, kind in eng.switches] for s, eng in runs.items()}
    assert "break" in kinds["fast"] and kinds["fast"] == kinds["reference"]
    for (t_f, _), (t_r, _) in zip(runs["fast"].switches, runs["reference"].switches):
        assert t_f == pytest.approx(t_r, abs=LOCKUP_S)
    assert abs(runs["fast"].energy_j["relative_residual"]) < ENERGY_REL
