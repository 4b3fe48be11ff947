"""``clutch-judder regress``: the CI regression of the reference materials against a baseline."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from clutch_judder.cli.common import EXIT_FAIL, EXIT_OK, handle_errors, output_dir, table_text
from clutch_judder.cli.options import (AllowLarge, Backend, DaskAddress, check_backend_options,
                                       print_note)
from clutch_judder.report.formatting import format_number

DEFAULT_CAMPAIGN = Path("campaigns/regression.toml")
DEFAULT_BASELINE = Path("tests/baseline/regression.parquet")


UPDATE_HINT = ("if the change is meant: clutch-judder regress --update, and commit the new "
               "baseline with the reason (which columns moved, by how much, why)")


def _cell(value: object, column: str = "") -> str:
    from clutch_judder.signoff.regress import short

    if isinstance(value, float):
        return format_number(value, "{:.9g}", missing="nan")
    return short(value) if column.endswith("sha256") else str(value)


def changes_table(changes) -> str:
    """A plain-text table: run, column, baseline, current, |delta|, |delta| relative to the
    baseline, tolerance, verdict; hashes shortened."""
    rows = []
    for c in changes:
        old = c.baseline
        relative = (c.delta / abs(float(old)) if isinstance(old, (int, float))
                    and not isinstance(old, bool) and old and not math.isnan(c.delta)
                    else math.nan)
        rows.append([c.run_id, c.column, _cell(c.baseline, c.column),
                     _cell(c.current, c.column), "" if math.isnan(c.delta) else f"{c.delta:.3g}",
                     "" if math.isnan(relative) else f"{relative:.2e}", c.tolerance,
                     "REGRESSED" if c.regressed else "within"])
    return table_text(["run", "column", "baseline", "current", "|delta|", "relative",
                       "tolerance", ""], rows)


def runs_table(changes) -> str:
    """Per run, worst first: the verdict change, the largest relative change and its
    column, the cells regressed (``regress.run_changes``)."""
    from clutch_judder.signoff.regress import run_changes

    rows = [[e["run_id"], e["kind"] or e["verdict"] or "same verdict",
             "" if math.isnan(e["relative"]) else f"{e['column']} {e['relative']:.2e}",
             str(e["regressed"])] for e in run_changes(changes)]
    return table_text(["run", "verdict (baseline -> current)", "largest relative change",
                       "cells regressed"], rows)


def _print_outcome(outcome) -> int:
    """Print what the regression found; the exit code."""
    from clutch_judder.archive.reader import read_archive
    from clutch_judder.signoff.regress import summary_by_material

    for note in outcome.notes:
        typer.echo(f"note: {note}")
    changes = list(outcome.changes)
    if changes:
        typer.echo(runs_table(changes))
        typer.echo("\ncells:")
        typer.echo(changes_table(changes))
    if outcome.updated:
        typer.echo(f"updated baseline {outcome.baseline_path}: {len(changes)} cells changed "
                   f"({sum(c.regressed for c in changes)} beyond tolerance), {outcome.n_runs} runs")
        return EXIT_OK
    if outcome.regressed:
        results = read_archive(outcome.archive_dir).results
        by_material = summary_by_material(changes, results)
        listed = ", ".join(f"{m} ({n} cells)" for m, n in by_material.items())
        typer.echo(f"REGRESSION against {outcome.baseline_path}: {listed}")
        typer.echo(UPDATE_HINT)
        typer.echo(f"archive: {outcome.archive_dir}")
        return EXIT_FAIL
    moved = f"; {len(changes)} cells moved within tolerance" if changes else ""
    typer.echo(f"ok: all {outcome.n_runs} runs hold against {outcome.baseline_path}{moved}")
    return EXIT_OK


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
        jobs: int | None = typer.Option(None, "--jobs", min=1,
                                        help="Worker processes (default: CPUs)."),
        update: bool = typer.Option(False, "--update",
                                    help="Rewrite the baseline from this run (deliberately)."),
        backend: Backend = "process",
        dask_address: DaskAddress = None,
        allow_large: AllowLarge = False,
) -> None:
    """Run the regression campaign and compare every score with the baseline.

    Exit code 0: every run holds (or --update wrote the baseline), 1: a regression
    (a score beyond its tolerance, a changed status/verdict, a run missing or new),
    2: bad input.
    """
    from clutch_judder.signoff.regress import run_regress
    from clutch_judder.signoff.policy import load_policy

    backend = check_backend_options(backend, dask_address)
    outcome = run_regress(campaign, baseline, load_policy(policy), database, output_dir(out),
                          jobs, update, backend=backend, address=dask_address, notify=print_note,
                          allow_large=allow_large)
    raise typer.Exit(_print_outcome(outcome))
