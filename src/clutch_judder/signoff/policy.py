"""The sign-off policy: criterion and policy definitions, and loading a policy file.

The policy (packaged ``data/policies/signoff.toml``, or any file of that format) is
versioned data: each criterion names a results column (docs/architecture.md, archive
columns), a bound (``min`` / ``max``), a threshold and the physical basis of that threshold.
A criterion of ``kind = "probability"`` bounds instead the probability that a run is
outside a per-run ``limit``: the one-sided upper Clopper-Pearson bound of that fraction at
``confidence`` must lie below ``p_max`` (signoff/probability.py).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from importlib import resources
from typing import Any

from clutch_judder.campaign.spec import Campaign
from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, Spec, optional
from clutch_judder.inputs.files import read_toml
from clutch_judder.materials.checks import ID_PATTERN
from clutch_judder.signoff.policyfields import results_column
from clutch_judder.signoff.tolerances import RegressionTolerances, parse_regression

POLICY_SCHEMA = 1
DEFAULT_POLICY = "signoff.toml"
BOUNDS = ("min", "max")
BOUND_KIND, PROBABILITY_KIND = "bound", "probability"
KINDS = (BOUND_KIND, PROBABILITY_KIND)

TOP_SPECS = (Spec("schema", "integer", description=f"format version, {POLICY_SCHEMA}"),
             Spec("policy", "table"), Spec("criteria", description="[[criteria]] blocks"),
             Spec("extrapolation", "table"), optional("regression", "table"))
POLICY_SPECS = (Spec("name", "nonempty"), Spec("version", "nonempty"),
                Spec("description", "nonempty"))
CRITERION_SPECS = (
    optional("kind", "nonempty", description='"bound" (default) or "probability"'),
    Spec("id", "nonempty", description="criterion id, [a-z0-9][a-z0-9._-]*"),
    Spec("title", "nonempty"),
    Spec("column", description="numeric results column measured"),
    Spec("bound", description='"min" or "max"'),
    Spec("threshold", "number", description="the limit, in `unit`"),
    Spec("unit", "nonempty", description="unit of the measure"),
    Spec("basis", "nonempty", description="the physical basis of the threshold"),
    optional("subtract", description="a column subtracted from `column`"),
    optional("reference", "nonempty", description="material id the measure is divided by"),
    optional("floor", "number", description="values of `column` at or below it are exempt"),
    optional("drivers", description="drivers the criterion applies to (default all)"),
    optional("per_driver", "boolean", description="one verdict per driver"),
    optional("curve_gradient", "nonempty",
             description='"local" or "mean": judged on the smoothed curve with its band'),
    optional("confidence", "number", unit="1", low=0.5, high=0.999,
             description="confidence of the gradient judgement (default 0.9)"),
)
PROBABILITY_SPECS = (
    Spec("kind", "nonempty", description='"probability"'),
    Spec("id", "nonempty", description="criterion id, [a-z0-9][a-z0-9._-]*"),
    Spec("title", "nonempty"),
    Spec("column", description="numeric results column measured in every run"),
    optional("bound", description='"max" (default): a run is outside when column > limit; '
                                  '"min": when column < limit'),
    optional("limit", "number", description="the per-run limit, in `unit`"),
    optional("limit_from", "nonempty",
             description="id of a bound criterion on the same column whose threshold is the limit"),
    Spec("p_max", "number", unit="1", low=0.0, high=1.0, low_open=True, high_open=True,
         description="the largest acceptable probability of a run outside the limit"),
    Spec("confidence", "number", unit="1", low=0.5, high=0.999,
         description="confidence of the upper bound on that probability"),
    Spec("unit", "nonempty", description="unit of the column and the limit"),
    Spec("basis", "nonempty", description="the physical basis of the limit and of p_max"),
    optional("drivers", description="drivers the criterion applies to (default all)"),
)
CURVE_GRADIENTS = {"local": "dmu_dv_min_s_m", "mean": "dmu_dv_s_m"}
DEFAULT_CONFIDENCE = 0.9
EXTRAPOLATION_SPECS = (
    Spec("max_beyond_table_m_s", "number", unit="m/s", low=0.0,
         description="how far a reached slip may lie outside the mu-v table"),
    Spec("basis", "nonempty", description="why that distance is acceptable"),
)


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
    curve_gradient: str | None = None
    confidence: float = DEFAULT_CONFIDENCE
    kind: str = BOUND_KIND
    p_max: float | None = None
    limit_from: str | None = None

    @property
    def is_probability(self) -> bool:
        """A ``kind = "probability"`` criterion (``threshold`` is its per-run limit)."""
        return self.kind == PROBABILITY_KIND

    def measure_text(self) -> str:
        """What is measured, e.g. ``dmu_dv_min_s_m - critical_dmu_dv_s_m``."""
        if self.is_probability:
            return f"P({self.column} {'>' if self.bound == 'max' else '<'} {self.threshold:g})"
        if self.subtract:
            return f"{self.column} - {self.subtract}"
        if self.reference:
            return f"{self.column} / {self.column}[{self.reference}]"
        return self.column

    def threshold_text(self) -> str:
        """``>= 0`` or ``<= 1.2 (values <= 0.05 exempt)``; ``< 0.01 at 90 % confidence``."""
        if self.is_probability:
            return f"< {self.p_max:g} at {100.0 * self.confidence:g} % confidence"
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



def _kind(doc: Document, table: Any, where: tuple) -> str:
    """The criterion's ``kind`` ("bound" when absent)."""
    kind = doc.table(table, where).get("kind", BOUND_KIND)
    if kind not in KINDS:
        doc.fail(where + ("kind",), f'must be "bound" or "probability", got {kind!r}'[:160])
    return kind


