"""The campaign's materials: the ``[materials] database`` directory and each ``[[matrix]]``
block's material patterns resolved in it (ids, globs or ``"all"``;
``materials/database.py`` reads a file only when a block selects it).
"""

from __future__ import annotations

from pathlib import Path

from clutch_judder.campaign.schema import MATERIALS_SPECS, TOP_SPECS
from clutch_judder.campaign.spec import RUN_ID_SEPARATOR, MatrixBlock
from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document
from clutch_judder.inputs.files import path_fault, read_toml
from clutch_judder.inputs.locate import locate_line, render_field

DEFAULT_DATABASE = "../materials"


def database_dir(ctx: Document, doc: dict, override: str | Path | None) -> Path:
    """The material database directory: ``override`` if given, else the file's
    ``[materials] database`` (default ``../materials``) relative to the campaign file."""
    table = ctx.keys(doc.get("materials", {}), ("materials",), MATERIALS_SPECS)
    if override is not None:
        directory = Path(override)
    else:
        relative = ctx.value(table, ("materials",), MATERIALS_SPECS[0], DEFAULT_DATABASE)
        if not relative or "\x00" in relative:
            raise ctx.error(("materials", "database"), "must be a directory path")
        directory = Path(ctx.source).parent / relative
    fault = path_fault(directory)
    if fault is not None:
        raise ctx.error(("materials", "database"), f"material database {directory}: {fault}")
    if not directory.is_dir():
        raise ctx.error(("materials", "database"), f"material database {directory} is not a "
                                                   "directory")
    return directory


def campaign_database_dir(path: str | Path) -> Path:
    """The material database directory a campaign file names (``[materials] database``,
    resolved against the file), read and checked like the whole file would be there."""
    path = Path(path)
    _data, text, doc = read_toml(path)
    ctx = Document(path, text)
    ctx.keys(doc, (), TOP_SPECS)
    return database_dir(ctx, doc, None)


def load_database(ctx: Document, directory: Path) -> dict:
    """The material database of ``directory`` (ids to files, read on selection)."""
    from clutch_judder.materials.database import open_database

    try:
        return open_database(directory)  # a file is read when the matrix selects it
    except InputError:
        raise
    except (ValueError, TypeError, KeyError, OSError) as exc:
        raise ctx.error(("materials", "database"), f"cannot load {directory}: {exc}") from None


def resolve_block_materials(ctx: Document, block: MatrixBlock, database: dict) -> list:
    """The block's materials sorted by id (the materials module resolves ids and globs)."""
    from clutch_judder.materials.database import resolve_materials

    where = ("matrix", block.index, "materials")
    try:
        found = resolve_materials(list(block.patterns), database, Path(ctx.source),
                                  render_field(where))
    except InputError as exc:
        if exc.source != str(ctx.source):  # a selected material's own file is bad
            raise
        line = exc.line if exc.line is not None else locate_line(ctx.text, where)
        raise InputError(exc.source, exc.field, exc.reason, line=line) from None
    for material in found:
        if RUN_ID_SEPARATOR in material.id:
            raise ctx.error(where, f"material id {material.id!r} contains "
                                   f"{RUN_ID_SEPARATOR!r}, which separates run-id parts")
    return sorted({m.id: m for m in found}.values(), key=lambda m: m.id)
