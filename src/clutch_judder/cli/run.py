"""``clutch-judder run``: run a campaign into an archive and render its report.

Progress goes to stderr (a rich progress bar on a terminal, else one line per finished run),
the summary table and the archive / report paths to stdout. Exit code 0 when every run is
completed (whatever its verdict), 1 when any run ended in an error, 2 on bad input (nothing
written), 3 when the operating system refused a write (disk full, read-only: the message names
the path and how to resume), 130 on Ctrl-C and 143 on SIGTERM (the finished runs are kept; the
message says how to resume).
"""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from clutch_judder.cli.common import (EXIT_FAIL, carrying_on, handle_errors, output_dir, run_line,
                                      stderr_is_tty, table_text)
from clutch_judder.cli.options import (AllowLarge, Backend, DaskAddress, check_backend_options,
                                       print_note)
from clutch_judder.errors import InputError
from clutch_judder.inputs.files import check_path
from clutch_judder.report.formatting import counts_text, format_number, outcome_counts

if TYPE_CHECKING:  # the campaign layer (materials, scipy) is imported when a command runs
    from clutch_judder.campaign.spec import Campaign

DEFAULT_OUT = Path("reports")

# Summary table: (header, results column, number format); units from the registry.
SUMMARY_COLUMNS = (
    ("frequency", "dominant_frequency_hz", "{:.2f}"),
    ("amplitude", "amplitude_m_s2", "{:.3f}"),
    ("damping ratio", "damping_ratio", "{:+.4f}"),
)


def _header(label: str, column: str) -> str:
    """``label [unit]`` with the column's registry unit; no bracket for a ratio ('1')."""
    from clutch_judder.scoring.columns import result_column

    unit = result_column(column).unit
    return label if unit in ("", "1") else f"{label} [{unit}]"


def dry_run_text(campaign: Campaign) -> str:
    """The expanded run matrix of ``run --dry-run``."""
    from clutch_judder.campaign.spec import campaign_dry_run_table

    rows = campaign_dry_run_table(campaign)
    header = ["run_id", "material", "driver", "shape", "pedal_release_s", "throttle", "variant"]
    body = [[str(row[key]) if not isinstance(row[key], float) else f"{row[key]:g}"
             for key in header] for row in rows]
    return (table_text(header, body)
            + f"\n{len(rows)} runs in campaign {campaign.name!r}; nothing was run")


# Runs the terminal lists by default (the worst first); ``--verbose`` lists every run.
TERMINAL_WORST_N = 20
AMPLITUDE_NOTE = ("amplitude: amplitude_m_s2, the mean of the fitted oscillation envelope "
                  "(not the band-passed peak_amplitude_m_s2)")


def worst_first(results):
    """The rows of the results frame worst first (``archive.writer.worst_first``)."""
    from clutch_judder.archive.writer import worst_first as worst_rows_first

    return worst_rows_first(results.to_dict("records"))


def summary_text(results, worst_n: int | None = None) -> str:
    """One line per run: id, frequency, amplitude, damping ratio, verdict and the reason of a
    fail (``fail_reason``) or of an error. ``worst_n``: only that many, the worst first
    (``worst_first``), with a line saying how many more there are; None: every run in
    planned order."""
    header = (["run_id"] + [_header(h, col) for h, col, _ in SUMMARY_COLUMNS]
              + ["verdict", "reason"])
    rows = results.to_dict("records")
    shown = rows if worst_n is None or len(rows) <= worst_n else worst_first(results)[:worst_n]
    body = []
    for row in shown:
        if row["status"] == "ok":
            cells = [format_number(row[col], fmt, missing="-") for _, col, fmt in SUMMARY_COLUMNS]
            body.append([row["run_id"], *cells, row["verdict"] or "not scored",
                         row.get("fail_reason") or ""])
        else:
            body.append([row["run_id"], *["-"] * len(SUMMARY_COLUMNS), "ERROR",
                         row["error"]])
    text = table_text(header, body) + "\n" + AMPLITUDE_NOTE
    if len(shown) < len(rows):
        text += (f"\nthe {len(shown)} worst of {len(rows)} runs shown; every run: --verbose, "
                 "or the report")
    return text


def print_summary(archive_dir: Path, report_path: Path, verbose: bool) -> None:
    """The run's summary on stdout: the worst runs (every run with ``verbose``), the counts,
    a robustness study's answer, the archive and report paths."""
    from clutch_judder.archive.reader import read_archive
    from clutch_judder.report.robustness import answer_lines

    results = read_archive(archive_dir).results
    typer.echo(summary_text(results, None if verbose else TERMINAL_WORST_N))
    typer.echo(f"{len(results)} runs: {counts_text(outcome_counts(results))}")
    for line in answer_lines(archive_dir, results):
        typer.echo(line)
    typer.echo(f"archive: {archive_dir}")
    typer.echo(f"report: {report_path}")


def resume_hint(campaign_path: Path, archive_dir: Path, allow_large: bool = False) -> str:
    """The command that completes an interrupted archive."""
    return (f"clutch-judder run {shlex.quote(str(campaign_path))} "
            f"--resume {shlex.quote(str(archive_dir))}" + (" --allow-large" if allow_large
                                                            else ""))


def report_hint(archive_dir: Path) -> str:
    """The command that renders a complete archive's report."""
    return f"clutch-judder report {shlex.quote(str(archive_dir))}"