def _parse_criterion(doc: Document, index: int, table: Any) -> Criterion:
    where = ("criteria", index)
    if _kind(doc, table, where) == PROBABILITY_KIND:
        return _parse_probability(doc, where, table)
    doc.keys(table, where, CRITERION_SPECS)
    at = lambda key: where + (key,)  # noqa: E731
    cid = doc.nonempty_text(table["id"], at("id"))
    if not ID_PATTERN.fullmatch(cid):
        doc.fail(at("id"), f"{cid!r} is not a valid id ([a-z0-9][a-z0-9._-]*)")
    bound = table["bound"]
    if bound not in BOUNDS:
        doc.fail(at("bound"), f"must be \"min\" or \"max\", got {bound!r}")
    values = {spec.name: doc.value(table, where, spec) for spec in CRITERION_SPECS
              if spec.kind != "any"}
    crit = Criterion(
        bound=bound, column=results_column(doc, table["column"], at("column")),
        subtract=(results_column(doc, table["subtract"], at("subtract"))
                  if "subtract" in table else None),
        drivers=_drivers(doc, table, at("drivers")),
        per_driver=values["per_driver"] or False,
        confidence=values["confidence"] if values["confidence"] is not None
        else DEFAULT_CONFIDENCE,
        **{k: v for k, v in values.items() if k not in ("per_driver", "confidence", "kind")})
    _check_criterion(doc, crit, where)
    return crit


def _parse_probability(doc: Document, where: tuple, table: dict) -> Criterion:
    """A ``kind = "probability"`` criterion; a ``limit_from`` is resolved by the caller
    (``_resolve_limits``), until then ``threshold`` is NaN."""
    if "threshold" in table:
        doc.fail(where + ("threshold",), "a probability criterion takes `limit` (the per-run "
                                         "limit) and `p_max`, not `threshold`")
    doc.keys(table, where, PROBABILITY_SPECS)
    at = lambda key: where + (key,)  # noqa: E731
    values = {spec.name: doc.value(table, where, spec) for spec in PROBABILITY_SPECS
              if spec.kind != "any"}
    if not ID_PATTERN.fullmatch(values["id"]):
        doc.fail(at("id"), f"{values['id']!r} is not a valid id ([a-z0-9][a-z0-9._-]*)")
    bound = table.get("bound", "max")
    if bound not in BOUNDS:
        doc.fail(at("bound"), f"must be \"min\" or \"max\", got {bound!r}"[:160])
    if (values["limit"] is None) == (values["limit_from"] is None):
        doc.fail(at("limit"), "give exactly one of `limit` (a number) and `limit_from` (the "
                              "id of a criterion whose threshold is the limit)")
    crit = Criterion(
        values["id"], values["title"], results_column(doc, table["column"], at("column")),
        bound, math.nan if values["limit"] is None else values["limit"], values["unit"],
        values["basis"], drivers=_drivers(doc, table, at("drivers")),
        confidence=values["confidence"], kind=PROBABILITY_KIND, p_max=values["p_max"],
        limit_from=values["limit_from"])
    if values["limit"] is not None:
        _check_probability_limit(doc, crit, at("limit"))
    return crit


