"""The output grid ends on the simulated duration, and both solvers fill its last sample.

Found in issue 18's work: a 3.3 s take-up at 500 Hz put the last output time an ulp past the
end (np.arange), the fast solver never wrote that sample, and its stick flag held junk.
"""

from __future__ import annotations

import numpy as np
import pytest

from clutch_judder.materials.toml_file import load_material
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.simulation.engagement import SimulationSettings, output_times, simulate
from tests.paths import MATERIALS


@pytest.mark.parametrize("duration_s, rate_hz", [(3.3, 500.0), (3.3, 1000.0), (6.0, 1000.0),
                                                  (0.7, 300.0)])
def test_the_grid_is_uniform_and_ends_on_the_duration(duration_s, rate_hz):
    t = output_times(duration_s, rate_hz)
    assert t[0] == 0.0 and t[-1] == duration_s
    assert len(t) == round(duration_s * rate_hz) + 1
    assert np.allclose(np.diff(t), 1.0 / rate_hz, rtol=1e-12, atol=0.0)


@pytest.mark.slow
def test_both_solvers_fill_the_last_sample_of_an_awkward_duration():
    vehicle = load_vehicle("reference")
    curve = load_material(MATERIALS / "paper-mu043-n008.toml").curve()
    driver = DriverProfile(shape="linear", pedal_release_s=2.0)
    runs = {solver: simulate(vehicle, curve, driver,
                             SimulationSettings(duration_s=3.3, output_rate_hz=500.0,
                                                solver=solver))
            for solver in ("fast", "reference")}
    for eng in runs.values():
        sig = eng.signals
        assert sig["time_s"][-1] == 3.3
        assert set(np.unique(sig["stuck"]).tolist()) <= {0, 1}
        assert all(np.isfinite(v[-1]) for v in sig.values() if v.dtype.kind == "f")
    fast, ref = runs["fast"].signals, runs["reference"].signals
    assert fast["engine_speed_rpm"][-1] == pytest.approx(ref["engine_speed_rpm"][-1], rel=1e-3)
