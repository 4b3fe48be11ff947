"""The package's shape (docs/architecture.md): stages import only what is upstream of them.

Every ``import`` in ``src/clutch_judder`` is read with ``ast`` - module level, function level
and under ``TYPE_CHECKING`` alike - so a cycle hidden in a function body fails here too.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = "clutch_judder"
SRC = Path(__file__).resolve().parents[2] / "src" / PACKAGE

# The stages, upstream first (docs/architecture.md). A module may import modules of its own
# stage or of an earlier one, never of a later one. Matched by the longest prefix (the root
# package only by its own name, so that a new top-level module must be given a stage).
STAGES: tuple[tuple[str, ...], ...] = (
    ("clutch_judder", "clutch_judder.errors", "clutch_judder.settings", "clutch_judder.atomicfile",
     "clutch_judder.inputs"),
    ("clutch_judder.model",),
    ("clutch_judder.materials", "clutch_judder.solve"),
    ("clutch_judder.simulation",),
    ("clutch_judder.scoring",),
    ("clutch_judder.campaign",),
    ("clutch_judder.archive",),
    ("clutch_judder.run",),
    ("clutch_judder.signoff", "clutch_judder.logs"),
    ("clutch_judder.report",),
    ("clutch_judder.cli",),
)

MAX_FUNCTION_LINES = 60
# No exceptions left: driveline.evaluate (61 lines) and reference.integrate (86) were split
# by the solver interface of issue 8.
KNOWN_LONG: set[str] = set()


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    is_package = MODULES[module].name == "__init__.py"
    base = module.split(".")[: len(module.split(".")) - node.level + is_package]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: str) -> set[str]:
    """The package modules ``module`` imports anywhere in its source."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            names = {f"{target}.{alias.name}" for alias in node.names}
            found |= {n for n in names if n in MODULES} or {target}
    return {name for name in found if name in MODULES and name != module}


GRAPH = {module: imports_of(module) for module in MODULES}


def stage_of(module: str) -> int:
    """Index in ``STAGES`` of the longest prefix that matches ``module``."""
    best, best_len = None, -1
    for index, prefixes in enumerate(STAGES):
        for prefix in prefixes:
            below = prefix != PACKAGE and module.startswith(prefix + ".")  # the root: itself
            if (module == prefix or below) and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    if best is None:
        raise AssertionError(f"{module} is in no stage of STAGES: add it")
    return best


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (as a path that returns to its start), or None."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return path[path.index(target):] + [target] if target in path else [node, target]
            if target not in state and (cycle := visit(target, path + [target])):
                return cycle
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start, [start])):
            return cycle
    return None


def test_the_walker_sees_function_level_imports_and_finds_a_cycle():
    assert "clutch_judder.materials.database" in GRAPH["clutch_judder.campaign.database"]  # function-level
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle_in_the_package():
    assert find_cycle(GRAPH) is None, " -> ".join(find_cycle(GRAPH))


def test_every_module_has_a_stage():
    for module in MODULES:
        stage_of(module)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_module_imports_nothing_downstream_of_it(module):
    downstream = sorted(t for t in GRAPH[module] if stage_of(t) > stage_of(module))
    assert not downstream, f"{module} (stage {stage_of(module)}) imports {downstream}"


def test_the_domain_draws_nothing():
    """Only ``report`` and ``cli`` import jinja2 or matplotlib, or the report modules."""
    for module, path in MODULES.items():
        if module.startswith(("clutch_judder.report", "clutch_judder.cli")):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                 for alias in node.names}
        names |= {node.module or "" for node in ast.walk(tree)
                  if isinstance(node, ast.ImportFrom)}
        drawing = sorted(n for n in names if n.split(".")[0] in ("jinja2", "matplotlib"))
        assert not drawing, f"{module} imports {drawing}"


def test_no_function_is_longer_than_60_lines():
    long = []
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                name = f"{module}.{node.name}"
                if length > MAX_FUNCTION_LINES and name not in KNOWN_LONG:
                    long.append(f"{name}: {length} lines")
    assert not long, long


DOC = SRC.parents[1] / "docs" / "architecture.md"


def _doc_stages() -> list[set[str]]:
    """The modules of each row of the 'Stages' table of docs/architecture.md, in order."""
    text = DOC.read_text(encoding="utf-8").split("## Stages", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|") for line in text.splitlines()
            if line.startswith("| ") and line[2:3].isdigit()]
    return [{PACKAGE if name == PACKAGE else f"{PACKAGE}.{name}"
             for name in re.findall(r"`([a-z_]+)`", row[2])} for row in rows]


def test_the_architecture_document_shows_these_stages():
    assert _doc_stages() == [set(prefixes) for prefixes in STAGES]


# --- the layout of issue 17: folders by capability ------------------------------------------

MAX_TOP_LEVEL_MODULES = 6     # modules directly in the package (its __init__ included)
MAX_FILE_LINES = 800
# Modules nobody imports that are still alive: the console script's entry point.
ENTRY_POINTS = {"clutch_judder.cli.main"}


def test_the_top_level_holds_at_most_six_modules():
    top = sorted(p.name for p in SRC.glob("*.py"))
    assert len(top) <= MAX_TOP_LEVEL_MODULES, top


def test_every_folder_is_a_stage_and_has_a_docstring():
    """A folder of the package is a stage of STAGES (so the tree shows the architecture),
    and its __init__ says what it holds."""
    folders = sorted(p.parent for p in SRC.glob("*/__init__.py"))
    stage_names = {prefix for prefixes in STAGES for prefix in prefixes}
    for folder in folders:
        assert f"{PACKAGE}.{folder.name}" in stage_names, f"{folder.name}/ is in no stage"
        tree = ast.parse((folder / "__init__.py").read_text(encoding="utf-8"))
        assert ast.get_docstring(tree), f"{folder.name}/__init__.py has no docstring"


def test_no_file_is_longer_than_800_lines():
    long = {module: n for module, path in MODULES.items()
            if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_FILE_LINES}
    assert not long, long


def _private_crossings(module: str, source: str | None = None) -> list[str]:
    """Private names (``_x``) that ``module`` (its ``source``, by default its file) takes from
    another package module: imported by name, or read as an attribute of an imported module."""
    tree = ast.parse(source if source is not None else MODULES[module].read_text(encoding="utf-8"))
    found, aliases = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            for alias in node.names:
                full = f"{target}.{alias.name}"
                if full in MODULES:
                    aliases[alias.asname or alias.name] = full
                elif alias.name.startswith("_") and target in MODULES and target != module:
                    found.append(f"{alias.name} from {target}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in MODULES and alias.asname:
                    aliases[alias.asname] = alias.name
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            found.append(f"{node.value.id}.{node.attr} ({aliases[node.value.id]})")
    return found


def test_the_private_name_check_finds_both_kinds_of_crossing():
    source = ("from clutch_judder.report.figures import _hidden, public\n"
              "from clutch_judder.report import figures\n"
              "figures._drawn(public)\nfigures.__name__\n")
    assert _private_crossings("clutch_judder.cli.main", source) == [
        "_hidden from clutch_judder.report.figures",
        "figures._drawn (clutch_judder.report.figures)"]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_private_name_crosses_a_module(module):
    assert not _private_crossings(module), _private_crossings(module)


def test_no_dead_module():
    """Every module is imported by another one (or is the console script's entry point, or a
    package's __init__): a module nothing imports is dead code."""
    imported = set().union(*GRAPH.values())
    packages = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    dead = sorted(set(MODULES) - imported - packages - ENTRY_POINTS)
    assert not dead, dead
