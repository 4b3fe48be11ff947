"""Per-process memos of model parts (model/memo.py): keyed on exact content, bounded, and
the memoised model is the model built afresh."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from clutch_judder.materials.database import load_material_file
from clutch_judder.model import driveline as dv
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.memo import Memo, exact_key
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.solve.packed import pack_model
from tests.paths import MATERIALS


def test_exact_key_tells_apart_what_equality_would_not():
    assert exact_key((0.0, 1.0)) != exact_key((-0.0, 1.0))        # -0.0 == 0.0 in Python
    assert exact_key((math.nan,)) == exact_key((math.nan,))        # nan != nan, same bits
    assert exact_key((1, 2.0)) != exact_key((1.0, 2.0))            # int and float
    assert exact_key(("a", 0.1)) == exact_key(("a", 0.1))
    assert exact_key({"a": 1.0}) != exact_key((("a", 1.0),))       # a dict is tagged
    assert exact_key(0.1 + 0.2) != exact_key(0.3)                  # every bit counts


def test_exact_key_refuses_what_it_cannot_key_exactly():
    assert exact_key(np.linspace(0.0, 1.0, 2000)) is None          # may change in place
    assert exact_key((1.0, object())) is None
    assert exact_key({"table": [1.0, 2.0]}) is None                # a list may change


def test_exact_key_of_a_dataclass_is_its_type_and_every_field():
    a = FrictionCurve((0.0, 10.0), (0.43, 0.40))
    assert exact_key(a) == exact_key(FrictionCurve((0.0, 10.0), (0.43, 0.40)))
    assert exact_key(a) != exact_key(FrictionCurve((0.0, 10.0), (0.43, 0.40), 0.45))
    assert exact_key(a) != exact_key(FrictionCurve((0.0, 10.0), (0.43, 0.4000000000000001)))


def test_a_memo_builds_once_per_key_keeps_at_most_size_and_forgets_failures():
    memo, built = Memo(2), []

    def build(value):
        built.append(value)
        return value

    assert memo.get("a", lambda: build(1)) == 1
    assert memo.get("a", lambda: build(2)) == 1            # memoised: not built again
    memo.get("b", lambda: build(3))
    memo.get("a", lambda: build(4))                        # "a" is now the most recent
    memo.get("c", lambda: build(5))                        # drops "b", the least recent
    assert len(memo) == 2 and built == [1, 3, 5]
    assert memo.get("b", lambda: build(6)) == 6
    assert memo.get(None, lambda: build(7)) == 7 and memo.get(None, lambda: build(8)) == 8
    with pytest.raises(ZeroDivisionError):
        memo.get("d", lambda: 1 / 0)
    assert memo.get("d", lambda: build(9)) == 9            # a failure memoised nothing
    with pytest.raises(ValueError):
        Memo(0)


def _packed(model):
    return pack_model(model, DriverProfile())


def test_the_memoised_model_is_the_model_built_afresh():
    vehicle = load_vehicle("reference")
    for name in ("paper-mu043-n008", "organic-vtp"):  # a mu(v) curve and a mu(v, T, p) table
        law = load_material_file(MATERIALS / f"{name}.toml").law()
        fresh = dv.build_model(vehicle, law)
        for _ in range(2):  # the first call builds the parts, the second reuses them
            model = dv.model_for(vehicle, law)
            assert model.law is law
            assert _packed(model).tobytes() == _packed(fresh).tobytes()
            assert model.driveline == fresh.driveline and model.thermal == fresh.thermal
            assert model.forcing == fresh.forcing


def test_a_changed_vehicle_or_law_never_gets_a_stale_model():
    vehicle = load_vehicle("reference")
    law = FrictionCurve((0.0, 10.0), (0.43, 0.40))
    model = dv.model_for(vehicle, law)
    heavier = load_vehicle("reference", {"actuation.clamp_load_nominal": 5500.0})
    assert dv.model_for(heavier, law).chain.clamp_nominal_n == 5500.0
    # the same file hash, other values (a vehicle changed in code): its own model
    p = vehicle.parameters
    changed = dataclasses.replace(vehicle, parameters=dataclasses.replace(
        p, vehicle=dataclasses.replace(p.vehicle, mass=2000.0)))
    assert dv.model_for(changed, law).driveline.mass_kg == 2000.0
    assert dv.model_for(vehicle, law).driveline == model.driveline
    steeper = FrictionCurve((0.0, 10.0), (0.43, 0.30))
    assert dv.model_for(vehicle, steeper).mu.value(10.0, 20.0, 1.0) == 0.30
    assert dv.model_for(vehicle, law).mu.value(10.0, 20.0, 1.0) == 0.40


def test_a_scaled_material_keeps_its_file_hash_but_gets_its_own_curve():
    material = load_material_file(MATERIALS / "paper-mu043-n008.toml")
    scaled = material.scaled_mu(1.1)
    assert scaled.sha256 == material.sha256
    assert scaled.curve().mu_at(0.0) == pytest.approx(1.1 * material.curve().mu_at(0.0))
    assert material.curve() is material.curve()    # built once per exact table


def test_a_vehicle_text_parsed_once_loads_as_it_would_parsed_again():
    from clutch_judder.errors import InputError
    from clutch_judder.model import vehicle as vh

    text = vh.read_vehicle_text("reference")
    overrides = {"actuation.clamp_load_nominal_n": 4400.0, "vehicle.mass": 1900.0}
    vh.PARSED.clear()
    fresh = vh.load_vehicle_text(text, "reference", overrides)
    again = vh.load_vehicle_text(text, "reference", overrides)   # from the parsed entries
    assert again == fresh and again.sources == fresh.sources and again.sha256 == fresh.sha256
    assert vh.load_vehicle_text(text, "reference") == load_vehicle("reference")
    # an override changes its own load only, not the memoised entries
    assert vh.load_vehicle_text(text, "reference").parameters.vehicle.mass != 1900.0
    broken = text.replace('[vehicle]', '[vehicle]\nmass_typo = 1', 1)
    for _ in range(2):  # a faulty file fails every time, naming its line
        with pytest.raises(InputError, match="mass_typo"):
            vh.load_vehicle_text(broken, "reference")
