"""Bad-input cases of issues 5 and 10, shared by tests/integration/test_bad_input.py and
tools/bad_input_table.py.

Each case is one malformed file of one kind (material file, supplier CSV, campaign file,
vehicle file, policy file, regression baseline, campaign archive) and the fragments its
error line must contain. Each kind has ``ROUTES``: every command that reads a file of that
kind, with the command line that makes it read the case's file. ``run_case`` puts the file
in a scratch directory, invokes the real command through typer's CliRunner and reports the
exit code, the stderr lines and whether anything was written.
"""

from __future__ import annotations

import copy
import io
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import tomli_w

from clutch_judder.archive.schema import result_schema
from tests.paths import BASELINE, CAMPAIGNS, MATERIALS, REPO

GOOD_MATERIAL_ID = "paper-mu043-n004"
SURFACE_MATERIAL_ID = "organic-vtp"
VEHICLE_FILE = REPO / "src" / "clutch_judder" / "data" / "vehicles" / "reference.toml"
SIGNOFF_CAMPAIGN = CAMPAIGNS / "signoff.toml"
REGRESSION_CAMPAIGN = CAMPAIGNS / "regression.toml"
HUGE_BYTES = (1 << 20) + 4096  # just over every loader's 1 MiB limit

@dataclass(frozen=True)
class Case:
    """One malformed input: ``content()`` gives the file's bytes; ``expect`` the fragments
    the error line must hold besides the file name."""

    kind: str
    name: str
    content: Callable[[], bytes] | None  # None: the file does not exist
    expect: tuple[str, ...] = ()
    known_gap: str = ""  # a loader bug reported to its owner; the test expects it to fail
    path_fault: str = ""  # the file's path itself is bad: one of PATH_FAULTS (issue 21)

    @property
    def id(self) -> str:
        return f"{self.kind}-{self.name}"


# --------------------------------------------------------------------------- base documents

def _material_doc() -> dict:
    return tomllib.loads((MATERIALS / f"{GOOD_MATERIAL_ID}.toml").read_text(encoding="utf-8"))


def _surface_doc() -> dict:
    """The shipped mu(v, T, p) material (schema 2 [surface]) under the good material's id."""
    doc = tomllib.loads((MATERIALS / f"{SURFACE_MATERIAL_ID}.toml").read_text(encoding="utf-8"))
    return doc | {"id": GOOD_MATERIAL_ID}


def _campaign_doc() -> dict:
    return {
        "campaign": {"name": "bad-input", "description": "one run"},
        "vehicle": {"file": "reference"},
        "materials": {"database": str(MATERIALS)},
        "drivers": {"normal": {"shape": "linear", "pedal_release_s": 5.0}},
        "matrix": [{"materials": ["paper-mu043-flat"], "drivers": ["normal"]}],
        "simulation": {"duration_s": 6.0, "output_rate_hz": 1000.0},
        "scoring": {"band_hz": [5.0, 20.0]},
        "thresholds": {"max_amplitude_m_s2": 0.3, "min_damping_ratio": 0.0},
    }


def _vehicle_doc() -> dict:
    return tomllib.loads(VEHICLE_FILE.read_text(encoding="utf-8"))


def _edit(base: Callable[[], dict], change: Callable[[dict], object]) -> Callable[[], bytes]:
    """Bytes of ``base()`` after ``change`` mutates it in place."""
    def content() -> bytes:
        doc = copy.deepcopy(base())
        change(doc)
        return tomli_w.dumps(doc).encode("utf-8")
    return content


def _set(doc: dict, dotted: str, value) -> None:
    *parents, last = dotted.split(".")
    for part in parents:
        doc = doc[part]
    doc[last] = value


def _drop(doc: dict, dotted: str) -> None:
    *parents, last = dotted.split(".")
    for part in parents:
        doc = doc[part]
    del doc[last]


def _rename(doc: dict, dotted: str, new: str) -> None:
    *parents, last = dotted.split(".")
    for part in parents:
        doc = doc[part]
    doc[new] = doc.pop(last)


def _raw(data: bytes) -> Callable[[], bytes]:
    return lambda: data


