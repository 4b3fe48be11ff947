"""Issue 21 B end to end: a damaged archive is reported and repaired, not trusted or fatal.

Each test copies the session's reference archive of quick.toml (three runs, every history
kept), damages one file and drives ``report`` and ``run --resume`` through the CLI: the
report is written with a note naming the damage; the resume says what it redoes or
rebuilds and ends with an archive bit-identical (but wall time) to the reference.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import tomli_w

from clutch_judder.archive.files import run_file, timeseries_file
from clutch_judder.archive.schema import MATERIALS_NAME, PLAN_NAME, RESULTS_NAME
from tests.integration.cli_support import QUICK, QUICK_RUN_IDS, assert_same_archive, invoke
from tests.paths import MATERIALS

DAMAGED = QUICK_RUN_IDS[0]


def _copy(reference: Path, tmp_path: Path) -> Path:
    target = tmp_path / "archive"
    shutil.copytree(reference, target)
    (target / "report.html").unlink(missing_ok=True)
    return target


def _notes(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("note: ")]


def _flip_64_bytes(path: Path) -> None:
    data = bytearray(path.read_bytes())
    for i in range(64):
        data[len(data) // 2 + i] ^= 0xFF
    path.write_bytes(bytes(data))


def _resume(directory: Path):
    return invoke("run", QUICK, "--resume", directory, "--jobs", "1")


def _simulated(stderr: str) -> int:
    """How many runs a resume simulated (its progress lines ``[k/n] ...``)."""
    return sum(line.startswith("[") for line in stderr.splitlines())


@pytest.mark.parametrize("damage", ["bit-flips", "garbage"])
def test_a_damaged_time_series_file_is_reported_and_simulated_again(reference_archive,
                                                                   tmp_path, damage):
    directory = _copy(reference_archive, tmp_path)
    path = timeseries_file(directory, DAMAGED)
    _flip_64_bytes(path) if damage == "bit-flips" else path.write_bytes(b"\x01junk" * 600)
    report = invoke("report", directory)
    assert report.exit_code == 0, report.stderr
    [note] = _notes(report.stderr)
    assert DAMAGED in note and "damaged: its SHA-256" in note
    html = (directory / "report.html").read_text(encoding="utf-8")
    assert "Time histories not shown" in html
    resumed = _resume(directory)
    assert resumed.exit_code == 0, resumed.stderr
    assert any("simulated again" in n for n in _notes(resumed.stderr))
    assert _simulated(resumed.stderr) == 1
    assert_same_archive(directory, reference_archive)
    assert path.read_bytes() == timeseries_file(reference_archive, DAMAGED).read_bytes()
    assert _notes(invoke("report", directory).stderr) == []


@pytest.mark.parametrize("damage", ["deleted", "garbled"])
def test_a_lost_plan_of_an_interrupted_archive_is_rebuilt_from_the_campaign(
        reference_archive, tmp_path, damage):
    directory = _copy(reference_archive, tmp_path)
    plan = directory / PLAN_NAME
    plan.unlink() if damage == "deleted" else plan.write_text('{"planned_run')
    run_file(directory, DAMAGED, "result").unlink()  # interrupted: one run to go
    (directory / RESULTS_NAME).unlink()
    report = invoke("report", directory)  # the committed runs are all shown
    assert report.exit_code == 0, report.stderr
    assert len(_notes(report.stderr)) >= 1
    resumed = _resume(directory)
    assert resumed.exit_code == 0, resumed.stderr
    assert any("rebuilt from the campaign file (3 planned runs)" in n
               for n in _notes(resumed.stderr))
    assert _simulated(resumed.stderr) == 1  # the two committed runs are kept
    assert_same_archive(directory, reference_archive)


@pytest.mark.parametrize("name", [MATERIALS_NAME, RESULTS_NAME])
def test_a_garbage_derived_file_does_not_block_report_or_resume(reference_archive, tmp_path,
                                                                name):
    directory = _copy(reference_archive, tmp_path)
    (directory / name).write_bytes(b"garbage" * 100)
    report = invoke("report", directory)
    assert report.exit_code == 0, report.stderr
    [note] = _notes(report.stderr)
    assert name in note
    resumed = _resume(directory)
    assert resumed.exit_code == 0, resumed.stderr
    assert _simulated(resumed.stderr) == 0
    assert_same_archive(directory, reference_archive)
    assert (directory / MATERIALS_NAME).read_bytes() == \
        (reference_archive / MATERIALS_NAME).read_bytes()


def _long_id_campaign(tmp_path: Path) -> Path:
    """A campaign whose run ids are 201 characters: a 64-character material id, driver and
    variant name, and a two-launch series (``__L01``)."""
    database = tmp_path / "db"
    database.mkdir()
    material_id = "m" * 64
    text = (MATERIALS / "paper-mu043-flat.toml").read_text(encoding="utf-8")
    (database / f"{material_id}.toml").write_text(
        text.replace('id = "paper-mu043-flat"', f'id = "{material_id}"'), encoding="utf-8")
    driver, variant = "d" * 64, "v" * 64
    doc = {"campaign": {"name": "long-ids"}, "vehicle": {"file": "reference"},
           "materials": {"database": str(database)},
           "drivers": {driver: {"shape": "linear", "pedal_release_s": 1.0, "launches": 2,
                                "rest_s": 10.0}},
           "variants": {variant: {}},
           "matrix": [{"materials": [material_id], "drivers": [driver]}],
           "simulation": {"duration_s": 1.2, "output_rate_hz": 500.0}}
    path = tmp_path / "long.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


def test_a_run_id_over_200_characters_is_refused_by_dry_run_and_run_creates_nothing(tmp_path):
    campaign = _long_id_campaign(tmp_path)
    for args in (("--dry-run",), ("--out", tmp_path / "out")):
        result = invoke("run", campaign, *args)
        assert result.exit_code == 2, result.output
        [line] = [x for x in result.stderr.splitlines() if x.strip()]
        assert line.startswith(f"error: {campaign}:") and "201 characters" in line, line
        assert "drivers." in line
    assert not (tmp_path / "out").exists()
