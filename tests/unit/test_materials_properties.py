"""Property tests: any file content either loads into a valid Material or raises InputError."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clutch_judder.materials.checks import ID_PATTERN, MU_MAX, MU_MIN
from clutch_judder.materials.curve_tables import CURVE_REQUIRED
from clutch_judder.materials.material import Material
from clutch_judder.materials.toml_file import load_material, material_to_toml, top_specs
from tests.loaders import loads_or_one_line_error

STEM = "good"
PROPERTY_SETTINGS = settings(max_examples=300, deadline=None,
                             suppress_health_check=[HealthCheck.too_slow])

VALID_TEXT = (Path(__file__).resolve().parents[2] / "materials" / "maucher-n0075.toml"
              ).read_text(encoding="utf-8").replace('id = "maucher-n0075"', f'id = "{STEM}"')


@pytest.fixture(scope="module")
def scratch():
    with tempfile.TemporaryDirectory() as directory:
        yield Path(directory) / f"{STEM}.toml"


def assert_valid(material: Material) -> None:
    """Everything the loader promises about a Material it returns."""
    assert ID_PATTERN.fullmatch(material.id) and material.id == STEM
    assert len(material.speed_m_s) == len(material.mu) >= 2
    assert all(math.isfinite(v) and v >= 0 for v in material.speed_m_s)
    assert all(b > a for a, b in zip(material.speed_m_s, material.speed_m_s[1:]))
    assert all(MU_MIN <= mu <= MU_MAX for mu in material.mu)
    assert material.mu_static is None or MU_MIN <= material.mu_static <= MU_MAX
    assert len(material.sha256) == 64
    material.curve()                              # the physics accepts it
    material_to_toml(material)                    # and it can be written back


def load_or_input_error(path: Path) -> None:
    loads_or_one_line_error(load_material, path, assert_valid)


@PROPERTY_SETTINGS
@given(data=st.binary(max_size=2000))
def test_arbitrary_bytes(scratch, data):
    scratch.write_bytes(data)
    load_or_input_error(scratch)


@PROPERTY_SETTINGS
@given(data=st.binary(max_size=60), position=st.integers(min_value=0))
def test_valid_file_with_junk_spliced_in(scratch, data, position):
    raw = VALID_TEXT.encode("utf-8")
    cut = position % (len(raw) + 1)
    scratch.write_bytes(raw[:cut] + data + raw[cut:])
    load_or_input_error(scratch)


@PROPERTY_SETTINGS
@given(text=st.text(max_size=40), position=st.integers(min_value=0),
       drop=st.integers(min_value=0, max_value=20))
def test_valid_file_with_text_edits(scratch, text, position, drop):
    cut = position % (len(VALID_TEXT) + 1)
    scratch.write_text(VALID_TEXT[:cut] + text + VALID_TEXT[cut + drop:], encoding="utf-8")
    load_or_input_error(scratch)


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(min_value=0.0, max_value=1.2),
                    st.integers(min_value=-(10**400), max_value=10**400),
                    st.integers(min_value=0, max_value=50), st.booleans())
scalars = st.one_of(numbers, st.text(max_size=20), st.sampled_from([STEM, "m/s", "1", ""]))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=6),
    st.dictionaries(st.text(max_size=8), inner, max_size=4)), max_leaves=12)
speed_arrays = st.lists(st.one_of(st.floats(min_value=-1.0, max_value=50.0), numbers),
                        max_size=8)
mu_arrays = st.lists(st.one_of(st.floats(min_value=0.0, max_value=1.2), numbers), max_size=8)
curve_keys = st.sampled_from(CURVE_REQUIRED + ("mu_units", "slip_speed", "x"))
curves = st.fixed_dictionaries(
    {}, optional={"slip_speed_unit": st.sampled_from(["m/s", "km/h", 1]),
                  "mu_unit": st.sampled_from(["1", "-", 1.0]),
                  "slip_speed_m_s": st.one_of(speed_arrays, values),
                  "mu": st.one_of(mu_arrays, values)}) | st.dictionaries(curve_keys, values)
top_keys = st.sampled_from(tuple(s.name for s in top_specs()) + ("nmae", "mu_statc", "extra"))
documents = st.fixed_dictionaries(
    {"schema": st.sampled_from([1, 1, 1, 2, "1", True]),
     "id": st.sampled_from([STEM, STEM, "Good", "other", ""]),
     "curve": st.one_of(curves, curves, values)},
    optional={key: st.one_of(st.text(max_size=30), values)
              for key in ("name", "supplier", "grade", "revision", "source",
                          "test_conditions", "notes")}
    | {"mu_static": numbers}) | st.dictionaries(top_keys, values)




def base_doc() -> dict:
    return {"schema": 1, "id": STEM, "name": "n", "supplier": "", "grade": "", "revision": "1",
            "source": "s", "test_conditions": "", "notes": "", "mu_static": 0.45,
            "curve": {"slip_speed_unit": "m/s", "mu_unit": "1",
                      "slip_speed_m_s": [0.0, 1.0, 5.0, 20.0], "mu": [0.45, 0.42, 0.4, 0.41]}}


@st.composite
def mutated_documents(draw) -> dict:
    """A valid document with a few random edits, so the deep checks are reached too."""
    doc = base_doc()
    for _ in range(draw(st.integers(min_value=0, max_value=3))):
        table = doc if draw(st.booleans()) or not isinstance(doc.get("curve"), dict) \
            else doc["curve"]
        action = draw(st.sampled_from(["replace", "delete", "add", "element", "element"]))
        keys = sorted(table)
        if action == "add":
            table[draw(st.one_of(top_keys, curve_keys, st.text(max_size=8)))] = draw(values)
        elif keys and action in ("replace", "delete"):
            key = draw(st.sampled_from(keys))
            if action == "delete":
                del table[key]
            else:
                table[key] = draw(values)
        elif action == "element" and isinstance(doc.get("curve"), dict):
            array = doc["curve"].get(draw(st.sampled_from(["slip_speed_m_s", "mu"])))
            if isinstance(array, list):
                index = draw(st.integers(min_value=0, max_value=len(array)))
                array[index:index + draw(st.integers(0, 1))] = [draw(numbers)]
    return doc


@PROPERTY_SETTINGS
@given(doc=st.one_of(documents, mutated_documents(), mutated_documents()))
def test_arbitrary_toml_documents(scratch, doc):
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):   # tomli_w cannot express every Python structure
        return
    scratch.write_text(text, encoding="utf-8")
    load_or_input_error(scratch)


valid_curves = st.lists(
    st.tuples(st.integers(min_value=0, max_value=10**6).map(lambda n: n * 1e-4),
              st.floats(min_value=MU_MIN, max_value=MU_MAX)),
    min_size=2, max_size=30, unique_by=lambda point: point[0]).map(sorted)
texts = st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=30)


@PROPERTY_SETTINGS
@given(points=valid_curves, name=texts.filter(str.strip), notes=st.text(max_size=30),
       mu_static=st.none() | st.floats(min_value=MU_MIN, max_value=MU_MAX))
def test_valid_materials_load_and_round_trip_exactly(scratch, points, name, notes, mu_static):
    """The valid side of the property: such documents always load, bit for bit."""
    doc = {"schema": 1, "id": STEM, "name": name, "supplier": "", "grade": "",
           "revision": "1", "source": "s", "test_conditions": "", "notes": notes,
           "curve": {"slip_speed_unit": "m/s", "mu_unit": "1",
                     "slip_speed_m_s": [v for v, _ in points], "mu": [m for _, m in points]}}
    if mu_static is not None:
        doc["mu_static"] = mu_static
    scratch.write_text(tomli_w.dumps(doc), encoding="utf-8")
    material = load_material(scratch)
    assert_valid(material)
    assert material.speed_m_s == tuple(v for v, _ in points)
    assert material.mu == tuple(m for _, m in points)
    assert (material.name, material.notes, material.mu_static) == (name, notes, mu_static)
    scratch.write_text(material_to_toml(material), encoding="utf-8")
    assert load_material(scratch).mu == material.mu
