"""A pedal held where the axial chain gives a chosen clamp load: the steady-slip validations
(eq. 5 friction damping, the runout forced response) hold the clamp load constant with it."""

from __future__ import annotations

from scipy.optimize import brentq

from clutch_judder.model.driver import DriverProfile


def held_pedal_for_clamp(model, clamp_n: float) -> DriverProfile:
    """A table driver holding the pedal, for ever, at the travel whose static chain state
    gives ``clamp_n`` [N] of clamp load (found by Brent's method to 1e-12 of travel)."""
    chain = model.chain

    def clamp_at(travel):
        _, x_p, _ = chain.static_state(travel * chain.stroke_m)
        return chain.clamp_load(x_p, 0.0) - clamp_n

    travel = brentq(clamp_at, 0.0, 0.5, xtol=1e-12)
    return DriverProfile(shape="table", table_time_s=(0.0, 1e3), table_travel=(travel, travel))
