"""Every validation rule of ``load_vehicle``, unit conversion to SI, and overrides."""

from __future__ import annotations

import copy
import math
import tomllib

import pytest
import tomli_w

from clutch_judder.errors import InputError
from clutch_judder.inputs.files import MAX_FILE_BYTES
from clutch_judder.model.driveline import build_model
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.parameters import parameter
from clutch_judder.model.vehicle import (SCHEMA, TABLE_KEYS, Vehicle, load_vehicle,
                                         reference_vehicle_path)

REFERENCE_TEXT = reference_vehicle_path().read_text(encoding="utf-8")
REFERENCE_DOC = tomllib.loads(REFERENCE_TEXT)


def reference_doc() -> dict:
    return copy.deepcopy(REFERENCE_DOC)


def write_doc(tmp_path, doc: dict, name: str = "truck.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


def expect_error(path, field, *fragments, overrides=None, line=None) -> InputError:
    """load_vehicle fails with one InputError naming the file, ``field`` and each fragment."""
    with pytest.raises(InputError) as info:
        load_vehicle(path, overrides)
    exc = info.value
    assert exc.source == str(path)
    assert exc.field == field, str(exc)
    for fragment in fragments:
        assert fragment in exc.reason, str(exc)
    if line is not None:
        assert exc.line == line, str(exc)
    text = str(exc)
    assert "\n" not in text and text.startswith(str(path)) and (field is None or field in text)
    return exc


def with_value(key: str, value) -> dict:
    doc = reference_doc()
    section, name = key.split(".")
    doc[section][name]["value"] = value
    return doc


# --------------------------------------------------------------------------- the reference

def test_reference_loads_with_a_source_for_every_key():
    vehicle = load_vehicle()
    expected = {f"{s}.{k}" for s, keys in SCHEMA.items() for k in keys}
    assert isinstance(vehicle, Vehicle)
    assert expected == set(vehicle.sources)
    assert all(isinstance(s, str) and s.strip() and "override" not in s
               for s in vehicle.sources.values())
    assert vehicle.name.startswith("Centea 1999") and vehicle.overrides == ()
    assert vehicle.path == str(reference_vehicle_path())


def test_reference_builds_into_the_model():
    model = build_model(load_vehicle(), FrictionCurve.linear(0.43, 0.0))
    assert model.chain.clamp_nominal_n == file_value("actuation.clamp_load_nominal")
    assert 0.0 < model.engine.idle_state()[0] < model.engine.w_max


def test_a_path_and_the_name_reference_load_the_same_vehicle():
    by_name, by_path = load_vehicle("reference"), load_vehicle(reference_vehicle_path())
    assert by_name.parameters == by_path.parameters and by_name.sha256 == by_path.sha256


def test_written_copy_of_the_reference_loads(tmp_path):
    vehicle = load_vehicle(write_doc(tmp_path, reference_doc()))
    assert vehicle.parameters == load_vehicle().parameters


# --------------------------------------------------------------------------- units

def file_value(key: str):
    section, name = key.split(".")
    return REFERENCE_DOC[section][name]["value"]


@pytest.mark.parametrize("key, factor", [
    ("stiffness.gearbox", 180.0 / math.pi),            # N m/deg -> N m/rad
    ("damper.k2_positive", 180.0 / math.pi),
    ("damper.knee_positive", math.pi / 180.0),         # deg -> rad
    ("engine.idle_speed", math.pi / 30.0),             # rpm -> rad/s
    ("engine.friction_torque_slope", 30.0 / math.pi),  # N m/rpm -> N m/(rad/s)
    ("actuation.pedal_travel", 1e-3),                  # mm -> m
    ("actuation.cable_stiffness", 1e3),                # N/mm -> N/m
    ("actuation.strap_angle", math.pi / 180.0),
    ("inertia.flywheel", 1.0),
])
def test_scalars_are_converted_to_si(key, factor):
    assert factor != 1.0 or REFERENCE_DOC["inertia"]["flywheel"]["unit"] == "kg m^2"
    assert parameter(load_vehicle().parameters, key) == pytest.approx(file_value(key) * factor,
                                                                      rel=1e-12)


def test_tables_are_converted_to_si():
    vehicle = load_vehicle()
    assert vehicle.parameters.actuation.cushion_compression == pytest.approx(
        tuple(c * 1e-3 for c in file_value("actuation.cushion_compression")))
    assert vehicle.parameters.engine.full_load_speed == pytest.approx(
        tuple(n * math.pi / 30.0 for n in file_value("engine.full_load_speed")))
    assert vehicle.parameters.engine.full_load_torque == \
        tuple(file_value("engine.full_load_torque"))
    assert all(isinstance(parameter(vehicle.parameters, k), tuple) for k in TABLE_KEYS)


def test_derived_quantities():
    vehicle = load_vehicle()
    assert vehicle.parameters.wheel_radius_m == pytest.approx(
        math.sqrt(file_value("inertia.vehicle") / file_value("vehicle.mass")))
    assert vehicle.parameters.overall_ratio == pytest.approx(
        file_value("driveline.gear_ratio") * file_value("driveline.final_drive_ratio"))


# --------------------------------------------------------------------------- overrides

def test_override_changes_the_si_value_the_source_and_the_digest():
    base = load_vehicle()
    changed = load_vehicle("reference", {"stiffness.gearbox": 100.0})
    assert changed.parameters.stiffness.gearbox == pytest.approx(100.0 * 180.0 / math.pi)
    assert changed.parameters.stiffness.driveshaft == base.parameters.stiffness.driveshaft
    assert changed.sources["stiffness.gearbox"].startswith("override")
    assert changed.overrides == (("stiffness.gearbox", 100.0),)
    assert changed.sha256 != base.sha256
    assert load_vehicle("reference", {"stiffness.gearbox": 100.0}).sha256 == changed.sha256
    assert load_vehicle("reference", {"stiffness.gearbox": 101.0}).sha256 != changed.sha256


def test_override_of_a_table_and_the_si_suffixed_alias():
    speeds = [0.0, 1000.0, 2000.0]
    vehicle = load_vehicle("reference", {"engine.full_load_speed": speeds,
                                         "engine.full_load_torque": [0.0, 150.0, 100.0],
                                         "actuation.clamp_load_nominal_n": 4000.0})
    assert vehicle.parameters.engine.full_load_speed == pytest.approx(
        tuple(s * math.pi / 30.0 for s in speeds))
    assert vehicle.parameters.actuation.clamp_load_nominal == 4000.0


def test_override_of_an_unknown_key_suggests_the_closest():
    path = reference_vehicle_path()
    expect_error(path, "overrides.driveline.gear_ratoi", "unknown key",
                 "did you mean 'driveline.gear_ratio'", overrides={"driveline.gear_ratoi": 4.0})


@pytest.mark.parametrize("value, fragment", [
    ("3.89", "must be a number, got a string"), (True, "must be a number, got a boolean"),
    ([3.89, 4.0], "must be a number, got an array"), (math.nan, "must be finite"),
    (math.inf, "must be finite"), ({"value": 3.0}, "must be a number, got a table")])
def test_override_with_a_bad_value(value, fragment):
    expect_error(reference_vehicle_path(), "overrides.driveline.gear_ratio", fragment,
                 overrides={"driveline.gear_ratio": value})


def test_override_of_a_table_with_a_scalar():
    expect_error(reference_vehicle_path(), "overrides.engine.full_load_speed",
                 "list of at least two numbers", overrides={"engine.full_load_speed": 800.0})


def test_override_that_breaks_the_physics_names_the_key():
    expect_error(reference_vehicle_path(), "driveline.gear_ratio", "must be positive",
                 overrides={"driveline.gear_ratio": -3.89})


# --------------------------------------------------------------------------- structure

def test_missing_table(tmp_path):
    doc = reference_doc()
    del doc["engine"]
    expect_error(write_doc(tmp_path, doc), "engine", "missing required table")


def test_section_that_is_not_a_table(tmp_path):
    doc = reference_doc()
    doc["lining"] = 0.14
    expect_error(write_doc(tmp_path, doc), "lining", "must be a table")


def test_missing_entry(tmp_path):
    doc = reference_doc()
    del doc["inertia"]["hub"]
    expect_error(write_doc(tmp_path, doc), "inertia.hub", "missing entry")


def test_entry_given_as_a_bare_number(tmp_path):
    doc = reference_doc()
    doc["inertia"]["hub"] = 0.00001
    expect_error(write_doc(tmp_path, doc), "inertia.hub", "missing entry { value, unit, source }")


def test_unknown_key_in_a_table_suggests_the_closest(tmp_path):
    doc = reference_doc()
    doc["inertia"]["flywhel"] = doc["inertia"].pop("flywheel")
    expect_error(write_doc(tmp_path, doc), "inertia.flywhel", "unknown key 'flywhel'",
                 "did you mean 'flywheel'?")


def test_unknown_table_suggests_the_closest(tmp_path):
    doc = reference_doc()
    doc["enigne"] = doc.pop("engine")
    expect_error(write_doc(tmp_path, doc), "enigne", "did you mean 'engine'?")


def test_unknown_field_of_an_entry(tmp_path):
    doc = reference_doc()
    doc["inertia"]["hub"]["uint"] = "kg m^2"
    expect_error(write_doc(tmp_path, doc), "inertia.hub.uint", "unknown key 'uint'")


@pytest.mark.parametrize("unit", ["N m/rad", "Nm/deg", "", 150])
def test_wrong_unit(tmp_path, unit):
    doc = reference_doc()
    doc["stiffness"]["gearbox"]["unit"] = unit
    expect_error(write_doc(tmp_path, doc), "stiffness.gearbox.unit", "must be 'N m/deg'",
                 repr(unit))


def test_missing_unit(tmp_path):
    doc = reference_doc()
    del doc["engine"]["idle_speed"]["unit"]
    expect_error(write_doc(tmp_path, doc), "engine.idle_speed.unit", "must be 'rpm', got None")


@pytest.mark.parametrize("source", [None, "", "   ", 7])
def test_missing_or_empty_source(tmp_path, source):
    doc = reference_doc()
    if source is None:
        del doc["vehicle"]["mass"]["source"]
    else:
        doc["vehicle"]["mass"]["source"] = source
    expect_error(write_doc(tmp_path, doc), "vehicle.mass.source", "needs a source")


def test_note_must_be_text(tmp_path):
    doc = reference_doc()
    doc["vehicle"]["mass"]["note"] = 3
    expect_error(write_doc(tmp_path, doc), "vehicle.mass.note", "must be a string")


@pytest.mark.parametrize("schema", [None, 2, "1", True])
def test_schema_must_be_the_integer_one(tmp_path, schema):
    doc = reference_doc()
    if schema is None:
        del doc["schema"]
    else:
        doc["schema"] = schema
    expect_error(write_doc(tmp_path, doc), "schema", "must be the integer 1")


def test_name_must_be_text(tmp_path):
    doc = reference_doc()
    doc["name"] = 12
    expect_error(write_doc(tmp_path, doc), "name", "must be a string")


# --------------------------------------------------------------------------- values

@pytest.mark.parametrize("value, fragment", [
    (True, "must be a number, got a boolean"), ("2900", "must be a number, got a string"),
    ([2900.0], "must be a number, got an array"), (None, "must be a number, got nothing")])
def test_value_of_the_wrong_type(tmp_path, value, fragment):
    doc = reference_doc()
    if value is None:
        del doc["vehicle"]["mass"]["value"]
    else:
        doc["vehicle"]["mass"]["value"] = value
    expect_error(write_doc(tmp_path, doc), "vehicle.mass.value", fragment)


@pytest.mark.parametrize("literal", ["nan", "inf", "-inf", "+nan"])
def test_nan_and_inf_literals(tmp_path, literal):
    text = REFERENCE_TEXT.replace('mass = { value = 2900.0,', f'mass = {{ value = {literal},')
    assert text != REFERENCE_TEXT
    path = tmp_path / "truck.toml"
    path.write_text(text, encoding="utf-8")
    expect_error(path, "vehicle.mass.value", "must be finite")


def test_nan_inside_a_table(tmp_path):
    doc = with_value("engine.full_load_torque", [0.0, 70.0, math.nan] + [100.0] * 8)
    expect_error(write_doc(tmp_path, doc), "engine.full_load_torque.value[2]", "must be finite")


def test_value_that_overflows_in_si(tmp_path):
    doc = with_value("stiffness.gearbox", 1e308)  # x 57.3 for N m/deg -> N m/rad
    expect_error(write_doc(tmp_path, doc), "stiffness.gearbox", "overflows")


@pytest.mark.parametrize("key", ["inertia.flywheel", "inertia.vehicle", "stiffness.tyres",
                                 "stiffness.gearbox", "vehicle.mass", "driveline.gear_ratio",
                                 "damping.reference_frequency", "actuation.lever_ratio",
                                 "actuation.strap_radius", "actuation.cover_stiffness",
                                 "engine.governor_time_constant", "damper.k1_positive"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_values(tmp_path, key, value):
    expect_error(write_doc(tmp_path, with_value(key, value)), key, "must be positive",
                 f"got {value:g}")


def test_non_positive_value_names_the_file_unit(tmp_path):
    exc = expect_error(write_doc(tmp_path, with_value("stiffness.tyres", -700.0)),
                       "stiffness.tyres")
    assert exc.reason == "must be positive, got -700 N m/deg"


@pytest.mark.parametrize("key", ["inertia.hub", "damper.hysteresis_torque",
                                 "actuation.cushion_damping", "engine.ripple_amplitude"])
def test_may_be_zero_but_not_negative(tmp_path, key):
    assert parameter(load_vehicle(write_doc(tmp_path, with_value(key, 0.0))).parameters,
                     key) == 0.0
    expect_error(write_doc(tmp_path, with_value(key, -0.5)), key, "must not be negative")


def test_grade_takes_either_sign(tmp_path):
    downhill = load_vehicle(write_doc(tmp_path, with_value("vehicle.grade", -0.05)))
    assert downhill.parameters.vehicle.grade == -0.05


@pytest.mark.parametrize("key, value, fragment", [
    ("damping.modal_damping_ratio", 1.0, "must lie in [0, 1)"),
    ("actuation.strap_angle", 90.0, "must lie in [0, 1.5708)"),
    ("actuation.strap_torque_sign", 2.0, "must lie in [-1, 1]"),
    ("lining.friction_faces", 2.5, "whole number"),
    ("engine.cylinders", 3.5, "whole number")])
def test_ranges_and_counts(tmp_path, key, value, fragment):
    expect_error(write_doc(tmp_path, with_value(key, value)), key, fragment)


@pytest.mark.parametrize("inner", [0.14, 0.2])
def test_inner_radius_not_below_outer(tmp_path, inner):
    expect_error(write_doc(tmp_path, with_value("lining.inner_radius", inner)),
                 "lining.inner_radius", "smaller than outer_radius")


def test_max_governed_speed_must_exceed_idle(tmp_path):
    expect_error(write_doc(tmp_path, with_value("engine.max_governed_speed", 800.0)),
                 "engine.max_governed_speed", "must exceed idle_speed")


def test_diaphragm_installed_past_flat(tmp_path):
    expect_error(write_doc(tmp_path, with_value("actuation.diaphragm_installed_deflection",
                                                5.5)),
                 "actuation.diaphragm_installed_deflection", "cone_height")


# --------------------------------------------------------------------------- tables

@pytest.mark.parametrize("value", [[], [5.0], 5.0, "0, 1"])
def test_table_needs_two_numbers(tmp_path, value):
    expect_error(write_doc(tmp_path, with_value("engine.full_load_speed", value)),
                 "engine.full_load_speed.value", "list of at least two numbers")


def test_table_with_a_string_point(tmp_path):
    doc = with_value("actuation.cushion_force", [0.0, "120"] + [0.0] * 6)
    expect_error(write_doc(tmp_path, doc), "actuation.cushion_force.value[1]",
                 "must be a number, got a string")


def test_table_length_mismatch(tmp_path):
    doc = with_value("engine.full_load_torque", [0.0, 70.0, 125.0])
    expect_error(write_doc(tmp_path, doc), "engine.full_load_torque", "has 3 points",
                 "engine.full_load_speed has 11")


@pytest.mark.parametrize("speeds", [
    [0.0, 400.0, 1200.0, 800.0, 1600.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0, 4400.0],
    [0.0, 400.0, 400.0, 1200.0, 1600.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0, 4400.0]])
def test_unsorted_or_repeated_table(tmp_path, speeds):
    expect_error(write_doc(tmp_path, with_value("engine.full_load_speed", speeds)),
                 "engine.full_load_speed", "strictly increasing")


def test_table_starting_below_zero(tmp_path):
    speeds = [-100.0] + REFERENCE_DOC["engine"]["full_load_speed"]["value"][1:]
    expect_error(write_doc(tmp_path, with_value("engine.full_load_speed", speeds)),
                 "engine.full_load_speed", "below zero")


def test_negative_full_load_torque(tmp_path):
    torque = [-10.0] + REFERENCE_DOC["engine"]["full_load_torque"]["value"][1:]
    expect_error(write_doc(tmp_path, with_value("engine.full_load_torque", torque)),
                 "engine.full_load_torque", "must not be negative")


def test_cushion_must_start_at_zero(tmp_path):
    force = [50.0] + REFERENCE_DOC["actuation"]["cushion_force"]["value"][1:]
    expect_error(write_doc(tmp_path, with_value("actuation.cushion_force", force)),
                 "actuation.cushion_force", "must start at (0 mm, 0 N)")
    compression = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    expect_error(write_doc(tmp_path, with_value("actuation.cushion_compression", compression)),
                 "actuation.cushion_force", "must start at (0 mm, 0 N)")


def test_cushion_force_must_rise(tmp_path):
    force = [0.0, 120.0, 380.0, 8000.0, 1450.0, 2400.0, 3800.0, 5900.0]
    expect_error(write_doc(tmp_path, with_value("actuation.cushion_force", force)),
                 "actuation.cushion_force", "strictly increasing")


@pytest.mark.parametrize("clamp", [5900.0, 7000.0])
def test_clamp_load_beyond_the_cushion_curve(tmp_path, clamp):
    expect_error(write_doc(tmp_path, with_value("actuation.clamp_load_nominal", clamp)),
                 "actuation.clamp_load_nominal", "cushion would be solid")


# --------------------------------------------------------------------------- bytes

def test_missing_file(tmp_path):
    expect_error(tmp_path / "none.toml", None, "not found")


def test_directory_instead_of_a_file(tmp_path):
    (tmp_path / "dir.toml").mkdir()
    expect_error(tmp_path / "dir.toml", None, "not a regular file")


@pytest.mark.parametrize("data", [b"", b"\n  \n"])
def test_empty_file(tmp_path, data):
    path = tmp_path / "empty.toml"
    path.write_bytes(data)
    expect_error(path, None, "file is empty")


def test_binary_junk(tmp_path):
    path = tmp_path / "junk.toml"
    path.write_bytes(b"schema = 1\n\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    expect_error(path, None, "binary content", "NUL byte", line=4)


def test_non_utf8_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('schema = 1\nname = "Camión"\n'.encode("latin-1"))
    expect_error(path, None, "not UTF-8", "0xf3", line=2)


def test_file_over_one_mebibyte_is_refused_before_parsing(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_bytes(REFERENCE_TEXT.encode() + b"#" * MAX_FILE_BYTES)
    expect_error(path, None, "the limit is 1048576")


def test_toml_syntax_error_names_its_line(tmp_path):
    lines = REFERENCE_TEXT.splitlines()
    index = next(i for i, line in enumerate(lines) if line.startswith("flywheel ="))
    lines[index] = "flywheel = { value = 0.25, unit = kg m^2 }"
    path = tmp_path / "broken.toml"
    path.write_text("\n".join(lines), encoding="utf-8")
    exc = expect_error(path, None, "TOML syntax error", line=index + 1)
    assert "(at line" not in exc.reason


@pytest.mark.parametrize("text", ["schema = " + "9" * 5000, "x = " + "[" * 3000 + "]" * 3000])
def test_toml_the_parser_cannot_hold(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text, encoding="utf-8")
    expect_error(path, None, "TOML cannot be read")


@pytest.mark.parametrize("key, value", [("inertia.hub", 1e-12), ("actuation.strap_radius", 1e12),
                                        ("stiffness.gearbox", 1e9)])
def test_implausible_magnitudes(tmp_path, key, value):
    expect_error(write_doc(tmp_path, with_value(key, value)), key, "plausible magnitude")


def test_implausible_magnitude_inside_a_table(tmp_path):
    torque = list(REFERENCE_DOC["engine"]["full_load_torque"]["value"])
    torque[3] = 1e11
    expect_error(write_doc(tmp_path, with_value("engine.full_load_torque", torque)),
                 "engine.full_load_torque[3]", "plausible magnitude")


def test_engine_whose_friction_exceeds_its_full_load_torque(tmp_path):
    expect_error(write_doc(tmp_path, with_value("engine.friction_torque_idle", 500.0)),
                 "engine.friction_torque_idle", "could not run")


# --------------------------------------------------------------------------- line numbers

def _edited_reference(tmp_path, key: str, old: str, new: str):
    """The reference file with ``old`` replaced by ``new`` on the line of ``key = {...}``,
    and that line's number (found by scanning the text, independently of the loader)."""
    lines = REFERENCE_TEXT.splitlines()
    section, name = key.split(".")
    start = lines.index(f"[{section}]")
    index = next(i for i in range(start, len(lines)) if lines[i].startswith(f"{name} ="))
    assert old in lines[index]
    lines[index] = lines[index].replace(old, new, 1)
    path = tmp_path / "edited.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path, index + 1


@pytest.mark.parametrize("key, old, new, field, fragment", [
    ("inertia.flywheel", "0.25", "-0.25", "inertia.flywheel", "must be positive"),
    ("lining.inner_radius", "0.095", "0.2", "lining.inner_radius", "outer_radius"),
    ("vehicle.mass", "2900.0", '"2900"', "vehicle.mass.value", "must be a number"),
    ("inertia.flywheel", "flywheel =", "flywhel =", "inertia.flywhel", "did you mean"),
    ("vehicle.mass", 'unit = "kg"', 'unit = "g"', "vehicle.mass.unit", "must be 'kg'")])
def test_vehicle_errors_name_the_line_of_the_key(tmp_path, key, old, new, field, fragment):
    path, line = _edited_reference(tmp_path, key, old, new)
    exc = expect_error(path, field, fragment, line=line)
    assert str(exc).startswith(f"{path}:{line}: {field}: ")


def test_a_bad_override_names_no_line_of_the_file():
    """The overridden value is not the one written at the key's line."""
    exc = expect_error(reference_vehicle_path(), "driveline.gear_ratio", "must be positive",
                       overrides={"driveline.gear_ratio": -3.89})
    assert exc.line is None


# --------------------------------------------------------------------------- [thermal]

def test_a_file_without_thermal_takes_the_reference_values_with_their_sources(tmp_path):
    """Vehicle files written before the thermal model load unchanged."""
    doc = reference_doc()
    del doc["thermal"]
    old = load_vehicle(write_doc(tmp_path, doc))
    ref = load_vehicle("reference")
    for name in SCHEMA["thermal"]:
        key = f"thermal.{name}"
        assert parameter(old.parameters, key) == parameter(ref.parameters, key)
        assert old.sources[key].startswith("packaged reference vehicle (the file has no "
                                           "[thermal])")
    assert old.parameters == ref.parameters


def test_thermal_unit_and_temperature_checks(tmp_path):
    doc = reference_doc()
    doc["thermal"]["flywheel_mass"]["unit"] = "g"
    expect_error(write_doc(tmp_path, doc), "thermal.flywheel_mass.unit", "must be 'kg'")
    expect_error(write_doc(tmp_path, with_value("thermal.initial_temperature", -300.0)),
                 "thermal.initial_temperature", "must lie in [-60, 600]")
    cold = load_vehicle(write_doc(tmp_path, with_value("thermal.initial_temperature", -25.0)))
    assert cold.parameters.thermal.initial_temperature == -25.0
    expect_error(write_doc(tmp_path, with_value("thermal.disc_convection", -1.0)),
                 "thermal.disc_convection", "must not be negative")


def test_a_plate_lighter_than_its_friction_ring_is_refused(tmp_path):
    expect_error(write_doc(tmp_path, with_value("thermal.pressure_plate_mass", 0.5)),
                 "thermal.pressure_plate_mass", "must be at least the mass of its friction ring")


def test_the_conduction_grid_must_be_the_state_layout_and_graded_outwards(tmp_path):
    expect_error(write_doc(tmp_path, with_value("thermal.face_nodes", 5.0)),
                 "thermal.face_nodes", "must be 7 (the thermal state layout")
    expect_error(write_doc(tmp_path, with_value("thermal.face_nodes", 7.5)),
                 "thermal.face_nodes", "must be a whole number")
    expect_error(write_doc(tmp_path, with_value("thermal.face_node_growth", 0.8)),
                 "thermal.face_node_growth", "must be at least 1")
