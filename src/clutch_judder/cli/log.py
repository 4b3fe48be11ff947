"""``clutch-judder log``: score, replay and calibrate to measured launches (MDF4/MDF3, CSV).

``log score LOG`` writes ``scores.parquet`` (one row, the columns and units of
``results.parquet``) and ``log.html`` into ``--out``; ``log compare LOG --material M``
replays the log's pedal and throttle through the model and prints measured against
simulated (``--out`` adds the two rows and the page); ``log calibrate LOG... --material M
--vehicle V --out CALIBRATED.toml`` writes the calibrated vehicle file. Each prints the
channel used for each signal. Bad input: one line, exit 2, nothing written.
"""

from __future__ import annotations

from pathlib import Path

import typer

from clutch_judder.cli.common import handle_errors, output_dir, table_text
from clutch_judder.errors import InputError

app = typer.Typer(help="Measured launches (MDF4/MDF3 or CSV logs): score, compare, calibrate.",
                  no_args_is_help=True)

DEFAULT_OUT_ROOT = Path("reports") / "log"
DEFAULT_DATABASE = Path("materials")
SCORES_NAME = "scores.parquet"
PAGE_NAME = "log.html"
COMPARE_PAGE_NAME = "compare.html"

AccelOption = typer.Option("vehicle_accel", "--accel", metavar="CHANNEL",
                           help="Body fore-aft acceleration channel (g or m/s^2).")
EngineOption = typer.Option("engine_speed", "--engine-speed", metavar="CHANNEL",
                            help="Engine speed channel (rpm or rad/s).")
GearboxOption = typer.Option("gearbox_speed", "--gearbox-speed", metavar="CHANNEL",
                             help="Gearbox input speed channel (rpm or rad/s).")
PedalOption = typer.Option("pedal_travel", "--pedal", metavar="CHANNEL",
                           help="Clutch pedal travel channel (%, mm or 0-1; 100 % = pressed).")
ThrottleOption = typer.Option("throttle", "--throttle", metavar="CHANNEL",
                              help="Accelerator pedal channel (% or 0-1).")
LockSlipOption = typer.Option(10.0, "--lock-slip-rpm", min=0.1,
                              help="Slip engine - gearbox [rpm] at which the clutch counts as "
                                   "locked.")
MaterialOption = typer.Option(..., "--material", help="Material id in --database, or a "
                              "material file.")
DatabaseOption = typer.Option(DEFAULT_DATABASE, "--database",
                              help="Directory of <id>.toml material files.")
SolverOption = typer.Option("fast", "--solver", help="fast or reference.")


def _names(accel, engine, gearbox, pedal, throttle):
    from clutch_judder.logs.reading import ChannelNames

    return ChannelNames(accel, engine, gearbox, pedal, throttle)


def _pedal_stroke_mm(vehicle) -> float:
    return 1000.0 * vehicle.parameters.actuation.pedal_travel


def _measured(path: Path, names, signals, vehicle, lock_slip_rpm):
    """(the log, its scored row) with the channel lines printed."""
    from clutch_judder.logs.reading import read_log
    from clutch_judder.logs.scoring import score_log

    log = read_log(path, names, signals, _pedal_stroke_mm(vehicle) if vehicle else None)
    typer.echo(f"{log.path}: {log.format}, {log.signals['time_s'].size} samples at "
               f"{1.0 / (log.signals['time_s'][1] - log.signals['time_s'][0]):.4g} Hz")
    for use in log.used:
        typer.echo(f"  {use.line()}")
    return log, score_log(log, vehicle=vehicle, lock_slip_rpm=lock_slip_rpm)


def _fmt(value) -> str:
    from clutch_judder.report.formatting import format_number

    return value if isinstance(value, str) else format_number(value, "{:.4g}", "NaN")


def _write_page(directory: Path, name: str, context: dict) -> Path:
    from clutch_judder.atomicfile import atomic_write_text
    from clutch_judder.report.logpage import render_log_page

    return atomic_write_text(directory / name, render_log_page(context))


def _write_rows(path: Path, rows: list[dict], log) -> Path:
    import pyarrow as pa

    from clutch_judder.archive.store import RESULT_SCHEMA, atomic_write_parquet

    return atomic_write_parquet(pa.Table.from_pylist(rows, schema=RESULT_SCHEMA), path,
                                {"log": str(log.path), "log_sha256": log.sha256,
                                 "channels": [use.line() for use in log.used]})


