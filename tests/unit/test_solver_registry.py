"""Solvers by name (issue 17): the registry ``simulate`` dispatches on, and an unknown name is
an error everywhere a name enters (settings, simulate, prepare_solver, campaign, CLI)."""

from __future__ import annotations


import pytest

from clutch_judder import settings
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.settings import SimulationSettings
from clutch_judder.simulation import engagement
from clutch_judder.simulation.engagement import SOLVERS_BY_NAME, Solver, prepare_solver, simulate

SHORT = DriverProfile(pedal_release_s=0.2, throttle=0.3, throttle_ramp_s=0.1)


def _unchecked(solver) -> SimulationSettings:
    """Settings naming ``solver`` past ``SimulationSettings``' own check (as a caller that
    builds them some other way would): what ``simulate`` itself must refuse."""
    s = SimulationSettings(duration_s=0.3, solver="reference")
    object.__setattr__(s, "solver", solver)
    return s


def test_the_loaders_list_names_the_registered_solvers():
    # settings.SOLVERS lets a campaign or an option be checked without importing a solver
    assert settings.SOLVERS == tuple(SOLVERS_BY_NAME)


@pytest.mark.parametrize("name", ["Fast", "radau", "", None])
def test_an_unknown_solver_is_an_error_that_names_the_known_ones(vehicle, name):
    with pytest.raises(ValueError, match=r"unknown solver .*; expected one of fast, reference"):
        simulate(vehicle, FrictionCurve.linear(0.43, 0.0), SHORT, _unchecked(name))
    with pytest.raises(ValueError, match="unknown solver"):
        prepare_solver(name)
    with pytest.raises(ValueError, match="unknown solver"):
        SimulationSettings(solver=name)


def test_simulate_runs_the_solver_its_settings_name(vehicle):
    # A toy solver registered by name is the one that runs (here: the reference, counted).
    calls = []
    reference = SOLVERS_BY_NAME["reference"]

    def toy(*args):
        calls.append(args[0].solver)
        return reference.integrate(*args)

    engagement.register_solver("toy", Solver(toy, lambda: 0.25))
    try:
        assert settings.SOLVERS == ("fast", "reference", "toy")   # the loaders accept it
        toy_settings = SimulationSettings(duration_s=0.3, solver="toy")
        eng = simulate(vehicle, FrictionCurve.linear(0.43, 0.0), SHORT, toy_settings)
        assert calls == ["toy"] and eng.solver_stats.n_steps > 0
        assert prepare_solver("toy") == 0.25
        with pytest.raises(ValueError, match="already registered"):
            engagement.register_solver("toy", Solver(toy, lambda: 0.0))
    finally:
        engagement.unregister_solver("toy")
    assert settings.SOLVERS == ("fast", "reference") and "toy" not in SOLVERS_BY_NAME
    with pytest.raises(ValueError, match="unknown solver"):
        SimulationSettings(solver="toy")
    assert engagement.solver_named("reference") is reference
