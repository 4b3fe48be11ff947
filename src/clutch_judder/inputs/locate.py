"""The one key-to-line locator: which line of a TOML text holds a dotted field.

A field is a tuple of parts, string keys and integer indices of ``[[array]]`` tables
(``("matrix", 1, "drivers")``, ``("criteria", 2, "limit")``, ``("inertia", "flywheel")``).
The scan is best effort and never raises: it indexes table headers (``[a.b]``, counting
``[[a]]`` blocks from 0) and the keys set under each (bare, quoted or dotted), then returns
the line of the deepest header or key the field points at, or None.
"""

from __future__ import annotations

import re
from functools import lru_cache

FieldPath = tuple  # str keys and int array indices

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_KEY_PART = r'(?:[A-Za-z0-9_-]+|"[^"\\]*"|\'[^\']*\')'
_HEADER = re.compile(rf"^\s*(\[\[?)\s*({_KEY_PART}(?:\s*\.\s*{_KEY_PART})*)\s*\]\]?\s*(?:#.*)?$")
_KEY_LINE = re.compile(rf"^\s*({_KEY_PART}(?:\s*\.\s*{_KEY_PART})*)\s*=")


def render_field(parts: FieldPath) -> str:
    """``("drivers", "hasty", "x")`` -> ``drivers.hasty.x``; ints become ``[i]``; keys that
    are not bare TOML keys are quoted."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        key = part if _BARE_KEY.fullmatch(part) else '"' + part.replace('"', '\\"') + '"'
        out += f".{key}" if out else key
    return out


_FIELD_PART = re.compile(r"\[(\d+)\]|([^.\[\]]+)")


def parse_field(text: str) -> FieldPath:
    """``"criteria[2].limit"`` -> ``("criteria", 2, "limit")`` (the inverse of render_field
    for bare keys; used to locate fields that were written as dotted text)."""
    return tuple(int(index) if index else key for index, key in _FIELD_PART.findall(text))


def split_key(text: str) -> tuple[str, ...]:
    """Split a TOML dotted key (bare or quoted parts) into its parts."""
    parts = re.findall(_KEY_PART, text)
    return tuple(p[1:-1] if p[:1] in "\"'" else p for p in parts)


@lru_cache(maxsize=32)
def index_sections(text: str) -> dict[FieldPath, tuple[int, dict[FieldPath, int]]]:
    """Map each table header path to (its line, {key path: line}) -- a best-effort scan."""
    sections: dict[FieldPath, tuple[int, dict[FieldPath, int]]] = {(): (0, {})}
    counts: dict[FieldPath, int] = {}
    current: FieldPath = ()
    for number, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header:
            keys = split_key(header.group(2))
            if header.group(1) == "[[":
                counts[keys] = counts.get(keys, -1) + 1
                current = keys + (counts[keys],)
            else:
                current = keys
            sections.setdefault(current, (number, {}))
            continue
        key = _KEY_LINE.match(line)
        if key:
            sections.setdefault(current, (0, {}))[1].setdefault(split_key(key.group(1)), number)
    return sections


def locate_line(text: str | None, parts: FieldPath) -> int | None:
    """1-based line of the deepest table header / key that ``parts`` points at, if found."""
    if not text or not parts:
        return None
    sections = index_sections(text)
    for cut in range(len(parts), -1, -1):
        section = sections.get(tuple(parts[:cut]))
        if section is None:
            continue
        header_line, keys = section
        rest = tuple(parts[cut:])
        for depth in range(len(rest), 0, -1):
            if rest[:depth] in keys:
                return keys[rest[:depth]]
        return header_line or None
    return None
