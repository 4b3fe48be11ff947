"""Options shared by the commands that run campaigns (``run``, ``signoff``, ``regress``).

One definition each, so that the three commands spell, document and check them alike.
"""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from clutch_judder.errors import InputError
from clutch_judder.executor import BACKENDS

Backend = Annotated[str, typer.Option(
    "--backend", help="Executor: process (a local process pool), serial or dask.")]
DaskAddress = Annotated[Optional[str], typer.Option(
    "--dask-address", metavar="tcp://HOST:PORT",
    help="Scheduler of an existing Dask cluster (--backend dask; default: a local cluster).")]


def check_backend_options(backend: str, dask_address: str | None) -> None:
    """Refuse an unknown backend, or a Dask address without the Dask backend."""
    if backend not in BACKENDS:
        raise InputError(None, "--backend", f"unknown backend {backend!r}; choose one of "
                         f"{', '.join(BACKENDS)}")
    if dask_address is not None and backend != "dask":
        raise InputError(None, "--dask-address", "only applies with --backend dask")


def print_note(note: str) -> None:
    """A one-line note on stderr (``note: ...``), e.g. a stale archive lock taken over."""
    typer.echo(f"note: {note}", err=True)
