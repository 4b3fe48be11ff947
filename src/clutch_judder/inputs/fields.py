"""Checking parsed documents: one error context, declarative field specs, typed values.

Every loader (materials, campaigns, vehicles, policies) validates its parsed TOML through a
:class:`Document`: ``doc.error(("curve", "mu", 3), "...")`` is an ``InputError`` naming the
file, the rendered field (``curve.mu[3]``), the line the locator finds for it, and the
reason. A table's keys are declared as :class:`Spec` s (name, kind, required, unit, range,
description, like PyBaMM's parameter checks); :meth:`Document.keys` rejects unknown keys
with a did-you-mean and missing required ones, :meth:`Document.value` checks one value
against its spec. Reasons read the same in every file kind: ``must be a number, got a
string``, ``unknown key 'suplier'; did you mean 'supplier'?``, ``must be positive, got -1``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from clutch_judder.errors import InputError
from clutch_judder.inputs.locate import FieldPath, locate_line, parse_field, render_field

MAX_LISTED = 12  # known keys listed when no close match exists
KINDS = ("text", "nonempty", "number", "integer", "boolean", "table", "array", "numbers",
         "any")


@dataclass(frozen=True)
class Spec:
    """One key of a table: its name, value kind, whether it is required, unit and range.

    ``kind``: one of ``KINDS`` (``numbers``: an array of finite numbers, of ``length``
    items when given). ``low`` / ``high`` bound a number or an integer (None: unbounded);
    ``low_open`` / ``high_open`` exclude the bound itself (``low=0, low_open=True``: positive).
    ``limit``: a further bound of a number, a function giving the reason a value breaks it
    in the value's unit (``settings.duration_reason``), or None when it holds.
    ``unit`` and ``description`` document the key (shown in docs, not checked here).
    """

    name: str
    kind: str = "any"
    required: bool = True
    unit: str = ""
    description: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    limit: Callable[[float], str | None] | None = None
    length: int | None = None


def optional(name: str, kind: str = "any", **kwargs) -> Spec:
    """A :class:`Spec` of a key that may be left out."""
    return Spec(name, kind, required=False, **kwargs)


def type_name(value: Any) -> str:
    """A parsed TOML value's type as a user would say it: ``a string``, ``an array``."""
    if value is None:
        return "nothing"
    for kind, name in ((bool, "a boolean"), (int, "an integer"), (float, "a float"),
                       (str, "a string"), (list, "an array"), (dict, "a table")):
        if isinstance(value, kind):
            return name
    return f"a {type(value).__name__}"  # datetimes


def unknown_key_reason(key: str, known: Iterable[str], what: str = "key",
                       listing: str = "known keys") -> str:
    """``unknown key 'x'; did you mean 'y'?`` -- or the list of what is known."""
    known = list(known)
    close = difflib.get_close_matches(str(key), known, n=1, cutoff=0.6)
    shown = ", ".join(known[:MAX_LISTED]) + (", ..." if len(known) > MAX_LISTED else "")
    hint = f"did you mean {close[0]!r}?" if close else f"{listing}: {shown}"
    return f"unknown {what} {key!r}; {hint}"


def child(where: FieldPath | str, part: str | int) -> FieldPath | str:
    """The field ``part`` below ``where`` (parts, or dotted text such as ``overrides.x``)."""
    if isinstance(where, tuple):
        return where + (part,)
    return f"{where}[{part}]" if isinstance(part, int) else f"{where}.{part}"


def range_reason(value: float, spec: Spec) -> str | None:
    """Why ``value`` is outside the range of ``spec`` (None when inside); an integer's
    range reads in whole numbers (``must be at least 1``)."""
    low, high = spec.low, spec.high
    below = low is not None and (value < low or (spec.low_open and value == low))
    above = high is not None and (value > high or (spec.high_open and value == high))
    if not (below or above):
        return None
    if spec.kind == "integer" and low is not None and low != 0:
        return (f"must be at least {low:g}, got {value:g}" if high is None else
                f"must be a whole number in [{low:g}, {high:g}], got {value:g}")
    if high is None and low == 0.0:
        return f"must be positive, got {value:g}" if spec.low_open else \
            f"must not be negative, got {value:g}"
    if high is None:
        return f"must be {'>' if spec.low_open else '>='} {low:g}, got {value:g}"
    if low is None:
        return f"must be {'<' if spec.high_open else '<='} {high:g}, got {value:g}"
    return (f"must lie in {'(' if spec.low_open else '['}{low:g}, {high:g}"
            f"{')' if spec.high_open else ']'}, got {value:g}")


