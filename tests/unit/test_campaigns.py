"""Campaign files: validation rules, expansion order and ids, records, shipped campaigns."""

from __future__ import annotations

import copy
import dataclasses
import pickle
from pathlib import Path

import pytest
import tomli_w

from clutch_judder.campaign import drivers, parse, vehicles
from clutch_judder.campaign.expand import load_campaign, with_material
from clutch_judder.campaign.spec import Campaign, campaign_dry_run_table, settings_to_dict
from clutch_judder.errors import InputError
from clutch_judder.inputs import files as textfile
from clutch_judder.inputs.files import MAX_FILE_BYTES
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import load_vehicle as real_load_vehicle
from clutch_judder.settings import ArchiveSettings, SimulationSettings

REPO = Path(__file__).resolve().parents[2]
MATERIAL_IDS = ("paper-flat", "paper-n008", "paper-p008", "stribeck")
KNOWN_OVERRIDES = {"actuation.clamp_load_nominal_n", "driveline.gear_ratio"}

BASE = {
    "campaign": {"name": "unit", "description": "unit-test campaign"},
    "vehicle": {"file": "reference", "overrides": {"driveline.gear_ratio": 3.89}},
    "materials": {"database": "../materials"},
    "drivers": {
        "normal": {"shape": "linear", "pedal_release_s": 5.0},
        "hasty": {"shape": "hasty", "pedal_release_s": 1.5},
    },
    "variants": {
        "low": {"actuation.clamp_load_nominal_n": 4250.0},
        "base": {},
    },
    "matrix": [
        {"materials": ["paper-*"], "drivers": ["normal", "hasty"]},
        {"materials": ["stribeck", "paper-flat"], "drivers": ["normal"], "variants": ["base"]},
    ],
    "simulation": {"duration_s": 6.0, "output_rate_hz": 1000.0},
    "scoring": {"band_hz": [5.0, 20.0]},
    "thresholds": {"max_amplitude_m_s2": 0.3, "min_damping_ratio": 0.0},
}


def _material_toml(material_id: str) -> str:
    return tomli_w.dumps({
        "schema": 1, "id": material_id, "name": f"Test {material_id}", "supplier": "tests",
        "grade": "linear", "revision": "1", "source": "unit test", "test_conditions": "none",
        "curve": {"slip_speed_unit": "m/s", "mu_unit": "1",
                  "slip_speed_m_s": [0.0, 10.0, 30.0], "mu": [0.43, 0.42, 0.40]},
    })


@pytest.fixture(autouse=True)
def fake_vehicle(monkeypatch):
    """A stand-in vehicle loader that knows two override keys, so tests do not depend on
    the real vehicle file; it records its calls."""
    calls = []

    def load_vehicle(source="reference", overrides=None):
        calls.append((source, dict(overrides or {})))
        for key, value in (overrides or {}).items():
            if key not in KNOWN_OVERRIDES:
                raise InputError("reference.toml", key, "unknown parameter")
            if isinstance(value, float) and value < 0:
                raise InputError("reference.toml", key, "must be positive")
        return object()

    monkeypatch.setattr(vehicles, "load_vehicle", load_vehicle)
    return calls


@pytest.fixture
def tree(tmp_path):
    """tmp/materials/<ids>.toml and tmp/campaigns/ (the repository's layout)."""
    (tmp_path / "materials").mkdir()
    for material_id in MATERIAL_IDS:
        (tmp_path / "materials" / f"{material_id}.toml").write_text(_material_toml(material_id))
    (tmp_path / "campaigns").mkdir()
    return tmp_path


def write(tree: Path, doc: dict | str | bytes, name: str = "unit.toml") -> Path:
    path = tree / "campaigns" / name
    if isinstance(doc, dict):
        doc = tomli_w.dumps(doc)
    if isinstance(doc, str):
        doc = doc.encode("utf-8")
    path.write_bytes(doc)
    return path


def mutated(change) -> dict:
    doc = copy.deepcopy(BASE)
    change(doc)
    return doc


def expect_error(path: Path, field: str | None, *reason_parts: str) -> InputError:
    with pytest.raises(InputError) as info:
        load_campaign(path)
    exc = info.value
    assert exc.source == str(path)
    assert exc.field == field, str(exc)
    for part in reason_parts:
        assert part in exc.reason, str(exc)
    assert str(exc).startswith(str(path))
    return exc


# --------------------------------------------------------------------------- happy path

def test_loads_and_expands_in_stable_order(tree):
    campaign = load_campaign(write(tree, BASE))
    ids = [run.run_id for run in campaign.runs]
    # Block 0: paper-* sorted by id x drivers sorted x variants sorted; block 1 adds the
    # stribeck run only (paper-flat__normal__base is already there).
    expected = [f"{m}__{d}__{v}" for m in ("paper-flat", "paper-n008", "paper-p008")
                for d in ("hasty", "normal") for v in ("base", "low")]
    expected.append("stribeck__normal__base")
    assert ids == expected
    assert ids == [r.run_id for r in load_campaign(write(tree, BASE)).runs]
    assert [m.id for m in campaign.materials] == list(MATERIAL_IDS)


