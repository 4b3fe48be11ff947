"""Friction laws by material kind: the one place a material file's kind is defined.

A material file says which friction law it holds with ``kind`` ("exact", "measured",
"surface"); each kind reads one TOML table (``[curve]``, ``[measured]``, ``[surface]``).
A :class:`MaterialKind` joins everything the code needs of a kind: the table's name, the
file schema it needs, the function that checks the table into ``Material`` fields, how to
build the friction law the model runs from the ``Material``, how to write the table back,
and (optionally) how to make the table from a rig CSV's points. The loader
(``materials/toml_file.py``), the writer, the CSV import (``materials/supplier_csv.py``) and
``Material.law()`` look the kind up here; nothing else branches on a kind's name.

A new friction law is one :func:`register_material_kind` call. The law it builds must be
one the solvers can integrate: a ``FrictionCurve`` (mu(v), ``model/friction.py``) or a
``FrictionSurface`` (mu(v, T, p), ``model/friction_surface.py``). Both solvers evaluate the
law through ``friction_surface.SurfaceTable`` (PCHIP nodes on a (T, p) grid), which the
compiled solver packs into its parameter vector (``solve/packed.pack_surface``); a law of
another shape is refused there with a ``TypeError``, never run as something else.

A registration lives in the process that made it (and processes forked from it after).
The process backend's workers fork from a fork server that imports the package afresh
(``run/executor.py``), and a run calls ``Material.law()`` in its worker: a kind registered
at run time (a test, a notebook) runs with ``--backend serial`` / ``SerialExecutor``, or is
registered by a module that every worker imports.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document
from clutch_judder.materials.checks import (MEASURED_SCHEMA_VERSION, SCHEMA_VERSION,
                                            SURFACE_SCHEMA_VERSION)
from clutch_judder.materials.curve_tables import (check_curve, check_measured, curve_from_rig,
                                                  curve_table, measured_from_rig,
                                                  measured_table)
from clutch_judder.materials.surface_table import (check_surface, material_surface_table,
                                                   surface_from_rig)

KIND_EXACT, KIND_MEASURED, KIND_SURFACE = "exact", "measured", "surface"
DEFAULT_KIND = KIND_EXACT   # a file without ``kind`` (schema 1 predates the key)


@dataclass(frozen=True)
class MaterialKind:
    """One kind of material file and the friction law it makes.

    Attributes:
        name: the file's ``kind`` value.
        table: the TOML table holding the law's data (one per kind).
        schema: the file schema a material of this kind needs.
        parse: ``(doc, file mapping, mu_static [-] or None) -> dict`` of ``Material``
            fields; it must give ``speed_m_s`` [m/s] and ``mu`` [-] (the mu(v) view that
            list, show and materials.parquet read) and raise through ``doc.fail``.
        law: ``Material -> FrictionCurve | FrictionSurface``, the law the model runs.
        write: ``Material -> dict``, the table back (the canonical TOML text and its sha256).
        from_rig: ``(RigCurve, span [-], condition columns) -> dict``, the table from a rig
            CSV's points (``materials import``); None when the kind is not imported.
        implied: a file holding this kind's table without a ``kind`` key is of this kind.
    """

    name: str
    table: str
    schema: int
    parse: Callable[[Document, Mapping, float | None], dict]
    law: Callable
    write: Callable[[object], dict]
    from_rig: Callable | None = None
    implied: bool = False


# The registered kinds, in registration order (the order their tables are listed in).
KINDS: dict[str, MaterialKind] = {}


def register_material_kind(name: str, table: str, parse: Callable, law: Callable, *,
                           write: Callable, schema: int = MEASURED_SCHEMA_VERSION,
                           from_rig: Callable | None = None,
                           implied: bool = False) -> MaterialKind:
    """Register a material kind (``MaterialKind`` says what each argument is); returns it.

    A name or a table already registered raises ValueError (unregister it first). Undo with
    :func:`unregister_material_kind` (a test's clean-up).
    """
    if name in KINDS:
        raise ValueError(f"material kind {name!r} is already registered")
    if any(kind.table == table for kind in KINDS.values()):
        raise ValueError(f"table [{table}] is already read by another material kind")
    kind = MaterialKind(name, table, schema, parse, law, write, from_rig, implied)
    KINDS[name] = kind
    return kind


def unregister_material_kind(name: str) -> None:
    """Remove a registered kind (the undo of ``register_material_kind``)."""
    del KINDS[name]


def kinds_text(names=None) -> str:
    """The kind names as an error lists them: ``"exact", "measured" or "surface"``."""
    quoted = [f'"{name}"' for name in (KINDS if names is None else names)]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def material_kind(name: str, source=None, field: str = "kind") -> MaterialKind:
    """The registered kind ``name``; an unknown one raises InputError listing the kinds."""
    if name not in KINDS:
        raise InputError(source, field, f"must be {kinds_text()}, got {name!r}"[:160])
    return KINDS[name]


def imported_kinds() -> tuple[str, ...]:
    """The kinds a rig CSV can be imported as (those with ``from_rig``)."""
    return tuple(name for name, kind in KINDS.items() if kind.from_rig is not None)


def _curve_law(material):
    """The mu(v) curve of an exact or measured material (``Material.curve``)."""
    return material.curve()


def _surface_law(material):
    """The mu(v, T, p) surface of a surface material."""
    return material.surface


register_material_kind(KIND_EXACT, "curve", check_curve, _curve_law, write=curve_table,
                       schema=SCHEMA_VERSION, from_rig=curve_from_rig)
register_material_kind(KIND_MEASURED, "measured", check_measured, _curve_law,
                       write=measured_table, from_rig=measured_from_rig)
register_material_kind(KIND_SURFACE, "surface", check_surface, _surface_law,
                       write=material_surface_table, schema=SURFACE_SCHEMA_VERSION,
                       from_rig=surface_from_rig, implied=True)