def _check_probability_limit(doc: Document, crit: Criterion, where: tuple) -> None:
    """A per-run limit every run breaks can never be shown to hold."""
    if "amplitude" in crit.column and crit.bound == "max" and crit.threshold <= 0.0:
        doc.fail(where, "an amplitude is >= 0: every run would exceed a limit <= 0")
    if crit.column == "damping_ratio" and not -1.0 < crit.threshold < 1.0:
        doc.fail(where, f"a damping ratio limit of {crit.threshold:g} is outside (-1, 1)")


def _resolve_limits(doc: Document, criteria: list[Criterion]) -> list[Criterion]:
    """Probability criteria with ``limit_from``: the named bound criterion's threshold,
    which must judge the same column with the same bound and nothing subtracted."""
    by_id = {c.id: c for c in criteria}
    resolved = []
    for i, crit in enumerate(criteria):
        if crit.is_probability and crit.limit_from is not None:
            where = ("criteria", i, "limit_from")
            source = by_id.get(crit.limit_from)
            if source is None or source.is_probability:
                doc.fail(where, f"{crit.limit_from!r} is not the id of a bound criterion of "
                                "this policy"[:200])
            plain = source.subtract is None and source.reference is None
            if not plain or (source.column, source.bound) != (crit.column, crit.bound):
                doc.fail(where, f"criterion {source.id!r} judges {source.measure_text()} with "
                                f"bound {source.bound!r}, not {crit.column} with bound "
                                f"{crit.bound!r}")
            crit = dataclasses.replace(crit, threshold=source.threshold)
        resolved.append(crit)
    return resolved


def _drivers(doc: Document, table: dict, where: tuple) -> tuple[str, ...] | None:
    if "drivers" not in table:
        return None
    value = table["drivers"]
    if not isinstance(value, list) or not value or \
            not all(isinstance(v, str) and v for v in value):
        doc.fail(where, "must be a non-empty array of driver names")
    return tuple(dict.fromkeys(value))


def _check_criterion(doc: Document, crit: Criterion, where: tuple) -> None:
    """Rules a single criterion must obey to be satisfiable and meaningful."""
    if crit.subtract and crit.reference:
        doc.fail(where + ("reference",), "cannot be combined with subtract")
    if crit.reference is not None:
        if not ID_PATTERN.fullmatch(crit.reference):
            doc.fail(where + ("reference",), f"{crit.reference!r} is not a material id")
        if crit.bound != "max" or crit.threshold <= 0.0:
            doc.fail(where + ("threshold",), "a ratio to a reference needs bound = \"max\" "
                                             "and a threshold > 0")
    if crit.curve_gradient is not None:
        wanted = CURVE_GRADIENTS.get(crit.curve_gradient)
        if wanted is None:
            doc.fail(where + ("curve_gradient",), f'must be "local" or "mean", got '
                                                  f"{crit.curve_gradient!r}"[:160])
        if crit.column != wanted or crit.bound != "min" or crit.reference:
            doc.fail(where + ("curve_gradient",), f'"{crit.curve_gradient}" judges column '
                                                  f'{wanted} with bound = "min"')
    if crit.floor is not None and (crit.reference is None or crit.floor < 0.0):
        doc.fail(where + ("floor",), "needs a reference and must be >= 0")
    plain = crit.subtract is None and crit.reference is None
    if plain and crit.column == "damping_ratio" and not -1.0 < crit.threshold < 1.0:
        doc.fail(where + ("threshold",), f"a damping ratio limit of {crit.threshold:g} "
                                         "is outside (-1, 1)")
    if plain and "amplitude" in crit.column and crit.bound == "max" and crit.threshold <= 0.0:
        doc.fail(where + ("threshold",), "an amplitude is >= 0: a limit <= 0 can never be met")


