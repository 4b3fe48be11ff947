"""Print the issue-5 bad-input cases as a Markdown table: what each real command answers.

Runs every case of tests/integration/bad_input_cases.py through the CLI (as the tests do) in
a scratch directory and prints ``case | file kind | exit code | error line``. Scratch and
repository paths are shortened to ``<tmp>/`` and ``<repo>/``. A case whose command is not
built yet is listed as skipped.

    /work/venv/bin/python tools/bad_input_table.py > bad_input.md
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.integration.bad_input_cases import (CASES, Case, error_lines,  # noqa: E402
                                               run_case)

MAX_LINE_CHARS = 240


def _cell(text: str, scratch: Path) -> str:
    """Markdown-safe table cell with the scratch and repository paths shortened."""
    for long, short in ((str(scratch.resolve()), "<tmp>"), (str(scratch), "<tmp>"),
                        (str(REPO), "<repo>")):
        text = text.replace(long, short)
    if len(text) > MAX_LINE_CHARS:
        text = text[:MAX_LINE_CHARS - 3] + "..."
    return text.replace("|", "\\|").replace("`", "'")


def table_row(case: Case, root: Path) -> str:
    """One Markdown row: the case run in its own directory under ``root``."""
    scratch = root / case.id
    outcome = run_case(case, scratch)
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
    return f"| {case.name} | {case.kind} | {outcome.exit_code} | {_cell(shown, scratch)} |"


def main() -> int:
    rows = ["| case | file kind | exit code | error line |", "|---|---|---|---|"]
    with tempfile.TemporaryDirectory(prefix="bad-input-") as root:
        rows += [table_row(case, Path(root)) for case in CASES]
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
