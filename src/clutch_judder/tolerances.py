"""Regression tolerances: how ``regress`` compares each results column.

Read from the ``[regression]`` section of the sign-off policy file (``parse_regression``)
and stored with a baseline (``regress.write_baseline``), so a baseline and its tolerances
always travel together.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from clutch_judder import archive
from clutch_judder.policyfields import _Ctx, _check_keys, _column, _number

REGRESSION_KEYS = ("rel", "exact", "not_compared", "abs_floor")


@dataclass(frozen=True)
class RegressionTolerances:
    """How ``regress`` compares a column: exactly, not at all, or within max(abs, rel |old|)."""

    rel: float
    exact: tuple[str, ...]
    not_compared: tuple[str, ...]
    abs_floor: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"rel": self.rel, "exact": list(self.exact),
                "not_compared": list(self.not_compared), "abs_floor": dict(self.abs_floor)}



def _column_list(ctx: _Ctx, value: Any, where: str, key: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise ctx.error(where, "expected an array of results column names", key)
    for i, item in enumerate(value):
        if item not in archive.RESULT_COLUMNS:
            raise ctx.error(f"{where}[{i}]", f"{item!r} is not a results column", key)
    return tuple(value)


def parse_regression(ctx: _Ctx, doc: dict) -> RegressionTolerances:
    table = _check_keys(ctx, doc.get("regression"), "regression", REGRESSION_KEYS[:1],
                        REGRESSION_KEYS[1:])
    rel = _number(ctx, table["rel"], "regression.rel", "rel")
    if rel < 0.0:
        raise ctx.error("regression.rel", "must be >= 0", "rel")
    exact = _column_list(ctx, table.get("exact", []), "regression.exact", "exact")
    skipped = _column_list(ctx, table.get("not_compared", []), "regression.not_compared",
                           "not_compared")
    floors = table.get("abs_floor", {})
    if not isinstance(floors, dict):
        raise ctx.error("regression.abs_floor", "expected a table of column = floor")
    both = set(exact) & set(skipped)
    if both:
        raise ctx.error("regression.not_compared", f"{sorted(both)} also listed in exact",
                        "not_compared")
    checked = {}
    for key, value in floors.items():
        where = f"regression.abs_floor.{key}"
        _column(ctx, key, where, key, None)
        if key in exact or key in skipped:
            raise ctx.error(where, "column is also listed in exact / not_compared", key)
        checked[key] = _number(ctx, value, where, key)
        if checked[key] < 0.0:
            raise ctx.error(where, "must be >= 0", key)
    return RegressionTolerances(rel, exact, skipped, checked)
