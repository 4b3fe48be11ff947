"""What decided a campaign's verdicts: the thresholds (with their source) and, per failing
run, the criteria it failed.

The limits are read back from the archive (the ``[thresholds]`` of the campaign text stored
in its provenance; a limit the campaign file does not set is ``settings.Thresholds``'s
default). A limit named ``max_<column>`` / ``min_<column>`` bounds the results column
``<column>`` (``scoring.verdict.verdict``: a NaN score fails too, compliance is not shown).
"""

from __future__ import annotations

import dataclasses
import tomllib
from typing import Any, Mapping

from clutch_judder.scoring.verdict import Limit, broken_limits, fail_reason
from clutch_judder.settings import LIMIT_KINDS, Thresholds

SOURCE_CAMPAIGN = "campaign file [thresholds]"
SOURCE_DEFAULT = "default (settings.Thresholds)"


def _campaign_thresholds(campaign_toml: Any) -> dict:
    try:
        table = tomllib.loads(campaign_toml or "").get("thresholds", {})
    except (tomllib.TOMLDecodeError, TypeError, AttributeError):
        return {}
    return table if isinstance(table, dict) else {}


def limits(provenance: Mapping[str, Any]) -> list[Limit]:
    """The limits an archive's verdicts were decided by, each with its source (the list
    ``scoring.verdict.fail_reason`` reads, as ``scoring.verdict.verdict_limits`` gives it for a run).

    Every ``max_`` / ``min_`` field of ``settings.Thresholds`` (``Thresholds.limits``, the
    ones ``scoring.verdict.verdict`` judges): the campaign's value, else the default; an optional
    limit (``max_peak_amplitude_m_s2``) that neither sets is not judged and not listed.
    """
    stated = _campaign_thresholds(provenance.get("campaign_toml"))
    found = []
    for field in dataclasses.fields(Thresholds):
        kind, _, column = field.name.partition("_")
        if kind not in LIMIT_KINDS:
            continue
        value = stated.get(field.name)
        default = getattr(Thresholds(), field.name)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            found.append(Limit(field.name, column, kind, float(value), SOURCE_CAMPAIGN))
        elif default is not None:
            found.append(Limit(field.name, column, kind, float(default), SOURCE_DEFAULT))
    return found


def limit_value(found: list[Limit], column: str) -> float | None:
    """The value of the first limit on ``column`` among ``found`` (None: no such limit)."""
    return next((limit.value for limit in found if limit.column == column), None)


def reason_of(row: Mapping[str, Any], found: list[Limit]) -> str:
    """A run's fail reason: its stored ``fail_reason``, or (an archive written before the
    column) the same text recomputed from its stored scores and ``found``."""
    if row.get("status", "ok") != "ok" or row.get("verdict") != "fail":
        return ""
    stored = row.get("fail_reason")
    return stored if isinstance(stored, str) and stored else fail_reason(row, found)


def _worst(rows: list[Mapping[str, Any]], column: str, largest: bool) -> float:
    values = []
    for row in rows:
        try:
            value = float(row.get(column))
        except (TypeError, ValueError):
            continue
        if value == value:  # not NaN
            values.append(value)
    if not values:
        return float("nan")
    return max(values) if largest else min(values)


def binding_limit(rows: list[Mapping[str, Any]], found: list[Limit]) -> tuple[str, int]:
    """The limit broken by the most runs scored 'fail' among ``rows`` and that count
    (('', 0) when none failed); ties go to the earlier limit of ``found``."""
    counts = {limit.name: 0 for limit in found}
    for row in rows:
        if row.get("status") == "ok" and row.get("verdict") == "fail":
            for limit in broken_limits(row, found):
                counts[limit.name] += 1
    name = max(counts, key=lambda n: counts[n]) if counts else ""
    return (name, counts[name]) if name and counts[name] else ("", 0)


def material_summary(rows: list[Mapping[str, Any]], found: list[Limit]) -> list[dict]:
    """Per material, worst first: runs, pass, fail, errors, fails per driver (driver ->
    (fails, runs)), the largest amplitude_m_s2 and peak_amplitude_m_s2 [m/s^2], the lowest
    damping_ratio, and the binding limit (``binding_limit``). Worst: the largest share of
    runs failed or in error, then the largest amplitude, then the material id."""
    groups: dict[str, list] = {}
    for row in rows:
        groups.setdefault(str(row.get("material", "")), []).append(row)
    summary = []
    for material, group in groups.items():
        ok = [row for row in group if row.get("status") == "ok"]
        fails = [row for row in ok if row.get("verdict") == "fail"]
        drivers: dict[str, list[int]] = {}
        for row in group:
            tally = drivers.setdefault(str(row.get("driver", "")), [0, 0])
            tally[1] += 1
            tally[0] += row.get("status") != "ok" or row.get("verdict") == "fail"
        name, n_binding = binding_limit(group, found)
        summary.append({
            "material": material, "material_name": str(group[0].get("material_name", "")),
            "runs": len(group), "pass": sum(row.get("verdict") == "pass" for row in ok),
            "fail": len(fails), "errors": len(group) - len(ok),
            "drivers": {d: (t[0], t[1]) for d, t in drivers.items()},
            "amplitude_max": _worst(ok, "amplitude_m_s2", True),
            "peak_amplitude_max": _worst(ok, "peak_amplitude_m_s2", True),
            "damping_ratio_min": _worst(ok, "damping_ratio", False),
            "binding": name, "n_binding": n_binding})
    summary.sort(key=lambda s: (-(s["fail"] + s["errors"]) / s["runs"],
                                -s["amplitude_max"] if s["amplitude_max"] == s["amplitude_max"]
                                else float("inf"), s["material"]))
    return summary
