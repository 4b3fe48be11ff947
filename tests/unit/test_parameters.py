"""The typed vehicle records (model/parameters.py): one declaration per parameter, read as
attributes, equal to the file's values in SI, and the only place the model reads them from."""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import math
import re
import tomllib
from pathlib import Path

import pytest

from clutch_judder.model import driveline as dv
from clutch_judder.model import parameters as pm
from clutch_judder.model.forcing import without_forcing
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.vehicle import SCHEMA, TABLE_KEYS, load_vehicle, reference_vehicle_path

REFERENCE_TEXT = reference_vehicle_path().read_text(encoding="utf-8")
REFERENCE_DOC = tomllib.loads(REFERENCE_TEXT)
SECTIONS = [key for key, value in REFERENCE_DOC.items() if isinstance(value, dict)]
# Unit factors written out here, not taken from UNIT_TO_SI: a slip in the module's table shows.
FACTORS = {"mm": 0.001, "N/mm": 1000.0, "deg": math.pi / 180.0, "rpm": math.pi / 30.0,
           "N m/deg": 180.0 / math.pi, "N m/rpm": 30.0 / math.pi}
MODEL = Path(pm.__file__).parent


def test_every_file_entry_is_one_typed_field_with_the_unit_the_file_states():
    declared = {(section, name): entry.metadata["unit"]
                for section, name, entry in pm.entries()}
    in_file = {(section, name): entry["unit"]
               for section in SECTIONS for name, entry in REFERENCE_DOC[section].items()}
    assert declared == in_file
    assert len(declared) == sum(1 for _ in pm.entries())  # no field declared twice
    assert SCHEMA == {section: {name: unit for (s, name), unit in in_file.items() if s == section}
                      for section in SECTIONS}
    assert list(SCHEMA) == SECTIONS  # the file's section order
    assert TABLE_KEYS == {f"{s}.{n}" for s in SECTIONS for n, e in REFERENCE_DOC[s].items()
                          if isinstance(e["value"], list)}


def test_the_reference_records_are_the_file_values_times_their_unit_factors():
    p = load_vehicle().parameters
    for section in SECTIONS:
        record = getattr(p, section)
        for name, entry in REFERENCE_DOC[section].items():
            factor = FACTORS.get(entry["unit"], 1.0)
            value = entry["value"]
            expected = (tuple(v * factor for v in value) if isinstance(value, list)
                        else value * factor)
            assert getattr(record, name) == expected, f"{section}.{name}"  # bit for bit
            assert pm.parameter(p, f"{section}.{name}") == expected
            assert type(getattr(record, name)) is type(expected if isinstance(value, list)
                                                       else float(expected))


def test_a_misspelt_parameter_is_an_error_not_a_default():
    p = load_vehicle().parameters
    with pytest.raises(AttributeError):
        p.actuation.clamp_load_nominl  # noqa: B018
    with pytest.raises(AttributeError):
        p.thermals  # noqa: B018
    with pytest.raises(KeyError):
        pm.parameter(p, "actuation.clamp_load_nominl")
    with pytest.raises(KeyError):
        pm.parameter(p, "wheel_radius_m")
    with pytest.raises(TypeError):  # every field must be given: none has a default
        pm.Brake(hold_torque=1.0, hold_speed=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.actuation.clamp_load_nominal = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="unknown unit"):
        pm.quantity("furlong", "a unit the loader cannot convert")


def test_the_records_key_the_model_memo_by_content():
    law = FrictionCurve.linear(0.43, 0.0)
    first = dv.model_for(load_vehicle(), law)
    again = dv.model_for(load_vehicle(), law)     # a second load of the same file: a hit
    assert again.driveline is first.driveline and again.chain is first.chain
    assert hash(load_vehicle().parameters) == hash(load_vehicle().parameters)
    off = dv.model_for(without_forcing(load_vehicle(overrides={"forcing.runout_tir": 0.1})),
                       law)
    assert off.chain is first.chain and off.forcing == first.forcing  # the unforced content
    heavier = dv.model_for(load_vehicle(overrides={"vehicle.mass": 3000.0}), law)
    assert heavier.driveline.mass_kg == 3000.0 and heavier.chain is not first.chain


def test_the_digest_is_the_file_text_and_overrides_as_before():
    """Provenance and resume compare sha256: the records must not enter it."""
    assert load_vehicle().sha256 == hashlib.sha256(REFERENCE_TEXT.encode("utf-8")
                                                   + b"[]").hexdigest()
    changed = load_vehicle(overrides={"actuation.clamp_load_nominal": 4000.0})
    assert changed.sha256 == hashlib.sha256(
        REFERENCE_TEXT.encode("utf-8") + b"[('actuation.clamp_load_nominal', 4000.0)]"
    ).hexdigest()


DOTTED = re.compile(r"^(%s)\.[a-z_{]" % "|".join(SCHEMA))


@pytest.mark.parametrize("path", sorted(p for p in MODEL.glob("*.py")
                                        if p.name not in ("vehicle.py", "parameters.py")),
                         ids=lambda p: p.name)
def test_the_model_reads_no_parameter_by_its_dotted_key(path):
    """Outside the loader, no ``v["actuation.clamp_load_nominal"]`` (or f-string of one)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Subscript):
            key = node.slice
            text = (key.value if isinstance(key, ast.Constant) and isinstance(key.value, str)
                    else ast.unparse(key) if isinstance(key, ast.JoinedStr) else "")
            if DOTTED.match(text.lstrip("f'\"")):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    assert not found, found
