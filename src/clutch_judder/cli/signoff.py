"""``clutch-judder signoff MATERIAL``: sign a friction material off against the policy."""

from __future__ import annotations

import datetime as dt
import shlex
from pathlib import Path

import typer

from clutch_judder.cli.common import (EXIT_FAIL, EXIT_OK, carrying_on, handle_errors, output_dir,
                                      run_line, table_text)
from clutch_judder.cli.options import (AllowLarge, Backend, DaskAddress, check_backend_options,
                                       print_note)
from clutch_judder.errors import InputError
from clutch_judder.report.formatting import format_number

DEFAULT_CAMPAIGN = Path("campaigns/signoff.toml")
DEFAULT_OUT_ROOT = Path("reports/signoff")


def _campaign_database(campaign_path: Path) -> Path:
    """The ``[materials] database`` of a campaign file, resolved (read by the input layer)."""
    from clutch_judder.campaign.database import campaign_database_dir

    return campaign_database_dir(campaign_path)


def _archive_dir(out: Path | None, material_id: str) -> Path:
    """``--out`` (must be empty or absent) or ``reports/signoff/<material>/<UTC stamp>``."""
    if out is not None:
        return output_dir(out, empty=True)
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    base = path = DEFAULT_OUT_ROOT / material_id / stamp
    n = 1
    while path.exists():
        path, n = base.with_name(f"{stamp}-{n}"), n + 1
    return output_dir(path)


def verdict_table(criteria) -> str:
    """criterion, what is measured, the worst value, limit, worst run, verdict -- one line
    each (the measure says when a value is a margin, e.g. ``dmu_dv_min_s_m -
    critical_dmu_dv_s_m``)."""
    rows = []
    for c in criteria:
        if c.probability is not None:  # a probability: the upper bound and p_max, in %
            p = c.probability
            rows.append([c.id, c.measure,
                         f"P <= {100 * p['upper_bound']:.3g} % ({p['x']} of {p['n']})",
                         f"< {100 * p['p_max']:g} % at {100 * p['confidence']:g} %",
                         c.run_id or "-", c.verdict])
            continue
        unit = "" if c.unit == "1" else c.unit
        value = format_number(c.measured, "{:.4g}", missing="nan")
        rows.append([c.id, c.measure, f"{value} {unit}".strip(), f"{c.threshold} {unit}".strip(),
                     c.run_id or "-", c.verdict])
    return table_text(["criterion", "measure", "worst value", "limit", "worst run", "verdict"],
                      rows)


def why_text(criteria) -> str:
    """One line per failing criterion saying why; gradients within noise are noted too."""
    from clutch_judder.signoff.explain import disagreement_note

    lines = [f"FAIL {c.id}: {c.why or c.detail}" for c in criteria if not c.passed]
    lines += [f"note {c.id}: {c.why}" for c in criteria
              if c.passed and c.classification == "within noise"]
    note = disagreement_note(criteria)
    return "\n" + "\n".join(lines + ([f"note: {note}"] if note else [])) if lines else ""


def _progress(done: int, total: int, n_failed: int, record: dict) -> None:
    typer.echo(run_line(done, total, record), err=True)


def friction_radius(options: dict, campaign) -> tuple[float, str]:
    """The radius [m] at which the binding requirement is also given in rpm, and whose it
    is: the rig CSV's ``--friction-radius-mm``, else the vehicle's mean friction radius."""
    if options["--friction-radius-mm"]:
        return 1e-3 * float(options["--friction-radius-mm"]), " (the CSV's --friction-radius-mm)"
    from clutch_judder.model.friction import mean_friction_radius
    from clutch_judder.model.vehicle import load_vehicle_text

    vehicle = load_vehicle_text(campaign.vehicle_text, campaign.vehicle_source,
                                dict(campaign.vehicle_overrides))
    lining = vehicle.parameters.lining
    return (mean_friction_radius(lining.outer_radius, lining.inner_radius),
            " (the vehicle's mean friction radius)")


