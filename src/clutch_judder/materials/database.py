"""The materials database: a folder of material files, and materials chosen from it.

A database is a directory of ``<id>.toml`` files (not recursive), read on demand
(``MaterialDatabase``) or all at once (``load_database``). A campaign or a command selects
materials by exact id, fnmatch glob or ``"all"`` (``resolve_materials``); a command's
MATERIAL argument may also name a file (``is_material_file``): a material ``.toml``, or a
supplier rig ``.csv`` imported in memory (``load_material_file``).
"""

from __future__ import annotations

import difflib
import fnmatch
import os
import re
from collections.abc import Mapping
from pathlib import Path

from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import type_name
from clutch_judder.inputs.files import check_path
from clutch_judder.materials.checks import ID_PATTERN
from clutch_judder.materials.kinds import KIND_EXACT
from clutch_judder.materials.material import Material
from clutch_judder.materials.supplier_csv import import_csv
from clutch_judder.materials.toml_file import load_material

MATERIAL_SUFFIXES = (".toml", ".csv")  # a material file, or a supplier CSV to import
GLOB_CHARS = "*?["


_NOT_ID_CHARS = re.compile(r"[^a-z0-9._-]+")


def sanitise_id(stem: str) -> str:
    """A material id from a file stem: lower case, other characters to '-', max 64."""
    text = _NOT_ID_CHARS.sub("-", stem.lower())
    text = re.sub(r"_{2,}", "_", text).lstrip("._-")[:64].rstrip("._-")
    if not ID_PATTERN.fullmatch(text):
        raise InputError(stem, "--id", "cannot make a material id from the file name; give --id")
    return text


def is_material_file(spec: str | Path) -> bool:
    """Whether a material argument names a file (rather than a database id or glob)."""
    text = str(spec)
    return (Path(text).suffix.lower() in MATERIAL_SUFFIXES or os.sep in text
            or Path(text).is_file())


def load_material_file(path: str | Path, material_id: str | None = None, supplier: str = "",
                       imported_by: str = "clutch-judder",
                       kind: str = KIND_EXACT) -> Material:
    """A material from a file: a material ``.toml``, or a supplier rig ``.csv`` imported in
    memory (nothing is written) as ``kind`` ("measured": smoothed; "exact": as a table).

    A CSV gets the id ``material_id`` or its sanitised file stem, and ``supplier``; its
    test conditions say which command imported it. Any fault raises one InputError.
    """
    path = Path(path)
    if path.suffix.lower() != ".csv":
        return load_material(path)
    return import_csv(path, material_id or sanitise_id(path.stem),
                      name=f"{path.stem} (imported from {path.name})", supplier=supplier,
                      test_conditions=f"supplier CSV, imported by {imported_by}", kind=kind)


def index_by_id(materials: list[Material], source: Path | str) -> dict[str, Material]:
    """Materials keyed by id, sorted by id; a repeated id raises InputError naming both files."""
    by_id: dict[str, Material] = {}
    for material in materials:
        if material.id in by_id:
            raise InputError(source, "id", f"duplicate material id '{material.id}' in "
                                            f"{by_id[material.id].path} and {material.path}")
        by_id[material.id] = material
    return dict(sorted(by_id.items()))


def _database_files(directory: str | Path) -> list[Path]:
    """The ``*.toml`` files of a database directory (not recursive), sorted; a symbolic link
    among them is kept, so that a broken one is reported rather than skipped."""
    directory = check_path(directory)
    if not directory.is_dir():
        raise InputError(directory, None, "materials database directory not found")
    return sorted(p for p in directory.glob("*.toml") if p.is_file() or p.is_symlink())


def load_database(directory: str | Path) -> dict[str, Material]:
    """Load every ``*.toml`` in a directory (not recursive) into a dict sorted by id."""
    return index_by_id([load_material(p) for p in _database_files(directory)], directory)


class MaterialDatabase(Mapping):
    """A database directory read on demand: ids are the file stems (a material's id must
    equal its file's stem), a material is loaded (and checked) when it is first looked up.

    So a campaign that selects some materials reads only those files: one invalid file in
    the database is named in the error of exactly the campaigns that select it (by id, by a
    glob that matches its name, or by "all").
    """

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self._paths = {p.stem: p for p in _database_files(directory)}
        self._loaded: dict[str, Material] = {}

    def __getitem__(self, material_id: str) -> Material:
        if material_id not in self._loaded:
            self._loaded[material_id] = load_material(self._paths[material_id])
        return self._loaded[material_id]

    def __iter__(self):
        return iter(self._paths)

    def __len__(self) -> int:
        return len(self._paths)

    def __contains__(self, material_id: object) -> bool:
        return material_id in self._paths


def open_database(directory: str | Path) -> MaterialDatabase:
    """The database in ``directory``, its files read when a material is looked up."""
    return MaterialDatabase(directory)


def resolve_materials(patterns: list[str], database: Mapping[str, Material],
                      source: Path | str | None, field: str,
                      indexed: bool = True) -> list[Material]:
    """Select materials by exact id, fnmatch glob, or ``"all"``; sorted by id, no repeats.

    An unknown id, or a glob that matches nothing, raises InputError on ``field[i]`` (on
    ``field`` itself when not ``indexed``: a command's one MATERIAL argument).
    """
    if isinstance(patterns, str) or not isinstance(patterns, (list, tuple)):
        raise InputError(source, field, "must be a list of material ids or globs")
    if not patterns:
        raise InputError(source, field, "is empty: give material ids, globs, or \"all\"")
    chosen: dict[str, Material] = {}
    for index, pattern in enumerate(patterns):
        where = f"{field}[{index}]" if indexed else field
        if not isinstance(pattern, str):
            raise InputError(source, where, f"must be a string, got {type_name(pattern)}")
        chosen.update(_match_pattern(pattern, database, source, where))
    return [chosen[key] for key in sorted(chosen)]


def _match_pattern(pattern: str, database: Mapping[str, Material], source, where: str) -> dict:
    if pattern == "all":
        if not database:
            raise InputError(source, where, "\"all\" selects nothing: the database is empty")
        return dict(database)
    if pattern in database:
        return {pattern: database[pattern]}
    if any(char in pattern for char in GLOB_CHARS):
        hits = {key: database[key] for key in database if fnmatch.fnmatchcase(key, pattern)}
        if not hits:
            raise InputError(source, where, f"glob '{pattern}' matches no material in the "
                                            f"database ({len(database)} materials)")
        return hits
    close = difflib.get_close_matches(pattern, list(database), n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    raise InputError(source, where, f"unknown material id '{pattern}'{hint}")
