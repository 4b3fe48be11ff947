"""Print the bad-input matrix as a Markdown table: what each real command answers.

Runs every case of tests/integration/bad_input_cases.py through every command that reads a
file of its kind (as the tests do), each in its own scratch directory, and prints
``case | file kind | command | exit code | error line``. Scratch and repository paths are
shortened to ``<tmp>/`` and ``<repo>/``. ``--summary`` prints only the count of cases per
command and exit code.

    /work/venv/bin/python tools/bad_input_table.py > bad_input.md
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.integration.bad_input_cases import (CASES, Case, Route,  # noqa: E402
                                               error_lines, routes_of, run_case)

MAX_LINE_CHARS = 240


def _cell(text: str, scratch: Path) -> str:
    """Markdown-safe table cell with the scratch and repository paths shortened."""
    for long, short in ((str(scratch.resolve()), "<tmp>"), (str(scratch), "<tmp>"),
                        (str(REPO), "<repo>")):
        text = text.replace(long, short)
    if len(text) > MAX_LINE_CHARS:
        text = text[:MAX_LINE_CHARS - 3] + "..."
    return text.replace("|", "\\|").replace("`", "'")


def table_row(case: Case, route: Route, root: Path) -> tuple[int, str]:
    """(exit code, one Markdown row): the case run through ``route`` in its own directory."""
    scratch = root / f"{route.id}-{case.id}"
    outcome = run_case(case, scratch, route)
    lines = error_lines(outcome)
    shown = lines[0] if len(lines) == 1 else f"({len(lines)} lines) " + " / ".join(lines)
    if not lines:
        shown = "(nothing on stderr)"
    if outcome.exception:
        shown += f" [uncaught {outcome.exception}: a traceback in a terminal]"
    if outcome.written:
        shown += f" [WROTE {', '.join(outcome.written)}]"
    if case.known_gap:
        shown += f" [known gap: {case.known_gap}]"
    return outcome.exit_code, (f"| {case.name} | {case.kind} | {route.command} | "
                               f"{outcome.exit_code} | {_cell(shown, scratch)} |")


def main(argv: list[str]) -> int:
    rows = ["| case | file kind | command | exit code | error line |", "|---|---|---|---|---|"]
    counts: dict[tuple[str, str, int], int] = {}
    with tempfile.TemporaryDirectory(prefix="bad-input-") as root:
        for case in CASES:
            for route in routes_of(case.kind):
                code, row = table_row(case, route, Path(root))
                rows.append(row)
                key = (route.command, case.kind, code)
                counts[key] = counts.get(key, 0) + 1
    if "--summary" in argv:
        rows = ["| command | file kind | exit code | cases |", "|---|---|---|---|"]
        rows += [f"| {c} | {k} | {code} | {n} |" for (c, k, code), n in sorted(counts.items())]
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