def binding_text(outcome, options: dict, campaign) -> str:
    """The binding requirement in one sentence (``signoff.explain.binding_requirement``)."""
    from clutch_judder.archive.reader import read_archive
    from clutch_judder.signoff.explain import binding_requirement

    radius_m, whose = friction_radius(options, campaign)
    return binding_requirement(outcome.criteria, outcome.policy,
                               read_archive(outcome.archive_dir).results, radius_m, whose)


def _print_outcome(outcome, campaign, report_path: Path, binding: str = "") -> None:
    m, policy = outcome.material, outcome.policy
    typer.echo(f"sign-off {m.id}: {outcome.verdict}")
    typer.echo(f"  {m.name} | supplier {m.supplier or '-'} | revision {m.revision} | "
               f"sha256 {m.sha256[:16]}")
    typer.echo(f"  policy {policy.name} v{policy.version} | campaign "
               f"{campaign.name} ({len(campaign.runs)} runs)\n")
    typer.echo(verdict_table(outcome.criteria))
    if binding:
        typer.echo(f"\n{binding}")
    typer.echo(why_text(outcome.criteria))
    for row in outcome.extrapolated:
        typer.echo(f"extrapolated: {row['run_id']}: {row['how']}")
    typer.echo(f"\nreport: {report_path}\narchive: {outcome.archive_dir}")


def _run(under_test, prepared, policy, target: Path, options: dict, backend, address,
         resume: bool):
    """``signoff.orchestrate.run_signoff`` with the command's options."""
    from clutch_judder.signoff.orchestrate import run_signoff

    return run_signoff(under_test, prepared, policy, target, options["--jobs"], _progress,
                       backend=backend, address=address, notify=print_note, resume=resume)


def _report_and_print(outcome, campaign, options: dict) -> None:
    """Render signoff.html and print the outcome, both leading with the binding target."""
    from clutch_judder.report.signoff import render_signoff_report

    binding = binding_text(outcome, options, campaign)
    _print_outcome(outcome, campaign, render_signoff_report(outcome.archive_dir, outcome,
                                                            binding=binding), binding)


def resume_command(material: str, options: dict, archive_dir: Path) -> str:
    """The command line that resumes this sign-off into ``archive_dir``."""
    words = ["clutch-judder", "signoff", material]
    for flag, value in options.items():
        if value is True:
            words.append(flag)
        elif value not in (None, False, ""):
            words += [flag, str(value)]
    return " ".join(shlex.quote(w) for w in words + ["--resume", str(archive_dir)])


def _next_step(material: str, options: dict, archive_dir: Path):
    """What a stopped or refused sign-off keeps and the command that resumes it (None
    before its archive exists)."""
    if not archive_dir.is_dir():
        return None
    return (f"finished runs are kept in {archive_dir}", "resume",
            resume_command(material, options, archive_dir))


def _target(out: Path | None, resume: Path | None, material_id: str) -> Path:
    if resume is not None and out is not None:
        raise InputError(resume, "--resume", "cannot be combined with --out (the archive "
                                             "to resume is where the runs go)")
    if resume is not None:
        if not resume.is_dir():
            raise InputError(resume, "--resume", "archive directory not found")
        return resume
    return _archive_dir(out, material_id)


def _inputs(material: str, options: dict):
    """(material under test, prepared campaign, policy) from the command's options."""
    from clutch_judder.campaign.expand import load_campaign
    from clutch_judder.cli.materials import columns_message, rig_read_options
    from clutch_judder.inputs.rigcsv import read_rig_csv
    from clutch_judder.signoff.orchestrate import prepare_signoff, resolve_material
    from clutch_judder.signoff.policy import load_policy

    loaded_policy = load_policy(options["--policy"])
    campaign, database = options["--campaign"], options["--database"]
    loaded = load_campaign(campaign, database,  # validated before its database is looked up
                           allow_large=options.get("--allow-large", False))
    database_dir = database if database is not None else _campaign_database(campaign)
    read = rig_read_options(options["--delimiter"], options["--decimal"],
                            options["--speed-unit"] or "m/s", options["--friction-radius-mm"],
                            options["--speed-column"], options["--mu-column"])
    under_test = resolve_material(material, database_dir, options["--id"],
                                  options["--supplier"],
                                  "exact" if options["--exact"] else "measured", read,
                                  options["--name"])
    prepared = prepare_signoff(under_test, loaded, loaded_policy)
    if material.lower().endswith(".csv"):
        typer.echo(columns_message(under_test, read_rig_csv(Path(material), **read)), err=True)
    return under_test, prepared, loaded_policy