def test_campaign_fields(tree):
    path = write(tree, BASE)
    campaign = load_campaign(path)
    assert isinstance(campaign, Campaign)
    assert campaign.name == "unit" and campaign.path == path
    assert campaign.toml_text == path.read_text()
    import hashlib
    assert campaign.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert campaign.vehicle_source == "reference"
    assert campaign.vehicle_overrides == (("driveline.gear_ratio", 3.89),)
    assert campaign.variants == {"low": (("actuation.clamp_load_nominal_n", 4250.0),),
                                 "base": ()}
    assert campaign.drivers["hasty"].shape == "hasty"
    assert campaign.drivers["hasty"].name == "hasty"
    assert campaign.scoring.band_hz == (5.0, 20.0)


def test_run_overrides_merge_campaign_then_variant(tree):
    doc = mutated(lambda d: d["variants"]["low"].update({"driveline.gear_ratio": 4.11}))
    runs = {r.run_id: r for r in load_campaign(write(tree, doc)).runs}
    low = dict(runs["paper-flat__normal__low"].vehicle_overrides)
    assert low == {"driveline.gear_ratio": 4.11, "actuation.clamp_load_nominal_n": 4250.0}
    assert dict(runs["paper-flat__normal__base"].vehicle_overrides) == \
        {"driveline.gear_ratio": 3.89}


def test_runspec_is_picklable_and_hashable(tree):
    run = load_campaign(write(tree, BASE)).runs[0]
    clone = pickle.loads(pickle.dumps(run))
    assert clone == run
    hash(run)
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.run_id = "x"  # type: ignore[misc]


def test_defaults_when_optional_tables_missing(tree):
    doc = {"campaign": {"name": "mini"}, "drivers": {"normal": {}},
           "matrix": [{"materials": ["all"], "drivers": ["normal"]}]}
    campaign = load_campaign(write(tree, doc))
    assert [r.run_id for r in campaign.runs] == [f"{m}__normal__base" for m in MATERIAL_IDS]
    assert campaign.variants == {"base": ()}
    assert campaign.simulation == SimulationSettings()
    assert campaign.archive == ArchiveSettings("worst", 20)
    doc["archive"] = {"timeseries": "failing"}
    assert load_campaign(write(tree, doc)).archive == ArchiveSettings("failing")


def test_database_dir_argument_overrides_file(tree, tmp_path_factory):
    other = tmp_path_factory.mktemp("db")
    (other / "solo.toml").write_text(_material_toml("solo"))
    doc = mutated(lambda d: d.__setitem__("matrix", [{"materials": ["all"],
                                                      "drivers": ["normal"]}]))
    campaign = load_campaign(write(tree, doc), database_dir=other)
    assert [m.id for m in campaign.materials] == ["solo"]


def test_ints_accepted_for_floats_and_lists_become_tuples(tree):
    doc = mutated(lambda d: d["drivers"].update(
        {"tab": {"shape": "table", "table_time_s": [0, 2, 4], "table_travel": [1, 0.5, 0]}}))
    doc["simulation"]["duration_s"] = 6
    campaign = load_campaign(write(tree, doc))
    assert campaign.simulation.duration_s == 6.0
    assert isinstance(campaign.simulation.duration_s, float)
    assert campaign.drivers["tab"].table_time_s == (0.0, 2.0, 4.0)


def test_a_throttle_table_is_read_on_any_shape(tree):
    doc = mutated(lambda d: d["drivers"].update(
        {"blip": {"shape": "linear", "throttle_table_time_s": [0, 1, 1.2, 1.5],
                  "throttle_table_value": [0, 0.18, 0.4, 0.18]}}))
    driver = load_campaign(write(tree, doc)).drivers["blip"]
    assert driver.throttle_table_value == (0.0, 0.18, 0.4, 0.18)
    assert driver.throttle_at(1.1) == pytest.approx(0.29)


def test_nested_override_tables_are_flattened(tree):
    text = tomli_w.dumps(BASE).replace('"driveline.gear_ratio" = 3.89',
                                       "driveline.gear_ratio = 3.89")
    assert "driveline.gear_ratio = 3.89" in text
    campaign = load_campaign(write(tree, text))
    assert campaign.vehicle_overrides == (("driveline.gear_ratio", 3.89),)


def test_block_simulation_override(tree):
    def change(d):
        d["drivers"]["half"] = {"pedal_release_s": 10.0}
        d["matrix"].append({"materials": ["paper-flat"], "drivers": ["half"],
                            "simulation": {"duration_s": 11.0}})
    runs = {r.run_id: r for r in load_campaign(write(tree, mutated(change))).runs}
    assert runs["paper-flat__half__base"].simulation.duration_s == 11.0
    assert runs["paper-flat__half__base"].simulation.output_rate_hz == 1000.0
    assert runs["paper-flat__normal__base"].simulation.duration_s == 6.0


