"""Options shared by the commands that run campaigns (``run``, ``signoff``, ``regress``).

One definition each, so that the three commands spell, document and check them alike.
"""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from clutch_judder.cli.common import choices
from clutch_judder.errors import InputError
from clutch_judder.run.executor import BACKENDS

BackendName = choices("BackendName", BACKENDS)  # Typer checks the value against BACKENDS
Backend = Annotated[BackendName, typer.Option(
    "--backend", help="Executor: process (a local process pool), serial or dask.")]
# settings.MAX_CAMPAIGN_ROWS, written out: the option's help is built without the settings.
AllowLarge = Annotated[bool, typer.Option(
    "--allow-large", help="Run a campaign of more than 10,000 result rows (refused "
                          "without it: README \"Limits\").")]
DaskAddress = Annotated[Optional[str], typer.Option(
    "--dask-address", metavar="tcp://HOST:PORT",
    help="Scheduler of an existing Dask cluster (--backend dask; default: a local cluster).")]


def check_backend_options(backend, dask_address: str | None) -> str:
    """The backend's name; refuse a Dask address without the Dask backend.

    (An unknown backend never gets here: Typer refuses it against ``BACKENDS``.)
    """
    backend = getattr(backend, "value", backend)
    if dask_address is not None and backend != "dask":
        raise InputError(None, "--dask-address", "only applies with --backend dask")
    return backend


def print_note(note: str) -> None:
    """A one-line note on stderr (``note: ...``), e.g. a stale archive lock taken over."""
    typer.echo(f"note: {note}", err=True)
