"""Checks of the sign-off policy file's fields: errors name the file, dotted field and line.

Shared by the policy loader (``signoff.policy``) and the regression tolerances
(``tolerances``), which both read sections of the same policy file.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pyarrow as pa

from clutch_judder import archive
from clutch_judder.errors import InputError

FLOAT_COLUMNS = tuple(c for c, (t, _, _) in archive.RESULT_COLUMNS.items()
                      if t == pa.float64())


class _Ctx:
    """Errors name the file, the dotted field and (best effort) the line of the key."""

    def __init__(self, path: Path, text: str):
        self.path, self.lines = path, text.splitlines()

    def error(self, field: str, reason: str, key: str | None = None,
              block: int | None = None) -> InputError:
        return InputError(self.path, field, reason, line=self._line(key, block))

    def _line(self, key: str | None, block: int | None) -> int | None:
        if key is None:
            return None
        seen = -1
        pattern = re.compile(rf"\s*\"?{re.escape(key)}\"?\s*=")
        for number, line in enumerate(self.lines, start=1):
            if line.strip().startswith("[[criteria]]"):
                seen += 1
            if (block is None or seen == block) and pattern.match(line):
                return number
        return None


def _check_keys(ctx: _Ctx, table: Any, where: str, required: tuple, optional: tuple = (),
                block: int | None = None) -> dict:
    if not isinstance(table, dict):
        raise ctx.error(where or "<top>", "expected a table")
    prefix = f"{where}." if where else ""
    for key in table:
        if key not in required + optional:
            raise ctx.error(prefix + key, f"unknown key; known keys: "
                                          f"{', '.join(required + optional)}", key, block)
    for key in required:
        if key not in table:
            raise ctx.error(prefix + key, "missing required key")
    return table


def _text(ctx: _Ctx, value: Any, where: str, key: str, block: int | None = None) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ctx.error(where, "expected a non-empty string", key, block)
    return value


def _number(ctx: _Ctx, value: Any, where: str, key: str, block: int | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(float(value)):
        raise ctx.error(where, f"expected a finite number, got {value!r}"[:120], key, block)
    return float(value)


def _column(ctx: _Ctx, value: Any, where: str, key: str, block: int | None,
            columns: tuple[str, ...] = FLOAT_COLUMNS) -> str:
    name = _text(ctx, value, where, key, block)
    if name not in columns:
        raise ctx.error(where, f"{name!r} is not a numeric results column", key, block)
    return name