@handle_errors
def signoff(
        material: str = typer.Argument(..., metavar="MATERIAL",
                                       help="A material id, a material .toml, or a rig CSV."),
        campaign: Path = typer.Option(DEFAULT_CAMPAIGN, "--campaign",
                                      help="Sign-off campaign file."),
        policy: Path | None = typer.Option(None, "--policy",
                                           help="Sign-off policy (default: the packaged one)."),
        database: Path | None = typer.Option(None, "--database",
                                             help="Materials database (default: the campaign's)."),
        material_id: str | None = typer.Option(None, "--id", help="Id for an imported CSV."),
        name: str | None = typer.Option(None, "--name", help="Display name for an imported "
                                        "CSV (default: '<stem> (imported from <file>)')."),
        supplier: str = typer.Option("", "--supplier", help="Supplier of an imported CSV."),
        exact: bool = typer.Option(False, "--exact", help="The CSV is a fitted table (used "
                                   "as it is), not measured points (smoothed)."),
        delimiter: str | None = typer.Option(None, "--delimiter",
                                             help="CSV cell separator: ',' ';' or 'tab'."),
        decimal: str | None = typer.Option(None, "--decimal", help="CSV decimal: '.' or ','."),
        speed_unit: str = typer.Option("m/s", "--speed-unit",
                                       help="Unit of the CSV speed column: m/s, rpm or km/h."),
        friction_radius_mm: float | None = typer.Option(
            None, "--friction-radius-mm", min=0.0, help="Mean friction radius in mm (rpm)."),
        speed_column: str | None = typer.Option(None, "--speed-column",
                                                help="CSV speed column: name or index."),
        mu_column: str | None = typer.Option(None, "--mu-column",
                                             help="CSV mu column: name or index."),
        out: Path | None = typer.Option(None, "--out", help="Archive directory (default: "
                                        "reports/signoff/<material>/<stamp>)."),
        resume: Path | None = typer.Option(None, "--resume", metavar="ARCHIVE_DIR",
                                           help="Complete an interrupted sign-off's archive."),
        jobs: int | None = typer.Option(None, "--jobs", min=1,
                                        help="Worker processes (default: CPUs)."),
        backend: Backend = "process",
        dask_address: DaskAddress = None,
        allow_large: AllowLarge = False,
) -> None:
    """Run the sign-off campaign with MATERIAL and judge it against the sign-off policy.

    Exit code 0: PASS, 1: FAIL, 2: bad input (nothing written), 3: the operating system
    refused a write (disk full, read-only), 130 / 143: interrupted by Ctrl-C / SIGTERM (the
    finished runs are kept; the message gives the command that resumes).
    """
    from clutch_judder.signoff.evaluate import PASS

    backend = check_backend_options(backend, dask_address)
    options = {"--campaign": campaign, "--policy": policy, "--database": database,
               "--id": material_id, "--name": name, "--supplier": supplier, "--exact": exact,
               "--delimiter": delimiter, "--decimal": decimal,
               "--speed-unit": None if speed_unit == "m/s" else speed_unit,
               "--friction-radius-mm": friction_radius_mm, "--speed-column": speed_column,
               "--mu-column": mu_column, "--jobs": jobs, "--allow-large": allow_large}
    under_test, prepared, loaded_policy = _inputs(material, options)
    target = _target(out, resume, under_test.id)
    with carrying_on(lambda: _next_step(material, options, target)):
        outcome = _run(under_test, prepared, loaded_policy, target, options, backend,
                       dask_address, resume is not None)
    _report_and_print(outcome, prepared, options)
    raise typer.Exit(EXIT_OK if outcome.verdict == PASS else EXIT_FAIL)
