"""Whole take-ups on a mu(v, T, p) material (materials/organic-vtp.toml, schema 2).

- A surface that is constant in T and p runs exactly like its mu(v) curve (the same bits).
- The shipped surface at a cold and a hot interface (vehicle override
  ``thermal.initial_temperature``): the hot lining has the lower mu (it transmits less torque
  and locks later), a more negative reached gradient dmu/dv and so a lower judder-mode
  damping ratio (eq. 5); the figures are printed for the report.
- The fast solver against the reference (the oracle) on the hot surface, with the agreement
  targets of tests/validation/test_fast_solver.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from clutch_judder.materials.toml_file import load_material
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.friction_surface import FrictionSurface
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.scoring.record import score_take_up
from clutch_judder.simulation.engagement import SimulationSettings, simulate
from tests.paths import MATERIALS

NORMAL = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
COLD_C, HOT_C = 20.0, 300.0
AMPLITUDE_REL, FREQUENCY_HZ, LOCKUP_S, GROWTH_REL = 0.01, 0.05, 1e-3, 0.05


@pytest.fixture(scope="module")
def surface() -> FrictionSurface:
    return load_material(MATERIALS / "organic-vtp.toml").law()


def _run(law, temperature_c: float, solver: str = "fast"):
    vehicle = load_vehicle("reference", {"thermal.initial_temperature": temperature_c})
    eng = simulate(vehicle, law, NORMAL, SimulationSettings(solver=solver))
    return eng, score_take_up(eng)


@pytest.fixture(scope="module")
def cold_and_hot(surface):
    return _run(surface, COLD_C), _run(surface, HOT_C)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["fast", "reference"])
def test_a_surface_constant_in_t_and_p_runs_exactly_like_its_curve(solver):
    speeds, mu = (0.0, 2.0, 6.0, 12.0, 20.0), (0.44, 0.42, 0.41, 0.40, 0.39)
    curve = FrictionCurve(speeds, mu)
    flat = FrictionSurface(speeds, (20.0, 200.0, 350.0), (0.05, 1.0),
                           tuple(tuple(mu for _ in range(2)) for _ in range(3)))
    eng_curve, curve_scores = _run(curve, 140.0, solver)
    eng_flat, flat_scores = _run(flat, 140.0, solver)
    assert eng_curve.timeseries.equals(eng_flat.timeseries)
    assert eng_curve.switches == eng_flat.switches
    assert curve_scores.keys() == flat_scores.keys()
    for key, value in curve_scores.items():
        nan = isinstance(value, float) and math.isnan(value)
        assert (math.isnan(flat_scores[key]) if nan else flat_scores[key] == value), key


@pytest.mark.slow
def test_a_hot_lining_has_less_mu_a_steeper_gradient_and_less_damping(surface, cold_and_hot):
    (cold_eng, cold), (hot_eng, hot) = cold_and_hot
    pressure = 0.06
    assert surface.mu_at(5.0, HOT_C, pressure) < 0.8 * surface.mu_at(5.0, COLD_C, pressure)
    torque = [np.abs(e.timeseries["friction_torque_nm"]).where(e.timeseries["stuck"] == 0)
              for e in (cold_eng, hot_eng)]
    assert hot["lockup_time_s"] > cold["lockup_time_s"]            # less mu: slips longer
    assert hot["peak_clamp_load_n"] > cold["peak_clamp_load_n"]    # locks at a higher load
    assert torque[1].max() > 0.0 and torque[0].max() > 0.0
    assert hot["dmu_dv_s_m"] < cold["dmu_dv_s_m"] < 0.0           # the reached gradient
    assert hot["dmu_dv_min_s_m"] < cold["dmu_dv_min_s_m"] < 0.0
    assert hot["damping_ratio"] < cold["damping_ratio"]            # eq. 5: less damping
    # the mean slope's margin at the peak clamp load: negative only when hot
    mean_margin = {k: r["dmu_dv_s_m"] - r["critical_dmu_dv_s_m"] for k, r in (("cold", cold),
                                                                              ("hot", hot))}
    assert mean_margin["hot"] < 0.0 < mean_margin["cold"]
    # along the take-up (issue 18): the cold lining too is past its critical gradient, but
    # only at the low slip before lock-up, briefly; the hot one for longer and further
    assert hot["critical_margin_s_m"] < cold["critical_margin_s_m"] < 0.0
    assert hot["self_excited_s"] > cold["self_excited_s"] > 0.0
    assert cold["stability_agreement"] in ("brief", "window-short")
    for scores in (cold, hot):                                      # inside the data
        assert scores["temperature_beyond_data_c"] == 0.0 == scores["pressure_beyond_data_mpa"]
    print(f"\norganic-vtp, normal driver: cold {COLD_C:g} C / hot {HOT_C:g} C: "
          + "; ".join(f"{k} {cold[k]:.4g} / {hot[k]:.4g}" for k in (
              "amplitude_m_s2", "peak_amplitude_m_s2", "dmu_dv_s_m", "dmu_dv_min_s_m",
              "damping_ratio", "critical_margin_s_m", "lockup_time_s")))


@pytest.mark.slow
def test_beyond_the_measured_temperatures_the_run_is_flagged(surface):
    eng, scores = _run(surface, 420.0)
    # the data end at 350 C; the run starts 70 K beyond and heats further while it slips
    t_max = surface.valid_range.temperature_c[1]
    assert scores["temperature_beyond_data_c"] > 70.0
    assert scores["temperature_beyond_data_c"] <= scores["interface_temperature_max_c"] - t_max + 1e-9
    assert scores["pressure_beyond_data_mpa"] == 0.0


@pytest.mark.slow
def test_fast_solver_agrees_with_the_reference_on_the_hot_surface(surface, cold_and_hot):
    fast_eng, fast = cold_and_hot[1]
    ref_eng, ref = _run(surface, HOT_C, "reference")
    assert ref["amplitude_m_s2"] > 0.0 and math.isfinite(ref["lockup_time_s"])
    assert fast["amplitude_m_s2"] == pytest.approx(ref["amplitude_m_s2"], rel=AMPLITUDE_REL)
    assert fast["dominant_frequency_hz"] == pytest.approx(ref["dominant_frequency_hz"],
                                                          abs=FREQUENCY_HZ)
    assert fast["lockup_time_s"] == pytest.approx(ref["lockup_time_s"], abs=LOCKUP_S)
    assert fast["growth_rate_1_s"] == pytest.approx(ref["growth_rate_1_s"], rel=GROWTH_REL)
    assert fast["verdict"] == ref["verdict"]
    assert [kind for _, kind in fast_eng.switches] == [kind for _, kind in ref_eng.switches]
    for column in ("clamp_load_n", "slip_speed_m_s", "vehicle_accel_m_s2"):
        scale = np.abs(ref_eng.timeseries[column]).max()
        assert np.abs(fast_eng.timeseries[column] - ref_eng.timeseries[column]).max() \
            < 1e-3 * scale


@pytest.mark.slow
def test_a_cold_start_at_the_lowest_measured_temperature_is_not_flagged():
    """The shipped study's cold series starts at organic-vtp's lowest measured 20 C; in its
    sample s0016 the interface dips ~3e-8 K below the start at the take-up's onset (the
    solver's tolerance), which flagged it as an extrapolation before the floor."""
    from clutch_judder.campaign.expand import load_campaign
    from clutch_judder.run.pipeline import execute_run
    from tests.paths import CAMPAIGNS

    campaign = load_campaign(CAMPAIGNS / "robustness.toml")
    spec = next(r for r in campaign.runs if r.run_id == "organic-vtp__hill-series__cold__s0016")
    assert spec.material.law().valid_range.temperature_c[0] == 20.0
    record, timeseries = execute_run(spec)        # its first launch
    assert record["status"] == "ok" and record["temperature_beyond_data_c"] == 0.0
    assert record["interface_temperature_max_c"] > 21.0                    # it did heat
