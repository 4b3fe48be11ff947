"""Material files: every validation rule, round trips, CSV import, resolution, shipped data."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from clutch_judder.errors import InputError
from clutch_judder.inputs.files import MAX_FILE_BYTES
from clutch_judder.materials.checks import MU_MAX, MU_MIN
from clutch_judder.materials.database import index_by_id, load_database, resolve_materials
from clutch_judder.materials.material import Material
from clutch_judder.materials.supplier_csv import import_csv
from clutch_judder.materials.toml_file import load_material, material_to_toml, write_material

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "materials"

VALID_TEXT = """\
schema = 1
id = "lining-a"
name = "Lining A"
supplier = "ACME"
grade = "G1"
revision = "2"
source = "bench test 2024"
test_conditions = "pin-on-disc, 20 C"
notes = "a note"
mu_static = 0.45

[curve]
slip_speed_unit = "m/s"
mu_unit = "1"
slip_speed_m_s = [0.0, 1.0, 5.0, 10.0, 20.0]
mu = [0.44, 0.42, 0.40, 0.41, 0.42]
"""


def valid_doc() -> dict:
    return {"schema": 1, "id": "lining-a", "name": "Lining A", "supplier": "ACME",
            "grade": "G1", "revision": "2", "source": "bench test 2024",
            "test_conditions": "pin-on-disc, 20 C", "notes": "a note", "mu_static": 0.45,
            "curve": {"slip_speed_unit": "m/s", "mu_unit": "1",
                      "slip_speed_m_s": [0.0, 1.0, 5.0, 10.0, 20.0],
                      "mu": [0.44, 0.42, 0.40, 0.41, 0.42]}}


def write_doc(tmp_path: Path, doc: dict, stem: str = "lining-a") -> Path:
    path = tmp_path / f"{stem}.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


def write_bytes(tmp_path: Path, data: bytes, stem: str = "lining-a") -> Path:
    path = tmp_path / f"{stem}.toml"
    path.write_bytes(data)
    return path


def load_error(path: Path) -> InputError:
    with pytest.raises(InputError) as info:
        load_material(path)
    return info.value


def assert_names(err: InputError, path: Path, field: str | None, reason: str) -> None:
    """The error names the file, the field and the reason, on one line."""
    assert err.source == str(path)
    assert err.field == field
    assert reason in err.reason
    text = str(err)
    assert text.startswith(str(path)) and reason in text and "\n" not in text
    if field:
        assert f": {field}: " in text


# --------------------------------------------------------------------------- good files

def test_valid_file_loads_every_field(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text(VALID_TEXT, encoding="utf-8")
    m = load_material(path)
    assert (m.id, m.name, m.supplier, m.grade, m.revision) == \
        ("lining-a", "Lining A", "ACME", "G1", "2")
    assert m.source == "bench test 2024" and m.test_conditions == "pin-on-disc, 20 C"
    assert m.notes == "a note" and m.mu_static == 0.45
    assert m.speed_m_s == (0.0, 1.0, 5.0, 10.0, 20.0)
    assert m.mu == (0.44, 0.42, 0.40, 0.41, 0.42)
    assert all(isinstance(v, float) for v in m.speed_m_s + m.mu)
    assert m.path == path
    import hashlib
    assert m.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def test_curve_is_the_pchip_friction_curve(tmp_path):
    m = load_material(write_doc(tmp_path, valid_doc()))
    curve = m.curve()
    assert curve.mu_at(5.0) == pytest.approx(0.40)
    assert curve.static_mu == 0.45
    assert curve.mu_at(100.0) == pytest.approx(0.42)   # flat beyond the table


def test_optional_keys_may_be_omitted(tmp_path):
    doc = valid_doc()
    del doc["notes"], doc["mu_static"]
    m = load_material(write_doc(tmp_path, doc))
    assert m.notes == "" and m.mu_static is None
    assert m.curve().static_mu == pytest.approx(0.44)


def test_integer_values_are_numbers(tmp_path):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"] = [0, 1, 5, 10, 20]
    doc["mu_static"] = 1
    m = load_material(write_doc(tmp_path, doc))
    assert m.speed_m_s == (0.0, 1.0, 5.0, 10.0, 20.0) and m.mu_static == 1.0


def test_mu_bounds_are_inclusive(tmp_path):
    doc = valid_doc()
    doc["curve"]["mu"] = [MU_MAX, 0.5, 0.3, 0.2, MU_MIN]
    assert load_material(write_doc(tmp_path, doc)).mu[-1] == MU_MIN


def test_utf8_bom_and_non_ascii_text_are_accepted(tmp_path):
    path = write_bytes(tmp_path, b"\xef\xbb\xbf" + VALID_TEXT.replace(
        "Lining A", "Belag \u00c4").encode("utf-8"))
    assert load_material(path).name == "Belag \u00c4"


# --------------------------------------------------------------------------- keys

@pytest.mark.parametrize("key", ["schema", "id", "name", "supplier", "grade", "revision",
                                 "source", "test_conditions", "curve"])
def test_missing_top_level_key(tmp_path, key):
    doc = valid_doc()
    del doc[key]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, key, "missing required")


@pytest.mark.parametrize("key", ["slip_speed_unit", "mu_unit", "slip_speed_m_s", "mu"])
def test_missing_curve_key(tmp_path, key):
    doc = valid_doc()
    del doc["curve"][key]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, f"curve.{key}", "missing required key")


def test_misspelt_top_level_key_suggests_the_known_one_with_its_line(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text(VALID_TEXT.replace("mu_static", "mu_statc"), encoding="utf-8")
    err = load_error(path)
    assert_names(err, path, "mu_statc", "unknown key 'mu_statc'; did you mean 'mu_static'?")
    assert err.line == 10 and str(err).startswith(f"{path}:10: ")


def test_misspelt_curve_key_suggests_the_known_one(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text(VALID_TEXT.replace("slip_speed_m_s =", "slip_speed_ms ="), encoding="utf-8")
    err = load_error(path)
    assert_names(err, path, "curve.slip_speed_ms", "did you mean 'slip_speed_m_s'?")
    assert err.line == 15


def test_unknown_key_without_a_close_match_lists_the_known_keys(tmp_path):
    doc = valid_doc()
    doc["colour"] = "red"
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "colour", "unknown key 'colour'; known keys: schema")


def test_misspelt_table_header_names_its_line(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text(VALID_TEXT.replace("[curve]", "[curv]"), encoding="utf-8")
    err = load_error(path)
    assert_names(err, path, "curv", "unknown key 'curv'; did you mean 'curve'?")
    assert err.line == 12


def test_unknown_table_is_rejected(tmp_path):
    doc = valid_doc()
    doc["curves"] = {"mu": [0.4]}
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curves", "did you mean 'curve'?")


# --------------------------------------------------------------------------- types

@pytest.mark.parametrize("key, value, kind", [
    ("name", 3, "an integer"), ("supplier", ["x"], "an array"), ("notes", True, "a boolean"),
    ("revision", 2, "an integer"), ("id", 1.5, "a float")])
def test_text_fields_must_be_strings(tmp_path, key, value, kind):
    doc = valid_doc()
    doc[key] = value
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, key, f"must be a string, got {kind}")


def test_bool_is_not_a_number_in_mu(tmp_path):
    doc = valid_doc()
    doc["curve"]["mu"][3] = True
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.mu[3]", "must be a number, got a boolean")


def test_bool_is_not_a_number_in_mu_static(tmp_path):
    doc = valid_doc()
    doc["mu_static"] = False
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "mu_static", "must be a number, got a boolean")


def test_string_speed_is_rejected(tmp_path):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"][1] = "1.0"
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.slip_speed_m_s[1]",
                 "must be a number, got a string")


def test_curve_must_be_a_table(tmp_path):
    doc = valid_doc()
    doc["curve"] = "flat"
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve", "must be a table, got a string")


def test_curve_arrays_must_be_arrays(tmp_path):
    doc = valid_doc()
    doc["curve"]["mu"] = 0.43
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.mu", "must be an array of numbers, got a float")


@pytest.mark.parametrize("value, reason", [("1", "must be the integer 1"),
                                           (True, "must be the integer 1"),
                                           (2, "unsupported schema 2"),
                                           (0, "unsupported schema 0")])
def test_schema_must_be_1(tmp_path, value, reason):
    doc = valid_doc()
    doc["schema"] = value
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "schema", reason)


# --------------------------------------------------------------------------- values

@pytest.mark.parametrize("array, index, token", [
    ("mu", 2, "nan"), ("mu", 0, "inf"), ("slip_speed_m_s", 4, "inf"),
    ("slip_speed_m_s", 1, "nan"), ("mu", 1, "-inf")])
def test_non_finite_values_are_rejected(tmp_path, array, index, token):
    doc = valid_doc()
    doc["curve"][array][index] = float(token)
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, f"curve.{array}[{index}]", "must be finite")


def test_integer_too_large_for_a_float_is_not_finite(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text(VALID_TEXT.replace("20.0]", "1" + "0" * 400 + "]"), encoding="utf-8")
    assert_names(load_error(path), path, "curve.slip_speed_m_s[4]", "must be finite")


def test_negative_speed_is_rejected(tmp_path):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"][0] = -0.5
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.slip_speed_m_s[0]", "-0.5 m/s is negative")


def test_unsorted_speeds_are_rejected(tmp_path):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"] = [0.0, 5.0, 1.0, 10.0, 20.0]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.slip_speed_m_s[2]",
                 "must be increasing: 1 follows 5 m/s")


def test_duplicate_speeds_are_rejected(tmp_path):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"] = [0.0, 1.0, 1.0, 10.0, 20.0]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.slip_speed_m_s[2]", "duplicate slip speed 1")


def test_speeds_closer_than_the_minimum_step_are_rejected(tmp_path):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"] = [0.0, 1e-300, 5.0, 10.0, 20.0]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.slip_speed_m_s[1]",
                 "is closer than 1e-06 m/s to the previous point")


def test_speeds_above_the_plausible_maximum_are_rejected(tmp_path):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"] = [0.0, 500.0, 1000.0, 2000.0, 3000.0]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.slip_speed_m_s[1]",
                 "500 m/s is above 100 m/s (a speed in rpm or km/h?)")


@pytest.mark.parametrize("n_points", [0, 1])
def test_fewer_than_two_points(tmp_path, n_points):
    doc = valid_doc()
    doc["curve"]["slip_speed_m_s"] = [0.0, 1.0][:n_points]
    doc["curve"]["mu"] = [0.4, 0.4][:n_points]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.slip_speed_m_s",
                 f"needs at least 2 points, got {n_points}")


def test_mismatched_lengths(tmp_path):
    doc = valid_doc()
    doc["curve"]["mu"] = doc["curve"]["mu"][:4]
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.mu",
                 "has 4 values but curve.slip_speed_m_s has 5")


@pytest.mark.parametrize("value", [0.04, 1.01, 43.0, -0.4, 0.0])
def test_mu_outside_the_physical_range(tmp_path, value):
    doc = valid_doc()
    doc["curve"]["mu"][3] = value
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "curve.mu[3]",
                 f"friction coefficient {value:g} is outside the physical range [0.05, 1]")


@pytest.mark.parametrize("value", [0.01, 1.5])
def test_mu_static_outside_the_physical_range(tmp_path, value):
    doc = valid_doc()
    doc["mu_static"] = value
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "mu_static", "outside the physical range")


@pytest.mark.parametrize("key, value", [("slip_speed_unit", "km/h"), ("slip_speed_unit", "rpm"),
                                        ("mu_unit", "%"), ("mu_unit", 1)])
def test_units_other_than_m_s_and_1(tmp_path, key, value):
    doc = valid_doc()
    doc["curve"][key] = value
    path = write_doc(tmp_path, doc)
    expected = "m/s" if key == "slip_speed_unit" else "1"
    assert_names(load_error(path), path, f"curve.{key}", f'unit must be "{expected}", got')


@pytest.mark.parametrize("bad_id", ["Lining-a", "-lining", ".hidden", "a b", "a" * 65, "",
                                    "lin/ing", "li\u00f1ing"])
def test_id_pattern(tmp_path, bad_id):
    doc = valid_doc()
    doc["id"] = bad_id
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, "id", "is not a valid id")


def test_id_of_64_characters_is_the_longest_allowed(tmp_path):
    doc = valid_doc()
    doc["id"] = "a" * 64
    assert load_material(write_doc(tmp_path, doc, stem="a" * 64)).id == "a" * 64


def test_id_must_equal_the_file_stem(tmp_path):
    path = write_doc(tmp_path, valid_doc(), stem="lining-b")
    assert_names(load_error(path), path, "id",
                 "'lining-a' does not match the file name 'lining-b.toml'")


@pytest.mark.parametrize("key, value, reason", [("name", "", "must not be empty"),
                                                ("source", "  ", "must not be empty"),
                                                ("name", "two\nlines", "single line")])
def test_one_line_text_fields(tmp_path, key, value, reason):
    doc = valid_doc()
    doc[key] = value
    path = write_doc(tmp_path, doc)
    assert_names(load_error(path), path, key, reason)


def test_notes_may_span_lines(tmp_path):
    doc = valid_doc()
    doc["notes"] = "line one\nline two"
    assert load_material(write_doc(tmp_path, doc)).notes == "line one\nline two"


# --------------------------------------------------------------------------- bytes and syntax

@pytest.mark.parametrize("data", [b"", b"   \n\n\t ", b"\r\n"])
def test_empty_file(tmp_path, data):
    path = write_bytes(tmp_path, data)
    assert_names(load_error(path), path, None, "file is empty")


def test_comment_only_file(tmp_path):
    path = write_bytes(tmp_path, b"# nothing here\n")
    assert_names(load_error(path), path, None, "no material in the file")


def test_non_utf8_bytes_name_the_offset_and_line(tmp_path):
    data = VALID_TEXT.encode("utf-8").replace(b"Lining A", b"Lining \xe9")
    path = write_bytes(tmp_path, data)
    err = load_error(path)
    assert_names(err, path, None, "not UTF-8 text (byte 0xe9")
    assert err.line == 3


@pytest.mark.parametrize("data, reason", [
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary content (NUL byte"),
    (b"schema = 1\x00\x00", "binary content (NUL byte at offset 10)"),
    (b"schema = 1\nid = \"a\x07\"\n", "binary content (control character U+0007)"),
    (bytes(range(1, 32)) * 4, "binary content (control character")])
def test_binary_junk(tmp_path, data, reason):
    path = write_bytes(tmp_path, data)
    assert_names(load_error(path), path, None, reason)


def test_file_over_1_mib_is_refused_before_parsing(tmp_path, monkeypatch):
    from clutch_judder.materials import toml_file

    def must_not_parse(*_args, **_kwargs):
        raise AssertionError("parsed a file over the size limit")

    monkeypatch.setattr(toml_file.tomllib, "loads", must_not_parse)
    path = write_bytes(tmp_path, b"# " + b"x" * MAX_FILE_BYTES)
    assert_names(load_error(path), path, None, f"the limit is {MAX_FILE_BYTES}")


def test_file_of_exactly_the_limit_is_read(tmp_path):
    padding = MAX_FILE_BYTES - len(VALID_TEXT.encode()) - 3
    path = write_bytes(tmp_path, VALID_TEXT.encode() + b"\n# " + b"x" * padding)
    assert path.stat().st_size == MAX_FILE_BYTES
    assert load_material(path).id == "lining-a"


def test_toml_syntax_error_carries_tomllib_line(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text(VALID_TEXT.replace('supplier = "ACME"', 'supplier = "ACME'), encoding="utf-8")
    err = load_error(path)
    assert_names(err, path, None, "TOML syntax error: ")
    assert err.line == 4 and str(err).startswith(f"{path}:4: ")
    assert "(at line" not in str(err)


def test_toml_error_at_end_of_document_points_at_the_last_line(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text(VALID_TEXT + "mu = [0.4]", encoding="utf-8")
    err = load_error(path)
    assert_names(err, path, None, "TOML syntax error: Cannot overwrite a value")
    assert err.line == VALID_TEXT.count("\n") + 1


@pytest.mark.parametrize("text, reason", [("x = " + "[" * 5000, "TOML"),
                                          ("x = " + "1" * 5000, "TOML cannot be read")])
def test_pathological_toml_is_an_input_error(tmp_path, text, reason):
    path = write_bytes(tmp_path, text.encode())
    assert_names(load_error(path), path, None, reason)


def test_missing_file_and_directory(tmp_path):
    missing = tmp_path / "nope.toml"
    assert_names(load_error(missing), missing, None, "file not found")
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    assert_names(load_error(folder), folder, None, "not a regular file")


# --------------------------------------------------------------------------- writing

def make_material(**changes) -> Material:
    fields = dict(id="lining-a", name="Lining A", supplier="ACME", grade="G1", revision="2",
                  source="bench", test_conditions="20 C", notes="", mu_static=None,
                  speed_m_s=(0.0, 2.5, 7.0), mu=(0.41, 0.1 + 0.2, 1 / 3))
    fields.update(changes)
    return Material(**fields)


@pytest.mark.parametrize("mu_static, notes", [(None, ""), (0.47, "multi\nline \"quoted\"")])
def test_round_trip_to_toml_and_back(tmp_path, mu_static, notes):
    material = make_material(mu_static=mu_static, notes=notes)
    path = write_material(material, tmp_path / "lining-a.toml")
    loaded = load_material(path)
    assert loaded.path == path
    for field in ("id", "name", "supplier", "grade", "revision", "source", "test_conditions",
                  "notes", "mu_static", "speed_m_s", "mu"):
        assert getattr(loaded, field) == getattr(material, field), field
    assert path.read_text(encoding="utf-8") == material_to_toml(material)
    assert material_to_toml(loaded) == material_to_toml(material)


def test_write_refuses_to_overwrite_unless_asked(tmp_path):
    path = tmp_path / "lining-a.toml"
    path.write_text("original", encoding="utf-8")
    with pytest.raises(InputError, match="file exists"):
        write_material(make_material(), path)
    assert path.read_text(encoding="utf-8") == "original"
    write_material(make_material(), path, overwrite=True)
    assert load_material(path).name == "Lining A"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lining-a.toml"]  # no temp files


def test_write_requires_the_file_stem_to_be_the_id(tmp_path):
    with pytest.raises(InputError, match="must be written to 'lining-a.toml'"):
        write_material(make_material(), tmp_path / "other.toml")
    assert list(tmp_path.iterdir()) == []


def test_write_validates_and_writes_nothing_invalid(tmp_path):
    with pytest.raises(InputError) as info:
        write_material(make_material(mu=(0.4, 2.0, 0.4)), tmp_path / "lining-a.toml")
    assert info.value.field == "curve.mu[1]"
    assert list(tmp_path.iterdir()) == []


def test_write_into_a_missing_directory(tmp_path):
    with pytest.raises(InputError, match="directory does not exist"):
        write_material(make_material(), tmp_path / "no" / "lining-a.toml")


# --------------------------------------------------------------------------- CSV import

NOISY_CSV = """\
# bench run 17, pin-on-disc, 0.8 MPa
# columns: slip speed [m/s], friction coefficient, temperature [C]
slip_speed_m_s,mu,temp_c

