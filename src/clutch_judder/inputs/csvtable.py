"""The small CSV reader: the rows of a text file with the line each came from.

Kept separate and small so that rig exports (other delimiters, decimal commas, unit rows)
can be added here without touching the material format.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from clutch_judder.inputs.files import read_text


def csv_rows(text: str) -> list[tuple[int, list[str]]]:
    """(1-based line number, cells) of each non-blank line not starting with '#'."""
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        rows.append((number, next(csv.reader(io.StringIO(line)))))
    return rows


def read_csv_rows(path: Path) -> list[tuple[int, list[str]]]:
    """The rows of a CSV file, through the same size / UTF-8 / binary guards as any input."""
    return csv_rows(read_text(path)[1])
