"""Property tests: any file content gives a Campaign or one InputError, nothing else."""

from __future__ import annotations

import copy
import datetime
import re
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clutch_judder.campaign.expand import load_campaign
from clutch_judder.campaign.spec import Campaign
from clutch_judder.errors import InputError

from test_campaigns import BASE, MATERIAL_IDS, _material_toml

PROPERTY_SETTINGS = settings(max_examples=150, deadline=None,
                             suppress_health_check=[HealthCheck.function_scoped_fixture])
RUN_ID = re.compile(r"[a-z0-9][a-z0-9._-]*__[a-z0-9][a-z0-9._-]*__[a-z0-9][a-z0-9._-]*")

# Keys a campaign file uses, so that generated documents reach past the first key check.
VOCABULARY = ["campaign", "name", "description", "vehicle", "file", "overrides", "materials",
              "database", "drivers", "normal", "hasty", "variants", "base", "matrix",
              "simulation", "duration_s", "output_rate_hz", "scoring", "band_hz",
              "thresholds", "max_amplitude_m_s2", "min_damping_ratio", "shape",
              "pedal_release_s", "throttle", "dwell_s", "dwell_travel", "table_time_s",
              "table_travel", "start_s", "rtol", "atol", "actuation.clamp_load_nominal_n",
              "driveline.gear_ratio"]

scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-10**6, max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 0.5, 1.0, 1.5, 5.0, 6.0, 11.0, 20.0, 1000.0]),
    st.text(max_size=12),
    st.sampled_from(["linear", "hasty", "slow", "dwell", "table", "all", "paper-*",
                     "reference", "../materials", "normal", "base"] + list(MATERIAL_IDS)),
    st.dates(min_value=datetime.date(1, 1, 1)),
)
keys = st.one_of(st.sampled_from(VOCABULARY), st.text(min_size=1, max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=4)), max_leaves=12)
documents = st.dictionaries(keys, st.dictionaries(keys, values, max_size=5) | values,
                            max_size=6)


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("campaigns-properties")
    (root / "materials").mkdir()
    for material_id in MATERIAL_IDS:
        (root / "materials" / f"{material_id}.toml").write_text(_material_toml(material_id))
    (root / "campaigns").mkdir()
    return root


def check_loads_or_input_error(tree: Path, content: bytes) -> Campaign | None:
    """The property: a Campaign with well-formed unique run ids, or one InputError."""
    path = tree / "campaigns" / "prop.toml"
    path.write_bytes(content)
    try:
        campaign = load_campaign(path)
    except InputError as exc:
        assert exc.source == str(path)
        assert "\n" not in str(exc)
        return None
    ids = [run.run_id for run in campaign.runs]
    assert ids and len(ids) == len(set(ids))
    assert all(RUN_ID.fullmatch(run_id) for run_id in ids)
    return campaign


@PROPERTY_SETTINGS
@given(content=st.binary(max_size=512))
def test_arbitrary_bytes(tree, content):
    check_loads_or_input_error(tree, content)


@PROPERTY_SETTINGS
@given(text=st.text(max_size=400))
def test_arbitrary_text(tree, text):
    check_loads_or_input_error(tree, text.encode("utf-8", "surrogatepass"))


@PROPERTY_SETTINGS
@given(doc=documents)
def test_arbitrary_toml_documents(tree, doc):
    check_loads_or_input_error(tree, tomli_w.dumps(doc).encode("utf-8"))


def _paths(doc, prefix=()):
    """Every (path to a value) in a nested dict/list document."""
    if isinstance(doc, dict):
        items = doc.items()
    elif isinstance(doc, list):
        items = enumerate(doc)
    else:
        return
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


BASE_PATHS = list(_paths(BASE))


@st.composite
def mutated_campaigns(draw):
    """The valid unit campaign with one to three values replaced, deleted or added."""
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(BASE_PATHS))
        target = doc
        try:
            for key in path[:-1]:
                target = target[key]
            action = draw(st.sampled_from(["replace", "delete", "add"]))
            if action == "replace":
                target[path[-1]] = draw(values)
            elif action == "delete":
                del target[path[-1]]
            elif isinstance(target, dict):
                target[draw(keys)] = draw(values)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this path
    return doc


@PROPERTY_SETTINGS
@given(doc=mutated_campaigns())
def test_mutated_valid_campaigns(tree, doc):
    check_loads_or_input_error(tree, tomli_w.dumps(doc).encode("utf-8"))


@PROPERTY_SETTINGS
@given(cut=st.integers(min_value=0, max_value=len(tomli_w.dumps(BASE))),
       junk=st.binary(max_size=8))
def test_truncated_and_spliced_valid_file(tree, cut, junk):
    text = tomli_w.dumps(BASE).encode("utf-8")
    check_loads_or_input_error(tree, text[:cut] + junk + text[cut:])


def test_the_unmutated_base_loads(tree):
    assert check_loads_or_input_error(tree, tomli_w.dumps(BASE).encode("utf-8")) is not None
