"""The reference solver: its default tolerance is adequate, and its Jacobian sees every coupling.

Nothing here is timed (speed is measured by bench/bench_engagement.py). The tolerance test
runs each engagement at the default tolerance and at rtol 1e-9 and asks that the headline
scores agree within what a judder assessment can resolve; the measured disagreement is far
smaller (bench/README.md: ~5e-7 relative in amplitude, < 1e-5 ms in the lock-up instant).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from clutch_judder.campaign.spec import RunSpec
from clutch_judder.materials.toml_file import load_material
from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import read_vehicle_text
from clutch_judder.run.pipeline import score_engagement
from clutch_judder.settings import ScoringSettings, Thresholds
from clutch_judder.simulation.engagement import SimulationSettings, initial_state, simulate
from clutch_judder.solve.reference import (JAC_REL_STEP, STATE_SCALE, GroupedJacobian,
                                           column_groups, integrate)

MATERIALS_DIR = Path(__file__).resolve().parents[2] / "materials"
NORMAL = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
DEFAULT = SimulationSettings(solver="reference")   # this file checks the reference solver
TIGHT = replace(DEFAULT, rtol=1e-9, atol=1e-10)

# What the default tolerance must resolve: 1 % of the judder amplitude (the thresholds are
# set to ~0.1 m/s^2 steps), 0.01 Hz of the judder frequency (a tenth of the spread of the
# paper's sweep), 1 ms of the lock-up instant (the output grid).
AMPLITUDE_REL = 0.01
FREQUENCY_HZ = 0.01
LOCKUP_S = 1e-3
ENERGY_REL = 1e-6


def _scores(vehicle, material_id: str, settings: SimulationSettings) -> dict:
    material = load_material(MATERIALS_DIR / f"{material_id}.toml")
    curve = material.curve()
    eng = simulate(vehicle, curve, NORMAL, settings)
    spec = RunSpec(run_id=f"accuracy__{material_id}", campaign="accuracy", material=material,
                   driver=NORMAL, variant="base", vehicle_source="reference",
                   vehicle_text=read_vehicle_text("reference"), vehicle_overrides=(), simulation=settings, scoring=ScoringSettings(),
                   thresholds=Thresholds())
    scores = score_engagement(eng, spec)
    scores["lockup_event_s"] = eng.final_lock_s
    scores["relative_residual"] = eng.energy_j["relative_residual"]
    return scores


@pytest.mark.parametrize("material_id", ["paper-mu043-flat", "paper-mu043-n008"])
def test_default_tolerance_agrees_with_a_tight_one(vehicle, material_id):
    """Flat and negative-gradient linings: default-tolerance scores = rtol 1e-9 scores."""
    default = _scores(vehicle, material_id, DEFAULT)
    tight = _scores(vehicle, material_id, TIGHT)
    assert tight["amplitude_m_s2"] > 0.0 and math.isfinite(tight["lockup_time_s"])
    assert default["amplitude_m_s2"] == pytest.approx(tight["amplitude_m_s2"], rel=AMPLITUDE_REL)
    assert default["dominant_frequency_hz"] == pytest.approx(tight["dominant_frequency_hz"],
                                                             abs=FREQUENCY_HZ)
    assert default["lockup_time_s"] == pytest.approx(tight["lockup_time_s"], abs=LOCKUP_S)
    assert default["lockup_event_s"] == pytest.approx(tight["lockup_event_s"], abs=LOCKUP_S)
    assert abs(default["relative_residual"]) < ENERGY_REL


@pytest.fixture(scope="module")
def sampled_states(vehicle):
    """States across a stick-slip take-up (free, touching, clamped, stuck) at a loose tolerance."""
    curve = load_material(MATERIALS_DIR / "paper-mu043-n016.toml").curve()
    model = dv.build_model(vehicle, curve)
    t_out = np.linspace(0.0, DEFAULT.duration_s, 61)
    traj = integrate(model, NORMAL, initial_state(model, NORMAL), DEFAULT.duration_s, t_out,
                     1e-5, 1e-6)
    return model, traj


def _probe(model, t, y, mode, direction):
    """Columns j whose perturbation changes each derivative (bool matrix), by differencing."""
    offset = y[dv.TH + 1] - y[dv.TH]
    f0 = dv.rhs(t, y, model, NORMAL, mode, offset, direction)
    seen = np.zeros((dv.N_STATES, dv.N_STATES), dtype=bool)
    for j in range(dv.N_STATES):
        y_j = y.copy()
        y_j[j] += 1e-6 * max(abs(y[j]), STATE_SCALE[j])
        seen[:, j] = dv.rhs(t, y_j, model, NORMAL, mode, offset, direction) != f0
    return seen


def test_jacobian_sparsity_covers_every_dependence(sampled_states):
    """No state influences a derivative the pattern says it cannot (both modes, signs)."""
    model, traj = sampled_states
    pattern = dv.jacobian_sparsity()
    rng = np.random.default_rng(1)
    seen = np.zeros_like(pattern)
    for k in range(0, len(traj.t), 3):
        y = traj.y[k] * (1.0 + 0.01 * rng.standard_normal(dv.N_STATES))
        for mode in (dv.SLIP, dv.STUCK):
            for direction in (1.0, -1.0):
                seen |= _probe(model, float(traj.t[k]), y, mode, direction)
    missing = np.argwhere(seen & ~pattern)
    assert missing.size == 0, f"(row, column) couplings missing from the pattern: {missing}"
    assert not pattern[:, list(dv.INTEGRALS)].any()        # energy integrals feed nothing
    # the thermal nodes feed only themselves and the heat lost to ambient (no mu(T) yet)
    assert not pattern[:dv.N_CORE, list(dv.THERMAL_NODES)].any()
    back = dv.TEMP + dv.CONVECTED[0]
    assert seen[dv.FACE_FW, dv.W] and seen[dv.E_AMB, back] and seen[dv.FACE_FW, dv.FACE_FW + 1]
    assert seen[dv.VP, dv.W] and seen[dv.W, dv.XP]        # the probe does see couplings


def test_column_groups_share_no_row():
    pattern = dv.jacobian_sparsity()
    groups = column_groups(pattern)
    # the vehicle's angle is its position: since the tyres' tread deflection is a state of
    # its own (model/tyre.py) it feeds nothing, like the integrals
    feeding = [j for j in range(dv.E_ENG) if j != dv.TH + 6]
    assert (groups[list(dv.INTEGRALS) + [dv.TH + 6]] == -1).all() and (groups[feeding] >= 0).all()
    assert (groups[list(dv.THERMAL_NODES)] >= 0).all()
    for g in range(groups.max() + 1):
        assert (pattern[:, groups == g].sum(axis=1) <= 1).all()
    assert groups.max() + 1 < dv.N_STATES // 2


def test_grouped_jacobian_equals_column_by_column_differences(sampled_states):
    """Differencing a group of columns at once gives each column's own forward difference."""
    model, traj = sampled_states
    k = int(np.searchsorted(traj.t, 3.0))          # slipping, plate clamped
    t, y = float(traj.t[k]), traj.y[k]
    assert traj.mode[k] == dv.SLIP and y[dv.XP] < 0.0
    for mode in (dv.SLIP, dv.STUCK):
        offset = y[dv.TH + 1] - y[dv.TH]

        def fun(tt, yy):
            return dv.rhs(tt, yy, model, NORMAL, mode, offset, 1.0)

        grouped = GroupedJacobian(fun, dv.jacobian_sparsity(), STATE_SCALE)
        jac = grouped(t, y)
        assert grouped.n_calls == grouped.n_groups + 1
        f0 = fun(t, y)
        plain = np.empty_like(jac)
        for j in range(dv.N_STATES):
            y_j = y.copy()
            y_j[j] += JAC_REL_STEP * max(abs(y[j]), STATE_SCALE[j])
            plain[:, j] = (fun(t, y_j) - f0) / (y_j[j] - y[j])
        row_scale = np.abs(plain).max(axis=1, keepdims=True)
        assert np.all(np.abs(jac - plain) <= 1e-9 * row_scale)
        assert np.count_nonzero(jac) > 2 * dv.N_DOF
