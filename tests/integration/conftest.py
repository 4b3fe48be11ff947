"""Fixtures of the CLI and reliability tests: one reference archive per session.

``quick.toml`` (three materials, about half a second per run) is run once, serially through
the CLI; other tests compare their archives with that one.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.integration.cli_support import QUICK, archive_dir_of, invoke


@pytest.fixture(scope="session")
def reference_run(tmp_path_factory):
    """``clutch-judder run quick.toml --jobs 1`` once: (CLI result, archive directory)."""
    out = tmp_path_factory.mktemp("reference")
    result = invoke("run", QUICK, "--jobs", "1", "--out", out)
    assert result.exit_code == 0, result.output
    return result, archive_dir_of(result.stdout)


@pytest.fixture(scope="session")
def reference_archive(reference_run) -> Path:
    return reference_run[1]