def _check_contradictions(doc: Document, criteria: list[Criterion]) -> None:
    """Ids are unique; a min and a max on the same measure and drivers must leave a range."""
    for j, b in enumerate(criteria):
        for i, a in enumerate(criteria[:j]):
            if a.id == b.id:
                doc.fail(("criteria", j, "id"), f"duplicate id {b.id!r} (criteria[{i}])")
            if a.is_probability or b.is_probability:
                continue  # a probability bounds a share of runs: no range to contradict
            same = (a.column, a.subtract, a.reference) == (b.column, b.subtract, b.reference)
            shared = a.drivers is None or b.drivers is None or set(a.drivers) & set(b.drivers)
            if same and shared and a.bound != b.bound:
                low, high = (a, b) if a.bound == "min" else (b, a)
                if low.threshold > high.threshold:
                    doc.fail(("criteria", j, "threshold"),
                             f"contradicts criteria[{i}] ({a.id!r}): {a.measure_text()} "
                             f"cannot be >= {low.threshold:g} and <= {high.threshold:g}")


def _parse_extrapolation(doc: Document, policy: dict) -> tuple[float, str]:
    where = ("extrapolation",)
    table = doc.keys(policy.get("extrapolation"), where, EXTRAPOLATION_SPECS)
    return (doc.value(table, where, EXTRAPOLATION_SPECS[0]),
            doc.value(table, where, EXTRAPOLATION_SPECS[1]))


def load_policy(path: str | Path | None = None) -> Policy:
    """Load and validate a sign-off policy file (default: the packaged one).

    Any fault raises one ``InputError`` naming the file, the dotted field, its line and the
    reason: unknown or missing keys, wrong types, unknown results columns, unsatisfiable or
    mutually contradicting thresholds, duplicate criterion ids.
    """
    path = Path(path) if path is not None else default_policy_path()
    data, text, parsed = read_toml(path)
    doc = Document(path, text)
    doc.keys(parsed, (), TOP_SPECS)
    doc.schema(parsed, POLICY_SCHEMA)
    head = doc.keys(parsed["policy"], ("policy",), POLICY_SPECS)
    blocks = parsed["criteria"]
    if not isinstance(blocks, list) or not blocks:
        doc.fail(("criteria",), "expected one or more [[criteria]] blocks")
    criteria = [_parse_criterion(doc, i, block) for i, block in enumerate(blocks)]
    _check_contradictions(doc, criteria)
    criteria = _resolve_limits(doc, criteria)
    beyond, basis = _parse_extrapolation(doc, parsed)
    regression = (parse_regression(doc, parsed) if "regression" in parsed
                  else RegressionTolerances(0.0, (), ()))
    name, version, description = (doc.value(head, ("policy",), spec) for spec in POLICY_SPECS)
    return Policy(name, version, description, tuple(criteria), beyond, basis, regression,
                  path, text, hashlib.sha256(data).hexdigest())


def check_policy_against_campaign(policy: Policy, campaign: Campaign) -> None:
    """Every reference material a criterion names must be in the campaign, and of the
    drivers a criterion is limited to, at least one (the others judge no run there: a
    reduced campaign may leave some out, as tests/data/signoff-quick.toml does)."""
    materials = {m.id for m in campaign.materials}
    for i, crit in enumerate(policy.criteria):
        if crit.reference and crit.reference not in materials:
            raise InputError(policy.path, f"criteria[{i}].reference",
                             f"reference material {crit.reference!r} is not in campaign "
                             f"{campaign.name!r} ({campaign.path})")
        if crit.drivers and not set(crit.drivers) & set(campaign.drivers):
            raise InputError(policy.path, f"criteria[{i}].drivers",
                             f"none of the drivers {list(crit.drivers)} is defined in "
                             f"campaign {campaign.name!r}")
