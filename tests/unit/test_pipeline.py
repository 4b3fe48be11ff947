"""The pipeline joins the stages: provenance written with an archive, nothing rendered."""

from __future__ import annotations

import inspect
from clutch_judder import archive
from clutch_judder.campaigns import load_campaign
from clutch_judder.pipeline import campaign_provenance, run_campaign
from tests.paths import MATERIALS, QUICK


def test_provenance_stores_the_band_the_runs_are_scored_in(tmp_path):
    text = QUICK.read_text(encoding="utf-8").replace("band_hz = [5.0, 20.0]",
                                                     "band_hz = [4.0, 16.0]")
    (tmp_path / "quick.toml").write_text(text.replace("../../materials",
                                                      str(MATERIALS)))
    campaign = load_campaign(tmp_path / "quick.toml")
    provenance = campaign_provenance(campaign)
    assert provenance[archive.BAND_KEY] == [4.0, 16.0]
    stored_only = {**provenance, "campaign_toml": ""}
    assert archive.scoring_band_hz(stored_only) == (4.0, 16.0)


def test_run_campaign_does_not_render():
    assert "render" not in inspect.signature(run_campaign).parameters
