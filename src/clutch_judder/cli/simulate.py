"""``clutch-judder simulate``: one take-up, its time histories, a Fig. 5-style plot, a summary.

Writes ``timeseries.parquet`` (the engagement columns with units in the field metadata and
the provenance of the inputs) and ``engagement.png`` into ``--out`` (default
``reports/simulate/<material>/``), then prints the scores, the linear analysis, the solver's
counts and the energy balance on one screen. Nothing is written when an input is bad
(exit 2) or the solver fails (exit 1).
"""

from __future__ import annotations

import base64
import math
from pathlib import Path

import typer

from clutch_judder.atomicfile import atomic_file
from clutch_judder.cli.common import choices, handle_errors, output_dir
from clutch_judder.errors import InputError
from clutch_judder.report.formatting import format_number

DEFAULT_MATERIAL = "paper-mu043-flat"
DEFAULT_DATABASE = Path("materials")
DEFAULT_OUT_ROOT = Path("reports") / "simulate"
TIMESERIES_NAME = "timeseries.parquet"
FIGURE_NAME = "engagement.png"
DRIVER_NAME = "cli"
# Release shapes given by name alone (dwell and table profiles need a campaign file).
CLI_SHAPES = ("linear", "hasty", "slow")
Shape = choices("Shape", CLI_SHAPES)


# --------------------------------------------------------------------------- inputs

def is_material_path(material: str) -> bool:
    """A material argument names a file (.toml or .csv) rather than a database id."""
    from clutch_judder.materials.database import is_material_file

    return is_material_file(material)


def resolve_material(material: str, database: Path):
    """The material with id ``material`` in ``database``, or the material file (TOML or a
    supplier CSV) ``material``."""
    from clutch_judder.materials.database import (load_database, load_material_file,
                                                  resolve_materials)

    if is_material_path(material):
        return load_material_file(Path(material), imported_by="simulate")
    found = resolve_materials([material], load_database(database), database, "MATERIAL",
                              indexed=False)
    if len(found) != 1:
        raise InputError(database, "MATERIAL", f"{material!r} matches {len(found)} materials "
                         "(" + ", ".join(m.id for m in found) + "); simulate takes one")
    return found[0]


def make_driver(shape: str, pedal_release_s: float, throttle: float, throttle_ramp_s: float):
    """A ``DriverProfile`` from the options; a bad value is an InputError naming its option.

    (Typer's ``min=`` would let NaN and infinity through, so the numbers are checked here.)
    """
    from clutch_judder.model.driver import DriverProfile
    from clutch_judder.settings import transition_reason

    for option, value in (("--pedal-release-s", pedal_release_s),
                          ("--throttle-ramp-s", throttle_ramp_s)):
        if not (math.isfinite(value) and value > 0.0):
            raise InputError(None, option, f"must be a positive number of seconds, got {value:g}")
        if transition_reason(value) is not None:
            raise InputError(None, option, transition_reason(value))
    if not 0.0 <= throttle <= 1.0:
        raise InputError(None, "--throttle", f"must lie in [0, 1], got {throttle:g}")
    return DriverProfile(name=DRIVER_NAME, shape=shape, pedal_release_s=pedal_release_s,
                         throttle=throttle, throttle_ramp_s=throttle_ramp_s)


def make_settings(duration_s: float, rate_hz: float, release_end_s: float,
                  solver: str = "fast"):
    """``SimulationSettings`` from the options; the run must outlast the pedal release."""
    from clutch_judder.settings import (SOLVERS, SimulationSettings, duration_reason,
                                        output_rate_reason, samples_reason)

    if solver not in SOLVERS:
        raise InputError(None, "--solver", f"unknown solver {solver!r}; choose one of "
                         f"{', '.join(SOLVERS)}")
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise InputError(None, "--rate-hz", f"must be a positive rate, got {rate_hz:g}")
    if not (math.isfinite(duration_s) and duration_s >= release_end_s):
        raise InputError(None, "--duration-s", f"{duration_s:g} s ends before the pedal is "
                         f"released at {release_end_s:g} s")
    for option, reason in (("--duration-s", duration_reason(duration_s)),
                           ("--rate-hz", output_rate_reason(rate_hz)),
                           ("--rate-hz", samples_reason(duration_s, rate_hz))):
        if reason is not None:
            raise InputError(None, option, reason)
    return SimulationSettings(duration_s=duration_s, output_rate_hz=rate_hz, solver=solver)


# --------------------------------------------------------------------------- outputs