def test_vehicle_is_validated_per_variant(tree, fake_vehicle):
    load_campaign(write(tree, BASE))
    assert ("reference", {"driveline.gear_ratio": 3.89,
                          "actuation.clamp_load_nominal_n": 4250.0}) in fake_vehicle
    assert ("reference", {"driveline.gear_ratio": 3.89}) in fake_vehicle


def test_vehicle_path_resolved_relative_to_campaign(tree):
    (tree / "campaigns" / "truck.toml").write_text("# vehicle\n")
    doc = mutated(lambda d: d["vehicle"].__setitem__("file", "truck.toml"))
    campaign = load_campaign(write(tree, doc))
    assert campaign.vehicle_source == str((tree / "campaigns" / "truck.toml").resolve())
    assert campaign.runs[0].vehicle_source == campaign.vehicle_source


# --------------------------------------------------------------------------- validation

def _set(*keys_and_value):
    *keys, value = keys_and_value

    def change(d):
        target = d
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
    return change


def _delete(*keys):
    def change(d):
        target = d
        for key in keys[:-1]:
            target = target[key]
        del target[keys[-1]]
    return change


CASES = [
    # (id, change, field, reason fragments)
    ("unknown-top", _set("simulaton", {}), "simulaton", ("unknown key", "'simulation'")),
    ("misspelt-driver-key", _set("drivers", "hasty", "pedal_relase_s", 1.0),
     "drivers.hasty.pedal_relase_s", ("did you mean 'pedal_release_s'",)),
    ("driver-name-key", _set("drivers", "hasty", "name", "x"), "drivers.hasty.name",
     ("unknown key",)),
    ("unknown-sim-key", _set("simulation", "dt", 1.0), "simulation.dt", ("unknown key",)),
    ("unknown-scoring-key", _set("scoring", "band", [5, 20]), "scoring.band",
     ("did you mean 'band_hz'",)),
    ("unknown-threshold-key", _set("thresholds", "max_amplitude", 0.3),
     "thresholds.max_amplitude", ("did you mean 'max_amplitude_m_s2'",)),
    ("unknown-campaign-key", _set("campaign", "nmae", "x"), "campaign.nmae",
     ("did you mean 'name'",)),
    ("unknown-matrix-key", _set("matrix", 1, "driver", ["normal"]), "matrix[1].driver",
     ("did you mean 'drivers'",)),
    ("missing-campaign", _delete("campaign"), None, ("[campaign]",)),
    ("missing-name", _delete("campaign", "name"), "campaign.name", ("missing required key",)),
    ("missing-drivers", _delete("drivers"), None, ("[drivers]",)),
    ("no-drivers", _set("drivers", {}), "drivers", ("no drivers",)),
    ("missing-matrix", _delete("matrix"), None, ("zero runs",)),
    ("empty-matrix", _set("matrix", []), "matrix", ("zero runs",)),
    ("matrix-no-materials", _delete("matrix", 0, "materials"), "matrix[0].materials",
     ("missing required key",)),
    ("bool-not-number", _set("drivers", "hasty", "pedal_release_s", True),
     "drivers.hasty.pedal_release_s", ("must be a number", "boolean")),
    ("string-not-number", _set("simulation", "duration_s", "6"), "simulation.duration_s",
     ("must be a number", "string")),
    ("nan", _set("simulation", "duration_s", float("nan")), "simulation.duration_s",
     ("finite",)),
    ("inf", _set("drivers", "normal", "throttle_ramp_s", float("inf")),
     "drivers.normal.throttle_ramp_s", ("finite",)),
    ("zero-release", _set("drivers", "hasty", "pedal_release_s", 0.0),
     "drivers.hasty.pedal_release_s", ("positive",)),
    ("negative-release", _set("drivers", "hasty", "pedal_release_s", -1.0),
     "drivers.hasty.pedal_release_s", ("positive",)),
    ("negative-start", _set("drivers", "hasty", "start_s", -0.5), "drivers.hasty.start_s",
     ("negative",)),
    ("zero-duration", _set("simulation", "duration_s", 0.0), "simulation.duration_s",
     ("positive",)),
    ("zero-rate", _set("simulation", "output_rate_hz", 0), "simulation.output_rate_hz",
     ("positive",)),
    ("negative-rtol", _set("simulation", "rtol", -1e-6), "simulation.rtol", ("positive",)),
    ("aliasing", _set("simulation", "output_rate_hz", 30.0), "simulation.output_rate_hz",
     ("alias", "20 Hz")),
    ("aliasing-at-nyquist", _set("simulation", "output_rate_hz", 40.0),
     "simulation.output_rate_hz", ("alias",)),
    ("band-reversed", _set("scoring", "band_hz", [20.0, 5.0]), "scoring.band_hz",
     ("low < high",)),
    ("band-zero", _set("scoring", "band_hz", [0.0, 20.0]), "scoring.band_hz", ("0 < low",)),
    ("band-three", _set("scoring", "band_hz", [1.0, 2.0, 3.0]), "scoring.band_hz",
     ("2 values",)),
    ("band-not-array", _set("scoring", "band_hz", 5.0), "scoring.band_hz",
     ("must be an array",)),
    ("band-item-string", _set("scoring", "band_hz", [5.0, "x"]), "scoring.band_hz[1]",
     ("must be a number",)),
    ("signal-is-not-a-setting", _set("scoring", "primary_signal", "x"),
     "scoring.primary_signal", ("unknown key",)),
    ("throttle-high", _set("drivers", "normal", "throttle", 1.5), "drivers.normal.throttle",
     ("[0, 1]",)),
    ("throttle-negative", _set("drivers", "normal", "throttle", -0.1),
     "drivers.normal.throttle", ("[0, 1]",)),
    ("unknown-shape", _set("drivers", "normal", "shape", "jerky"), "drivers.normal.shape",
     ("'jerky'", "linear, hasty, slow, dwell, table")),
    ("dwell-without-dwell_s", _set("drivers", "normal", "shape", "dwell"),
     "drivers.normal.dwell_s", ("dwell_s",)),
    ("dwell_s-on-linear", _set("drivers", "normal", "dwell_s", 1.0), "drivers.normal.dwell_s",
     ("only used with shape = 'dwell'",)),
    ("dwell-travel-range", _set("drivers", "normal", {"shape": "dwell", "dwell_s": 1.0,
                                                      "dwell_travel": 1.2}),
     "drivers.normal.dwell_travel", ("[0, 1]",)),
    ("table-unsorted", _set("drivers", "normal", {"shape": "table", "table_time_s": [0, 3, 2],
                                                  "table_travel": [1.0, 0.5, 0.0]}),
     "drivers.normal.table_time_s", ("increase",)),
    ("table-travel-range", _set("drivers", "normal", {"shape": "table",
                                                      "table_time_s": [0, 2, 4],
                                                      "table_travel": [1.0, 1.5, 0.0]}),
     "drivers.normal.table_travel", ("[0, 1]",)),
    ("table-lengths", _set("drivers", "normal", {"shape": "table", "table_time_s": [0, 2, 4],
                                                 "table_travel": [1.0, 0.0]}),
     "drivers.normal.table_travel", ("2 values for 3 times",)),
    ("table-one-point", _set("drivers", "normal", {"shape": "table", "table_time_s": [0],
                                                   "table_travel": [1.0]}),
     "drivers.normal.table_time_s", ("two points",)),
    ("throttle-table-one-point", _set("drivers", "normal", "throttle_table_time_s", [0]),
     "drivers.normal.throttle_table_time_s", ("two points",)),
    ("throttle-table-lengths", _set("drivers", "normal", {
        "throttle_table_time_s": [0, 2, 4], "throttle_table_value": [0.1, 0.2]}),
     "drivers.normal.throttle_table_value", ("2 values for 3 times",)),
    ("throttle-table-order", _set("drivers", "normal", {
        "throttle_table_time_s": [0, 3, 2], "throttle_table_value": [0.1, 0.2, 0.3]}),
     "drivers.normal.throttle_table_time_s", ("increase",)),
    ("throttle-table-range", _set("drivers", "normal", {
        "throttle_table_time_s": [0, 2], "throttle_table_value": [0.1, 1.2]}),
     "drivers.normal.throttle_table_value", ("[0, 1]",)),
    ("table-keys-on-linear", _set("drivers", "normal", "table_time_s", [0, 1]),
     "drivers.normal.table_time_s", ("only used with shape = 'table'",)),
    ("table-item-bool", _set("drivers", "normal", {"shape": "table",
                                                   "table_time_s": [0, True],
                                                   "table_travel": [1.0, 0.0]}),
     "drivers.normal.table_time_s[1]", ("boolean",)),
    ("driver-not-table", _set("drivers", "normal", 5), "drivers.normal",
     ("must be a table",)),
    ("undefined-driver", _set("matrix", 0, "drivers", ["normal", "hastey"]),
     "matrix[0].drivers", ("'hastey'", "did you mean 'hasty'")),
    ("undefined-variant", _set("matrix", 1, "variants", ["zzz"]), "matrix[1].variants",
     ("unknown variant 'zzz'", "defined variants: base, low")),
    ("empty-drivers-list", _set("matrix", 0, "drivers", []), "matrix[0].drivers",
     ("non-empty",)),
    ("drivers-not-list", _set("matrix", 0, "drivers", "normal"), "matrix[0].drivers",
     ("non-empty array",)),
    ("empty-materials-list", _set("matrix", 0, "materials", []), "matrix[0].materials",
     ("non-empty",)),
    ("glob-no-match", _set("matrix", 1, "materials", ["stribeck", "ceramic-*"]),
     "matrix[1].materials[1]", ("glob", "matches no material")),
    ("unknown-material", _set("matrix", 0, "materials", ["paper-flt"]),
     "matrix[0].materials[0]", ("unknown material id", "did you mean 'paper-flat'")),
    ("material-not-string", _set("matrix", 0, "materials", [3]), "matrix[0].materials[0]",
     ("must be a string",)),
    ("negative-amplitude", _set("thresholds", "max_amplitude_m_s2", -0.1),
     "thresholds.max_amplitude_m_s2", ("positive",)),
    ("zero-amplitude", _set("thresholds", "max_amplitude_m_s2", 0.0),
     "thresholds.max_amplitude_m_s2", ("positive",)),
    ("damping-ratio-one", _set("thresholds", "min_damping_ratio", 1.0),
     "thresholds.min_damping_ratio", ("(-1, 1)",)),
    ("campaign-name-upper", _set("campaign", "name", "Reference"), "campaign.name",
     ("must match",)),
    ("campaign-name-slash", _set("campaign", "name", "../x"), "campaign.name",
     ("must match",)),
    ("campaign-name-long", _set("campaign", "name", "a" * 65), "campaign.name",
     ("must match",)),
    ("campaign-name-int", _set("campaign", "name", 7), "campaign.name",
     ("must be a string",)),
    ("driver-name-bad", _set("drivers", "Hasty!", {"pedal_release_s": 1.0}),
     'drivers."Hasty!"', ("driver name", "must match")),
    ("driver-name-separator", _set("drivers", "a__b", {}), "drivers.a__b",
     ("must not contain '__'",)),
    ("variant-name-bad", _set("variants", "Low Load", {}), 'variants."Low Load"',
     ("variant name",)),
    ("variants-empty", _set("variants", {}), "variants", ("no variants",)),
    ("override-not-value", _set("variants", "low", "actuation.x", {"a": [{"b": 1}]}),
     'variants.low."actuation.x".a[0]', ("must be a number",)),
    ("override-nan", _set("vehicle", "overrides", "driveline.gear_ratio", float("nan")),
     'vehicle.overrides."driveline.gear_ratio"', ("finite",)),
    ("override-unknown-to-vehicle", _set("variants", "low", "actuation.clamp_lod_n", 1.0),
     'variants.low."actuation.clamp_lod_n"', ("clamp_lod_n", "unknown parameter")),
    ("override-rejected-by-vehicle", _set("vehicle", "overrides", "driveline.gear_ratio", -1.0),
     'vehicle.overrides."driveline.gear_ratio"', ("must be positive",)),
    ("vehicle-file-missing", _set("vehicle", "file", "nope.toml"), "vehicle.file",
     ("not found",)),
    ("vehicle-unknown-key", _set("vehicle", "fiel", "x"), "vehicle.fiel",
     ("did you mean 'file'",)),
    ("database-missing", _set("materials", "database", "../nowhere"), "materials.database",
     ("not a directory",)),
    ("duration-too-short", _set("simulation", "duration_s", 4.0), "simulation.duration_s",
     ("'normal'", "5 s")),
    ("duration-dwell", _set("drivers", "normal", {"shape": "dwell", "pedal_release_s": 5.0,
                                                  "dwell_s": 1.5}),
     "simulation.duration_s", ("'normal'", "6.5 s")),
    ("block-duration-short", _set("matrix", 1, "simulation", {"duration_s": 2.0}),
     "matrix[1].simulation.duration_s", ("'normal'",)),
    ("block-sim-unknown", _set("matrix", 1, "simulation", {"duraton_s": 2.0}),
     "matrix[1].simulation.duraton_s", ("did you mean 'duration_s'",)),
    ("block-aliasing", _set("matrix", 1, "simulation", {"output_rate_hz": 25.0}),
     "matrix[1].simulation.output_rate_hz", ("alias",)),
    ("matrix-not-array", _set("matrix", {"materials": ["all"]}), "matrix",
     ("array of tables",)),
    ("archive-keep-unknown", _set("archive", {"timeseries": "most"}), "archive.timeseries",
     ("'most'",)),
    ("archive-worst-n-zero", _set("archive", {"worst_n": 0}), "archive.worst_n", (">= 1",)),
    ("archive-misspelt", _set("archive", {"worstn": 3}), "archive.worstn",
     ("did you mean 'worst_n'",)),
    ("datetime-value", _set("simulation", "duration_s",
                            __import__("datetime").date(2024, 1, 1)),
     "simulation.duration_s", ("must be a number", "date")),
]


