"""Fields of the sign-off policy file that name results columns (policy and tolerances).

Shared by the policy loader (``signoff.policy``) and the regression tolerances
(``tolerances``), which both read sections of the same policy file through the input layer
(:class:`~clutch_judder.inputs.fields.Document`); neither imports the other.
"""

from __future__ import annotations

from typing import Any

import pyarrow as pa

from clutch_judder.archive.schema import result_fields
from clutch_judder.inputs.fields import Document, child

FLOAT_COLUMNS = tuple(c for c, (t, _, _) in result_fields().items()
                      if t == pa.float64())


def results_column(doc: Document, value: Any, where: tuple,
                   columns: tuple[str, ...] = FLOAT_COLUMNS) -> str:
    """The name of a numeric results column (docs/architecture.md, archive columns)."""
    name = doc.nonempty_text(value, where)
    if name not in columns:
        doc.fail(where, f"{name!r} is not a numeric results column")
    return name


def column_list(doc: Document, value: Any, where: tuple) -> tuple[str, ...]:
    """An array of results column names (any type of column)."""
    items = doc.array(value, where, "an array of results column names")
    for i, item in enumerate(items):
        if item not in result_fields():
            doc.fail(child(where, i), f"{item!r} is not a results column")
    return tuple(items)