def timeseries_table(timeseries):
    """The engagement columns as an Arrow table, with the archive's per-column units and
    descriptions."""
    import pyarrow as pa

    from clutch_judder.archive.store import TIMESERIES_SCHEMA
    from clutch_judder.simulation.engagement import COLUMNS

    schema = pa.schema([TIMESERIES_SCHEMA.field(name) for name in COLUMNS])
    return pa.Table.from_pandas(timeseries[list(COLUMNS)], schema=schema, preserve_index=False)


def simulate_provenance(material, vehicle, driver, settings) -> dict:
    """Provenance of a single simulation: tool, git revision, input hashes and settings."""
    from clutch_judder.archive.store import provenance
    from clutch_judder.campaign.spec import settings_to_dict

    record = provenance(campaign="simulate", vehicle_sha256=vehicle.sha256,
                        material_sha256={material.id: material.sha256})
    record["simulate"] = {"material": material.id, "material_path": str(material.path),
                          "vehicle": vehicle.path,
                          "vehicle_overrides": [list(o) for o in vehicle.overrides],
                          "driver": settings_to_dict(driver),
                          "simulation": settings_to_dict(settings)}
    return record


def write_bytes_atomically(data: bytes, path: Path) -> Path:
    """Write ``data`` to ``path`` with the tool's one atomic writer (``atomicfile``)."""
    with atomic_file(path) as handle:
        handle.write(data)
    return path


def engagement_png(timeseries, takeup_start_s: float, lockup_time_s: float, title: str,
                   note: str = "") -> bytes:
    """The Fig. 5-style time histories (report.figures.time_history) as PNG bytes, ``note``
    (``verdict_text``) boxed on the acceleration panel."""
    from clutch_judder.report.figures import time_history

    return base64.b64decode(time_history(timeseries, takeup_start_s, lockup_time_s, title,
                                         note))


def verdict_line(scores: dict) -> str:
    """The verdict and, for a fail, the limits broken (``fail_reason``)."""
    reason = scores.get("fail_reason") or ""
    return (scores["verdict"] or "not scored") + (f" ({reason})" if reason else "")


def verdict_text(scores: dict) -> str:
    """The result on two lines for the figure: verdict and reason; dominant frequency and the
    amplitude, saying which measure."""
    return (f"verdict: {verdict_line(scores)}\n"
            f"{_value(scores['dominant_frequency_hz'], '{:.2f}', 'Hz')}, amplitude "
            f"{_value(scores['amplitude_m_s2'], '{:.3f}', 'm/s$^2$')} (fitted envelope), peak "
            f"{_value(scores['peak_amplitude_m_s2'], '{:.3f}', 'm/s$^2$')} (band-passed)")


# --------------------------------------------------------------------------- summary

def _value(value: float, fmt: str, unit: str = "") -> str:
    text = format_number(value, fmt, missing="-")
    return text + (f" {unit}" if unit and text != "-" else "")


def summary_lines(material, eng, scores: dict) -> list[str]:
    """The one-screen summary of a take-up: scores, linear analysis, solver, energy."""
    stats, energy = eng.solver_stats, eng.energy_j
    lockup = (_value(scores["lockup_time_s"], "{:.3f}", "s")
              if math.isfinite(scores["lockup_time_s"]) else "no lock-up")
    rows = [
        ("verdict", verdict_line(scores)),
        ("material", f"{material.id} ({material.name})"),
        ("take-up start", _value(scores["takeup_start_s"], "{:.3f}", "s")),
        ("lock-up", lockup),
        ("dominant frequency", _value(scores["dominant_frequency_hz"], "{:.2f}", "Hz")),
        ("amplitude (envelope mean)", _value(scores["amplitude_m_s2"], "{:.3f}", "m/s^2")
         + "; band-passed peak " + _value(scores["peak_amplitude_m_s2"], "{:.3f}", "m/s^2")),
        ("envelope at end", _value(scores["amplitude_end_m_s2"], "{:.3f}", "m/s^2")),
        ("growth rate", _value(scores["growth_rate_1_s"], "{:+.3f}", "1/s")),
        ("contact transient", _value(scores["transient_amplitude_m_s2"], "{:.3f}", "m/s^2")),
        ("peak clamp load", _value(scores["peak_clamp_load_n"], "{:.0f}", "N")),
        ("mean dmu/dv reached", _value(scores["dmu_dv_s_m"], "{:+.5f}", "s/m")),
        ("linear judder mode", _value(scores["linear_frequency_hz"], "{:.2f}", "Hz")),
        ("damping ratio", _value(scores["damping_ratio"], "{:+.4f}") + " (least stable, at "
         + _value(scores["least_stable_slip_speed_m_s"], "{:.2f}", "m/s") + "; mean slope "
         + _value(scores["mean_slope_damping_ratio"], "{:+.4f}") + ")"),
        ("critical dmu/dv", _value(scores["critical_dmu_dv_s_m"], "{:+.5f}", "s/m")),
        ("margin to critical", _value(scores["critical_margin_s_m"], "{:+.5f}", "s/m")),
        ("self-excited", _value(scores["self_excited_s"], "{:.3f}", "s") + ", linear growth "
         + _value(scores["linear_growth_rate_1_s"], "{:+.2f}", "1/s") + " at the least "
         "stable instant, simulated " + _value(scores["growth_rate_1_s"], "{:+.2f}", "1/s")),
        ("stability", scores["stability_explanation"] or "not analysed"),
        ("peak interface temp.", _value(scores["interface_temperature_max_c"], "{:.1f}",
                                        "degC")),
        ("solver", f"{stats.n_steps} steps, {stats.n_rhs} RHS calls, {stats.n_jac} Jacobians, "
                   f"{stats.n_events} events (lock {stats.n_lock}, break {stats.n_break}, "
                   f"reverse {stats.n_reverse})"),
        ("wall time", _value(eng.wall_time_s, "{:.2f}", "s")),
        ("energy balance", f"residual {_value(energy['residual_j'], '{:+.3g}', 'J')} "
                           f"({_value(energy['relative_residual'], '{:+.2e}')} of "
                           f"{_value(energy['engine_work_j'], '{:.4g}', 'J')} engine work)"),
        ("heat balance", f"{_value(energy['heat_stored_j'], '{:.4g}', 'J')} stored + "
                         f"{_value(energy['heat_to_ambient_j'], '{:.3g}', 'J')} to ambient, "
                         f"residual {_value(energy['heat_relative_residual'], '{:+.2e}')} "
                         "of the friction loss"),
    ]
    width = max(len(key) for key, _ in rows) + 2
    return [f"{key + ':':{width}}{value}" for key, value in rows]