def _huge(base: Callable[[], dict]) -> Callable[[], bytes]:
    def content() -> bytes:
        text = tomli_w.dumps(base()).encode("utf-8")
        return text + b"# padding\n" * ((HUGE_BYTES - len(text)) // 10 + 1)
    return content


def _syntax_error(base: Callable[[], dict]) -> Callable[[], bytes]:
    def content() -> bytes:
        lines = tomli_w.dumps(base()).splitlines()
        lines.insert(2, "this line = = broken")
        return "\n".join(lines).encode("utf-8")
    return content


BINARY = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x01\x00"
LATIN1 = 'name = "Belag für Prüfstand"\n'.encode("latin-1")


def _bytes_cases(kind: str, base: Callable[[], dict]) -> list[Case]:
    """Empty, binary, non-UTF-8, enormous and unparsable files: every loader must refuse."""
    return [Case(kind, "empty-file", _raw(b""), ("empty",)),
            Case(kind, "binary-junk", _raw(BINARY), ("binary",)),
            Case(kind, "not-utf8", _raw(LATIN1), ("UTF-8",)),
            Case(kind, "enormous-file", _huge(base), ("1048576",)),
            Case(kind, "toml-syntax-error", _syntax_error(base), ("TOML", ":3:"))]


# --------------------------------------------------------------------------- materials

def _material(name: str, change, *expect: str) -> Case:
    return Case("material", name, _edit(_material_doc, change), expect)


MATERIAL_CASES = [
    _material("missing-key", lambda d: _drop(d, "source"), "source", "missing"),
    _material("misspelt-key", lambda d: _rename(d, "supplier", "suplier"), "did you mean"),
    _material("misspelt-table", lambda d: _rename(d, "curve", "curv"), "curv"),
    _material("wrong-type", lambda d: _set(d, "curve.mu", "0.43"), "curve.mu", "array"),
    _material("mu-nan", lambda d: d["curve"]["mu"].__setitem__(1, math.nan),
              "curve.mu[1]", "finite"),
    _material("speed-inf", lambda d: d["curve"]["slip_speed_m_s"].__setitem__(-1, math.inf),
              "slip_speed_m_s", "finite"),
    _material("negative-speed", lambda d: d["curve"]["slip_speed_m_s"].__setitem__(0, -1.0),
              "slip_speed_m_s[0]", "negative"),
    _material("unsorted-speeds", lambda d: d["curve"]["slip_speed_m_s"].reverse(),
              "slip_speed_m_s[1]", "increasing"),
    _material("duplicate-speed", lambda d: d["curve"]["slip_speed_m_s"].__setitem__(
        1, d["curve"]["slip_speed_m_s"][0]), "slip_speed_m_s[1]", "duplicate"),
    _material("mu-in-percent", lambda d: _set(d, "curve.mu", [m * 100 for m in d["curve"]["mu"]]),
              "curve.mu[0]", "physical range"),
    _material("single-point", lambda d: d["curve"].update(slip_speed_m_s=[0.0], mu=[0.43]),
              "slip_speed_m_s", "at least 2"),
    _material("length-mismatch", lambda d: d["curve"]["mu"].pop(), "curve.mu", "values but"),
    _material("wrong-unit", lambda d: _set(d, "curve.slip_speed_unit", "rpm"),
              "slip_speed_unit", "m/s"),
    _material("id-not-file-name", lambda d: _set(d, "id", "other-id"), "id", "file name"),
    *_bytes_cases("material", _material_doc),
    # schema 2, a mu(v, T, p) table ([surface])
    *[Case("material", f"surface-{name}", _edit(_surface_doc, change), expect) for
      name, change, expect in (
        ("unknown-axis", lambda d: _rename(d, "surface.pressure_mpa", "humidity_pct"),
         ("surface.humidity_pct", "unknown key")),
        ("non-increasing-axis", lambda d: d["surface"]["temperature_c"].__setitem__(2, 90.0),
         ("surface.temperature_c[2]", "strictly increasing")),
        ("wrong-mu-shape", lambda d: d["surface"]["mu"][3].pop(),
         ("surface.mu[3]", "rows but surface.pressure_mpa has 4")),
        ("mu-nan", lambda d: d["surface"]["mu"][1][2].__setitem__(4, math.nan),
         ("surface.mu[1][2][4]", "finite")),
        ("negative-mu", lambda d: d["surface"]["mu"][0][0].__setitem__(0, -0.4),
         ("surface.mu[0][0][0]", "physical range")),
        ("temperature-in-kelvin", lambda d: _set(d, "surface.temperature_c", [
            t + 273.15 for t in d["surface"]["temperature_c"]]),
         ("surface.temperature_c[6]", "outside [-60, 600]", "kelvin")),
        ("axis-unit", lambda d: _set(d, "surface.temperature_unit", "K"),
         ("surface.temperature_unit", "degC")),
        ("interpolation-unstated", lambda d: _drop(d, "surface.interpolation"),
         ("surface.interpolation", "missing")),
        ("no-axis", lambda d: [_drop(d, f"surface.{k}") for k in (
            "temperature_c", "temperature_unit", "pressure_mpa", "pressure_unit")],
         ("surface", "temperature_c or pressure_mpa axis")),
        ("schema-1", lambda d: _set(d, "schema", 1), ("schema", "must be the integer 2")),
      )],
]

# --------------------------------------------------------------------------- supplier CSVs

GOOD_CSV = "v_m_s,mu\n0.0,0.45\n1.0,0.44\n5.0,0.42\n"


def _csv(name: str, text: str, *expect: str) -> Case:
    return Case("csv", name, _raw(text.encode("utf-8")), expect)


CSV_CASES = [
    _csv("header-only", "v_m_s,mu\n", "at least 2"),
    _csv("single-point", "v_m_s,mu\n0.0,0.45\n", "at least 2"),
    _csv("no-header", "0.0,0.45\n1.0,0.44\n", ":1:", "header"),
    _csv("not-a-number", GOOD_CSV + "7.0,high\n", ":5:", "column 'mu'", "not a number"),
    _csv("missing-value", GOOD_CSV + "7.0,\n", ":5:", "missing value"),
    _csv("nan", GOOD_CSV + "7.0,nan\n", ":5:", "finite"),
    _csv("inf-speed", GOOD_CSV + "inf,0.41\n", ":5:", "finite"),
    _csv("negative-speed", "v_m_s,mu\n-1.0,0.45\n1.0,0.44\n", ":2:", "negative"),
    _csv("unsorted", GOOD_CSV + "2.0,0.41\n", ":5:", "increasing"),
    _csv("duplicate-speed", GOOD_CSV + "5.0,0.41\n", ":5:", "duplicate"),
    _csv("mu-in-percent", "v_m_s,mu\n0.0,45\n1.0,44\n", ":2:", "physical range"),
    _csv("speed-in-rpm", "n_rpm,mu\n0.0,0.45\n1500.0,0.44\n", ":3:", "rpm"),
    Case("csv", "empty-file", _raw(b""), ("empty",)),
    Case("csv", "binary-junk", _raw(BINARY), ("binary",)),
    Case("csv", "not-utf8", _raw("v_m_s,mu\n0.0,0.45 # Prüf\n".encode("latin-1")), ("UTF-8",)),
    Case("csv", "enormous-file", _raw(GOOD_CSV.encode() * (HUGE_BYTES // len(GOOD_CSV) + 1)),
         ("1048576",)),
]

# A rig CSV imported as a mu(v, T, p) table (materials import --temperature-column ...).
GOOD_SURFACE_CSV = "v_m_s,temperature (C),pressure (bar),mu\n" + "".join(
    f"{v},{t},{p},{0.45 - 0.0004 * t - 0.002 * v:.4f}\n" for t in (20, 300) for p in (1, 5)
    for v in (0, 5))


def _surface_csv(name: str, text: str, *expect: str) -> Case:
    return Case("surface-csv", name, _raw(text.encode("utf-8")), expect)


SURFACE_CSV_CASES = [
    _surface_csv("off-grid", GOOD_SURFACE_CSV.rsplit("\n", 2)[0] + "\n",
                 "do not lie on a grid", "temperature 300 C, pressure 0.5 MPa, slip speed 5"),
    _surface_csv("repeated-point", GOOD_SURFACE_CSV + "5,300,5,0.3\n", ":10:", "repeats",
                 "line 9"),
    _surface_csv("one-temperature", GOOD_SURFACE_CSV.replace(",300,", ",20,"),
                 "temperature_column", "one value"),
    _surface_csv("temperature-in-kelvin", GOOD_SURFACE_CSV.replace("(C)", "(K)"),
                 "temperature_column", "is in 'k'", "degC"),
    _surface_csv("not-a-number", GOOD_SURFACE_CSV.replace("5,300,5", "5,hot,5"), ":9:",
                 "column 'temperature (C)'", "not a number"),
    _surface_csv("no-such-column", GOOD_SURFACE_CSV.replace("pressure (bar)", "load (bar)"),
                 "pressure_column", "no column named"),
]

# --------------------------------------------------------------------------- campaigns

def _campaign(name: str, change, *expect: str) -> Case:
    return Case("campaign", name, _edit(_campaign_doc, change), expect)


def _huge_matrix(doc: dict) -> None:
    """101 drivers x 100 variants of one material: 10,100 runs, over the 10,000 limit."""
    doc["drivers"] = {f"d{i:03d}": {"shape": "linear", "pedal_release_s": 5.0}
                      for i in range(101)}
    doc["variants"] = {f"v{i:03d}": {} for i in range(100)}
    doc["matrix"] = [{"materials": ["paper-mu043-flat"], "drivers": sorted(doc["drivers"])}]


# Issue 21: values that pass every type and sign check but would fail every run with a
# MemoryError (or plan a campaign far beyond any measured one): refused by their bound.
BOUND_CASES = [
    _campaign("huge-output-rate", lambda d: _set(d, "simulation.output_rate_hz", 1e9),
              "simulation.output_rate_hz", "limit of 100000 Hz"),
    _campaign("largest-output-rate", lambda d: _set(d, "simulation.output_rate_hz", 9.2e18),
              "simulation.output_rate_hz", "limit of 100000 Hz"),
    _campaign("huge-duration", lambda d: _set(d, "simulation.duration_s", 1e6),
              "simulation.duration_s", "limit of 600 s"),
    _campaign("too-many-samples", lambda d: (_set(d, "simulation.duration_s", 500.0),
                                             _set(d, "simulation.output_rate_hz", 50000.0)),
              "simulation.output_rate_hz", "samples per run", "1,000,000"),
    _campaign("tiny-pedal-release", lambda d: _set(d, "drivers.normal.pedal_release_s", 1e-300),
              "drivers.normal.pedal_release_s", "limit of 0.001 s"),
    _campaign("huge-throttle-ramp", lambda d: _set(d, "drivers.normal.throttle_ramp_s", 1.7e308),
              "drivers.normal.throttle_ramp_s", "limit of 600 s"),
    _campaign("huge-throttle-start", lambda d: _set(d, "drivers.normal.throttle_start_s", 1e300),
              "drivers.normal.throttle_start_s", "limit of 600 s"),
    _campaign("huge-campaign", _huge_matrix, "matrix[0]", "10,100 result rows", "--allow-large"),
]

CAMPAIGN_CASES = [
    _campaign("database-name-too-long", lambda d: _set(d, "materials.database", "n" * 5000),
              "materials.database", "name too long"),
    _campaign("vehicle-name-too-long", lambda d: _set(d, "vehicle.file", "n" * 5000 + ".toml"),
              "vehicle.file", "name too long"),
    _campaign("missing-name", lambda d: _drop(d, "campaign.name"), "campaign", "name"),
    _campaign("misspelt-table", lambda d: _rename(d, "simulation", "simulaton"),
              "did you mean 'simulation'"),
    _campaign("misspelt-key", lambda d: _rename(d, "simulation.duration_s", "duraton_s"),
              "simulation.duraton_s", "did you mean"),
    _campaign("wrong-type", lambda d: _set(d, "simulation.duration_s", "6"),
              "simulation.duration_s", "number"),
    _campaign("nan-duration", lambda d: _set(d, "simulation.duration_s", math.nan),
              "simulation.duration_s", "finite"),
    _campaign("negative-duration", lambda d: _set(d, "simulation.duration_s", -6.0),
              "simulation.duration_s", "positive"),
    _campaign("negative-sample-rate", lambda d: _set(d, "simulation.output_rate_hz", -1000.0),
              "simulation.output_rate_hz", "positive"),
    _campaign("sample-rate-below-band", lambda d: _set(d, "simulation.output_rate_hz", 30.0),
              "output_rate_hz", "alias"),
    _campaign("band-reversed", lambda d: _set(d, "scoring.band_hz", [20.0, 5.0]),
              "scoring.band_hz", "low < high"),
    _campaign("damping-threshold-impossible", lambda d: _set(d, "thresholds.min_damping_ratio",
                                                              1.5),
              "thresholds.min_damping_ratio", "(-1, 1)"),
    _campaign("series-zero-launches", lambda d: _set(d, "drivers.normal.launches", 0),
              "drivers.normal.launches", "whole number in [1, 1000]"),
    _campaign("series-fractional-launches", lambda d: _set(d, "drivers.normal.launches", 2.5),
              "drivers.normal.launches", "integer"),
    _campaign("series-negative-rest", lambda d: (_set(d, "drivers.normal.launches", 3),
                                                 _set(d, "drivers.normal.rest_s", -30.0)),
              "drivers.normal.rest_s", "must not be negative"),
    _campaign("series-rest-without-launches", lambda d: _set(d, "drivers.normal.rest_s", 30.0),
              "drivers.normal.rest_s", "only used with launches > 1"),
    _campaign("series-misspelt-key", lambda d: _set(d, "drivers.normal.launchs", 3),
              "drivers.normal.launchs", "did you mean 'launches'"),
    _campaign("duration-before-release", lambda d: _set(d, "simulation.duration_s", 2.0),
              "simulation.duration_s", "releases the pedal"),
    _campaign("unknown-material-id", lambda d: _set(d, "matrix", [
        {"materials": ["paper-mu043-flatt"], "drivers": ["normal"]}]),
              "matrix[0].materials[0]", "unknown material id", "did you mean"),
    _campaign("glob-matches-nothing", lambda d: _set(d, "matrix", [
        {"materials": ["supplier-x-*"], "drivers": ["normal"]}]),
              "matrix[0].materials[0]", "matches no material"),
    _campaign("unknown-driver-shape", lambda d: _set(d, "drivers.normal.shape", "zigzag"),
              "drivers.normal.shape", "unknown pedal shape"),
    _campaign("undefined-driver", lambda d: _set(d, "matrix", [
        {"materials": ["paper-mu043-flat"], "drivers": ["hasty"]}]),
              "matrix[0].drivers", "unknown driver"),
    _campaign("negative-pedal-release", lambda d: _set(d, "drivers.normal.pedal_release_s", -5.0),
              "drivers.normal.pedal_release_s", "positive"),
    _campaign("no-matrix", lambda d: _drop(d, "matrix"), "zero runs"),
    _campaign("database-missing", lambda d: _set(d, "materials.database", "/nonexistent/x"),
              "materials.database", "not a directory"),
    _campaign("vehicle-file-missing", lambda d: _set(d, "vehicle.file", "no-such-vehicle.toml"),
              "vehicle.file", "not found"),
    *_bytes_cases("campaign", _campaign_doc),
    *BOUND_CASES,
]

# --------------------------------------------------------------------------- vehicles
# Written to vehicle.toml, which a good campaign names in [vehicle] file.

def _vehicle(name: str, change, *expect: str) -> Case:
    return Case("vehicle", name, _edit(_vehicle_doc, change), expect)


def _vehicle_value(key: str, value) -> Callable[[dict], None]:
    return lambda d: _set(d, f"{key}.value", value)


VEHICLE_CASES = [
    _vehicle("missing-table", lambda d: _drop(d, "engine"), "engine", "missing required table"),
    _vehicle("missing-key", lambda d: _drop(d, "inertia.hub"), "inertia.hub", "missing entry"),
    _vehicle("misspelt-key", lambda d: _rename(d, "inertia.flywheel", "flywhel"),
             "inertia.flywhel", "did you mean 'flywheel'"),
    _vehicle("wrong-unit", lambda d: _set(d, "stiffness.gearbox.unit", "N m/rad"),
             "stiffness.gearbox.unit", "N m/deg"),
    _vehicle("missing-source", lambda d: _drop(d, "vehicle.mass.source"),
             "vehicle.mass.source", "needs a source"),
    _vehicle("wrong-type", _vehicle_value("vehicle.mass", "2900"), "vehicle.mass.value",
             "must be a number"),
    _vehicle("nan", _vehicle_value("vehicle.mass", math.nan), "vehicle.mass.value", "finite"),
    _vehicle("negative-inertia", _vehicle_value("inertia.flywheel", -0.25), "inertia.flywheel",
             "positive"),
    _vehicle("zero-stiffness", _vehicle_value("stiffness.tyres", 0.0), "stiffness.tyres",
             "positive"),
    _vehicle("inner-radius-above-outer", _vehicle_value("lining.inner_radius", 0.2),
             "lining.inner_radius", "outer_radius"),
    _vehicle("unsorted-table", lambda d: d["engine"]["full_load_speed"]["value"].reverse(),
             "engine.full_load_speed", "increasing"),
    _vehicle("table-length-mismatch", lambda d: d["engine"]["full_load_torque"]["value"].pop(),
             "engine.full_load_torque", "points"),
    _vehicle("thermal-wrong-unit", lambda d: _set(d, "thermal.disc_mass.unit", "g"),
             "thermal.disc_mass.unit", "must be 'kg'"),
    _vehicle("thermal-below-absolute-zero", _vehicle_value("thermal.initial_temperature",
                                                           -300.0),
             "thermal.initial_temperature", "must lie in"),
    _vehicle("clamp-beyond-cushion", _vehicle_value("actuation.clamp_load_nominal", 1e5),
             "actuation.clamp_load_nominal", "cushion"),
    *_bytes_cases("vehicle", _vehicle_doc),
]

# Campaign overrides into the (good) reference vehicle: the campaign file is the bad one.
OVERRIDE_CASES = [
    _campaign("override-unknown-key", lambda d: _set(d, "vehicle.overrides",
                                                     {"driveline.gear_ratoi": 4.0}),
              "vehicle.overrides", "did you mean 'driveline.gear_ratio'"),
    _campaign("override-wrong-type", lambda d: _set(d, "vehicle.overrides",
                                                    {"driveline.gear_ratio": "3.89"}),
              "vehicle.overrides", "must be a number"),
    _campaign("override-negative", lambda d: _set(d, "vehicle.overrides",
                                                  {"driveline.gear_ratio": -3.89}),
              "driveline.gear_ratio", "positive"),
]

# --------------------------------------------------------------------------- policies

POLICY_FILE = REPO / "src" / "clutch_judder" / "data" / "policies" / "signoff.toml"


def _policy_doc() -> dict:
    return tomllib.loads(POLICY_FILE.read_text(encoding="utf-8"))


def _policy(name: str, change, *expect: str) -> Case:
    return Case("policy", name, _edit(_policy_doc, change), expect)


# The index a criterion appended to the shipped policy gets (its criteria count: a criterion
# added to the policy moves it, as max_peak_amplitude's did).
APPENDED = f"criteria[{len(_policy_doc()['criteria'])}]"


def _contradict(doc: dict) -> None:
    doc["criteria"].append({**doc["criteria"][2], "id": "damping-max", "bound": "max",
                            "threshold": -0.1})


def _probability(**changes):
    """Append a kind = "probability" criterion (``APPENDED``) with ``changes``."""
    criterion = {"kind": "probability", "id": "p-judder", "title": "P judder",
                 "column": "amplitude_m_s2", "limit": 0.3, "p_max": 0.01,
                 "confidence": 0.9, "unit": "m/s^2", "basis": "issue 12's example"}
    criterion.update(changes)
    return lambda doc: doc["criteria"].append({k: v for k, v in criterion.items()
                                               if v is not None})


POLICY_CASES = [
    _policy("misspelt-key", lambda d: _rename(d["criteria"][1], "threshold", "thresold"),
            "criteria[1].thresold", "did you mean 'threshold'"),
    _policy("wrong-type", lambda d: d["criteria"][4].__setitem__("threshold", "0.3"),
            "criteria[4].threshold", "must be a number"),
    _policy("unknown-column", lambda d: d["criteria"][0].__setitem__("column", "dmu_dv"),
            "criteria[0].column", "not a numeric results column"),
    _policy("contradicting-limits", _contradict, f"{APPENDED}.threshold", "contradicts"),
    _policy("negative-extrapolation", lambda d: _set(d, "extrapolation.max_beyond_table_m_s",
                                                     -1.0),
            "extrapolation.max_beyond_table_m_s", "must not be negative"),
    _policy("schema-2", lambda d: _set(d, "schema", 2), "schema", "must be the integer 1"),
    _policy("regression-unknown-column", lambda d: d["regression"]["exact"].append("nope"),
            "regression.exact[", "not a results column"),
    _policy("probability-p-max-above-1", _probability(p_max=1.5), f"{APPENDED}.p_max",
            "must lie in (0, 1)"),
    _policy("probability-with-threshold", _probability(threshold=0.3),
            f"{APPENDED}.threshold", "not `threshold`"),
    _policy("probability-limit-from-unknown", _probability(limit=None, limit_from="amplitud"),
            f"{APPENDED}.limit_from", "not the id of a bound criterion"),

    Case("policy", "empty-file", _raw(b""), ("empty",)),
    Case("policy", "binary-junk", _raw(BINARY), ("binary",)),
    Case("policy", "not-utf8", _raw(LATIN1), ("UTF-8",)),
    Case("policy", "enormous-file", _raw(b"# padding\n" * (HUGE_BYTES // 10 + 1)), ("1048576",)),
    Case("policy", "toml-syntax-error", _raw(b"schema = 1\n[policy\n"), ("TOML",)),
    Case("policy", "toml-too-deep", _raw(b"x = " + b"[" * 3000 + b"]" * 3000), ("TOML",)),
    Case("policy", "missing-everything", _raw(b"schema = 1\n"), ("policy",)),
]

# --------------------------------------------------------------------------- baselines, archives
# Parquet files the tool wrote (or something else under their name).

def _parquet(table: pa.Table, metadata: dict | None = None) -> Callable[[], bytes]:
    def content() -> bytes:
        buffer = io.BytesIO()
        pq.write_table(table.replace_schema_metadata(metadata), buffer)
        return buffer.getvalue()
    return content


def _baseline_without_tolerances() -> bytes:
    table = pq.read_table(BASELINE)
    meta = dict(table.schema.metadata)
    provenance = {k: v for k, v in __import__("json").loads(meta[b"clutch_judder"]).items()
                  if k != "regression_tolerances"}
    meta[b"clutch_judder"] = __import__("json").dumps(provenance).encode()
    return _parquet(table, meta)()


NOT_RESULTS = pa.table({"run_id": ["a"], "x": [1.0]})

BASELINE_CASES = [
    Case("baseline", "empty-file", _raw(b""), ("not a baseline",)),
    Case("baseline", "binary-junk", _raw(BINARY), ("not a baseline",)),
    Case("baseline", "text-file", _raw(b"run_id,status\na,ok\n"), ("not a baseline",)),
    Case("baseline", "no-provenance", _parquet(NOT_RESULTS), ("not a baseline", "provenance")),
    Case("baseline", "lacks-columns", _parquet(NOT_RESULTS, {"clutch_judder": "{}"}),
         ("lacks columns",)),
    Case("baseline", "no-tolerances", _baseline_without_tolerances, ("tolerances",)),
]

ARCHIVE_CASES = [
    Case("archive", "empty-results", _raw(b""), ("results.parquet", "not a readable Parquet")),
    Case("archive", "binary-junk", _raw(BINARY), ("not a readable Parquet",)),
    Case("archive", "results-lack-columns", _parquet(NOT_RESULTS), ("missing columns",)),
    Case("archive", "future-schema", _parquet(result_schema().empty_table(),
                                              {"clutch_judder": '{"schema_version": 99}'}),
         ("archive schema 99", "newer than")),
]

MISSING_FILE_CASES = [
    Case("material", "file-missing", None, ("not found",)),
    Case("csv", "file-missing", None, ("not found",)),
    Case("campaign", "file-missing", None, ("not found",)),
    Case("vehicle", "file-missing", None, ("not found",)),
    Case("policy", "file-missing", None, ("not found",)),
    Case("baseline", "file-missing", None, ("baseline not found",)),
    Case("archive", "directory-missing", None, ("archive directory not found",)),
]

def _log_csv(rows: list[str], header: str = "time [s];vehicle_accel [m/s^2];engine_speed [rpm]"
             ";gearbox_speed [rpm];pedal_travel [%];throttle [%]") -> Callable[[], bytes]:
    """A CSV log with the default channel names (``clutch-judder log``), ';' and decimal
    commas, of the rows given (time, then one cell a channel)."""
    return _raw(("# measured launch\n" + header + "\n" + "\n".join(rows) + "\n").encode())


def _log_rows(gearbox_rpm=lambda t: 0.0, times=None) -> list[str]:
    times = [i * 0.005 for i in range(200)] if times is None else times
    return [f"{t:.3f};0,0;800;{gearbox_rpm(t):.1f};100;0".replace(".", ",") for t in times]


_BACKWARDS = [i * 0.005 for i in range(50)] + [0.1] + [0.25 + i * 0.005 for i in range(50)]

LOG_CASES = [
    Case("log", "empty-file", _raw(b""), ("file is empty",)),
    Case("log", "header-only", _log_csv([]), ("a CSV log needs a header row and data rows",)),
    Case("log", "missing-channel", _log_csv(_log_rows(), "time [s];vehicle_accel [m/s^2];"
                                            "engine_speed [rpm];pedal_travel [%];throttle [%]"),
         ("--gearbox-speed", "no channel named 'gearbox_speed'")),
    Case("log", "unknown-unit", _log_csv(_log_rows(), "time [s];vehicle_accel [km/h];"
                                         "engine_speed [rpm];gearbox_speed [rpm];"
                                         "pedal_travel [%];throttle [%]"),
         ("channel 'vehicle_accel'", "unit 'km/h' is not an acceleration unit")),
    Case("log", "no-unit", _log_csv(_log_rows(), "time [s];vehicle_accel;engine_speed [rpm];"
                                    "gearbox_speed [rpm];pedal_travel [%];throttle [%]"),
         ("channel 'vehicle_accel'", "unit '' is not")),
    Case("log", "time-not-increasing", _log_csv(_log_rows(times=_BACKWARDS)),
         ("time is not strictly increasing",)),
    Case("log", "no-take-up", _log_csv(_log_rows()), ("no take-up in the record",)),
    Case("log", "decimal-mix", _log_csv(_log_rows() + ["1,000;0.5;800;0;100;0"]),
         ("decimal",)),
    Case("log", "not-a-number", _log_csv(_log_rows() + ["1,000;fast;800;0;100;0"]),
         ("'fast' is not a number",)),
    Case("log-mdf", "empty-file", _raw(b""), ("not a readable MDF file",)),
    Case("log-mdf", "binary-junk", _raw(BINARY), ("not a readable MDF file",)),
    Case("log-mdf", "text-file", _raw(b"time,a\n0,1\n"), ("not a readable MDF file",)),
]

MISSING_FILE_CASES += [Case("log", "file-missing", None, ("file not found",)),
                       Case("log-mdf", "file-missing", None, ("file not found",))]

# Issue 21: the path itself names no file. "symlink-loop": the file is a link to itself
# (ELOOP); "dangling-link": a link to nothing; "name-too-long": the file sits in a folder with
# a 5,000-character name (ENAMETOOLONG). Every loader says so in one line, exit 2.
LONG_NAME = "n" * 5000
PATH_FAULTS = {"symlink-loop": ("symbolic link loop",),
               "dangling-link": ("dangling symbolic link",),
               "name-too-long": ("name too long",)}
PATH_FAULT_CASES = [Case(kind, fault, None, expect, path_fault=fault)
                    for kind in ("material", "csv", "campaign", "vehicle", "policy", "baseline", "log",
                                 "log-mdf")
                    for fault, expect in PATH_FAULTS.items()] + [
    # an archive's results.parquet as a loop or a dangling link is exit 2 as well, though its
    # reason is pyarrow's ("Too many levels of symbolic links") or "file not found"
    Case("archive", "name-too-long", None, PATH_FAULTS["name-too-long"],
         path_fault="name-too-long")]


def _plant_path_fault(fault: str, path: Path) -> Path:
    """Make ``path`` (the case's file) bad as ``fault`` says; the path the command gets."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if fault == "symlink-loop":
        path.symlink_to(path.name)
    elif fault == "dangling-link":
        path.symlink_to(path.with_name("missing-target"))
    else:
        return path.parent / LONG_NAME / path.name
    return path


CASES = (MISSING_FILE_CASES + PATH_FAULT_CASES + MATERIAL_CASES + CSV_CASES + SURFACE_CSV_CASES
         + CAMPAIGN_CASES
         + OVERRIDE_CASES
         + VEHICLE_CASES + POLICY_CASES + BASELINE_CASES + ARCHIVE_CASES + LOG_CASES)


# --------------------------------------------------------------------------- routes
# Where each kind's file goes in the scratch directory, and every command that reads it.

def case_file(kind: str, scratch: Path) -> Path:
    """The path a case's file is written to (the one the error line must name)."""
    return {"material": scratch / "db" / f"{GOOD_MATERIAL_ID}.toml",
            "csv": scratch / "curve.csv", "surface-csv": scratch / "surface.csv",
            "campaign": scratch / "campaign.toml",
            "vehicle": scratch / "vehicle.toml", "policy": scratch / "policy.toml",
            "baseline": scratch / "baseline.parquet",
            "archive": scratch / "archive" / "results.parquet",
            "log": scratch / "launch.csv", "log-mdf": scratch / "launch.mf4"}[kind]


def _campaign_naming_the_vehicle(scratch: Path, vehicle: Path) -> Path:
    """A good campaign whose [vehicle] file is the case's vehicle file (vehicle.toml)."""
    doc = _campaign_doc()
    doc["vehicle"]["file"] = str(vehicle.relative_to(scratch))
    campaign = scratch / "campaign.toml"
    campaign.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return campaign


def _signoff(material: str, scratch: Path, *extra: str) -> list[str]:
    return ["signoff", material, "--campaign", str(SIGNOFF_CAMPAIGN), "--out",
            str(scratch / "out"), *extra]


def _regress(scratch: Path, campaign: Path = REGRESSION_CAMPAIGN, baseline: Path = BASELINE,
             *extra: str) -> list[str]:
    return ["regress", "--campaign", str(campaign), "--baseline", str(baseline), "--out",
            str(scratch / "out"), *extra]


def _simulate(material: str, scratch: Path, *extra: str) -> list[str]:
    return ["simulate", material, "--database", str(MATERIALS), "--out", str(scratch / "out"),
            *extra]


def _log(command: str, scratch: Path, log: Path, *extra: str) -> list[str]:
    """``log <command>`` on ``log``, with what else the command needs (a good material, the
    reference vehicle, an output) unless ``extra`` gives it."""
    argv = ["log", command, str(log), *extra]
    if command != "score" and "--material" not in extra:
        argv += ["--material", "paper-mu043-flat", "--database", str(MATERIALS)]
    if command == "calibrate" and "--vehicle" not in extra:
        argv += ["--vehicle", "reference"]
    return argv + ["--out", str(scratch / ("out.toml" if command == "calibrate" else "out"))]


@dataclass(frozen=True)
class Route:
    """One command reading one kind of file: ``argv(scratch, file)`` is its command line."""

    kind: str
    command: str
    argv: Callable[[Path, Path], list[str]]
    names_folder: bool = False  # the error may name the folder holding the file

    @property
    def id(self) -> str:
        return self.command.replace(" ", "_")


ROUTES = [
    Route("material", "materials validate", lambda d, f: ["materials", "validate", str(f)]),
    Route("material", "materials list", lambda d, f: ["materials", "list", "--database",
                                                      str(f.parent)], names_folder=True),
    Route("material", "materials show", lambda d, f: ["materials", "show", str(f)]),
    Route("material", "simulate", lambda d, f: _simulate(str(f), d)),
    Route("material", "signoff", lambda d, f: _signoff(str(f), d)),
    Route("csv", "materials import", lambda d, f: [
        "materials", "import", str(f), "--exact", "--id", "x", "--name", "y",
        "--out", str(d / "x.toml")]),
    Route("surface-csv", "materials import", lambda d, f: [
        "materials", "import", str(f), "--id", "x", "--name", "y", "--temperature-column",
        "temperature", "--pressure-column", "pressure", "--out", str(d / "x.toml")]),
    Route("csv", "materials validate", lambda d, f: ["materials", "validate", str(f)]),
    Route("csv", "materials show", lambda d, f: ["materials", "show", str(f)]),
    Route("csv", "simulate", lambda d, f: _simulate(str(f), d)),
    Route("csv", "signoff", lambda d, f: _signoff(str(f), d, "--exact")),
    Route("campaign", "run", lambda d, f: ["run", str(f), "--out", str(d / "out")]),
    Route("campaign", "run --dry-run", lambda d, f: ["run", str(f), "--dry-run"]),
    Route("campaign", "signoff", lambda d, f: _signoff("paper-mu043-flat", d)[:2]
          + ["--campaign", str(f), "--out", str(d / "out")]),
    Route("campaign", "regress", lambda d, f: _regress(d, f)),
    Route("vehicle", "run", lambda d, f: ["run", str(_campaign_naming_the_vehicle(d, f)),
                                          "--out", str(d / "out")]),
    Route("vehicle", "simulate", lambda d, f: _simulate("paper-mu043-flat", d, "--vehicle",
                                                        str(f))),
    Route("vehicle", "signoff", lambda d, f: ["signoff", "paper-mu043-flat", "--campaign",
                                              str(_campaign_naming_the_vehicle(d, f)), "--out",
                                              str(d / "out")]),
    Route("vehicle", "regress", lambda d, f: _regress(d, _campaign_naming_the_vehicle(d, f))),
    Route("policy", "signoff", lambda d, f: _signoff("paper-mu043-flat", d, "--policy", str(f))),
    Route("policy", "regress", lambda d, f: _regress(d, REGRESSION_CAMPAIGN, BASELINE,
                                                     "--policy", str(f))),
    Route("baseline", "regress", lambda d, f: _regress(d, REGRESSION_CAMPAIGN, f)),
    Route("archive", "report", lambda d, f: ["report", str(f.parent)], names_folder=True),
    Route("material", "log compare", lambda d, f: _log("compare", d, d / "launch.csv",
                                                       "--material", str(f))),
    Route("material", "log calibrate", lambda d, f: _log("calibrate", d, d / "launch.csv",
                                                         "--material", str(f))),
    Route("vehicle", "log score", lambda d, f: _log("score", d, d / "launch.csv",
                                                    "--vehicle", str(f))),
    Route("vehicle", "log compare", lambda d, f: _log("compare", d, d / "launch.csv",
                                                      "--vehicle", str(f))),
    Route("vehicle", "log calibrate", lambda d, f: _log("calibrate", d, d / "launch.csv",
                                                        "--vehicle", str(f))),
    *[Route(kind, f"log {command}", lambda d, f, c=command: _log(c, d, f))
      for kind in ("log", "log-mdf") for command in ("score", "compare", "calibrate")],
]
COMMANDS = sorted({route.command.split(" --")[0] for route in ROUTES})


def routes_of(kind: str) -> list[Route]:
    return [route for route in ROUTES if route.kind == kind]


# --------------------------------------------------------------------------- running

@dataclass(frozen=True)
class Outcome:
    """What one case did: exit code, stderr and stdout, the file the error must name, and
    the paths written that should not have been."""

    exit_code: int
    stderr: str
    stdout: str
    named: Path
    written: tuple[str, ...]
    exception: str = ""  # an exception the command let escape (a traceback for a user)


def _listing(directory: Path) -> set[str]:
    return {str(p.relative_to(directory)) for p in directory.rglob("*")}


def run_case(case: Case, scratch: Path, route: Route | None = None) -> Outcome:
    """Write the case's file into the empty directory ``scratch`` and run ``route``'s
    command on it (default: the first route of the case's kind)."""
    from typer.testing import CliRunner

    from clutch_judder.cli.main import app

    route = route or routes_of(case.kind)[0]
    assert route.kind == case.kind, (route, case)
    scratch.mkdir(parents=True, exist_ok=True)
    path = case_file(case.kind, scratch)
    if case.path_fault:
        path = _plant_path_fault(case.path_fault, path)
    if case.content is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(case.content())
    argv = route.argv(scratch, path)
    named = path.parent if route.names_folder else path
    before = _listing(scratch)
    result = CliRunner().invoke(app, argv)
    written = _listing(scratch) - before
    out = scratch / "out"
    if out.is_dir() and not any(out.iterdir()):
        written.discard(out.name)  # an empty --out directory holds nothing
    escaped = result.exception
    if isinstance(escaped, SystemExit):
        escaped = None
    return Outcome(result.exit_code, result.stderr, result.stdout, named,
                   tuple(sorted(written)), f"{type(escaped).__name__}: {escaped}"[:200]
                   if escaped is not None else "")


def error_lines(outcome: Outcome) -> list[str]:
    return [line for line in outcome.stderr.splitlines() if line.strip()]
