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
from clutch_judder.inputs.fields import Document, Spec, optional
from clutch_judder.inputs.files import read_toml
from clutch_judder.policyfields import results_column
from clutch_judder.tolerances import RegressionTolerances, parse_regression

POLICY_SCHEMA = 1
DEFAULT_POLICY = "signoff.toml"
BOUNDS = ("min", "max")

TOP_SPECS = (Spec("schema", "integer", description=f"format version, {POLICY_SCHEMA}"),
             Spec("policy", "table"), Spec("criteria", description="[[criteria]] blocks"),
             Spec("extrapolation", "table"), optional("regression", "table"))
POLICY_SPECS = (Spec("name", "nonempty"), Spec("version", "nonempty"),
                Spec("description", "nonempty"))
CRITERION_SPECS = (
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



def _parse_criterion(doc: Document, index: int, table: Any) -> Criterion:
    where = ("criteria", index)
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
        **{k: v for k, v in values.items() if k not in ("per_driver", "confidence")})
    _check_criterion(doc, crit, where)
    return crit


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
    beyond, basis = _parse_extrapolation(doc, parsed)
    regression = (parse_regression(doc, parsed) if "regression" in parsed
                  else RegressionTolerances(0.0, (), ()))
    name, version, description = (doc.value(head, ("policy",), spec) for spec in POLICY_SPECS)
    return Policy(name, version, description, tuple(criteria), beyond, basis, regression,
                  path, text, hashlib.sha256(data).hexdigest())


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
