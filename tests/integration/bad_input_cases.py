"""Bad-input cases of issue 5, shared by tests/integration/test_bad_input.py and
tools/bad_input_table.py.

Each case is one malformed file of one kind (material file, supplier CSV, campaign file,
vehicle file, policy file) and the fragments its error line must contain. ``run_case`` puts
the file in a scratch directory, invokes the real command through typer's CliRunner and
reports the exit code, the stderr lines and whether anything was written.
"""

from __future__ import annotations

import copy
import dataclasses
import importlib.util
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import tomli_w

REPO = Path(__file__).resolve().parents[2]
MATERIALS = REPO / "materials"
GOOD_MATERIAL_ID = "paper-mu043-n004"
VEHICLE_FILE = REPO / "src" / "clutch_judder" / "data" / "vehicles" / "reference.toml"
SIGNOFF_CAMPAIGN = REPO / "campaigns" / "signoff.toml"
HUGE_BYTES = (1 << 20) + 4096  # just over every loader's 1 MiB limit

# The command each kind of file goes through, and the module that provides it.
COMMAND_MODULE = {"material": "clutch_judder.cli.materials", "csv": "clutch_judder.cli.materials",
                  "campaign": "clutch_judder.cli.run", "vehicle": "clutch_judder.cli.run",
                  "policy": "clutch_judder.cli.signoff"}


@dataclass(frozen=True)
class Case:
    """One malformed input: ``content()`` gives the file's bytes; ``expect`` the fragments
    the error line must hold besides the file name."""

    kind: str
    name: str
    content: Callable[[], bytes] | None  # None: the file does not exist
    expect: tuple[str, ...] = ()
    known_gap: str = ""  # a loader bug reported to its owner; the test expects it to fail

    @property
    def id(self) -> str:
        return f"{self.kind}-{self.name}"


# --------------------------------------------------------------------------- base documents

def _material_doc() -> dict:
    return tomllib.loads((MATERIALS / f"{GOOD_MATERIAL_ID}.toml").read_text(encoding="utf-8"))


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

# --------------------------------------------------------------------------- campaigns

def _campaign(name: str, change, *expect: str) -> Case:
    return Case("campaign", name, _edit(_campaign_doc, change), expect)


CAMPAIGN_CASES = [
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
# Placeholder: the sign-off engineer owns the policy format; only byte-level faults here.

POLICY_CASES = [
    Case("policy", "empty-file", _raw(b""), ("empty",)),
    Case("policy", "binary-junk", _raw(BINARY), ("binary",)),
    Case("policy", "not-utf8", _raw(LATIN1), ("UTF-8",)),
    Case("policy", "enormous-file", _raw(b"# padding\n" * (HUGE_BYTES // 10 + 1)), ("1048576",)),
    Case("policy", "toml-syntax-error", _raw(b"schema = 1\n[policy\n"), ("TOML",)),
    Case("policy", "toml-too-deep", _raw(b"x = " + b"[" * 3000 + b"]" * 3000), ("TOML",)),
    Case("policy", "missing-everything", _raw(b"schema = 1\n"), ("policy",)),
]

MISSING_FILE_CASES = [
    Case("material", "file-missing", None, ("not found",)),
    Case("csv", "file-missing", None, ("not found",)),
    Case("campaign", "file-missing", None, ("not found",)),
    Case("policy", "file-missing", None, ("not found",)),
]

CASES = (MISSING_FILE_CASES + MATERIAL_CASES + CSV_CASES + CAMPAIGN_CASES + OVERRIDE_CASES + VEHICLE_CASES
         + POLICY_CASES)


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


def missing_command(case: Case) -> str | None:
    """Why the case cannot run yet (its command's module is not built), or None."""
    module = COMMAND_MODULE[case.kind]
    if importlib.util.find_spec(module) is None:
        return f"{module} is not built yet"
    return None


def _argv(case: Case, scratch: Path) -> tuple[list[str], Path, Path | None]:
    """(command line, the file the error must name, the output that must not appear)."""
    out = scratch / "out"
    if case.kind == "material":
        path = scratch / f"{GOOD_MATERIAL_ID}.toml"
        return ["materials", "validate", str(path)], path, None
    if case.kind == "csv":
        path, target = scratch / "curve.csv", scratch / "x.toml"
        return (["materials", "import", str(path), "--id", "x", "--name", "y", "--out",
                 str(target)], path, target)
    if case.kind == "policy":
        path = scratch / "policy.toml"
        return (["signoff", "paper-mu043-flat", "--policy", str(path), "--campaign",
                 str(SIGNOFF_CAMPAIGN), "--out", str(out)], path, out)
    campaign = scratch / "campaign.toml"
    if case.kind == "vehicle":
        doc = _campaign_doc()
        doc["vehicle"]["file"] = "vehicle.toml"
        campaign.write_text(tomli_w.dumps(doc), encoding="utf-8")
        return ["run", str(campaign), "--out", str(out)], scratch / "vehicle.toml", out
    return ["run", str(campaign), "--out", str(out)], campaign, out


def _listing(directory: Path) -> set[str]:
    return {str(p.relative_to(directory)) for p in directory.rglob("*")}


def run_case(case: Case, scratch: Path) -> Outcome:
    """Write the case's file into the empty directory ``scratch`` and run its command."""
    from typer.testing import CliRunner

    from clutch_judder.cli.main import app

    scratch.mkdir(parents=True, exist_ok=True)
    argv, named, target = _argv(case, scratch)
    if case.content is not None:
        named.write_bytes(case.content())
    before = _listing(scratch)
    result = CliRunner().invoke(app, argv)
    written = _listing(scratch) - before
    if target is not None and target.is_dir() and not any(target.iterdir()):
        written.discard(target.name)  # an empty --out directory holds nothing
    escaped = result.exception
    if isinstance(escaped, SystemExit):
        escaped = None
    return Outcome(result.exit_code, result.stderr, result.stdout, named,
                   tuple(sorted(written)), f"{type(escaped).__name__}: {escaped}"[:200]
                   if escaped is not None else "")


def error_lines(outcome: Outcome) -> list[str]:
    return [line for line in outcome.stderr.splitlines() if line.strip()]
