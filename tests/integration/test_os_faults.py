"""Issue 21: the operating system says no. A full disk (at the start, after some runs,
while the report is written), a read-only folder or archive, a path that can name no file:
one ``error:`` line naming the path and the cause, exit 3 (2 for a bad path, which is bad
input), the resume command whenever an archive exists, no traceback; what was finished is
kept and the resumed archive is the uninterrupted one, bit for bit.
"""

from __future__ import annotations

import errno
import shutil
from pathlib import Path

import pytest

from clutch_judder.archive.locking import ARCHIVE_LOCK_NAME
from clutch_judder.cli.common import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_SYSTEM
from tests.integration.cli_support import (QUICK, QUICK_RUN_IDS, archive_dir_of,
                                           assert_same_archive, invoke)
from tests.integration.os_faults import (fill, full_disk_after, read_only, real_tmpfs,
                                         remount_read_only)

LONG = "n" * 5000


def _one_error_line(result, *fragments: str) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()
             and not line.startswith("[")]  # progress lines of the runs before the fault
    assert "Traceback" not in result.stderr + result.stdout, result.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def _archives(out: Path) -> list[Path]:
    return sorted(out.glob("quick/*"))


# --------------------------------------------------------------------------- a full disk

def test_a_full_disk_at_the_start_is_one_line_and_leaves_nothing(monkeypatch, tmp_path):
    out = tmp_path / "out"
    with full_disk_after(monkeypatch, out) as hit:
        result = invoke("run", QUICK, "--jobs", "1", "--out", out)
    assert result.exit_code == EXIT_SYSTEM, result.output
    line = _one_error_line(result, "No space left on device (ENOSPC)")
    assert str(hit[0]) in line  # the file being written: the archive lock, first
    assert _archives(out) == []  # the empty archive folder is removed again
    assert "--resume" not in line  # nothing to resume


def test_a_full_tmpfs_at_the_start_is_one_line(tmp_path):
    with real_tmpfs(tmp_path / "fs", "256k") as fs:
        fill(fs)
        result = invoke("run", QUICK, "--jobs", "1", "--out", fs / "out")
        assert result.exit_code == EXIT_SYSTEM, result.output
        _one_error_line(result, str(fs / "out"), "No space left on device (ENOSPC)")
        assert _archives(fs / "out") == []


def test_a_disk_that_fills_after_two_runs_keeps_them_and_resumes_to_the_same_archive(
        monkeypatch, tmp_path, reference_archive):
    out = tmp_path / "out"
    markers: list[Path] = []

    def two_runs(path: Path) -> bool:
        if path.name.startswith(".") and ".result.parquet." in path.name:
            markers.append(path)
        return len(markers) <= 2

    with full_disk_after(monkeypatch, out, two_runs):
        result = invoke("run", QUICK, "--jobs", "1", "--out", out)
    assert result.exit_code == EXIT_SYSTEM, result.output
    [archive_dir] = _archives(out)
    line = _one_error_line(result, "No space left on device (ENOSPC)", str(archive_dir),
                           f"--resume {archive_dir}")
    assert line.split(": ")[1].startswith(str(archive_dir))  # names the file it was writing
    committed = sorted(p.name for p in (archive_dir / "runs").glob("*.result.parquet"))
    assert len(committed) == 2
    assert not (archive_dir / ARCHIVE_LOCK_NAME).exists()  # released: resumable at once
    assert not list(archive_dir.rglob(".*.tmp"))  # no temporary file left behind

    resumed = invoke("run", QUICK, "--jobs", "1", "--resume", archive_dir)
    assert resumed.exit_code == 0, resumed.output
    assert archive_dir_of(resumed.stdout) == archive_dir
    assert len([ln for ln in resumed.stderr.splitlines() if ln.startswith("[")]) == 1
    assert_same_archive(archive_dir, reference_archive)


def test_a_full_disk_while_the_report_is_written_names_the_report_command(
        monkeypatch, tmp_path, reference_archive):
    out = tmp_path / "out"
    with full_disk_after(monkeypatch, out, lambda path: "report.html" not in path.name):
        result = invoke("run", QUICK, "--jobs", "1", "--out", out)
    assert result.exit_code == EXIT_SYSTEM, result.output
    [archive_dir] = _archives(out)
    _one_error_line(result, "report.html", "No space left on device (ENOSPC)",
                    f"every run is kept in {archive_dir}", f"clutch-judder report {archive_dir}")
    assert not (archive_dir / "report.html").exists()
    assert_same_archive(archive_dir, reference_archive)  # every run is there
    again = invoke("report", archive_dir)
    assert again.exit_code == 0 and (archive_dir / "report.html").is_file(), again.output


