"""Regression tolerances: how ``regress`` compares each results column.

Read from the ``[regression]`` section of the sign-off policy file (``parse_regression``)
and stored with a baseline (``regress.write_baseline``), so a baseline and its tolerances
always travel together.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from clutch_judder.inputs.fields import Document, Spec, optional
from clutch_judder.signoff.policyfields import column_list, results_column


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



REGRESSION_SPECS = (
    Spec("rel", "number", low=0.0, description="relative tolerance of a score [-]"),
    optional("exact", "array", description="columns compared exactly"),
    optional("not_compared", "array", description="columns not compared (wall time)"),
    optional("abs_floor", "table", description="column = absolute tolerance floor"),
)


def parse_regression(doc: Document, policy: dict) -> RegressionTolerances:
    """The ``[regression]`` section of a policy file, checked."""
    where = ("regression",)
    table = doc.keys(policy.get("regression"), where, REGRESSION_SPECS)
    rel = doc.value(table, where, REGRESSION_SPECS[0])
    exact = column_list(doc, table.get("exact", []), where + ("exact",))
    skipped = column_list(doc, table.get("not_compared", []), where + ("not_compared",))
    floors = doc.value(table, where, REGRESSION_SPECS[3], default={})
    both = set(exact) & set(skipped)
    if both:
        doc.fail(where + ("not_compared",), f"{sorted(both)} also listed in exact")
    checked = {}
    for key, value in floors.items():
        at = where + ("abs_floor", key)
        results_column(doc, key, at)
        if key in exact or key in skipped:
            doc.fail(at, "column is also listed in exact / not_compared")
        checked[key] = doc.number(value, at)
        if checked[key] < 0.0:
            doc.fail(at, f"must not be negative, got {checked[key]:g}")
    return RegressionTolerances(rel, exact, skipped, checked)
