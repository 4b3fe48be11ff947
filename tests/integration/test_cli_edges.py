"""CLI edges of issue 20: errors that name what is wrong, a did-you-mean, --version."""

from __future__ import annotations

import re

from tests.integration.cli_support import invoke
from tests.paths import MATERIALS, SIGNOFF_QUICK


def _error(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    return lines[0]


def test_an_option_error_names_the_option_not_a_placeholder(tmp_path):
    line = _error(invoke("run", "campaigns/reference.toml", "--jobs", "0", "--out", tmp_path))
    assert line.startswith("error: --jobs: ") and "<input>" not in line


def test_simulate_names_its_one_argument_without_an_index(tmp_path):
    line = _error(invoke("simulate", "paper-mu043-n09", "--database", MATERIALS,
                         "--out", tmp_path / "o"))
    assert ": MATERIAL: " in line and "MATERIAL[0]" not in line
    assert "did you mean 'paper-mu043-n0" in line


def test_signoff_of_a_mistyped_id_suggests_the_close_one(tmp_path):
    line = _error(invoke("signoff", "paper-mu043-n09", "--campaign", SIGNOFF_QUICK,
                         "--out", tmp_path / "o"))
    assert "MATERIAL" in line and re.search(r"did you mean 'paper-mu043-n0\d+'\?", line)


def test_report_on_a_folder_that_is_not_an_archive_says_so(tmp_path):
    archive = tmp_path / "out" / "campaign" / "20261222T000000Z"
    archive.mkdir(parents=True)
    (archive / "results.parquet").write_bytes(b"")  # only its presence is looked at here
    line = _error(invoke("report", tmp_path / "out"))
    assert "not a clutch-judder archive" in line and "file not found" not in line
    assert str(archive) in line  # the archive one level below is named
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "not a clutch-judder archive" in _error(invoke("report", empty))


def test_version_prints_the_version_and_the_git_revision():
    import clutch_judder
    from clutch_judder.archive.provenance import git_revision

    result = invoke("--version")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == (f"clutch-judder {clutch_judder.__version__} "
                                     f"(git {git_revision() or 'unknown'})")