@app.command("score")
@handle_errors
def score(log_path: Path = typer.Argument(..., metavar="LOG", help="MDF4/MDF3 or CSV log."),
          accel: str = AccelOption, engine_speed: str = EngineOption,
          gearbox_speed: str = GearboxOption, lock_slip_rpm: float = LockSlipOption,
          vehicle: str | None = typer.Option(None, "--vehicle", help="A vehicle (for the "
                                             "friction radius of slip_speed_max_m_s)."),
          out: Path | None = typer.Option(None, "--out", metavar="DIR",
                                          help="Default: reports/log/<log stem>/.")) -> None:
    """Score a measured launch with the scoring a simulated run gets."""
    from clutch_judder.logs.reading import SCORED
    from clutch_judder.logs.scoring import ABSENT, log_spectrum
    from clutch_judder.model.vehicle import load_vehicle
    from clutch_judder.report.logpage import log_context
    from clutch_judder.settings import ScoringSettings

    directory = output_dir(out if out is not None else DEFAULT_OUT_ROOT / log_path.stem)
    car = load_vehicle(vehicle) if vehicle else None
    names = _names(accel, engine_speed, gearbox_speed, "pedal_travel", "throttle")
    log, row = _measured(log_path, names, SCORED, car, lock_slip_rpm)
    band = log_spectrum(log, row)
    absent = ABSENT if car else {**ABSENT, "slip_speed_max_m_s": "needs --vehicle (its "
                                 "friction radius)"}
    context = log_context(log, row, absent, ScoringSettings().band_hz, band)
    directory.mkdir(parents=True, exist_ok=True)
    scores_path = _write_rows(directory / SCORES_NAME, [row], log)
    page = _write_page(directory, PAGE_NAME, context)
    shown = [(k, _fmt(row[k])) for k in ("takeup_start_s", "lockup_time_s",
                                          "dominant_frequency_hz", "amplitude_m_s2",
                                          "peak_amplitude_m_s2", "growth_rate_1_s",
                                          "transient_amplitude_m_s2", "gearbox_frequency_hz",
                                          "gearbox_amplitude_rpm", "judder_kind",
                                          "forced_amplitude_m_s2")]
    typer.echo(table_text(["score", "value"], shown))
    typer.echo("not from a log (NaN): " + ", ".join(k for k in absent if not k.startswith("n_")))
    typer.echo(f"scores: {scores_path}\npage: {page}")


def _resolve(material: str, database: Path):
    from clutch_judder.cli.simulate import resolve_material

    return resolve_material(material, database)


@app.command("compare")
@handle_errors
def compare(log_path: Path = typer.Argument(..., metavar="LOG", help="MDF4/MDF3 or CSV log."),
            material: str = MaterialOption, database: Path = DatabaseOption,
            vehicle: str = typer.Option("reference", "--vehicle",
                                        help="'reference' or a vehicle .toml."),
            accel: str = AccelOption, engine_speed: str = EngineOption,
            gearbox_speed: str = GearboxOption, pedal: str = PedalOption,
            throttle: str = ThrottleOption, lock_slip_rpm: float = LockSlipOption,
            solver: str = SolverOption,
            out: Path | None = typer.Option(None, "--out", metavar="DIR",
                                            help="Also write scores.parquet (measured and "
                                                 "simulated rows) and compare.html here.")) -> None:
    """Replay a measured launch through the model; measured and simulated side by side."""
    from clutch_judder.logs.reading import DRIVEN
    from clutch_judder.logs.replay import comparison, replay
    from clutch_judder.logs.scoring import ABSENT, log_spectrum
    from clutch_judder.model.vehicle import load_vehicle
    from clutch_judder.report.logpage import log_context
    from clutch_judder.settings import ScoringSettings

    directory = output_dir(out) if out is not None else None
    chosen = _resolve(material, database)
    car = load_vehicle(vehicle)
    log, row = _measured(log_path, _names(accel, engine_speed, gearbox_speed, pedal, throttle),
                         DRIVEN, car, lock_slip_rpm)
    rep = replay(log, car, chosen.law(), solver)
    _echo_driver(rep)
    compared = comparison(row, rep.row)
    typer.echo(table_text(["quantity", "unit", "measured", "simulated", "sim - meas"],
                          [(a, b, _fmt(c), _fmt(d), _fmt(e)) for a, b, c, d, e in compared]))
    typer.echo(f"linear judder mode of the replay: {rep.linear.frequency_hz:.3f} Hz, damping "
               f"ratio {rep.linear.damping_ratio:+.4f}")
    if directory is None:
        return
    sim_row = {**row, **rep.row, "run_id": f"{row['run_id']}__replay", "material": chosen.id,
               "material_name": chosen.name, "material_revision": chosen.revision,
               "material_sha256": chosen.sha256, "driver": "log replay", "driver_shape": "table",
               "throttle": rep.throttle.level, "wall_time_s": rep.engagement.wall_time_s}
    context = log_context(log, row, ABSENT, ScoringSettings().band_hz, log_spectrum(log, row),
                          rep, compared)
    directory.mkdir(parents=True, exist_ok=True)
    typer.echo(f"scores: {_write_rows(directory / SCORES_NAME, [row, sim_row], log)}\n"
               f"page: {_write_page(directory, COMPARE_PAGE_NAME, context)}")


