"""The campaign's vehicle: the ``[vehicle]`` table (file and campaign-wide overrides), the
``[variants]`` axis of further overrides, and the checks that the vehicle loader accepts
every combination before a run starts.

Overrides are (dotted key, value) pairs in the vehicle file's units
(``driveline.gear_ratio = 3.89``); a variant's come after the campaign's. A vehicle fault is
reported on the campaign's field that caused it (``variants.low."actuation.x"``), the
vehicle file's own field and line in the reason.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from clutch_judder.campaign.schema import VEHICLE_SPECS, check_name, plain_value
from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, type_name
from clutch_judder.inputs.files import path_fault
from clutch_judder.inputs.locate import FieldPath
from clutch_judder.model.vehicle import load_vehicle, read_vehicle_text

REFERENCE_VEHICLE = "reference"
DEFAULT_VARIANT = "base"
VEHICLE_PREFIX = "vehicle."  # robustness parameters that are vehicle override keys

Overrides = tuple[tuple[str, Any], ...]


def flatten_overrides(ctx: Document, table: Any, where: FieldPath, prefix: str = ""
                      ) -> list[tuple[str, Any]]:
    """Overrides as (dotted key, value); unquoted dotted keys (nested tables) are joined."""
    if not isinstance(table, dict):
        raise ctx.error(where, f"must be a table of overrides, got {type_name(table)}")
    items: list[tuple[str, Any]] = []
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if not key or any(not part for part in dotted.split(".")):
            raise ctx.error(where + (key,), "override keys must be dotted names like "
                                            "'driveline.gear_ratio'")
        if isinstance(value, dict):
            items += flatten_overrides(ctx, value, where + (key,), dotted + ".")
        else:
            items.append((dotted, plain_value(ctx, value, where + (key,))))
    return items


def parse_vehicle(ctx: Document, doc: dict) -> tuple[str, Overrides]:
    """(vehicle source, campaign-wide overrides); a path is resolved against the file."""
    table = ctx.keys(doc.get("vehicle", {}), ("vehicle",), VEHICLE_SPECS)
    source = ctx.text_value(table.get("file", REFERENCE_VEHICLE), ("vehicle", "file"))
    if source != REFERENCE_VEHICLE:
        if not source or "\x00" in source:
            raise ctx.error(("vehicle", "file"), "must be 'reference' or a path")
        fault = path_fault(Path(ctx.source).parent / source)
        if fault is not None:
            raise ctx.error(("vehicle", "file"), f"vehicle file {source!r}: {fault}")
        resolved = (Path(ctx.source).parent / source).resolve()
        if not resolved.is_file():
            raise ctx.error(("vehicle", "file"), f"vehicle file {source!r} not found "
                                                 f"(looked for {resolved})")
        source = str(resolved)
    overrides = flatten_overrides(ctx, table.get("overrides", {}), ("vehicle", "overrides"))
    return source, tuple(overrides)


def parse_variants(ctx: Document, doc: dict) -> dict[str, Overrides]:
    """Variant name -> its vehicle overrides; ``{"base": ()}`` when there is no axis."""
    if "variants" not in doc:
        return {DEFAULT_VARIANT: ()}
    table = doc["variants"]
    if not isinstance(table, dict):
        raise ctx.error(("variants",), f"must be a table of variants, got {type_name(table)}")
    if not table:
        raise ctx.error(("variants",), "no variants defined; define one or leave out [variants]")
    variants = {}
    for name, overrides in table.items():
        check_name(ctx, name, ("variants", name), "variant name")
        variants[name] = tuple(flatten_overrides(ctx, overrides, ("variants", name)))
    return variants


def validate_vehicle(ctx: Document, source: str, base: Overrides, variants: dict) -> None:
    """Load the vehicle with the campaign's overrides, then with each variant's on top."""
    checks = [(("vehicle", "overrides") if base else ("vehicle",), base, base)]
    checks += [(("variants", name), base + own, own) for name, own in variants.items() if own]
    for where, overrides, own in checks:
        try:
            load_vehicle(source, dict(overrides) or None)
        except InputError as exc:
            culprit = _override_key(exc.field, own)
            detail = f"{exc.field}: {exc.reason}" if exc.field else exc.reason
            at = f"{source}:{exc.line}" if exc.line is not None else source
            raise ctx.error(where + culprit, f"vehicle {at}: {detail}") from None
        except (ValueError, TypeError, KeyError, OSError) as exc:
            raise ctx.error(where, f"vehicle {source!r}: {exc}") from None


def vehicle_file_text(ctx: Document, source: str) -> str:
    """The vehicle file's text, which every run carries to its worker."""
    try:
        return read_vehicle_text(source)
    except InputError as exc:
        raise ctx.error(("vehicle", "file"), f"vehicle {source}: {exc.reason}") from None


def _override_key(field: str | None, overrides: Overrides) -> tuple[str, ...]:
    """The override key a vehicle-loader error names, as a one-part field, if any."""
    for key, _ in overrides:
        if field and (field == key or field.endswith("." + key)):
            return (key,)
    return ()


def vehicle_reason(vehicle_source: str, base_overrides: Overrides,
                   point: dict[str, float]) -> str | None:
    """Why the vehicle refuses the ``vehicle.*`` values of ``point`` (sampled parameter
    path -> value, in the vehicle file's unit) on top of the campaign's overrides, or None."""
    overrides = dict(base_overrides)
    overrides.update({p[len(VEHICLE_PREFIX):]: v for p, v in point.items()
                      if p.startswith(VEHICLE_PREFIX)})
    try:
        load_vehicle(vehicle_source, overrides)
    except InputError as exc:
        return f"the vehicle rejects it ({exc.field}: {exc.reason})" if exc.field else exc.reason
    except (ValueError, TypeError, KeyError) as exc:
        return f"the vehicle rejects it ({exc})"
    return None