@pytest.mark.parametrize("change, field, reasons", [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_validation_rule(tree, change, field, reasons):
    expect_error(write(tree, mutated(change)), field, *reasons)


def test_contradicting_min_max_thresholds(tree, monkeypatch):
    @dataclasses.dataclass(frozen=True)
    class Limits:
        max_amplitude_m_s2: float = 0.3
        min_damping_ratio: float = 0.0
        min_frequency_hz: float = 5.0
        max_frequency_hz: float = 20.0

    monkeypatch.setattr(parse, "Thresholds", Limits)
    doc = mutated(_set("thresholds", {"min_frequency_hz": 12.0, "max_frequency_hz": 8.0}))
    expect_error(write(tree, doc), "thresholds.min_frequency_hz", "exceeds max_frequency_hz")


def test_new_settings_field_is_accepted(tree, monkeypatch):
    @dataclasses.dataclass(frozen=True)
    class Settings(SimulationSettings):
        max_step_s: float = 0.01

    monkeypatch.setattr(parse, "SimulationSettings", Settings)
    doc = mutated(_set("simulation", "max_step_s", 0.002))
    assert load_campaign(write(tree, doc)).simulation.max_step_s == 0.002


def test_driver_profile_value_error_becomes_input_error(tree, monkeypatch):
    @dataclasses.dataclass(frozen=True)
    class Strict(DriverProfile):
        def __post_init__(self):
            super().__post_init__()
            if self.throttle_ramp_s > 2.0:
                raise ValueError("throttle_ramp_s is too long for this test")

    monkeypatch.setattr(drivers, "DriverProfile", Strict)
    doc = mutated(_set("drivers", "normal", "throttle_ramp_s", 3.0))
    expect_error(write(tree, doc), "drivers.normal.throttle_ramp_s", "too long")


# --------------------------------------------------------------------------- file level

def test_line_numbers_of_semantic_errors(tree):
    text = """[campaign]
name = "lines"

[drivers.normal]
shape = "linear"
pedal_release_s = -5.0

[[matrix]]
materials = ["all"]
drivers = ["normal"]
"""
    exc = expect_error(write(tree, text), "drivers.normal.pedal_release_s", "positive")
    assert exc.line == 6
    assert f"{tree / 'campaigns' / 'unit.toml'}:6: drivers.normal.pedal_release_s:" in str(exc)


def test_line_number_of_second_matrix_block(tree):
    text = """[campaign]
name = "lines"
[drivers.normal]
[[matrix]]
materials = ["all"]
drivers = ["normal"]
[[matrix]]
materials = ["all"]
drivers = ["nromal"]
"""
    exc = expect_error(write(tree, text), "matrix[1].drivers", "did you mean 'normal'")
    assert exc.line == 9


def test_line_number_of_material_error(tree):
    text = """[campaign]
name = "lines"
[drivers.normal]
[[matrix]]
drivers = ["normal"]
materials = ["nope-*"]
"""
    exc = expect_error(write(tree, text), "matrix[0].materials[0]", "matches no material")
    assert exc.line == 6


def test_toml_syntax_error_has_line(tree):
    exc = expect_error(write(tree, '[campaign]\nname = "x"\nbroken = = 1\n'), None,
                       "TOML syntax error")
    assert exc.line == 3
    assert "(at line" not in exc.reason


@pytest.mark.parametrize("content, reason", [
    (b"", "empty"),
    (b"   \n\n\t\n", "empty"),
    (b"# only a comment\n", "missing required table [campaign]"),
    (b"\xff\xfe[campaign]\n", "not UTF-8"),
    (b'[campaign]\nname = "caf\xe9"\n', "not UTF-8"),
    (b"\x00\x01\x02binary\x00junk", "binary"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary"),
    (b"PK\x03\x04\x14\x08junk", "binary content"),
])
def test_bad_file_content(tree, content, reason):
    expect_error(write(tree, content), None, reason)


def test_non_utf8_reports_line(tree):
    exc = expect_error(write(tree, b'[campaign]\nname = "caf\xe9"\n'), None, "not UTF-8")
    assert exc.line == 2


def test_file_over_one_mib_refused_before_parsing(tree, monkeypatch):
    def no_parse(*args, **kwargs):
        raise AssertionError("parsed a file over the size limit")

    monkeypatch.setattr(textfile.tomllib, "loads", no_parse)
    path = write(tree, b"# " + b"x" * MAX_FILE_BYTES + b"\n")
    expect_error(path, None, "the limit is")


def test_missing_file_and_directory(tree):
    expect_error(tree / "campaigns" / "absent.toml", None, "file not found")
    expect_error(tree / "campaigns", None, "not a regular file")


def test_huge_integer_and_deep_nesting(tree):
    expect_error(write(tree, "[campaign]\nname = " + "9" * 5000 + "\n"), None,
                 "TOML cannot be read")
    expect_error(write(tree, "x = " + "[" * 5000 + "]" * 5000 + "\n"), None,
                 "TOML cannot be read")


def test_duplicate_run_ids_dropped_and_material_separator_rejected(tree):
    (tree / "materials" / "odd__id.toml").write_text(_material_toml("odd__id"))
    try:
        exc_path = write(tree, mutated(_set("matrix", 0, "materials", ["odd__id"])))
        with pytest.raises(InputError) as info:
            load_campaign(exc_path)
        # Either the materials module rejects the id or the campaign does; both name it.
        assert "odd__id" in str(info.value)
    finally:
        (tree / "materials" / "odd__id.toml").unlink()


# --------------------------------------------------------------------------- records

def test_dry_run_table(tree):
    campaign = load_campaign(write(tree, BASE))
    table = campaign_dry_run_table(campaign)
    assert len(table) == len(campaign.runs)
    assert table[0] == {"run_id": "paper-flat__hasty__base", "material": "paper-flat",
                        "driver": "hasty", "shape": "hasty", "pedal_release_s": 1.5,
                        "throttle": 0.0, "variant": "base"}
    assert [row["run_id"] for row in table] == [r.run_id for r in campaign.runs]


def test_driver_and_settings_dicts_are_json_ready(tree):
    import json

    doc = mutated(_set("drivers", "tab", {"shape": "table", "table_time_s": [0, 2, 4],
                                          "table_travel": [1.0, 0.3, 0.0]}))
    campaign = load_campaign(write(tree, doc))
    record = settings_to_dict(campaign.drivers["tab"])
    assert record["table_time_s"] == [0.0, 2.0, 4.0]
    assert record["name"] == "tab" and record["shape"] == "table"
    assert settings_to_dict(campaign.scoring)["band_hz"] == [5.0, 20.0]
    assert settings_to_dict(campaign.simulation)["duration_s"] == 6.0
    json.dumps([record, settings_to_dict(campaign.thresholds)])
    rebuilt = DriverProfile(**{k: tuple(v) if isinstance(v, list) else v
                                         for k, v in record.items()})
    assert rebuilt == campaign.drivers["tab"]


def test_with_material_adds_runs_for_every_driver_and_variant(tree):
    from clutch_judder.materials.toml_file import load_material

    campaign = load_campaign(write(tree, BASE))
    (tree / "under-test.toml").write_text(_material_toml("under-test"))
    extended = with_material(campaign, load_material(tree / "under-test.toml"))
    new = [r.run_id for r in extended.runs if r.material.id == "under-test"]
    assert new == ["under-test__hasty__base", "under-test__hasty__low",
                   "under-test__normal__base", "under-test__normal__low"]
    assert extended.runs[len(new):] == campaign.runs
    assert "under-test" in [m.id for m in extended.materials]
    again = with_material(campaign, campaign.materials[-1])  # stribeck: one run already
    assert len(again.runs) == len(campaign.runs) + 3
    assert again.runs[3:] == campaign.runs


# --------------------------------------------------------------------------- shipped files

SHIPPED = ("reference", "centea-1999", "signoff")


def _shipped_materials_present(name: str) -> bool:
    text = (REPO / "campaigns" / f"{name}.toml").read_text()
    import tomllib

    ids = {m for block in tomllib.loads(text)["matrix"] for m in block["materials"]}
    return all((REPO / "materials" / f"{m}.toml").is_file() for m in ids)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_campaign_parses_without_materials(name, tmp_path, monkeypatch):
    """Everything but material resolution, against a stand-in database of the named ids."""
    import tomllib

    text = (REPO / "campaigns" / f"{name}.toml").read_text()
    ids = {m for block in tomllib.loads(text)["matrix"] for m in block["materials"]}
    for material_id in ids:
        (tmp_path / f"{material_id}.toml").write_text(_material_toml(material_id))
    campaign = load_campaign(REPO / "campaigns" / f"{name}.toml", database_dir=tmp_path)
    assert campaign.name == name
    assert len({r.run_id for r in campaign.runs}) == len(campaign.runs)


def test_shipped_reference_shape(tmp_path):
    campaign = _load_with_stand_in("reference", tmp_path)
    assert len(campaign.runs) == 6
    assert "paper-mu043-p008__hasty__base" in [r.run_id for r in campaign.runs]


def test_shipped_centea_shape(tmp_path):
    campaign = _load_with_stand_in("centea-1999", tmp_path)
    runs = {r.run_id: r for r in campaign.runs}
    assert len(runs) == 12
    assert runs["paper-mu043-flat__normal__base"].simulation.duration_s == 6.0
    assert runs["paper-mu043-flat__normal__base"].driver.pedal_release_s == 5.0
    for material_id in ("paper-mu043-p016", "paper-mu043-n008"):
        half = runs[f"{material_id}__half-speed__base"]
        assert half.driver.pedal_release_s == 10.0 and half.simulation.duration_s == 11.0


def test_shipped_signoff_shape(tmp_path):
    campaign = _load_with_stand_in("signoff", tmp_path)
    assert sorted(campaign.drivers) == ["dwell", "hasty", "normal", "slow"]
    assert campaign.drivers["dwell"].dwell_s == 1.0
    assert campaign.drivers["dwell"].dwell_travel == 0.40  # near the reference vehicle's bite point (first torque at ~0.46)
    loads = {name: dict(o)["actuation.clamp_load_nominal_n"]
             for name, o in campaign.variants.items()}
    assert sorted(loads.values()) == [4250.0, 5000.0, 5750.0]
    assert len(campaign.runs) == 3 * 4 * 3


def _load_with_stand_in(name: str, tmp_path: Path) -> Campaign:
    import tomllib

    text = (REPO / "campaigns" / f"{name}.toml").read_text()
    for block in tomllib.loads(text)["matrix"]:
        for material_id in block["materials"]:
            (tmp_path / f"{material_id}.toml").write_text(_material_toml(material_id))
    return load_campaign(REPO / "campaigns" / f"{name}.toml", database_dir=tmp_path)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_campaign_with_real_materials_and_vehicle(name, monkeypatch):
    if not _shipped_materials_present(name):
        pytest.skip(f"materials/ does not hold every material {name}.toml names yet")
    monkeypatch.setattr(vehicles, "load_vehicle", real_load_vehicle)
    campaign = load_campaign(REPO / "campaigns" / f"{name}.toml")
    assert campaign.runs and all(r.material.path is not None for r in campaign.runs)


def test_a_choice_setting_is_checked_against_its_declared_set(tree, monkeypatch):
    """``[simulation] solver`` names one of ``settings.SOLVERS``; anything else is one
    error naming the field, with a did-you-mean (the fast-solver branch adds the field)."""
    from clutch_judder import settings

    @dataclasses.dataclass(frozen=True)
    class WithSolver(SimulationSettings):
        solver: str = "reference"

    monkeypatch.setattr(parse, "SimulationSettings", WithSolver)
    monkeypatch.setattr(settings, "SOLVERS", ("reference", "fast"), raising=False)
    doc = mutated(_set("simulation", "solver", "fast"))
    assert load_campaign(write(tree, doc)).simulation.solver == "fast"
    exc = expect_error(write(tree, mutated(_set("simulation", "solver", "fats"))),
                       "simulation.solver", "unknown solver 'fats'", "did you mean 'fast'?")
    assert exc.line is not None
    expect_error(write(tree, mutated(_set("simulation", "solver", 3))), "simulation.solver",
                 "must be a string")


def test_a_value_the_settings_dataclass_rejects_names_its_field(tree, monkeypatch):
    @dataclasses.dataclass(frozen=True)
    class Strict(SimulationSettings):
        def __post_init__(self):
            if self.atol > 1e-3:
                raise ValueError("atol is too loose for this test")

    monkeypatch.setattr(parse, "SimulationSettings", Strict)
    expect_error(write(tree, mutated(_set("simulation", "atol", 0.1))), "simulation.atol",
                 "too loose")


# --------------------------------------------------------------------------- the package

def test_a_settings_table_is_checked_by_specs_from_its_dataclass_fields():
    """Every field of a settings dataclass is one optional Spec, its kind from the type hint
    and its rules from FIELD_RULES (a wrong kind or a lost limit would let a bad value in)."""
    from clutch_judder import settings
    from clutch_judder.campaign.schema import field_specs
    from clutch_judder.settings import ScoringSettings, Thresholds

    simulation = {s.name: s for s in field_specs(SimulationSettings)}
    assert list(simulation) == [f.name for f in dataclasses.fields(SimulationSettings)]
    assert not any(s.required for s in simulation.values())
    assert (simulation["duration_s"].kind, simulation["duration_s"].limit) == \
        ("number", settings.duration_reason)
    assert simulation["duration_s"].low == 0.0 and simulation["duration_s"].low_open
    assert simulation["solver"].kind == "text"
    band = field_specs(ScoringSettings)[0]
    assert (band.name, band.kind, band.length) == ("band_hz", "numbers", 2)
    peak = {s.name: s for s in field_specs(Thresholds)}["max_peak_amplitude_m_s2"]
    assert peak.kind == "number"  # float | None: off unless given, a number when given
    driver = {s.name: s for s in field_specs(DriverProfile, ("name",))}
    assert "name" not in driver and (driver["table_time_s"].kind,
                                     driver["table_time_s"].length) == ("numbers", None)
    assert (driver["throttle"].low, driver["throttle"].high) == (0.0, 1.0)


def test_no_private_campaign_name_crosses_a_module_and_no_module_is_long():
    """Issue 17: sign-off applies samples through the public ``sampling.apply_sample``; no
    module imports a ``_name`` from the campaign package, and none of its files exceeds 800
    lines (the split of the 1,071-line loader must not grow back)."""
    import ast

    package = REPO / "src" / "clutch_judder"
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and \
                    (node.module or "").startswith("clutch_judder.campaign"):
                private = [alias.name for alias in node.names if alias.name.startswith("_")]
                assert not private, f"{path} imports {private} from {node.module}"
    assert not (package / "campaign" / "load.py").exists()
    for path in (package / "campaign").glob("*.py"):
        assert len(path.read_text(encoding="utf-8").splitlines()) <= 800, path
