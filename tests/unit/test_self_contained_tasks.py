"""Issue 9: a run spec carries everything a remote worker needs; the ``[execution]`` setting.

A worker on another machine has none of the campaign's files: the spec must hold the
vehicle's text (not only its path), and running it must read no file at all.
"""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import pandas as pd
import pytest

from clutch_judder.campaign.expand import load_campaign
from clutch_judder.errors import InputError
from clutch_judder.model.vehicle import load_vehicle, load_vehicle_text, reference_vehicle_path
from clutch_judder.run.executor import DEFAULT_RUN_TIMEOUT_S
from clutch_judder.run.pipeline import execute_run

REPO = Path(__file__).resolve().parents[2]
QUICK = REPO / "tests" / "data" / "quick.toml"


def _campaign_copy(tmp_path: Path, extra: str = "", vehicle: str = "reference") -> Path:
    """quick.toml in ``tmp_path`` with its database made absolute, a vehicle and ``extra``."""
    text = QUICK.read_text(encoding="utf-8")
    text = text.replace('database = "../../materials"', f'database = "{REPO / "materials"}"')
    text = text.replace('file = "reference"', f'file = "{vehicle}"')
    path = tmp_path / "quick.toml"
    path.write_text(text + extra, encoding="utf-8")
    return path


def test_the_vehicle_from_its_text_equals_the_vehicle_from_its_file():
    text = reference_vehicle_path().read_text(encoding="utf-8")
    overrides = {"actuation.clamp_load_nominal_n": 4250.0, "driveline.gear_ratio": 3.89}
    from_file, from_text = load_vehicle("reference", overrides), load_vehicle_text(
        text, "reference", overrides)
    assert from_text.parameters == from_file.parameters and from_text.sources == from_file.sources
    assert (from_text.sha256, from_text.path, from_text.name) == (
        from_file.sha256, from_file.path, from_file.name)


def test_a_fault_in_vehicle_text_names_the_source_and_the_field():
    text = reference_vehicle_path().read_text(encoding="utf-8")
    with pytest.raises(InputError) as caught:
        load_vehicle_text(text, "/elsewhere/truck.toml", {"driveline.gear_ratoi": 3.0})
    assert str(caught.value).startswith("/elsewhere/truck.toml: overrides.driveline.gear_ratoi")
    with pytest.raises(InputError, match="^/elsewhere/truck.toml:1: "):
        load_vehicle_text("schema = [", "/elsewhere/truck.toml")


def test_a_run_spec_carries_the_vehicle_text_and_runs_without_any_file(tmp_path):
    """The campaign's own vehicle file is deleted before the run: the spec still runs, to
    the same bits as with the file in place."""
    vehicle = tmp_path / "truck.toml"
    shutil.copyfile(reference_vehicle_path(), vehicle)
    campaign = load_campaign(_campaign_copy(tmp_path, vehicle="truck.toml"))
    spec = campaign.runs[0]
    assert spec.vehicle_source == str(vehicle) and spec.vehicle_text == vehicle.read_text()
    record_with_file, series_with_file = execute_run(spec)
    vehicle.unlink()
    shipped = pickle.loads(pickle.dumps(spec))  # what a worker receives
    record, series = execute_run(shipped)
    assert record["status"] == "ok", record["error"]
    del record["wall_time_s"], record_with_file["wall_time_s"]
    assert record == record_with_file
    pd.testing.assert_frame_equal(series, series_with_file, check_exact=True)


def test_the_run_wall_time_limit_defaults_and_can_be_set(tmp_path):
    assert load_campaign(_campaign_copy(tmp_path)).execution.run_timeout_s == \
        DEFAULT_RUN_TIMEOUT_S
    limited = load_campaign(_campaign_copy(tmp_path, "\n[execution]\nrun_timeout_s = 12.5\n"))
    assert limited.execution.run_timeout_s == 12.5


@pytest.mark.parametrize("table, reason", [
    ("run_timeout_s = 0", "must be positive"),
    ("run_timeout_s = -3.0", "must be positive"),
    ("run_timeout_s = 'long'", "number"),
    ("run_timeout_s = inf", "finite"),
    ("run_timout_s = 10.0", "unknown key 'run_timout_s'; did you mean 'run_timeout_s'?"),
])
def test_a_bad_wall_time_limit_is_one_input_error(tmp_path, table, reason):
    path = _campaign_copy(tmp_path, f"\n[execution]\n{table}\n")
    with pytest.raises(InputError) as caught:
        load_campaign(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:") and "execution.run_t" in message
    assert reason in message and "\n" not in message
