"""The input layer itself: the key-to-line locator, field rendering, Document and Spec checks.

The loaders' own tests (materials, campaigns, vehicles, policies) check the messages each file
kind gives; these check the shared pieces against texts whose lines are known by construction.
"""

from __future__ import annotations

import math

import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import (Document, Spec, bound_reason, optional, range_reason,
                                         type_name, unknown_key_reason)
from clutch_judder.inputs.locate import locate_line, parse_field, render_field

TEXT = """\
schema = 1
name = "x"

[curve]
mu = [0.4, 0.3]
"quoted.key" = 2
a.b = 3

[[criteria]]
id = "one"

[[criteria]]
id = "two"
limit = 0.0

[inertia]
flywheel = { value = 0.25, unit = "kg m^2" }
"""


@pytest.mark.parametrize("parts, line", [
    (("schema",), 1), (("curve",), 4), (("curve", "mu"), 5), (("curve", "mu", 1), 5),
    (("curve", "quoted.key"), 6), (("curve", "a", "b"), 7), (("criteria", 0, "id"), 10),
    (("criteria", 1, "id"), 13), (("criteria", 1, "limit"), 14), (("criteria", 1), 12),
    (("inertia", "flywheel", "value"), 17), (("curve", "absent"), 4), (("absent",), None),
    ((), None)])
def test_locator_finds_the_line_of_a_field(parts, line):
    assert locate_line(TEXT, parts) == line


def test_locator_without_text_finds_nothing():
    assert locate_line(None, ("a",)) is None and locate_line("", ("a",)) is None


@pytest.mark.parametrize("parts, text", [
    (("drivers", "hasty", "x"), "drivers.hasty.x"), (("matrix", 1, "materials", 0),
                                                     "matrix[1].materials[0]"),
    (("vehicle", "overrides", "driveline.gear_ratio"),
     'vehicle.overrides."driveline.gear_ratio"'), (("drivers", "Hasty!"), 'drivers."Hasty!"')])
def test_render_field(parts, text):
    assert render_field(parts) == text


_KEY = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(_KEY, st.dictionaries(_KEY, st.floats(allow_nan=False), min_size=1,
                                             max_size=4), min_size=1, max_size=4))
def test_locator_finds_every_key_tomli_w_writes(doc):
    """Oracle: the written text itself; each key's line starts with that key."""
    text = tomli_w.dumps(doc)
    lines = text.splitlines()
    for table, keys in doc.items():
        assert lines[locate_line(text, (table,)) - 1] == f"[{table}]"
        for key in keys:
            assert lines[locate_line(text, (table, key)) - 1].startswith(f"{key} = ")
            assert parse_field(render_field((table, key, 3))) == (table, key, 3)


def test_document_errors_carry_file_field_line_and_one_line_text():
    doc = Document("p.toml", TEXT)
    exc = doc.error(("criteria", 1, "limit"), "unknown key 'limit'")
    assert (exc.source, exc.field, exc.line) == ("p.toml", "criteria[1].limit", 14)
    assert str(exc) == "p.toml:14: criteria[1].limit: unknown key 'limit'"
    dotted = doc.error("criteria[1].limit", "x")
    assert dotted.line == 14 and dotted.field == "criteria[1].limit"


SPECS = (Spec("schema", "integer"), Spec("curve", "table"), optional("notes", "text"),
         optional("rate_hz", "number", low=0.0, low_open=True),
         optional("ratio", "number", low=-1.0, high=1.0, low_open=True, high_open=True))


def test_keys_reject_unknown_keys_with_a_did_you_mean_and_missing_ones():
    doc = Document("f.toml", "schema = 1\ncurv = 2\n")
    with pytest.raises(InputError) as info:
        doc.keys({"schema": 1, "curv": 2}, (), SPECS)
    assert info.value.field == "curv" and "did you mean 'curve'?" in info.value.reason
    assert info.value.line == 2
    with pytest.raises(InputError) as info:
        doc.keys({"schema": 1}, (), SPECS)
    assert info.value.field == "curve" and info.value.reason == "missing required table"
    with pytest.raises(InputError, match="known keys: schema, curve"):
        doc.keys({"schema": 1, "curve": {}, "zzzzzz": 0}, (), SPECS)


