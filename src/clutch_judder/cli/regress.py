"""``clutch-judder regress``: the CI regression of the reference materials against a baseline."""

from __future__ import annotations

from pathlib import Path

import typer

from clutch_judder.cli.common import EXIT_FAIL, EXIT_OK, handle_errors

DEFAULT_CAMPAIGN = Path("campaigns/regression.toml")
DEFAULT_BASELINE = Path("tests/baseline/regression.parquet")


@handle_errors
def regress(
        campaign: Path = typer.Option(DEFAULT_CAMPAIGN, "--campaign",
                                      help="Regression campaign file."),
        baseline: Path = typer.Option(DEFAULT_BASELINE, "--baseline",
                                      help="Baseline results (Parquet, written by --update)."),
        database: Path | None = typer.Option(None, "--database",
                                             help="Materials database (default: the campaign's)."),
        policy: Path | None = typer.Option(None, "--policy", help="Policy whose [regression] "
                                           "tolerances --update stores (default: packaged)."),
        out: Path = typer.Option(Path("reports"), "--out",
                                 help="Where the campaign archive goes (<out>/<campaign>/<stamp>)."),
        jobs: int | None = typer.Option(None, "--jobs", help="Worker processes (default: CPUs)."),
        update: bool = typer.Option(False, "--update",
                                    help="Rewrite the baseline from this run (deliberately)."),
) -> None:
    """Run the regression campaign and compare every score with the baseline.

    Exit code 0: every run holds (or --update wrote the baseline), 1: a regression
    (a score beyond its tolerance, a changed status/verdict, a run missing or new),
    2: bad input.
    """
    from clutch_judder.regress import changes_table, run_regress, summary_by_material
    from clutch_judder.signoff.policy import load_policy

    outcome = run_regress(campaign, baseline, load_policy(policy), database, out, jobs, update)
    for note in outcome.notes:
        typer.echo(f"note: {note}")
    changes = list(outcome.changes)
    if changes:
        typer.echo(changes_table(changes))
    from clutch_judder.archive import read_archive

    results = read_archive(outcome.archive_dir).results
    if outcome.updated:
        typer.echo(f"updated baseline {outcome.baseline_path}: {len(changes)} cells changed "
                   f"({sum(c.regressed for c in changes)} beyond tolerance), {outcome.n_runs} runs")
        raise typer.Exit(EXIT_OK)
    if outcome.regressed:
        by_material = summary_by_material(changes, results)
        listed = ", ".join(f"{m} ({n} cells)" for m, n in by_material.items())
        typer.echo(f"REGRESSION against {outcome.baseline_path}: {listed}")
        typer.echo(f"archive: {outcome.archive_dir}")
        raise typer.Exit(EXIT_FAIL)
    moved = f"; {len(changes)} cells moved within tolerance" if changes else ""
    typer.echo(f"ok: all {outcome.n_runs} runs hold against {outcome.baseline_path}{moved}")
    raise typer.Exit(EXIT_OK)
