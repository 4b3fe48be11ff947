"""The verdict of a run and its reasons: the verdict limits ``settings.Thresholds`` sets
(``verdict_limits``), which a run breaks (``broken_limits``), the ``fail_reason`` text, and
``verdict`` ("pass" / "fail"). Limits are in their results column's unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from clutch_judder.scoring.window import not_applicable
from clutch_judder.settings import Thresholds


def verdict(scores, thresholds: Thresholds) -> str:
    """"pass" if the run's scores keep every verdict limit that ``thresholds`` sets.

    ``scores``: the run's results columns by name (at least the column of every set limit,
    ``Thresholds.limits``: ``amplitude_m_s2`` <= ``max_amplitude_m_s2``, ``damping_ratio`` >=
    ``min_damping_ratio``, and, when set, ``peak_amplitude_m_s2`` <=
    ``max_peak_amplitude_m_s2``). A NaN score gives "fail": a sign-off passes on evidence,
    and a NaN means the take-up could not be scored or the mode could not be analysed, so
    compliance is not shown - except an envelope score of a take-up that locked before a
    judder window (``no_judder_window``): there is no oscillation to judge, and its jolt is
    the peak limit's to judge (``limit_broken``).
    """
    return "fail" if broken_limits(scores, verdict_limits(thresholds)) else "pass"


@dataclass(frozen=True)
class Limit:
    """One verdict limit: results ``column`` must be <= (kind 'max') or >= (kind 'min')
    ``value``; ``source`` says where the value came from (for the report)."""

    name: str
    column: str
    kind: str
    value: float
    source: str = ""


def verdict_limits(thresholds: Thresholds, source: str = "") -> list[Limit]:
    """The verdict limits ``thresholds`` sets (``Thresholds.limits``: every field named
    ``max_<column>`` or ``min_<column>`` that is not None, the ones ``verdict`` judges), so a
    limit added to ``settings.Thresholds`` under that naming is included without change."""
    return [Limit(name, column, kind, value, source)
            for name, kind, column, value in thresholds.limits()]


def limit_broken(scores, limit: Limit) -> bool:
    """True if the run's ``scores`` (a mapping by column) break ``limit``; a missing or NaN
    score breaks it (compliance is not shown, as in ``verdict``) unless it is an envelope
    score of a take-up without a judder window (``not_applicable``)."""
    if not_applicable(scores, limit.column):
        return False
    try:
        value = float(scores[limit.column])
    except (KeyError, TypeError, ValueError):
        return True
    if not math.isfinite(value):
        return True
    return value > limit.value if limit.kind == "max" else value < limit.value


def broken_limits(scores, limits: list[Limit]) -> list[Limit]:
    """The limits of ``limits`` that ``scores`` break, in the order given."""
    return [limit for limit in limits if limit_broken(scores, limit)]


def limit_text(scores, limit: Limit) -> str:
    """One broken limit with the run's value, e.g. ``damping_ratio -0.18 < 0``
    (4 significant digits; ``<column> not scored (NaN)`` for a missing score)."""
    try:
        value = float(scores[limit.column])
    except (KeyError, TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        return f"{limit.column} not scored (NaN)"
    sign = ">" if limit.kind == "max" else "<"
    return f"{limit.column} {value:.4g} {sign} {limit.value:g}"


def fail_reason(scores, limits: list[Limit]) -> str:
    """The ``fail_reason`` column: every limit ``scores`` break, with values, joined by
    ``; `` ('' when none is broken)."""
    return "; ".join(limit_text(scores, limit) for limit in broken_limits(scores, limits))
