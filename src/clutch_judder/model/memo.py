"""Per-process memos of built model parts, keyed on the exact content they are built from.

A campaign's runs share a handful of vehicles and friction laws, and building the model's
parts from them (PCHIP tables, the actuation chain's installed equilibrium, the engine map,
a material's mu(v) curve) cost ~2 ms a run, a tenth of a fast engagement. A ``Memo`` keeps
the last ``size`` built values of this process (least recently used dropped first). A
worker forked from the fork server starts with the server's memos, which are empty: the
server runs nothing.

Keys are ``exact_key`` of the inputs: the pickle of plain values (floats, ints, text,
None, tuples, dicts and frozen dataclasses of them), which holds every float bit for bit
(-0.0 and NaN are told apart), so two inputs share an entry only if every number is the same
bit for bit and every other field is equal. An input that cannot be keyed exactly (an array,
which may be changed in place, or any other object) gets ``None``: it is built every time,
never memoised. Never a file hash or an object id (a material scaled by a
robustness sample keeps its file's sha256).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import pickle
import threading
from collections import OrderedDict
from typing import Any, Callable, TypeVar

import numpy as np

T = TypeVar("T")

_SCALARS = (float, int, str, bool, type(None), np.floating, np.integer, np.bool_)


def exact_key(value: Any) -> bytes | None:
    """Bytes that equal another value's only if both hold the same content exactly (the
    module docstring), or None if ``value`` holds anything that cannot be keyed so.

    The bytes are the pickle of the value's plain form: a float is stored as its 8 bytes
    (bit for bit, as ``repr`` would round-trip it, ~10x faster for a vehicle's ~130 numbers),
    and equal pickles unpickle to the same content.
    """
    try:
        return pickle.dumps(_plain(value), protocol=pickle.HIGHEST_PROTOCOL)
    except _NotExact:
        return None


class _NotExact(Exception):
    """Raised inside ``exact_key`` for a part without an exact repr."""


class _Tag:
    """A marker in a key that no plain value can be (an instance of this class)."""

    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return f"<{self.name}>"


_DICT, _DATACLASS = _Tag("dict"), _Tag("dataclass")


@functools.lru_cache(maxsize=None)
def _field_names(kind: type) -> tuple[str, ...]:
    """The field names of dataclass type ``kind``, in order (looked up once per type: a
    vehicle's parameters are 16 records of ~130 fields, keyed once per run)."""
    return tuple(f.name for f in dataclasses.fields(kind))


def _plain(value: Any) -> Any:
    """``value`` as nested tuples of scalars (a dataclass tagged with its type and fields)."""
    kind = type(value)
    if kind is float or kind is str or isinstance(value, _SCALARS):
        return value
    if isinstance(value, tuple):
        if kind is tuple and all(type(v) is float for v in value):
            return value  # a table of numbers, the usual case: as it is
        return tuple(_plain(v) for v in value)
    if isinstance(value, dict):
        return (_DICT, tuple((k if type(k) is str else _plain(k),
                              v if type(v) is float else _plain(v))
                             for k, v in value.items()))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        names = _field_names(kind)
        values = map(getattr, itertools.repeat(value), names)
        return (_DATACLASS, kind.__module__, kind.__qualname__, names,
                tuple(v if type(v) is float else _plain(v) for v in values))
    raise _NotExact


class Memo:
    """The last ``size`` values built per key in this process (least recently used out)."""

    def __init__(self, size: int):
        if size < 1:
            raise ValueError(f"a memo holds at least one value, got size {size}")
        self.size = size
        self._values: OrderedDict[bytes, Any] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: bytes | None, build: Callable[[], T]) -> T:
        """The value memoised under ``key``, else ``build()`` (memoised unless key is None).

        An exception from ``build`` propagates and memoises nothing.
        """
        if key is None:
            return build()
        with self._lock:
            if key in self._values:
                self._values.move_to_end(key)
                return self._values[key]
        value = build()
        with self._lock:
            self._values[key] = value
            while len(self._values) > self.size:
                self._values.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._values)

    def clear(self) -> None:
        """Forget every value."""
        with self._lock:
            self._values.clear()
