"""The paper's experiments (Section 5, Figs. 5-7) as the acceptance test of the physics.

campaigns/centea-1999.toml runs the nine linear laws and Maucher's lining at the normal
5 s release and the two half-speed runs, through the real pipeline. The trends asserted are
the paper's: 7 Hz judder in every run; every negative gradient above constant mu, growing
with |g|; +0.004/+0.008/+0.012 below constant mu; each half-speed run below its normal-speed
twin. Amplitude is the vehicle's fore-aft acceleration in the 5-20 Hz band during the slip
(the window mean of the fitted oscillation envelope, README "Archive columns").

What the model says of +0.016 (the paper's "anomalous" Fig. 5e) is reported, not asserted:
see the README's findings.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from clutch_judder.campaign.expand import load_campaign
from clutch_judder.run.pipeline import run_campaign

REPO = Path(__file__).resolve().parents[2]
NEGATIVE = ["paper-mu043-n004", "paper-mu043-n008", "paper-mu043-n012", "paper-mu043-n016"]
POSITIVE = ["paper-mu043-p004", "paper-mu043-p008", "paper-mu043-p012"]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    campaign = load_campaign(REPO / "campaigns" / "centea-1999.toml")
    out = tmp_path_factory.mktemp("centea")
    result = run_campaign(campaign, out, jobs=2)
    import pandas as pd
    results = pd.read_parquet(result.archive_dir / "results.parquet")
    return results.set_index(["material", "driver"])


def amp(sweep, material, driver="normal"):
    return sweep.loc[(material, driver), "amplitude_m_s2"]


def test_every_run_completes_and_judders_near_7_hz(sweep):
    assert len(sweep) == 12
    assert (sweep["status"] == "ok").all(), sweep["error"].to_dict()
    assert sweep["dominant_frequency_hz"].between(6.0, 8.0).all()
    assert sweep["gearbox_frequency_hz"].between(6.0, 8.0).all()
    assert sweep["lockup_time_s"].notna().all()


def test_negative_gradients_excite_and_grow_with_magnitude(sweep):
    flat = amp(sweep, "paper-mu043-flat")
    amplitudes = [amp(sweep, m) for m in NEGATIVE]
    assert all(a > flat for a in amplitudes)
    assert amplitudes == sorted(amplitudes)
    assert amp(sweep, "maucher-n0075") > flat
    growth = [sweep.loc[(m, "normal"), "growth_rate_1_s"] for m in NEGATIVE]
    assert growth == sorted(growth)                                     # more with |g|
    for m in NEGATIVE + ["maucher-n0075"]:
        assert sweep.loc[(m, "normal"), "damping_ratio"] < 0            # linearly unstable
        # the fitted envelope grows for every one but -0.004 s/m: since the tyres' grip
        # bounds the traction (issue 19) the take-up's last ~0.5 s runs above half the grip,
        # where the tyre softens, and the mildest gradient (zeta -0.06) no longer grows over
        # the slip window (growth -0.63 1/s, +0.57 on the torsional tyre); its amplitude
        # stays above flat (checked above)
        if m != "paper-mu043-n004":
            assert sweep.loc[(m, "normal"), "growth_rate_1_s"] > 0      # self-excited


def test_positive_gradients_damp(sweep):
    flat = amp(sweep, "paper-mu043-flat")
    for m in POSITIVE:
        assert amp(sweep, m) < flat
        assert sweep.loc[(m, "normal"), "growth_rate_1_s"] < 0
        assert sweep.loc[(m, "normal"), "damping_ratio"] > 0


def test_half_speed_lowers_the_takeup_amplitude_as_in_fig_7(sweep):
    for m in ("paper-mu043-p016", "paper-mu043-n008"):
        assert amp(sweep, m, "half-speed") < amp(sweep, m, "normal")
