"""The property every loader keeps: a file either loads to a valid object or raises one
``InputError`` whose message is a single line naming the file."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from clutch_judder.errors import InputError


def loads_or_one_line_error(load: Callable[[Path], object], path: Path,
                            check: Callable[[object], None]) -> None:
    """``check(load(path))``, or, if ``load`` refuses the file, a one-line error naming it."""
    try:
        loaded = load(path)
    except InputError as exc:
        text = str(exc)
        assert "\n" not in text and text.startswith(str(path))
        return
    check(loaded)
