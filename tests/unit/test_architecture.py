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
