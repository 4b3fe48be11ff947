"""A material TOML file: read and validate it into a :class:`Material`, write one back.

A material file (``materials/<id>.toml``, format in docs/architecture.md) holds one lining's
metadata and the table of its kind (``materials/kinds.py``): a kinetic mu-v ``[curve]``
tabulated at slip speeds ``v`` [m/s] at the mean friction radius (schema 1), ``[measured]``
points with their smoothing, or a mu(v, T, p) ``[surface]`` over slip speed, interface
temperature [degC] and contact pressure [MPa] (schema 2). The loader treats every file as
untrusted: any content either becomes a valid :class:`Material` or raises one
:class:`~clutch_judder.errors.InputError` naming the file, the field and the reason.
"""

from __future__ import annotations

import hashlib
import tomllib
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

import tomli_w

from clutch_judder.atomicfile import atomic_write_text
from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, Spec, optional
from clutch_judder.inputs.files import read_toml
from clutch_judder.materials.checks import (ID_PATTERN, MEASURED_SCHEMA_VERSION, MU_MAX,
                                            MU_MIN, MU_UNIT, SCHEMA_VERSION, mu_value,
                                            text_field)
from clutch_judder.materials.kinds import (DEFAULT_KIND, KINDS, MaterialKind, kinds_text,
                                           material_kind)
from clutch_judder.materials.material import Material

TEXT_FIELDS = ("name", "supplier", "grade", "revision", "source", "test_conditions", "notes")


def _text_spec(name: str, description: str, required: bool = True) -> Spec:
    return Spec(name, "text", required, description=description)


HEAD_SPECS = (
    Spec("schema", "integer", description=f"format version: {SCHEMA_VERSION}, or "
                                          f"{MEASURED_SCHEMA_VERSION} for a measured material"),
    _text_spec("id", "identifier, equal to the file stem"),
    _text_spec("name", "human-readable name"),
    _text_spec("supplier", "who makes the lining"),
    _text_spec("grade", "the supplier's grade"),
    _text_spec("revision", "revision of the data"),
    _text_spec("source", "where the numbers come from"),
    _text_spec("test_conditions", "how and where the curve was measured"),
)
TAIL_SPECS = (
    _text_spec("notes", "free text", required=False),
    optional("mu_static", "number", unit=MU_UNIT, low=MU_MIN, high=MU_MAX,
             description="static friction coefficient at v = 0 (default: mu at v = 0)"),
)


def top_specs() -> tuple[Spec, ...]:
    """The top-level keys of a material file: the metadata, ``kind``, and one optional
    table per registered kind (``materials/kinds.py``), in registration order."""
    kind = optional("kind", "text", description=f"{kinds_text()} (default \"{DEFAULT_KIND}\", "
                                                "or the kind a lone table implies)")
    tables = tuple(optional(k.table, "table", description=f"the table of kind \"{k.name}\"")
                   for k in KINDS.values())
    return HEAD_SPECS + tables + TAIL_SPECS[:1] + (kind,) + TAIL_SPECS[1:]


# --------------------------------------------------------------------------- validation

def _check_id(doc: Document, table: Mapping, stem: str | None) -> str:
    material_id = text_field(doc, table, "id")
    if not ID_PATTERN.fullmatch(material_id):
        doc.fail(("id",), f"'{material_id[:80]}' is not a valid id (1-64 characters of "
                          "a-z 0-9 . _ -, starting with a letter or digit)")
    if stem is not None and material_id != stem:
        doc.fail(("id",), f"'{material_id}' does not match the file name '{stem}.toml'")
    return material_id


