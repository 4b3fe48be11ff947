"""``clutch-judder report``: re-render an archive's HTML report without simulating."""

from __future__ import annotations

from pathlib import Path

import typer

from clutch_judder.cli.common import handle_errors
from clutch_judder.errors import InputError

REPORT_NAME = "report.html"


def report_path(archive_dir: Path, out: Path | None) -> Path:
    """Where the report goes: ``out`` (a file, or a directory to hold report.html), else
    ``<archive_dir>/report.html``."""
    if out is None:
        return archive_dir / REPORT_NAME
    target = out / REPORT_NAME if out.is_dir() else out
    if not target.parent.is_dir():
        raise InputError(out, "--out", "directory does not exist")
    return target


@handle_errors
def report(
        archive_dir: Path = typer.Argument(..., metavar="ARCHIVE_DIR",
                                           help="A campaign archive directory."),
        out: Path | None = typer.Option(None, "--out", metavar="PATH",
                                        help="Report file or directory "
                                             "(default: ARCHIVE_DIR/report.html)."),
) -> None:
    """Re-render the HTML report of a campaign archive (nothing is simulated)."""
    from clutch_judder.report.render import render_campaign_report

    typer.echo(str(render_campaign_report(archive_dir, report_path(archive_dir, out))))