def _echo_driver(rep) -> None:
    throttle = rep.throttle
    knots = (f"a table of {len(throttle.time_s)} knots (RMS off the trace "
             f"{throttle.rms_misfit:.4f})" if throttle.time_s else "none logged")
    typer.echo(f"replay driver: pedal table of {len(rep.driver.table_time_s)} knots to "
               f"{rep.driver.table_time_s[-1]:.3f} s; throttle {throttle.level:.3f} held, "
               f"{knots}")


@app.command("calibrate")
@handle_errors
def calibrate(logs: list[Path] = typer.Argument(..., metavar="LOG...",
                                                help="One or more MDF4/MDF3 or CSV logs."),
              material: str = MaterialOption, database: Path = DatabaseOption,
              vehicle: str = typer.Option(..., "--vehicle",
                                          help="The vehicle to calibrate: 'reference' or a "
                                               ".toml."),
              out: Path = typer.Option(..., "--out", metavar="CALIBRATED.toml",
                                       help="The calibrated vehicle file to write."),
              accel: str = AccelOption, engine_speed: str = EngineOption,
              gearbox_speed: str = GearboxOption, pedal: str = PedalOption,
              throttle: str = ThrottleOption, lock_slip_rpm: float = LockSlipOption,
              solver: str = SolverOption) -> None:
    """Fit the judder mode (and the torque capacity) of a vehicle to measured launches."""
    from clutch_judder.atomicfile import atomic_write_text
    from clutch_judder.logs import calibrate as cal
    from clutch_judder.logs.reading import DRIVEN
    from clutch_judder.model.vehicle import load_vehicle_text, read_vehicle_text

    if out.exists() and out.is_dir() or out.suffix != ".toml":
        raise InputError(out, "--out", "must name a .toml file to write")
    output_dir(out.parent)
    chosen = _resolve(material, database)
    text = read_vehicle_text(vehicle)
    car = load_vehicle_text(text, vehicle)
    names = _names(accel, engine_speed, gearbox_speed, pedal, throttle)
    measured = [_measured(p, names, DRIVEN, car, lock_slip_rpm) for p in logs]
    fit = cal.calibrate([m[0] for m in measured], [m[1] for m in measured], text, vehicle,
                        chosen.law(), solver)
    notes = {p.key: cal.prior_note(text, vehicle, p.key) for p in cal.PARAMETERS}
    new_text = cal.calibrated_text(text, vehicle, fit, [m[0] for m in measured], notes)
    load_vehicle_text(new_text, out)          # the file written must load
    typer.echo(table_text(["parameter", "prior", "calibrated"],
                          [(p.key, f"{fit.prior[p.key]:.6g}", f"{fit.values[p.key]:.6g}")
                           for p in cal.PARAMETERS]))
    typer.echo(table_text(["log", "quantity", "measured", "prior model", "calibrated model"],
                          _fit_rows(fit, [m[0] for m in measured])))
    typer.echo(f"{fit.iterations} iterations, "
               f"{'converged' if fit.converged else 'NOT converged'} (tolerances "
               f"{cal.FREQUENCY_TOLERANCE_HZ} Hz, {cal.GROWTH_TOLERANCE_1_S} 1/s, "
               f"{cal.LOCKUP_TOLERANCE_S} s)")
    out.parent.mkdir(parents=True, exist_ok=True)
    typer.echo(f"calibrated vehicle: {atomic_write_text(out, new_text)}")


def _fit_rows(fit, logs) -> list[tuple]:
    rows = []
    for log, m, prior, now in zip(logs, fit.measured, fit.prior_replays, fit.replays):
        for key in ("dominant_frequency_hz", "growth_rate_1_s", "lockup_time_s",
                    "amplitude_m_s2"):
            rows.append((log.path.name, key, _fmt(m[key]), _fmt(prior.row[key]),
                         _fmt(now.row[key])))
        rows.append((log.path.name, "linear_frequency_hz", "", _fmt(prior.linear.frequency_hz),
                     _fmt(now.linear.frequency_hz)))
    return rows