def _check_kind(doc: Document, table: Mapping) -> MaterialKind:
    """kind, its schema and its table: each kind reads its one table (exact [curve],
    measured [measured], surface [surface], the default kind when that table is there)."""
    default = next((k.name for k in KINDS.values() if k.implied and k.table in table),
                   DEFAULT_KIND)
    name = doc.text_value(table.get("kind", default), ("kind",))
    if name not in KINDS:
        doc.fail(("kind",), f"must be {kinds_text()}, got {name!r}"[:160])
    kind = KINDS[name]
    if (kind.schema == SCHEMA_VERSION and "kind" not in table
            and table.get("schema") == MEASURED_SCHEMA_VERSION):
        doc.fail(("schema",), f"unsupported schema {MEASURED_SCHEMA_VERSION} without kind = "
                              f"\"measured\" or a [surface] table (an exact table is schema "
                              f"{SCHEMA_VERSION})")
    doc.schema(table, kind.schema)
    if kind.table not in table:
        doc.fail((kind.table,), f"missing required table (kind = \"{name}\")")
    for other in KINDS.values():
        if other.table != kind.table and other.table in table:
            doc.fail((other.table,), f"not allowed with kind = \"{name}\" (the material has "
                                     f"one curve: [{kind.table}])")
    return kind


def material_from_mapping(doc: Mapping, source: Path | str, text: str | None = None,
                          stem: str | None = None, path: Path | None = None,
                          sha256: str | None = None) -> Material:
    """Validate a parsed material document and build the :class:`Material`.

    Args:
        doc: the parsed TOML document.
        source: what errors name (a path, or a label such as a CSV path).
        text: the TOML text, used only to find line numbers for errors.
        stem: the file stem the id must equal, or None (built in memory).
        path, sha256: recorded on the material; sha256 defaults to that of the canonical TOML.
    """
    check = Document(source, text)
    if not isinstance(doc, Mapping):
        check.fail((), "a material must be a TOML table")
    if not doc:
        check.fail((), "no material in the file (no keys)")
    check.keys(doc, (), top_specs())
    kind = _check_kind(check, doc)
    material_id = _check_id(check, doc, stem)
    texts = {key: text_field(check, doc, key) for key in TEXT_FIELDS}
    mu_static = None
    if "mu_static" in doc:
        mu_static = mu_value(check, doc["mu_static"], ("mu_static",))
    material = Material(id=material_id, mu_static=mu_static, path=path, sha256="",
                        kind=kind.name, **kind.parse(check, doc, mu_static), **texts)
    try:
        material.curve()
    except ValueError as exc:  # a last guard: whatever loads must be usable by the physics
        check.fail(("curve",), f"not a usable friction curve: {exc}")
    if sha256 is None:
        sha256 = hashlib.sha256(material_to_toml(material).encode("utf-8")).hexdigest()
    return replace(material, sha256=sha256)


def load_material(path: str | Path) -> Material:
    """Load and validate one material file; any fault raises one InputError."""
    path = Path(path)
    data, text, doc = read_toml(path)
    return material_from_mapping(doc, path, text=text, stem=path.stem, path=path,
                                 sha256=hashlib.sha256(data).hexdigest())


# --------------------------------------------------------------------------- writing

def material_to_toml(material: Material) -> str:
    """The canonical TOML text of a material (the format of docs/architecture.md): its
    metadata, then the table of its kind (``MaterialKind.write``)."""
    kind = material_kind(material.kind, material.path)
    doc: dict = {"schema": kind.schema}
    if kind.schema != SCHEMA_VERSION:       # schema 1 predates the key
        doc["kind"] = material.kind
    doc |= {"id": material.id, **{key: getattr(material, key) for key in TEXT_FIELDS}}
    if material.mu_static is not None:
        doc["mu_static"] = float(material.mu_static)
    doc[kind.table] = kind.write(material)
    return tomli_w.dumps(doc)


def write_material(material: Material, path: str | Path, overwrite: bool = False) -> Path:
    """Write a material atomically (temp file in the same directory, then os.replace).

    The material is validated as a file would be (nothing invalid is written); an existing
    file is replaced only with ``overwrite``; the file stem must be the id. Returns the path.
    """
    path = Path(path)
    if path.suffix != ".toml" or path.stem != material.id:
        raise InputError(path, "id", f"a material with id '{material.id}' must be written to "
                                     f"'{material.id}.toml'")
    if not path.parent.is_dir():
        raise InputError(path, None, "directory does not exist")
    if path.exists() and not overwrite:
        raise InputError(path, None, "file exists; refusing to overwrite it")
    text = material_to_toml(material)
    material_from_mapping(tomllib.loads(text), path, text=text, stem=path.stem)  # validate
    atomic_write_text(path, text)
    return path