def test_ctrl_c_while_the_report_is_written_still_names_the_archive(monkeypatch, tmp_path):
    import clutch_judder.report.render as render

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(render, "render_campaign_report", interrupted)
    result = invoke("run", QUICK, "--jobs", "1", "--out", tmp_path)
    assert result.exit_code == EXIT_INTERRUPTED, result.output
    [archive_dir] = _archives(tmp_path)
    assert result.stderr.splitlines()[-2:] == [
        f"interrupted: every run is kept in {archive_dir}; render its report with",
        f"  clutch-judder report {archive_dir}"]
    assert "Traceback" not in result.stderr


# --------------------------------------------------------------------------- read-only

@pytest.mark.parametrize("code, cause", [(errno.EROFS, "Read-only file system (EROFS)"),
                                         (errno.EACCES, "Permission denied (EACCES)")])
def test_a_read_only_out_folder_is_one_line(monkeypatch, tmp_path, code, cause):
    out = tmp_path / "out"
    out.mkdir()
    with read_only(monkeypatch, out, code):
        result = invoke("run", QUICK, "--jobs", "1", "--out", out)
    assert result.exit_code == EXIT_SYSTEM, result.output
    _one_error_line(result, str(out / "quick"), cause)


def test_a_read_only_tmpfs_out_folder_is_one_line(tmp_path):
    with real_tmpfs(tmp_path / "fs") as fs:
        remount_read_only(fs)
        result = invoke("run", QUICK, "--jobs", "1", "--out", fs / "out")
        assert result.exit_code == EXIT_SYSTEM, result.output
        _one_error_line(result, str(fs / "out"), "Read-only file system (EROFS)")


def test_resuming_a_read_only_archive_is_one_line_and_changes_nothing(
        monkeypatch, tmp_path, reference_archive):
    archive_dir = tmp_path / "archive"
    shutil.copytree(reference_archive, archive_dir)
    (archive_dir / "runs" / f"{QUICK_RUN_IDS[0]}.result.parquet").unlink()  # one to run again
    before = sorted(p.relative_to(archive_dir) for p in archive_dir.rglob("*"))
    with read_only(monkeypatch, archive_dir):
        result = invoke("run", QUICK, "--jobs", "1", "--resume", archive_dir)
    assert result.exit_code == EXIT_SYSTEM, result.output
    _one_error_line(result, str(archive_dir), "Read-only file system (EROFS)",
                    f"--resume {archive_dir}")
    assert sorted(p.relative_to(archive_dir) for p in archive_dir.rglob("*")) == before


def test_a_read_only_archive_report_is_one_line(monkeypatch, tmp_path, reference_archive):
    archive_dir = tmp_path / "archive"
    shutil.copytree(reference_archive, archive_dir)
    with read_only(monkeypatch, archive_dir):
        result = invoke("report", archive_dir, "--jobs", "1")
    assert result.exit_code == EXIT_SYSTEM, result.output
    # the first file the report writes: runs.csv, beside report.html
    _one_error_line(result, str(archive_dir / "runs.csv"), "Read-only file system (EROFS)")


# --------------------------------------------------------------------------- bad paths

def _loop(tmp_path: Path) -> Path:
    (tmp_path / "loop-a").symlink_to("loop-b")
    (tmp_path / "loop-b").symlink_to("loop-a")
    return tmp_path / "loop-a" / "x"


def _dangling(tmp_path: Path) -> Path:
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    return tmp_path / "dangling"


PATHS = {"name-too-long": (lambda d: d / LONG, "name too long"),
         "symlink-loop": (_loop, "symbolic link loop"),
         "dangling-link": (_dangling, "dangling symbolic link")}
COMMANDS = {"run --out": lambda p: ["run", QUICK, "--out", p],
            "run --resume": lambda p: ["run", QUICK, "--resume", p],
            "report": lambda p: ["report", p],
            "report --out": lambda p: ["report", "archive-not-read-first", "--out", p],
            "simulate --out": lambda p: ["simulate", "paper-mu043-flat", "--out", p],
            "materials validate": lambda p: ["materials", "validate", p],
            "materials list --database": lambda p: ["materials", "list", "--database", p]}


@pytest.mark.parametrize("fault", list(PATHS))
@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_path_that_names_no_file_is_bad_input(command, fault, tmp_path):
    make, reason = PATHS[fault]
    path = make(tmp_path)
    before = sorted(tmp_path.rglob("*")) if fault != "symlink-loop" else None
    result = invoke(*COMMANDS[command](path))
    if command == "report --out" and result.exit_code == EXIT_BAD_INPUT \
            and "archive-not-read-first" in result.stderr:
        pytest.skip("report reads its archive before its --out")
    assert result.exit_code == EXIT_BAD_INPUT, result.output
    line = _one_error_line(result, reason)
    assert str(path) in line
    if before is not None:
        assert sorted(tmp_path.rglob("*")) == before  # nothing created
