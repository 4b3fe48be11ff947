"""Shared CLI plumbing: errors to exit codes, the table printer, the output-folder check.

The one place where the tool's errors (and Click's usage errors, such as an option value
below its ``min=`` or outside its choices) become one ``error:`` line and an exit code.
"""

from __future__ import annotations

import contextlib
import enum
import functools
import io
import signal
import sys
import threading
from pathlib import Path
from typing import Callable, Sequence

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text
from typer.core import TyperGroup

from clutch_judder.errors import (ArchiveError, ClutchJudderError, InputError, SystemFault,
                                  Terminated, describe_os_error)
from clutch_judder.inputs.files import check_path

# Click's exceptions as Typer raises them (Typer may vendor its own copy of Click).
_CLICK = sys.modules[typer.BadParameter.__module__]
_NO_ARGS_IS_HELP = getattr(_CLICK, "NoArgsIsHelpError", ())

EXIT_OK = 0
EXIT_FAIL = 1       # a run, sign-off or regression failed
EXIT_BAD_INPUT = 2  # bad input: nothing was written
EXIT_SYSTEM = 3     # the operating system refused (disk full, read-only, ...): nothing lost
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)
EXIT_TERMINATED = 143   # SIGTERM (128 + SIGTERM), handled like Ctrl-C
TABLE_WIDTH = 1_000_000  # never wrap: one row per line, pipe-friendly
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def handle_errors(fn):
    """Turn the tool's own exceptions into one line on stderr and an exit code.

    An ``OSError`` nobody turned into bad input (a full disk, a read-only folder) is one
    ``error: <path>: <cause> (<ERRNO>)`` line and exit 3; the commands that write an archive
    raise it as a ``SystemFault`` that also says how to resume. The command runs under
    ``stop_signals``: SIGINT and SIGTERM stop it once, cleanly.
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with stop_signals():
            try:
                return fn(*args, **kwargs)
            except (ClutchJudderError, OSError) as exc:
                text = describe_os_error(exc) if isinstance(exc, OSError) else str(exc)
                typer.echo(f"error: {text}", err=True)
                raise typer.Exit(exit_code_of(exc)) from None
            except KeyboardInterrupt as exc:
                raise interrupted(exc, "finished runs are kept in the archive") from None

    return wrapper


def exit_code_of(exc: Exception) -> int:
    """The exit code of an error: 2 bad input, 3 the operating system refused, else 1."""
    if isinstance(exc, (InputError, ArchiveError)):
        return EXIT_BAD_INPUT
    if isinstance(exc, (SystemFault, OSError)):
        return EXIT_SYSTEM
    return EXIT_FAIL


def interrupted(exc: KeyboardInterrupt, what: str) -> typer.Exit:
    """Say ``interrupted: <what>`` (``what`` names the archive and the command that carries
    on) and give the exit: 130 for Ctrl-C, 143 for SIGTERM."""
    typer.echo(f"{'terminated' if isinstance(exc, Terminated) else 'interrupted'}: {what}",
               err=True)
    return typer.Exit(EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED)


@contextlib.contextmanager
def carrying_on(next_step: Callable[[], tuple[str, str, str] | None]):
    """Ctrl-C, SIGTERM or an OSError in the block, once ``next_step()`` gives ``(what is
    kept, the step, its command)`` (None: nothing to carry on yet, the error as it is): the
    stop message or the ``SystemFault`` that says so, e.g. ``finished runs are kept in A;
    resume with: clutch-judder run c.toml --resume A``."""
    try:
        yield
    except (KeyboardInterrupt, OSError) as exc:
        step = next_step()
        if step is None:
            raise
        kept, action, command = step
        if isinstance(exc, OSError):
            raise SystemFault(exc, f"{kept}; {action} with: {command}") from None
        raise interrupted(exc, f"{kept}; {action} with\n  {command}") from None


@contextlib.contextmanager
def stop_signals():
    """SIGINT and SIGTERM stop the command once, then are ignored while it cleans up.

    The first raises ``KeyboardInterrupt`` (SIGTERM: its subclass ``Terminated``) in the
    main thread, so the workers are stopped, the archive lock released and the resume
    command printed; a second one (an impatient double Ctrl-C) is ignored, so the clean-up
    finishes and the process ends quietly, with no traceback and no process left behind.
    Installed whatever the parent left: a shell that started the tool in the background
    with SIGINT ignored gets the same behaviour. The previous handlers come back when the
    command ends normally; after a stop, both stay ignored (``SIG_IGN``, which the
    interpreter's own shutdown keeps) until the process exits.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}
    stopping = threading.Event()

    def on_signal(signum, frame):
        stopping.set()
        for stop in STOP_SIGNALS:  # ignored by the kernel from now on: also while the
            signal.signal(stop, signal.SIG_IGN)  # interpreter shuts down
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    for signum in STOP_SIGNALS:
        signal.signal(signum, on_signal)
    try:
        yield
    finally:
        if not stopping.is_set():
            for signum, handler in previous.items():
                signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


def usage_error(exc: Exception) -> InputError:
    """A Click usage error as the tool's own one-line error, naming the option."""
    param = getattr(exc, "param", None)
    if isinstance(exc, _CLICK.BadParameter) and param is not None and param.opts \
            and exc.message:
        return InputError(None, param.opts[0], exc.message)
    return InputError(None, None, exc.format_message())


class OneLineErrors(TyperGroup):
    """The command group: Click's usage errors print like every other bad input.

    ``error: --jobs: 0 is not in the range x>=1.`` and exit 2, instead of Click's
    usage box; ``--help`` and a bare group (which shows its help) are left to Click.
    """

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except _NO_ARGS_IS_HELP:
            raise
        except _CLICK.UsageError as exc:
            typer.echo(f"error: {usage_error(exc)}", err=True)
            raise typer.Exit(EXIT_BAD_INPUT) from None


def table_text(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """Left-aligned columns two spaces apart, one row per line, no wrapping.

    Cells are plain text (no rich markup); trailing spaces are stripped from every line.
    Printable ASCII tables (every char one terminal column) are laid out here directly: the
    same text rich gives (tests/unit/test_cli_common.py), ~0.5 s sooner for a 1,000-run
    summary; any other text goes through rich, which knows the width of every character.
    """
    cells = [[str(name) for name in header], *([str(cell) for cell in row] for row in rows)]
    if not all(len(row) == len(header) and all(c.isascii() and c.isprintable() for c in row)
               for row in cells):
        return _rich_table_text(header, rows)
    widths = [max(len(row[i]) for row in cells) for i in range(len(header))]
    return "\n".join("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip()
                     for row in cells)


def _rich_table_text(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """``table_text`` laid out by rich (cell widths of any Unicode text)."""
    table = Table(box=None, show_edge=False, pad_edge=False, padding=(0, 1), header_style="",
                  expand=False)
    for name in header:
        table.add_column(Text(str(name)), no_wrap=True, overflow="ignore")
    for row in rows:
        table.add_row(*(Text(str(cell)) for cell in row))
    buffer = io.StringIO()
    Console(file=buffer, width=TABLE_WIDTH, color_system=None, highlight=False, emoji=False,
            markup=False, soft_wrap=False).print(table)
    return "\n".join(line.rstrip() for line in buffer.getvalue().splitlines())


def run_line(done: int, total: int, record: dict) -> str:
    """A progress line: ``[k/n] run_id ok`` or ``[k/n] run_id FAILED (reason)``."""
    status = "ok" if record["status"] == "ok" else f"FAILED ({record['error']})"
    return f"[{done}/{total}] {record['run_id']} {status}"


def output_dir(path: Path, option: str = "--out", empty: bool = False) -> Path:
    """``path`` if a command may create or fill it as a directory, else an InputError.

    Refused: a path that can name no file (too long, a symbolic link loop, a dangling link:
    ``inputs.files.path_fault``), an existing path that is not a directory, a path below an
    existing file, and (``empty``) a directory that is not empty. Nothing is created here.
    """
    check_path(path, option)
    if path.exists():
        if not path.is_dir():
            raise InputError(path, option, "exists and is not a directory")
        if empty and any(path.iterdir()):
            raise InputError(path, option, "exists and is not an empty directory")
        return path
    ancestor = next((p for p in path.parents if p.exists()), None)
    if ancestor is not None and not ancestor.is_dir():
        raise InputError(path, option, f"{ancestor} is a file, not a directory")
    return path


def choices(name: str, values: Sequence[str]) -> type[enum.Enum]:
    """A ``str`` Enum of ``values``: Typer checks an option of this type against them."""
    return enum.Enum(name, {value: value for value in values}, type=str)


def stderr_is_tty() -> bool:
    return sys.stderr.isatty()
