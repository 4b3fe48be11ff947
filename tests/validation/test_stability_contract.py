"""The consistency contract of issue 18, on simulations: the linear stability figure a run
reports (``damping_ratio`` at the take-up's least stable instant) never contradicts the
envelope growth of the simulation it comes from.

For unforced runs: an envelope growing faster than ``CONTRACT_GROWTH_1_S`` is never reported
with a positive ``damping_ratio``, and where the two answers legitimately differ the run
says so (``stability_agreement`` is never ``disagree``). Checked on one run of every
material x driver of every shipped campaign (forcing switched off, the launch series' first
take-up, the fast solver) and on synthetic linings whose local and mean slopes differ in
sign.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from clutch_judder.campaign.expand import load_campaign
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.vehicle import load_vehicle_text
from clutch_judder.run.pipeline import execute_task
from clutch_judder.scoring import stability as st
from clutch_judder.scoring.record import score_take_up
from clutch_judder.simulation.engagement import simulate

CAMPAIGNS = sorted((Path(__file__).resolve().parents[2] / "campaigns").glob("*.toml"))
# every forcing source off: the contract is about the mode, not the forcing
UNFORCED = (("forcing.runout_tir", 0.0), ("forcing.engine_order_tir", [0.0, 0.0]))


def _one_spec_per_material_and_driver(path: Path) -> list:
    seen, specs = set(), []
    for spec in load_campaign(path).runs:
        key = (spec.material.id, spec.run_id.split("__")[1])
        if key not in seen:
            seen.add(key)
            overrides = tuple(o for o in spec.vehicle_overrides if not o[0].startswith(
                "forcing.")) + UNFORCED
            specs.append(dataclasses.replace(spec, vehicle_overrides=overrides,
                                             series=dataclasses.replace(spec.series,
                                                                        launches=1)))
    return specs


def _assert_contract(record: dict) -> None:
    where = f"{record['run_id']}: {record['stability_explanation']}"
    growth, zeta = record["growth_rate_1_s"], record["damping_ratio"]
    assert record["status"] == "ok", where
    if growth > st.CONTRACT_GROWTH_1_S:
        assert zeta < 0.0, where
    assert record["stability_agreement"] in (st.AGREE, st.BRIEF, st.PARTIAL,
                                             st.WINDOW_SHORT), where
    # the evidence the self-excited label reads is consistent with the damping ratio
    assert (record["self_excited_s"] > 0.0) == (zeta < 0.0), where
    assert (record["critical_margin_s_m"] < 0.0) == (zeta < 0.0), where


@pytest.mark.slow
@pytest.mark.parametrize("path", CAMPAIGNS, ids=lambda p: p.stem)
def test_contract_on_every_shipped_campaigns_materials_and_drivers(path):
    specs = _one_spec_per_material_and_driver(path)
    assert specs
    for spec in specs:
        (record, _), = execute_task(spec)
        _assert_contract(record)


# A lining that rises on average over the take-up's 0-17 m/s (+0.007 s/m) but falls by
# 0.006 s/m between 2 and 12 m/s, where the slip spends its time (issue 18).
DIP = FrictionCurve((0.0, 2.0, 12.0, 17.0), (0.30, 0.40, 0.34, 0.419))
# The reverse: falls on average (a steep drop at the highest slip, where the clamp load is
# still small) but rises over the rest of the take-up.
DROP_AT_LOW_LOAD = FrictionCurve((0.0, 14.0, 16.0, 19.0), (0.40, 0.456, 0.40, 0.30))


def _score(curve: FrictionCurve, campaign: str, run_id: str) -> dict:
    path = Path(__file__).resolve().parents[2] / "campaigns" / f"{campaign}.toml"
    spec, = (s for s in load_campaign(path).runs if s.run_id == run_id)
    vehicle = load_vehicle_text(spec.vehicle_text, spec.vehicle_source,
                                dict(spec.vehicle_overrides))
    eng = simulate(vehicle, curve, spec.driver, spec.simulation)
    return {"run_id": run_id, "status": "ok",
            **score_take_up(eng, spec.scoring, spec.thresholds)}


def test_the_dip_lining_is_shown_self_excited_where_its_mean_slope_says_damped():
    assert DIP.mean_gradient(0.0, 17.0) == pytest.approx(0.007, abs=2e-4)
    assert DIP.mean_gradient(2.0, 12.0) == pytest.approx(-0.006)
    # the slow release spends long in the dip: the simulated envelope grows
    r = _score(DIP, "signoff", "paper-mu043-flat__slow__clamp-085")
    assert r["dmu_dv_s_m"] > 0.0 and r["mean_slope_damping_ratio"] > 0.1   # what was reported
    assert r["growth_rate_1_s"] > st.CONTRACT_GROWTH_1_S                  # what the run shows
    assert r["damping_ratio"] < 0.0 and r["verdict"] == "fail"             # now: fails
    assert 2.0 <= r["least_stable_slip_speed_m_s"] <= 12.0
    assert r["least_stable_dmu_dv_s_m"] < r["least_stable_critical_dmu_dv_s_m"] < 0.0
    assert r["critical_margin_s_m"] <= r["least_stable_dmu_dv_s_m"] - r[
        "least_stable_critical_dmu_dv_s_m"] < 0.0
    assert r["self_excited_s"] > 0.2 and r["linear_buildup_np"] >= st.MIN_BUILDUP_NP
    assert r["stability_agreement"] == st.AGREE
    assert r["stability_explanation"].startswith(f"grows at +{r['growth_rate_1_s']:.1f} 1/s "
                                                 "between ")
    _assert_contract(r)


def test_the_dip_lining_on_a_normal_release_builds_up_only_part_of_the_window():
    r = _score(DIP, "centea-1999", "paper-mu043-flat__normal__base")
    assert r["mean_slope_damping_ratio"] > 0.1 and r["damping_ratio"] < 0.0
    assert r["verdict"] == "fail"
    _assert_contract(r)     # decays over the window: the run says 'partial', not 'agree'
    if r["growth_rate_1_s"] <= 0.0:
        assert r["stability_agreement"] in (st.PARTIAL, st.BRIEF)


def test_a_falling_mean_slope_with_a_rising_working_range_keeps_the_contract():
    assert DROP_AT_LOW_LOAD.mean_gradient(0.0, 19.0) < 0.0
    r = _score(DROP_AT_LOW_LOAD, "centea-1999", "paper-mu043-flat__normal__base")
    assert r["dmu_dv_s_m"] < 0.0
    _assert_contract(r)
    if not math.isnan(r["damping_ratio"]) and r["damping_ratio"] >= 0.0:
        assert r["growth_rate_1_s"] <= st.CONTRACT_GROWTH_1_S
