"""The compiled Radau's grouped Jacobian equals the column-by-column one, bit for bit.

``radau_step.jacobian`` perturbs the columns of a group together
(``radau_step.jacobian_plan`` of the model's ``driveline.jacobian_sparsity``): that is exact
only if every derivative a column can change is among its pattern rows, in the compiled
model too. One group per column with every row read is the plain forward difference; both
plans must give the same Jacobian over random states in both clutch modes, for a mu(v)
curve, a mu(v, T, p) surface (the nodes feed the clutch) and with clamp-load forcing (the
angles feed the clamp load).
"""

from __future__ import annotations

import numpy as np
import pytest

from clutch_judder.model import driveline as dv
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.solve import compiled_model as cm
from clutch_judder.solve import radau_blocks, radau_step
from clutch_judder.solve.packed import pack_model
from clutch_judder.solve.reference import STATE_SCALE
from tests.unit.test_compiled_model import (CURVE, DRIVERS, FORCED, _random_state,  # noqa: F401
                                          surface_model)

N = dv.N_STATES
DIFFERENCED = list(range(radau_blocks.N_IMPLICIT)) + list(dv.THERMAL_NODES)


def _one_column_per_group():
    pattern = np.zeros((N, N), dtype=bool)
    pattern[:, DIFFERENCED] = True
    return radau_step.jacobian_plan(pattern)


def _jacobian(plan, t, y, packed, disc):
    f0, sig = np.empty(N), np.empty(cm.N_OUTPUT_SIGNALS)
    cm.evaluate(t, y, packed, *disc, f0, sig)
    jac = np.full((N, N), np.nan)
    coupling = np.zeros((N + 1, N + 1), radau_blocks.FACTOR_INDEX)
    counts = np.zeros(5, dtype=np.int64)
    radau_step.jacobian(t, y, f0, packed, disc, STATE_SCALE, jac, counts,
                        radau_step.new_scratch(), coupling, plan)
    return jac, counts[radau_step.N_RHS_JAC]


@pytest.mark.parametrize("case", ["curve", "surface", "forced"])
def test_grouped_jacobian_equals_the_column_by_column_one(case, surface_model):
    model = {"curve": lambda: dv.build_model(load_vehicle("reference"), CURVE),
             "surface": lambda: surface_model,
             "forced": lambda: dv.build_model(load_vehicle(overrides=FORCED), CURVE)}[case]()
    pattern = dv.jacobian_sparsity(model.forcing.active, dv.reads_temperature(model))
    grouped, dense = radau_step.jacobian_plan(pattern), _one_column_per_group()
    packed = pack_model(model, DRIVERS["linear"])
    rng = np.random.default_rng(5)
    for _ in range(100):
        y, t = _random_state(model, rng), rng.uniform(0.0, 6.0)
        disc = (int(rng.integers(0, 2)), rng.uniform(-0.1, 0.1), float(rng.choice([-1.0, 1.0])))
        jac_g, calls_g = _jacobian(grouped, t, y, packed, disc)
        jac_d, calls_d = _jacobian(dense, t, y, packed, disc)
        np.testing.assert_array_equal(jac_g, jac_d)
    assert calls_d == len(DIFFERENCED) and calls_g < calls_d    # 10 groups, 15 when heated
    assert np.count_nonzero(jac_d) > 40


def test_plan_groups_share_no_row_and_cover_every_differenced_column():
    for forced in (False, True):
        for heated in (False, True):
            pattern = dv.jacobian_sparsity(forced, heated)
            groups, rows = radau_step.jacobian_plan(pattern)
            covered = []
            for g in groups:
                columns = list(g[1:1 + g[0]])
                covered += columns
                assert not (pattern[:, columns].sum(axis=1) > 1).any()
            assert sorted(covered) == [j for j in range(N) if pattern[:, j].any()]
            for j in covered:
                assert list(rows[j, 1:1 + rows[j, 0]]) == list(np.flatnonzero(pattern[:, j]))