@pytest.mark.parametrize("name, value, reason", [
    ("notes", 3, "must be a string, got an integer"),
    ("rate_hz", True, "must be a number, got a boolean"),
    ("rate_hz", math.inf, "must be finite"), ("rate_hz", 0.0, "must be positive, got 0"),
    ("ratio", 1.0, "must lie in (-1, 1), got 1"), ("schema", 1.0, "must be an integer")])
def test_values_are_checked_against_their_spec(name, value, reason):
    spec = next(s for s in SPECS if s.name == name)
    with pytest.raises(InputError) as info:
        Document("f.toml").value({name: value}, ("t",), spec)
    assert info.value.field == f"t.{name}" and reason in info.value.reason


def test_values_inside_their_range_pass_and_absent_ones_default():
    doc = Document("f.toml")
    assert doc.value({"ratio": 0.5}, (), SPECS[4]) == 0.5
    assert doc.value({}, (), SPECS[3], default=7.0) == 7.0
    assert range_reason(-0.0, Spec("x", "number", low=0.0)) is None


def _at_most_ten_s(value: float) -> str | None:
    return f"{value:g} s exceeds the limit of 10 s" if value > 10.0 else None


LIMITED = optional("duration_s", "number", low=0.0, low_open=True, limit=_at_most_ten_s)
SAMPLES = optional("samples", "integer", low=1)
LAUNCHES = optional("launches", "integer", low=1, high=1000)
BAND = optional("band_hz", "numbers", length=2)


@pytest.mark.parametrize("spec, value, reason", [
    (LIMITED, -1.0, "must be positive, got -1"),           # the range is checked first
    (LIMITED, 11.0, "11 s exceeds the limit of 10 s"),      # then the limit, in its unit
    (SAMPLES, 0, "must be at least 1, got 0"),              # an integer's range in whole words
    (LAUNCHES, 1001, "must be a whole number in [1, 1000], got 1001"),
    (BAND, [5.0, 20.0, 30.0], "must be an array of 2 values, got 3"),
    (BAND, [5.0, "x"], "must be a number, got a string"),
    (BAND, 5.0, "must be an array, got a float")])
def test_limits_integer_ranges_and_number_arrays(spec, value, reason):
    """The Spec extensions the campaign's settings use: a limit after the range, integer
    ranges, arrays of numbers of a fixed length (each item named by its index)."""
    with pytest.raises(InputError) as info:
        Document("f.toml").value({spec.name: value}, ("t",), spec)
    assert info.value.reason == reason
    assert info.value.field == ("t.band_hz[1]" if value == [5.0, "x"] else f"t.{spec.name}")


def test_limited_values_inside_pass_and_arrays_become_tuples():
    doc = Document("f.toml")
    assert doc.value({"duration_s": 10.0}, (), LIMITED) == 10.0
    assert doc.value({"launches": 1000}, (), LAUNCHES) == 1000
    assert doc.value({"band_hz": [5, 20.0]}, (), BAND) == (5.0, 20.0)
    assert bound_reason(0.5, LIMITED) is None and bound_reason(12.0, LIMITED) is not None


@pytest.mark.parametrize("value, reason", [(None, "missing required key"), ("1", "a string"),
                                           (True, "a boolean"), (2, "unsupported schema 2")])
def test_schema_must_be_the_integer_version(value, reason):
    table = {} if value is None else {"schema": value}
    with pytest.raises(InputError) as info:
        Document("f.toml").schema(table, 1)
    assert "must be the integer 1" in info.value.reason and reason in info.value.reason


def test_type_names_and_a_long_listing_is_cut():
    assert [type_name(v) for v in (None, True, 1, 1.0, "", [], {})] == [
        "nothing", "a boolean", "an integer", "a float", "a string", "an array", "a table"]
    reason = unknown_key_reason("zzzz", [f"key{i}" for i in range(30)])
    assert reason.endswith(", ...") and "key11" in reason and "key12" not in reason