0.0,0.4512,21
0.5,0.4387,22
1.0,0.4301,22
# a comment between points
2.0,0.4215,23
5.0,0.4188,25
10.0,0.4233,28
20.0,0.4302,31
"""


def write_csv(tmp_path: Path, text: str, name: str = "bench.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_import_noisy_csv_with_a_header_and_comments(tmp_path):
    m = import_csv(write_csv(tmp_path, NOISY_CSV), "bench-17", "Bench 17", supplier="ACME",
                   kind="exact")
    assert m.speed_m_s == (0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
    assert m.mu == (0.4512, 0.4387, 0.4301, 0.4215, 0.4188, 0.4233, 0.4302)
    assert m.source == "imported from bench.csv" and m.supplier == "ACME"
    assert m.path is None
    import hashlib
    assert m.sha256 == hashlib.sha256(material_to_toml(m).encode()).hexdigest()
    written = write_material(m, tmp_path / "bench-17.toml")
    assert load_material(written).sha256 == m.sha256


@pytest.mark.parametrize("speed_column, mu_column", [("slip_speed_m_s", "mu"), (0, 1),
                                                     ("0", "1"), ("SLIP_SPEED_M_S", " Mu ")])
def test_import_chooses_columns_by_name_or_index(tmp_path, speed_column, mu_column):
    m = import_csv(write_csv(tmp_path, NOISY_CSV), "bench-17", "Bench 17", kind="exact",
                   speed_column=speed_column, mu_column=mu_column)
    assert m.mu[0] == 0.4512


def test_import_other_column_order(tmp_path):
    text = "temp,mu,v\n20,0.40,0\n21,0.41,3\n"
    m = import_csv(write_csv(tmp_path, text), "x", "X", speed_column="v", mu_column=1,
                   kind="exact")
    assert m.speed_m_s == (0.0, 3.0) and m.mu == (0.40, 0.41)


def test_import_unknown_column_name(tmp_path):
    path = write_csv(tmp_path, NOISY_CSV)
    with pytest.raises(InputError) as info:
        import_csv(path, "x", "X", mu_column="friction")
    assert info.value.source == str(path) and info.value.field == "mu_column"
    assert "no column named 'friction'" in info.value.reason


def test_import_column_index_out_of_range(tmp_path):
    with pytest.raises(InputError, match="column 7 does not exist"):
        import_csv(write_csv(tmp_path, NOISY_CSV), "x", "X", speed_column=7)


def test_import_non_number_names_the_line(tmp_path):
    path = write_csv(tmp_path, NOISY_CSV.replace("0.4215", "n/a"))
    with pytest.raises(InputError) as info:
        import_csv(path, "x", "X", kind="exact")
    assert info.value.line == 9 and info.value.field == "column 'mu'"
    assert "'n/a' is not a number" in info.value.reason


def test_import_unsorted_speed_names_the_csv_line(tmp_path):
    path = write_csv(tmp_path, NOISY_CSV.replace("5.0,0.4188", "1.5,0.4188"))
    with pytest.raises(InputError) as info:
        import_csv(path, "x", "X", kind="exact")
    assert info.value.line == 10 and info.value.field == "curve.slip_speed_m_s[4]"
    assert "increasing" in info.value.reason and str(path) in str(info.value)


def test_import_mu_in_percent_is_rejected(tmp_path):
    path = write_csv(tmp_path, "v,mu\n0,43\n10,41\n")
    with pytest.raises(InputError) as info:
        import_csv(path, "x", "X", kind="exact")
    assert info.value.field == "column 'mu'" and info.value.line == 2


def test_import_requires_a_header_row(tmp_path):
    with pytest.raises(InputError, match="header row"):
        import_csv(write_csv(tmp_path, "0,0.4\n10,0.41\n"), "x", "X", kind="exact")


@pytest.mark.parametrize("text, reason", [("# only comments\n", "no header row"),
                                          ("v,mu\n0,0.4\n", "needs at least 2 data rows"),
                                          ("v,mu\n0\n", "missing value")])
def test_import_degenerate_csv(tmp_path, text, reason):
    with pytest.raises(InputError, match=reason):
        import_csv(write_csv(tmp_path, text), "x", "X", kind="exact")


def test_import_validates_the_id(tmp_path):
    with pytest.raises(InputError) as info:
        import_csv(write_csv(tmp_path, NOISY_CSV), "Bad Id", "X", kind="exact")
    assert info.value.field == "id"


# --------------------------------------------------------------------------- resolve, database

@pytest.fixture(scope="module")
def database():
    return load_database(SHIPPED)


def ids(materials):
    return [m.id for m in materials]


def test_resolve_exact_glob_all_sorted_and_deduplicated(database):
    got = resolve_materials(["paper-mu043-p0*", "maucher-n0075", "paper-mu043-p004"],
                            database, "c.toml", "matrix[0].materials")
    assert ids(got) == ["maucher-n0075", "paper-mu043-p004", "paper-mu043-p008",
                        "paper-mu043-p012", "paper-mu043-p016"]
    assert ids(resolve_materials(["all"], database, None, "m")) == sorted(database)
    assert ids(resolve_materials(["paper-mu043-[np]00?"], database, None, "m")) == [
        "paper-mu043-n004", "paper-mu043-n008", "paper-mu043-p004", "paper-mu043-p008"]


def test_resolve_unknown_id_suggests_and_names_the_element(database):
    with pytest.raises(InputError) as info:
        resolve_materials(["paper-*", "maucher-n075"], database, "c.toml", "matrix[1].materials")
    err = info.value
    assert err.source == "c.toml" and err.field == "matrix[1].materials[1]"
    assert "unknown material id 'maucher-n075'; did you mean 'maucher-n0075'?" in err.reason


def test_resolve_glob_matching_nothing(database):
    with pytest.raises(InputError) as info:
        resolve_materials(["ceramic-*"], database, "c.toml", "materials")
    assert info.value.field == "materials[0]" and "matches no material" in info.value.reason


@pytest.mark.parametrize("patterns, reason", [([], "is empty"), ("all", "must be a list"),
                                              ([3], "must be a string")])
def test_resolve_rejects_malformed_patterns(database, patterns, reason):
    with pytest.raises(InputError, match=reason):
        resolve_materials(patterns, database, "c.toml", "materials")


def test_resolve_is_case_sensitive(database):
    with pytest.raises(InputError):
        resolve_materials(["PAPER-*"], database, None, "m")


def test_database_is_sorted_and_holds_every_file(database):
    assert list(database) == sorted(p.stem for p in SHIPPED.glob("*.toml"))
    assert all(m.path.parent == SHIPPED for m in database.values())


def test_database_reports_the_bad_file(tmp_path):
    write_doc(tmp_path, valid_doc())
    bad = write_bytes(tmp_path, b"schema = 1\n", stem="broken")
    with pytest.raises(InputError) as info:
        load_database(tmp_path)
    assert info.value.source == str(bad)


def test_database_missing_directory(tmp_path):
    with pytest.raises(InputError, match="directory not found"):
        load_database(tmp_path / "missing")


def test_duplicate_ids_name_both_files():
    first = make_material(path=Path("a/lining-a.toml"))
    second = make_material(path=Path("b/lining-a.toml"))
    with pytest.raises(InputError) as info:
        index_by_id([first, second], "db")
    assert "a/lining-a.toml" in info.value.reason and "b/lining-a.toml" in info.value.reason


# --------------------------------------------------------------------------- shipped materials

def load_tool():
    spec = importlib.util.spec_from_file_location("make_paper_materials",
                                                  REPO / "tools" / "make_paper_materials.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SWEEP = {"paper-mu043-flat": 0.0, "paper-mu043-p004": 0.004, "paper-mu043-p008": 0.008,
         "paper-mu043-p012": 0.012, "paper-mu043-p016": 0.016, "paper-mu043-n004": -0.004,
         "paper-mu043-n008": -0.008, "paper-mu043-n012": -0.012, "paper-mu043-n016": -0.016,
         "maucher-n0075": -0.0075}


def test_shipped_files_are_what_the_tool_generates(tmp_path):
    assert load_tool().main(["--out", str(tmp_path)]) == 0
    generated = sorted(p.name for p in tmp_path.glob("*.toml"))
    assert generated == sorted(p.name for p in SHIPPED.glob("*.toml"))
    for name in generated:
        assert (tmp_path / name).read_bytes() == (SHIPPED / name).read_bytes(), name


@pytest.mark.parametrize("material_id, gradient_s_m", sorted(SWEEP.items()))
def test_linear_laws_have_the_papers_gradient_and_intercept(database, material_id,
                                                             gradient_s_m):
    curve = database[material_id].curve()
    pivot_m_s = 0.0 if material_id == "maucher-n0075" else load_tool().DEFAULT_PIVOT_M_S
    v_m_s = np.linspace(curve.v_min_m_s, curve.v_max_m_s, 101)
    assert np.allclose(curve.mu_at(v_m_s), 0.43 + gradient_s_m * (v_m_s - pivot_m_s),
                       atol=1e-12)
    assert np.allclose(curve.dmu_dv_at(v_m_s[1:-1]), gradient_s_m, atol=1e-12)
    assert curve.v_min_m_s == 0.0 and curve.v_max_m_s >= 20.0   # covers take-up slip speeds
    assert "Section 5" in database[material_id].source


def test_maucher_is_eq_24(database):
    m = database["maucher-n0075"]
    assert "eq. 24" in m.source and m.curve().mu_at(40.0) == pytest.approx(0.43 - 0.0075 * 40)


def test_steep_laws_stop_where_mu_leaves_the_physical_range(database):
    # pivot 8 m/s: n016 leaves [0.05, 1] past 31.75 m/s, n012 past 39.7 m/s
    assert database["paper-mu043-n016"].speed_m_s[-1] == 30.0
    assert database["paper-mu043-n012"].speed_m_s[-1] == 35.0
    assert database["paper-mu043-p016"].speed_m_s[-1] == 40.0
    assert database["paper-mu043-p008"].speed_m_s[-1] == 40.0
    assert "held flat" in database["paper-mu043-n016"].notes


def test_pivot_moves_the_intercept_not_the_slope(tmp_path):
    load_tool().main(["--out", str(tmp_path), "--pivot-m-s", "20"])
    for material_id, gradient_s_m in SWEEP.items():
        curve = load_material(tmp_path / f"{material_id}.toml").curve()
        if material_id == "maucher-n0075":          # measured law: eq. 24 as printed
            assert curve.mu_at(0.0) == pytest.approx(0.43)
            continue
        assert curve.mu_at(20.0) == pytest.approx(0.43)
        assert curve.mean_gradient(0.0, 40.0) == pytest.approx(gradient_s_m)
    assert "Pivot 20 m/s" in load_material(tmp_path / "paper-mu043-p004.toml").notes


def test_stribeck_falls_from_a_static_peak_then_rises(database):
    m = database["stribeck-organic"]
    curve = m.curve()
    assert curve.static_mu > curve.mu_at(0.5)
    assert curve.dmu_dv_at(0.5) < 0 and curve.dmu_dv_at(10.0) > 0
    v_min = curve.speed_m_s[int(np.argmin(curve.mu))]
    assert 1.0 <= v_min <= 3.0
    assert sum(v <= 4.0 for v in m.speed_m_s) >= 10      # dense where it bends
    assert "Armstrong-Helouvry" in m.source and "representative" in m.source


def test_lowspeed_negative_only_below_1_m_s(database):
    m = database["lowspeed-negative"]
    curve = m.curve()
    below = np.linspace(0.0, 0.95, 50)
    above = np.linspace(1.0, 40.0, 400)
    assert np.all(curve.dmu_dv_at(below) < 0)
    assert np.all(curve.dmu_dv_at(above) >= -1e-12)
    assert sum(v <= 1.0 for v in m.speed_m_s) >= 8
    assert "Kani" in m.source and "representative" in m.source


def test_every_shipped_material_states_its_source_and_stays_in_range(database):
    assert len(database) >= 12
    for m in database.values():
        assert m.source and m.test_conditions and m.notes
        assert all(MU_MIN <= mu <= MU_MAX for mu in m.mu)
        assert all(math.isfinite(v) for v in m.speed_m_s)


# --------------------------------------------------------------------------- any material file

def test_a_csv_and_its_toml_load_to_the_same_curve(tmp_path):
    """Every command takes a material as TOML or CSV: both paths give the same mu-v table."""
    from clutch_judder.materials.database import is_material_file, load_material_file

    csv_path = tmp_path / "Rig Export 7.csv"
    csv_path.write_text("v_m_s,mu\n0.0,0.45\n1.0,0.44\n5.0,0.42\n", encoding="utf-8")
    from_csv = load_material_file(csv_path, imported_by="a test", kind="exact")
    assert from_csv.id == "rig-export-7" and "imported by a test" in from_csv.test_conditions
    toml_path = write_material(from_csv, tmp_path / f"{from_csv.id}.toml")
    from_toml = load_material_file(toml_path)
    assert (from_toml.speed_m_s, from_toml.mu) == (from_csv.speed_m_s, from_csv.mu)
    assert load_material_file(csv_path, material_id="given", kind="exact").id == "given"
    assert is_material_file(str(csv_path)) and is_material_file("x.toml")
    assert not is_material_file("paper-mu043-flat") and not is_material_file("paper-*")


def test_a_bad_csv_given_as_a_material_names_its_line(tmp_path):
    from clutch_judder.materials.database import load_material_file

    csv_path = tmp_path / "curve.csv"
    csv_path.write_text("v_m_s,mu\n0.0,0.45\n1.0,4.4\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_material_file(csv_path)
    assert info.value.line == 3 and info.value.field == "column 'mu'"
