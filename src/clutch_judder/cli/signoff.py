"""``clutch-judder signoff MATERIAL``: sign a friction material off against the policy."""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path

import typer

from clutch_judder.cli.common import EXIT_FAIL, EXIT_OK, handle_errors
from clutch_judder.errors import InputError

DEFAULT_CAMPAIGN = Path("campaigns/signoff.toml")
DEFAULT_OUT_ROOT = Path("reports/signoff")


def _campaign_database(campaign_path: Path) -> Path:
    """The ``[materials] database`` of a campaign file, resolved (read by the input layer)."""
    from clutch_judder.campaigns import campaign_database_dir

    return campaign_database_dir(campaign_path)


def _archive_dir(out: Path | None, material_id: str) -> Path:
    """``--out`` (must be empty or absent) or ``reports/signoff/<material>/<UTC stamp>``."""
    if out is not None:
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise InputError(out, "--out", "exists and is not an empty directory")
        return out
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    base = path = DEFAULT_OUT_ROOT / material_id / stamp
    n = 1
    while path.exists():
        path, n = base.with_name(f"{stamp}-{n}"), n + 1
    return path


def _table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def verdict_table(criteria) -> str:
    """criterion, worst measured, limit, worst run, verdict -- one line each."""
    rows = [["criterion", "measured", "limit", "worst run", "verdict"]]
    for c in criteria:
        unit = "" if c.unit == "1" else c.unit
        value = f"{c.measured:.4g}" if math.isfinite(c.measured) else "nan"
        rows.append([c.id, f"{value} {unit}".strip(), f"{c.threshold} {unit}".strip(),
                     c.run_id or "-", c.verdict])
    return _table(rows)


def _progress(done: int, total: int, n_failed: int, record: dict) -> None:
    typer.echo(f"[{done}/{total}] {record['run_id']} {record['status']}", err=True)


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
        jobs: int | None = typer.Option(None, "--jobs", help="Worker processes (default: CPUs)."),
) -> None:
    """Run the sign-off campaign with MATERIAL and judge it against the sign-off policy.

    Exit code 0: PASS, 1: FAIL, 2: bad input (nothing written).
    """
    from clutch_judder.report.signoff import render_signoff_report
    from clutch_judder.signoff.evaluate import PASS
    from clutch_judder.signoff.orchestrate import prepare_signoff, resolve_material, run_signoff
    from clutch_judder.signoff.policy import load_policy

    if jobs is not None and jobs < 1:
        raise InputError(None, "--jobs", f"must be at least 1, got {jobs}")
    loaded_policy = load_policy(policy)
    if not campaign.is_file():
        raise InputError(campaign, "--campaign", "campaign file not found")
    database_dir = database if database is not None else _campaign_database(campaign)
    under_test = resolve_material(material, database_dir, material_id, supplier)
    prepared = prepare_signoff(under_test, campaign, loaded_policy, database)
    target = _archive_dir(out, under_test.id)
    outcome = run_signoff(under_test, prepared, loaded_policy, target, jobs, _progress)
    report_path = render_signoff_report(outcome.archive_dir, outcome)
    m = under_test
    typer.echo(f"sign-off {m.id}: {outcome.verdict}")
    typer.echo(f"  {m.name} | supplier {m.supplier or '-'} | revision {m.revision} | "
               f"sha256 {m.sha256[:16]}")
    typer.echo(f"  policy {loaded_policy.name} v{loaded_policy.version} | campaign "
               f"{prepared.name} ({len(prepared.runs)} runs)\n")
    typer.echo(verdict_table(outcome.criteria))
    for row in outcome.extrapolated:
        typer.echo(f"extrapolated: {row['run_id']}: {row['how']}")
    typer.echo(f"\nreport: {report_path}\narchive: {outcome.archive_dir}")
    raise typer.Exit(EXIT_OK if outcome.verdict == PASS else EXIT_FAIL)
