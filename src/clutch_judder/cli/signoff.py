"""``clutch-judder signoff MATERIAL``: sign a friction material off against the policy."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import typer

from clutch_judder.cli.common import (EXIT_FAIL, EXIT_OK, handle_errors, output_dir,
                                      run_line, table_text)
from clutch_judder.cli.options import Backend, DaskAddress, check_backend_options, print_note
from clutch_judder.report.render import format_number

DEFAULT_CAMPAIGN = Path("campaigns/signoff.toml")
DEFAULT_OUT_ROOT = Path("reports/signoff")


def _campaign_database(campaign_path: Path) -> Path:
    """The ``[materials] database`` of a campaign file, resolved (read by the input layer)."""
    from clutch_judder.campaigns import campaign_database_dir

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
    """criterion, worst measured, limit, worst run, verdict -- one line each."""
    rows = []
    for c in criteria:
        unit = "" if c.unit == "1" else c.unit
        value = format_number(c.measured, "{:.4g}", missing="nan")
        rows.append([c.id, f"{value} {unit}".strip(), f"{c.threshold} {unit}".strip(),
                     c.run_id or "-", c.verdict])
    return table_text(["criterion", "measured", "limit", "worst run", "verdict"], rows)


def _progress(done: int, total: int, n_failed: int, record: dict) -> None:
    typer.echo(run_line(done, total, record), err=True)


def _print_outcome(outcome, campaign, report_path: Path) -> None:
    m, policy = outcome.material, outcome.policy
    typer.echo(f"sign-off {m.id}: {outcome.verdict}")
    typer.echo(f"  {m.name} | supplier {m.supplier or '-'} | revision {m.revision} | "
               f"sha256 {m.sha256[:16]}")
    typer.echo(f"  policy {policy.name} v{policy.version} | campaign "
               f"{campaign.name} ({len(campaign.runs)} runs)\n")
    typer.echo(verdict_table(outcome.criteria))
    for row in outcome.extrapolated:
        typer.echo(f"extrapolated: {row['run_id']}: {row['how']}")
    typer.echo(f"\nreport: {report_path}\narchive: {outcome.archive_dir}")


@handle_errors
def signoff(
        material: str = typer.Argument(..., metavar="MATERIAL",
                                       help="A material id, a material .toml, or a supplier CSV."),
        campaign: Path = typer.Option(DEFAULT_CAMPAIGN, "--campaign",
                                      help="Sign-off campaign file."),
        policy: Path | None = typer.Option(None, "--policy",
                                           help="Sign-off policy (default: the packaged one)."),
        database: Path | None = typer.Option(None, "--database",
                                             help="Materials database (default: the campaign's)."),
        material_id: str | None = typer.Option(None, "--id", help="Id for an imported CSV."),
        supplier: str = typer.Option("", "--supplier", help="Supplier of an imported CSV."),
        out: Path | None = typer.Option(None, "--out", help="Archive directory (default: "
                                        "reports/signoff/<material>/<stamp>)."),
        jobs: int | None = typer.Option(None, "--jobs", min=1,
                                        help="Worker processes (default: CPUs)."),
        backend: Backend = "process",
        dask_address: DaskAddress = None,
) -> None:
    """Run the sign-off campaign with MATERIAL and judge it against the sign-off policy.

    Exit code 0: PASS, 1: FAIL, 2: bad input (nothing written).
    """
    from clutch_judder.campaigns import load_campaign
    from clutch_judder.report.signoff import render_signoff_report
    from clutch_judder.signoff.evaluate import PASS
    from clutch_judder.signoff.orchestrate import prepare_signoff, resolve_material, run_signoff
    from clutch_judder.signoff.policy import load_policy

    backend = check_backend_options(backend, dask_address)
    loaded_policy = load_policy(policy)
    loaded = load_campaign(campaign, database)  # validated before its database is looked up
    database_dir = database if database is not None else _campaign_database(campaign)
    under_test = resolve_material(material, database_dir, material_id, supplier)
    prepared = prepare_signoff(under_test, loaded, loaded_policy)
    target = _archive_dir(out, under_test.id)
    outcome = run_signoff(under_test, prepared, loaded_policy, target, jobs, _progress,
                          backend=backend, address=dask_address, notify=print_note)
    _print_outcome(outcome, prepared, render_signoff_report(outcome.archive_dir, outcome))
    raise typer.Exit(EXIT_OK if outcome.verdict == PASS else EXIT_FAIL)