class LineProgress:
    """Progress as one stderr line per finished run (stderr is not a terminal)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        return None

    def start(self, archive_dir: Path, n_done: int, total: int) -> None:
        if n_done:
            typer.echo(f"resuming {archive_dir}: {n_done}/{total} runs already done", err=True)

    def update(self, done: int, total: int, n_failed: int, record: dict) -> None:
        typer.echo(run_line(done, total, record), err=True)


class BarProgress:
    """A rich progress bar on stderr: done/total, failures, elapsed and remaining time."""

    def __init__(self):
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)

        self._progress = Progress(
            TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("failed: {task.fields[failed]}"), TimeElapsedColumn(),
            TextColumn("left:"), TimeRemainingColumn(),
            console=Console(stderr=True), transient=False)
        self._task = None

    def __enter__(self):
        self._progress.__enter__()
        return self

    def __exit__(self, *exc_info) -> None:
        self._progress.__exit__(*exc_info)

    def start(self, archive_dir: Path, n_done: int, total: int) -> None:
        self._task = self._progress.add_task("runs", total=total, completed=n_done,
                                             failed=0)

    def update(self, done: int, total: int, n_failed: int, record: dict) -> None:
        self._progress.update(self._task, completed=done, failed=n_failed)
        if record["status"] != "ok":
            self._progress.console.print(run_line(done, total, record), markup=False,
                                         highlight=False)


def with_solver(campaign: Campaign, solver: str | None) -> Campaign:
    """The campaign with every run's (and the campaign-wide) solver set to ``solver``."""
    from dataclasses import replace

    from clutch_judder.settings import SOLVERS

    if solver is None:
        return campaign
    if solver not in SOLVERS:
        raise InputError(None, "--solver", f"unknown solver {solver!r}; choose one of "
                         f"{', '.join(SOLVERS)}")
    runs = tuple(replace(r, simulation=replace(r.simulation, solver=solver))
                 for r in campaign.runs)
    return replace(campaign, runs=runs,
                   simulation=replace(campaign.simulation, solver=solver))


def _run_archived(loaded: Campaign, campaign: Path, out: Path, jobs: int | None,
                  resume: Path | None, backend: str, dask_address: str | None,
                  allow_large: bool = False):
    """``pipeline.run_campaign`` with progress; once the archive exists, a stop or an
    OSError names it and the command that resumes it."""
    from clutch_judder.run import pipeline

    started: dict[str, Path] = {}
    display = BarProgress() if stderr_is_tty() else LineProgress()

    def on_start(archive_dir: Path, n_done: int, total: int) -> None:
        started["archive"] = archive_dir
        display.start(archive_dir, n_done, total)

    def next_step():
        archive_dir = started.get("archive", resume)  # an archive to resume exists already
        if archive_dir is None:
            return None
        return (f"finished runs are kept in {archive_dir}", "resume",
                resume_hint(campaign, archive_dir, allow_large))

    with carrying_on(next_step), display:
        return pipeline.run_campaign(loaded, out, jobs, resume, backend, display.update,
                                     on_start=on_start, address=dask_address,
                                     notify=print_note)


def _render(archive_dir: Path, jobs: int | None) -> Path:
    """The campaign report of a complete archive; a stop or an OSError names the archive
    and the command that renders it."""
    from clutch_judder.report.render import render_campaign_report

    with carrying_on(lambda: (f"every run is kept in {archive_dir}", "render its report",
                              report_hint(archive_dir))):
        return render_campaign_report(archive_dir, jobs=jobs, notify=print_note)


@handle_errors
def run(
        # existence is checked by the loaders: one error line, not Click's usage box
        campaign: Path = typer.Argument(..., help="Campaign .toml file."),
        out: Path = typer.Option(DEFAULT_OUT, "--out", metavar="DIR",
                                 help="Archives go to DIR/<campaign>/<UTC stamp>/."),
        jobs: int | None = typer.Option(None, "--jobs", min=1,
                                        help="Parallel runs (default: one per CPU)."),
        dry_run: bool = typer.Option(False, "--dry-run",
                                     help="Print the expanded run matrix; run nothing."),
        resume: Path | None = typer.Option(
            None, "--resume", metavar="ARCHIVE_DIR",
            help="Complete the missing runs of an interrupted archive "
                 "(give the same campaign file)."),
        backend: Backend = "process",
        dask_address: DaskAddress = None,
        solver: str | None = typer.Option(
            None, "--solver", help="reference or fast (default: the campaign's setting)."),
        allow_large: AllowLarge = False,
        verbose: bool = typer.Option(
            False, "--verbose", "-v",
            help=f"List every run (default: the {TERMINAL_WORST_N} worst)."),
) -> None:
    """Run a campaign: simulate every run, archive the results, render the report."""
    from clutch_judder.campaign.expand import load_campaign

    backend = check_backend_options(backend, dask_address)
    loaded = with_solver(load_campaign(campaign, allow_large=allow_large), solver)
    if dry_run:
        typer.echo(dry_run_text(loaded))
        return
    output_dir(out)
    if resume is not None:
        check_path(resume, "--resume")
    result = _run_archived(loaded, campaign, out, jobs, resume, backend, dask_address,
                           allow_large)
    report_path = _render(result.archive_dir, jobs)
    print_summary(result.archive_dir, report_path, verbose)
    if result.n_failed:
        typer.echo(f"{result.n_failed} of {result.n_ok + result.n_failed} runs ended in an "
                   "error (no scores)", err=True)
        raise typer.Exit(EXIT_FAIL)