# --------------------------------------------------------------------------- command

@handle_errors
def simulate(
        material: str = typer.Argument(DEFAULT_MATERIAL, metavar="MATERIAL",
                                       help="Material id in --database, a material .toml, or a supplier CSV."),
        database: Path = typer.Option(DEFAULT_DATABASE, "--database",
                                      help="Directory of <id>.toml material files."),
        pedal_release_s: float = typer.Option(5.0, "--pedal-release-s",
                                              help="Pedal release duration [s]."),
        shape: Shape = typer.Option("linear", "--shape", help="linear, hasty or slow."),
        throttle: float = typer.Option(0.18, "--throttle", help="Throttle held [0-1]."),
        throttle_ramp_s: float = typer.Option(1.0, "--throttle-ramp-s",
                                              help="Throttle ramp-in time [s]."),
        vehicle: str = typer.Option("reference", "--vehicle",
                                    help="'reference' or a vehicle .toml."),
        duration_s: float = typer.Option(6.0, "--duration-s", help="Simulated time [s]."),
        rate_hz: float = typer.Option(1000.0, "--rate-hz", help="Output sample rate [Hz]."),
        out: Path | None = typer.Option(None, "--out", metavar="DIR",
                                        help="Default: reports/simulate/<material>/."),
        solver: str = typer.Option("fast", "--solver", help="fast or reference."),
) -> None:
    """Simulate one take-up; write its time histories and plot, print a summary."""
    from clutch_judder.archive.store import atomic_write_parquet
    from clutch_judder.simulation.engagement import simulate as simulate_engagement
    from clutch_judder.model.vehicle import load_vehicle
    from clutch_judder.scoring.record import score_take_up

    chosen = resolve_material(material, database)
    shape = shape.value
    driver = make_driver(shape, pedal_release_s, throttle, throttle_ramp_s)
    settings = make_settings(duration_s, rate_hz, driver.release_end_s, solver)
    car = load_vehicle(vehicle)
    directory = output_dir(out if out is not None else DEFAULT_OUT_ROOT / chosen.id)
    law = chosen.law()
    eng = simulate_engagement(car, law, driver, settings)
    scores = score_take_up(eng, car, law)
    directory.mkdir(parents=True, exist_ok=True)
    ts_path = atomic_write_parquet(timeseries_table(eng.timeseries), directory / TIMESERIES_NAME,
                                   simulate_provenance(chosen, car, driver, settings))
    png_path = write_bytes_atomically(
        engagement_png(eng.timeseries, scores["takeup_start_s"], scores["lockup_time_s"],
                       f"{chosen.id}: {shape} release {pedal_release_s:g} s, "
                       f"throttle {throttle:g}", verdict_text(scores)), directory / FIGURE_NAME)
    typer.echo("\n".join(summary_lines(chosen, eng, scores)))
    typer.echo(f"time series: {ts_path}\nfigure: {png_path}")
