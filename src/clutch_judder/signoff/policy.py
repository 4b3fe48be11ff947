"""The sign-off policy: criterion and policy definitions, and loading a policy file.

The policy (packaged ``data/policies/signoff.toml``, or any file of that format) is
versioned data: each criterion names a results column (docs/architecture.md, archive
columns), a bound (``min`` / ``max``), a threshold and the physical basis of that threshold.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from importlib import resources
from typing import Any

from clutch_judder.campaigns import Campaign
from clutch_judder.errors import InputError
from clutch_judder.materials import ID_PATTERN
from clutch_judder.policyfields import _Ctx, _check_keys, _column, _number, _text
from clutch_judder.textfile import read_toml
from clutch_judder.tolerances import RegressionTolerances, parse_regression

POLICY_SCHEMA = 1
DEFAULT_POLICY = "signoff.toml"
BOUNDS = ("min", "max")

TOP_REQUIRED = ("schema", "policy", "criteria", "extrapolation")
TOP_OPTIONAL = ("regression",)
POLICY_KEYS = ("name", "version", "description")
CRITERION_REQUIRED = ("id", "title", "column", "bound", "threshold", "unit", "basis")
CRITERION_OPTIONAL = ("subtract", "reference", "floor", "drivers", "per_driver")
EXTRAPOLATION_KEYS = ("max_beyond_table_m_s", "basis")


@dataclass(frozen=True)
class Criterion:
    """One sign-off criterion (field meanings in the policy file's header)."""

    id: str
    title: str
    column: str
    bound: str
    threshold: float
    unit: str
    basis: str
    subtract: str | None = None
    reference: str | None = None
    floor: float | None = None
    drivers: tuple[str, ...] | None = None
    per_driver: bool = False

    def measure_text(self) -> str:
        """What is measured, e.g. ``dmu_dv_min_s_m - critical_dmu_dv_s_m``."""
        if self.subtract:
            return f"{self.column} - {self.subtract}"
        if self.reference:
            return f"{self.column} / {self.column}[{self.reference}]"
        return self.column

    def threshold_text(self) -> str:
        """``>= 0`` or ``<= 1.2 (values <= 0.05 exempt)``."""
        text = f"{'>=' if self.bound == 'min' else '<='} {self.threshold:g}"
        if self.floor is not None:
            text += f" (exempt if {self.column} <= {self.floor:g})"
        return text



@dataclass(frozen=True)
class Policy:
    """A loaded, validated sign-off policy; ``text`` and ``sha256`` are the file's."""

    name: str
    version: str
    description: str
    criteria: tuple[Criterion, ...]
    max_beyond_table_m_s: float
    extrapolation_basis: str
    regression: RegressionTolerances
    path: Path
    text: str
    sha256: str



# --------------------------------------------------------------------------- policy loading

def default_policy_path() -> Path:
    """The packaged sign-off policy."""
    return Path(str(resources.files("clutch_judder") / "data" / "policies" / DEFAULT_POLICY))



def _parse_criterion(ctx: _Ctx, index: int, table: Any) -> Criterion:
    where = f"criteria[{index}]"
    _check_keys(ctx, table, where, CRITERION_REQUIRED, CRITERION_OPTIONAL, index)
    f = lambda key: f"{where}.{key}"  # noqa: E731
    cid = _text(ctx, table["id"], f("id"), "id", index)
    if not ID_PATTERN.fullmatch(cid):
        raise ctx.error(f("id"), f"{cid!r} is not a valid id ([a-z0-9][a-z0-9._-]*)", "id", index)
    bound = table["bound"]
    if bound not in BOUNDS:
        raise ctx.error(f("bound"), f"must be \"min\" or \"max\", got {bound!r}", "bound", index)
    crit = Criterion(
        id=cid, title=_text(ctx, table["title"], f("title"), "title", index),
        column=_column(ctx, table["column"], f("column"), "column", index), bound=bound,
        threshold=_number(ctx, table["threshold"], f("threshold"), "threshold", index),
        unit=_text(ctx, table["unit"], f("unit"), "unit", index),
        basis=_text(ctx, table["basis"], f("basis"), "basis", index),
        subtract=(_column(ctx, table["subtract"], f("subtract"), "subtract", index)
                  if "subtract" in table else None),
        reference=(_text(ctx, table["reference"], f("reference"), "reference", index)
                   if "reference" in table else None),
        floor=(_number(ctx, table["floor"], f("floor"), "floor", index)
               if "floor" in table else None),
        drivers=_drivers(ctx, table, f("drivers"), index),
        per_driver=_flag(ctx, table.get("per_driver", False), f("per_driver"), index))
    _check_criterion(ctx, crit, where, index)
    return crit


def _drivers(ctx: _Ctx, table: dict, where: str, index: int) -> tuple[str, ...] | None:
    if "drivers" not in table:
        return None
    value = table["drivers"]
    if not isinstance(value, list) or not value or \
            not all(isinstance(v, str) and v for v in value):
        raise ctx.error(where, "expected a non-empty array of driver names", "drivers", index)
    return tuple(dict.fromkeys(value))


def _flag(ctx: _Ctx, value: Any, where: str, index: int) -> bool:
    if not isinstance(value, bool):
        raise ctx.error(where, "expected true or false", "per_driver", index)
    return value


def _check_criterion(ctx: _Ctx, crit: Criterion, where: str, index: int) -> None:
    """Rules a single criterion must obey to be satisfiable and meaningful."""
    if crit.subtract and crit.reference:
        raise ctx.error(f"{where}.reference", "cannot be combined with subtract", "reference",
                        index)
    if crit.reference is not None:
        if not ID_PATTERN.fullmatch(crit.reference):
            raise ctx.error(f"{where}.reference", f"{crit.reference!r} is not a material id",
                            "reference", index)
        if crit.bound != "max" or crit.threshold <= 0.0:
            raise ctx.error(f"{where}.threshold", "a ratio to a reference needs bound = \"max\" "
                                                  "and a threshold > 0", "threshold", index)
    if crit.floor is not None and (crit.reference is None or crit.floor < 0.0):
        raise ctx.error(f"{where}.floor", "needs a reference and must be >= 0", "floor", index)
    plain = crit.subtract is None and crit.reference is None
    if plain and crit.column == "damping_ratio" and not -1.0 < crit.threshold < 1.0:
        raise ctx.error(f"{where}.threshold", f"a damping ratio limit of {crit.threshold:g} "
                                              "is outside (-1, 1)", "threshold", index)
    if plain and "amplitude" in crit.column and crit.bound == "max" and crit.threshold <= 0.0:
        raise ctx.error(f"{where}.threshold", "an amplitude is >= 0: a limit <= 0 can never be "
                                              "met", "threshold", index)


def _check_contradictions(ctx: _Ctx, criteria: list[Criterion]) -> None:
    """Ids are unique; a min and a max on the same measure and drivers must leave a range."""
    for j, b in enumerate(criteria):
        for i, a in enumerate(criteria[:j]):
            if a.id == b.id:
                raise ctx.error(f"criteria[{j}].id", f"duplicate id {b.id!r} (criteria[{i}])",
                                "id", j)
            same = (a.column, a.subtract, a.reference) == (b.column, b.subtract, b.reference)
            shared = a.drivers is None or b.drivers is None or set(a.drivers) & set(b.drivers)
            if same and shared and a.bound != b.bound:
                low, high = (a, b) if a.bound == "min" else (b, a)
                if low.threshold > high.threshold:
                    raise ctx.error(f"criteria[{j}].threshold",
                                    f"contradicts criteria[{i}] ({a.id!r}): {a.measure_text()} "
                                    f"cannot be >= {low.threshold:g} and <= {high.threshold:g}",
                                    "threshold", j)


def _parse_extrapolation(ctx: _Ctx, doc: dict) -> tuple[float, str]:
    table = _check_keys(ctx, doc.get("extrapolation"), "extrapolation", EXTRAPOLATION_KEYS)
    beyond = _number(ctx, table["max_beyond_table_m_s"], "extrapolation.max_beyond_table_m_s",
                     "max_beyond_table_m_s")
    if beyond < 0.0:
        raise ctx.error("extrapolation.max_beyond_table_m_s", "must be >= 0",
                        "max_beyond_table_m_s")
    return beyond, _text(ctx, table["basis"], "extrapolation.basis", "basis")



def load_policy(path: str | Path | None = None) -> Policy:
    """Load and validate a sign-off policy file (default: the packaged one).

    Any fault raises one ``InputError`` naming the file, the dotted field and the reason:
    unknown or missing keys, wrong types, unknown results columns, unsatisfiable or
    mutually contradicting thresholds, duplicate criterion ids.
    """
    path = Path(path) if path is not None else default_policy_path()
    data, text, doc = read_toml(path)
    ctx = _Ctx(path, text)
    _check_keys(ctx, doc, "", TOP_REQUIRED, TOP_OPTIONAL)
    if doc["schema"] != POLICY_SCHEMA or isinstance(doc["schema"], bool):
        raise ctx.error("schema", f"unsupported schema {doc['schema']!r}; this tool reads "
                                  f"{POLICY_SCHEMA}", "schema")
    head = _check_keys(ctx, doc["policy"], "policy", POLICY_KEYS)
    blocks = doc["criteria"]
    if not isinstance(blocks, list) or not blocks:
        raise ctx.error("criteria", "expected one or more [[criteria]] blocks")
    criteria = [_parse_criterion(ctx, i, block) for i, block in enumerate(blocks)]
    _check_contradictions(ctx, criteria)
    beyond, basis = _parse_extrapolation(ctx, doc)
    regression = (parse_regression(ctx, doc) if "regression" in doc
                  else RegressionTolerances(0.0, (), ()))
    return Policy(_text(ctx, head["name"], "policy.name", "name"),
                  _text(ctx, head["version"], "policy.version", "version"),
                  _text(ctx, head["description"], "policy.description", "description"),
                  tuple(criteria), beyond, basis, regression, path, text,
                  hashlib.sha256(data).hexdigest())


def check_policy_against_campaign(policy: Policy, campaign: Campaign) -> None:
    """Every reference material and driver a criterion names must be in the campaign."""
    materials = {m.id for m in campaign.materials}
    for i, crit in enumerate(policy.criteria):
        if crit.reference and crit.reference not in materials:
            raise InputError(policy.path, f"criteria[{i}].reference",
                             f"reference material {crit.reference!r} is not in campaign "
                             f"{campaign.name!r} ({campaign.path})")
        unknown = [d for d in crit.drivers or () if d not in campaign.drivers]
        if unknown:
            raise InputError(policy.path, f"criteria[{i}].drivers",
                             f"drivers {unknown} are not defined in campaign {campaign.name!r}")
