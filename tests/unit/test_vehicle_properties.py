"""Property tests: any vehicle file or override either loads or raises one InputError.

A vehicle that loads must also build into the model (``driveline.build_model``): a file the
loader accepts but the physics cannot compile is a loader bug (``_check_physics``).
"""

from __future__ import annotations

import copy
import math
import tomllib
from functools import partial

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clutch_judder.errors import InputError
from clutch_judder.model.driveline import build_model
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.parameters import parameter
from clutch_judder.model.vehicle import (SCHEMA, TABLE_KEYS, UNIT_TO_SI, Vehicle, load_vehicle,
                                         reference_vehicle_path)

REFERENCE_BYTES = reference_vehicle_path().read_bytes()
REFERENCE_DOC = tomllib.loads(REFERENCE_BYTES.decode("utf-8"))
KEYS = sorted(f"{s}.{k}" for s, keys in SCHEMA.items() for k in keys)
CURVE = FrictionCurve.linear(0.43, 0.0)
FAST = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("vehicles") / "candidate.toml"


def outcome(path, overrides=None):
    """Load; a loaded vehicle must compile. Returns the Vehicle or the InputError."""
    try:
        vehicle = load_vehicle(path, overrides)
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc)
        assert exc.source == str(path)
        return exc
    assert isinstance(vehicle, Vehicle)
    assert all(math.isfinite(v) for value in map(partial(parameter, vehicle.parameters), KEYS)
               for v in (value if isinstance(value, tuple) else (value,)))
    build_model(vehicle, CURVE)
    return vehicle


# --------------------------------------------------------------------------- strategies

finite = st.floats(allow_nan=False, allow_infinity=False)
scalars = st.one_of(st.booleans(), st.integers(-10**6, 10**6), st.floats(), st.text(max_size=8))
toml_values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=12)
documents = st.dictionaries(st.sampled_from(list(SCHEMA) + ["schema", "name", "x"]) | st.text(
    max_size=6), toml_values, max_size=6)
number_like = st.one_of(finite, st.floats(), st.integers(-10**20, 10**20), st.booleans(),
                        st.text(max_size=4), st.lists(finite, max_size=12))

MUTATIONS = ("drop_key", "drop_field", "type", "nan", "inf", "negate", "zero", "scale",
             "unit", "value", "table_point", "table_length", "extra_key")


@st.composite
def mutated_reference(draw) -> dict:
    """The reference document with one to three mutations."""
    doc = copy.deepcopy(REFERENCE_DOC)
    for _ in range(draw(st.integers(1, 3))):
        section, name = draw(st.sampled_from(KEYS)).split(".")
        entry = doc.get(section, {}).get(name)
        if not isinstance(entry, dict):
            continue
        kind = draw(st.sampled_from(MUTATIONS))
        value = entry.get("value")
        if kind == "drop_key":
            del doc[section][name]
        elif kind == "drop_field":
            entry.pop(draw(st.sampled_from(("value", "unit", "source"))), None)
        elif kind == "type":
            entry["value"] = draw(st.one_of(st.booleans(), st.text(max_size=5),
                                            st.just({"v": 1}), st.just([])))
        elif kind in ("nan", "inf"):
            entry["value"] = math.nan if kind == "nan" else draw(st.sampled_from(
                (math.inf, -math.inf)))
        elif kind in ("negate", "zero", "scale") and isinstance(value, (int, float, list)):
            factor = {"negate": -1.0, "zero": 0.0}[kind] if kind != "scale" else draw(
                st.floats(1e-6, 1e6, allow_nan=False))
            entry["value"] = ([v * factor for v in value] if isinstance(value, list)
                              else value * factor)
        elif kind == "unit":
            entry["unit"] = draw(st.sampled_from(sorted(UNIT_TO_SI)))
        elif kind == "value":
            entry["value"] = draw(number_like)
        elif kind == "table_point" and isinstance(value, list) and value:
            value[draw(st.integers(0, len(value) - 1))] = draw(finite)
        elif kind == "table_length" and isinstance(value, list):
            entry["value"] = value[:draw(st.integers(0, len(value)))]
        elif kind == "extra_key":
            doc[section][draw(st.text(min_size=1, max_size=8))] = {"value": 1.0}
    return doc


# --------------------------------------------------------------------------- properties

@FAST
@given(data=st.binary(max_size=600))
def test_arbitrary_bytes_load_or_raise_input_error(scratch, data):
    scratch.write_bytes(data)
    assert isinstance(outcome(scratch), InputError)


@FAST
@given(head=st.integers(0, len(REFERENCE_BYTES)), junk=st.binary(max_size=40))
def test_truncated_or_corrupted_reference(scratch, head, junk):
    scratch.write_bytes(REFERENCE_BYTES[:head] + junk + REFERENCE_BYTES[head + len(junk):])
    outcome(scratch)


@FAST
@given(doc=documents)
def test_random_toml_documents(scratch, doc):
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return  # not representable as TOML
    scratch.write_text(text, encoding="utf-8")
    assert isinstance(outcome(scratch), InputError)


@settings(max_examples=400, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(doc=mutated_reference())
def test_mutations_of_the_reference(scratch, doc):
    scratch.write_text(tomli_w.dumps(doc), encoding="utf-8")
    result = outcome(scratch)
    # compared as TOML text: False == 0.0 in Python, so a value mutated to a boolean would
    # make the documents compare equal
    if tomli_w.dumps(doc) == tomli_w.dumps(REFERENCE_DOC):
        assert isinstance(result, Vehicle)


@FAST
@given(overrides=st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=12), number_like,
                                 max_size=4))
def test_random_overrides_of_the_reference(overrides):
    result = outcome(reference_vehicle_path(), overrides)
    if isinstance(result, Vehicle):
        for key, value in overrides.items():
            assert result.sources[key].startswith("override")
            assert (key, value) in result.overrides


@FAST
@given(key=st.sampled_from(KEYS), factor=st.floats(0.5, 2.0))
def test_moderate_changes_of_any_scalar_still_load(key, factor):
    """Scaling any one value by 0.5-2 keeps the reference usable (no over-strict check)."""
    if key in TABLE_KEYS or key in ("lining.friction_faces", "engine.cylinders",
                                    "actuation.strap_torque_sign"):
        return
    section, name = key.split(".")
    value = REFERENCE_DOC[section][name]["value"] * factor
    result = outcome(reference_vehicle_path(), {key: value})
    if isinstance(result, InputError):  # only the documented cross-checks may object
        assert result.field in {key, "lining.inner_radius", "engine.max_governed_speed",
                                "actuation.diaphragm_installed_deflection",
                                "actuation.clamp_load_nominal",
                                "damping.modal_damping_ratio",
                                # a metal part heavier than its friction-face layer
                                "thermal.flywheel_mass",
                                "thermal.pressure_plate_mass"}, str(result)
