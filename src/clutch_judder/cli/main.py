"""The ``clutch-judder`` command: wires the per-command modules, nothing else."""

from __future__ import annotations

import typer

from clutch_judder.cli import log, materials, regress, report, run, signoff, simulate
from clutch_judder.cli.common import OneLineErrors

app = typer.Typer(
    cls=OneLineErrors,
    name="clutch-judder",
    help="Predict clutch take-up judder from a lining's mu-v curve.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
    rich_markup_mode=None,  # markup would eat the units in help text: "[s]", "[m/s]"
)


def version_text() -> str:
    """``clutch-judder <version> (git <revision>)``: the revision the archives record."""
    import clutch_judder
    from clutch_judder.archive.provenance import git_revision

    return f"clutch-judder {clutch_judder.__version__} (git {git_revision() or 'unknown'})"


def _show_version(value: bool) -> None:
    if value:
        typer.echo(version_text())
        raise typer.Exit()


@app.callback()
def main(version: bool = typer.Option(False, "--version", is_eager=True,
                                      callback=_show_version,
                                      help="Print the version and git revision, then exit.")
         ) -> None:
    """Predict clutch take-up judder from a lining's mu-v curve."""


app.command(name="run")(run.run)
app.command(name="report")(report.report)
app.command(name="simulate")(simulate.simulate)
app.add_typer(materials.app, name="materials")
app.command(name="signoff")(signoff.signoff)
app.command(name="regress")(regress.regress)
app.add_typer(log.app, name="log")

if __name__ == "__main__":
    app()