def bound_reason(value: float, spec: Spec) -> str | None:
    """Why ``value`` breaks the range of ``spec`` or then its ``limit`` (None: it holds)."""
    reason = range_reason(value, spec)
    if reason is None and spec.limit is not None:
        reason = spec.limit(value)
    return reason


@dataclass(frozen=True)
class Document:
    """A file being checked: errors name ``source``, the field, and the line in ``text``."""

    source: Path | str | None
    text: str | None = None

    def error(self, where: FieldPath | str, reason: str, line: int | None = None
              ) -> InputError:
        """An InputError on field ``where`` (parts, or a dotted name shown as written)."""
        if isinstance(where, str):
            if line is None:
                line = locate_line(self.text, parse_field(where))
            return InputError(self.source, where or None, reason, line=line)
        if line is None:
            line = locate_line(self.text, where)
        return InputError(self.source, render_field(where) or None, reason, line=line)

    def fail(self, where: FieldPath | str, reason: str) -> NoReturn:
        raise self.error(where, reason)

    def table(self, value: Any, where: FieldPath) -> dict:
        """``value`` if it is a table."""
        if not isinstance(value, dict):
            self.fail(where, f"must be a table, got {type_name(value)}")
        return value

    def keys(self, table: Any, where: FieldPath, specs: Iterable[Spec]) -> dict:
        """Require a table holding only the keys of ``specs`` and all the required ones."""
        table = self.table(table, where)
        specs = list(specs)
        names = [spec.name for spec in specs]
        for key in table:
            if key not in names:
                self.fail(where + (key,), unknown_key_reason(key, names))
        for spec in specs:
            if spec.required and spec.name not in table:
                what = "table" if spec.kind == "table" else "key"
                self.fail(where + (spec.name,), f"missing required {what}")
        return table

    def value(self, table: Mapping, where: FieldPath, spec: Spec, default: Any = None) -> Any:
        """The value of ``spec`` in ``table`` (``default`` if absent), checked."""
        if spec.name not in table:
            return default
        at = where + (spec.name,)
        value = table[spec.name]
        if spec.kind == "numbers":
            return self.numbers(value, at, spec.length)
        checker = {"text": self.text_value, "nonempty": self.nonempty_text,
                   "number": self.number, "integer": self.integer,
                   "boolean": self.boolean, "table": self.table, "array": self.array}
        if spec.kind in checker:
            value = checker[spec.kind](value, at)
        if spec.kind in ("number", "integer"):
            reason = bound_reason(value, spec)
            if reason:
                self.fail(at, reason)
        return value

    def text_value(self, value: Any, where: FieldPath, nonempty: bool = False) -> str:
        """A string; with ``nonempty``, one that holds more than white space."""
        if not isinstance(value, str):
            self.fail(where, f"must be {'a non-empty' if nonempty else 'a'} string, got "
                             f"{type_name(value)}")
        if nonempty and not value.strip():
            self.fail(where, "must be a non-empty string")
        return value

    def nonempty_text(self, value: Any, where: FieldPath) -> str:
        return self.text_value(value, where, nonempty=True)

    def number(self, value: Any, where: FieldPath) -> float:
        """A finite float; integers are accepted, booleans are not."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(where, f"must be a number, got {type_name(value)}")
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            self.fail(where, f"must be finite, got {value!r}"[:120])
        return number

    def integer(self, value: Any, where: FieldPath) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(where, f"must be an integer, got {type_name(value)}")
        return value

    def boolean(self, value: Any, where: FieldPath) -> bool:
        if not isinstance(value, bool):
            self.fail(where, f"must be true or false, got {type_name(value)}")
        return value

    def array(self, value: Any, where: FieldPath, what: str = "an array") -> list:
        if not isinstance(value, list):
            self.fail(where, f"must be {what}, got {type_name(value)}")
        return value

    def schema(self, table: Mapping, version: int, key: str = "schema") -> int:
        """The format version of a file: the integer ``version`` and nothing else."""
        value = table.get(key)
        wanted = f"must be the integer {version}"
        if key not in table:
            self.fail((key,), f"missing required key: {wanted}")
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail((key,), f"{wanted}, got {type_name(value)}")
        if value != version:
            self.fail((key,), f"{wanted}: unsupported schema {value} (this tool reads schema "
                              f"{version})")
        return value

    def numbers(self, value: Any, where: FieldPath, length: int | None = None
                ) -> tuple[float, ...]:
        """An array of finite numbers (of ``length`` items when given)."""
        items = self.array(value, where)
        if length is not None and len(items) != length:
            self.fail(where, f"must be an array of {length} values, got {len(items)}")
        return tuple(self.number(item, child(where, i)) for i, item in enumerate(items))
