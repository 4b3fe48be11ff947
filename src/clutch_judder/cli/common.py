"""Shared CLI plumbing: the one place where the tool's errors become exit codes."""

from __future__ import annotations

import functools
import sys

import typer

from clutch_judder.errors import ArchiveError, ClutchJudderError, InputError

EXIT_OK = 0
EXIT_FAIL = 1       # a run, sign-off or regression failed
EXIT_BAD_INPUT = 2  # bad input: nothing was written


def handle_errors(fn):
    """Turn the tool's own exceptions into one line on stderr and an exit code."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (InputError, ArchiveError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except ClutchJudderError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(EXIT_FAIL) from None
        except KeyboardInterrupt:
            typer.echo("interrupted: finished runs are kept in the archive", err=True)
            raise typer.Exit(130) from None

    return wrapper


def stderr_is_tty() -> bool:
    return sys.stderr.isatty()
