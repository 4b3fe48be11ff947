"""The archive lock: exclusive, owner recorded, stale locks taken over, others refused."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from clutch_judder.archive.locking import (ARCHIVE_LOCK_NAME, TAKEOVER_SUFFIX, LockOwner, acquire,
                                           archive_lock, pid_alive, read_owner, release)
from clutch_judder.errors import ArchiveError


def _dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def _write_lock(directory, pid: int, host: str | None = None) -> None:
    (directory / ARCHIVE_LOCK_NAME).write_text(json.dumps(
        {"pid": pid, "host": host or socket.gethostname(), "started_utc": "2026-01-01T00:00:00Z"}))


def test_the_lock_file_records_its_owner_and_is_removed_on_release(tmp_path):
    me = acquire(tmp_path)
    assert (me.pid, me.host) == (os.getpid(), socket.gethostname())
    assert read_owner(tmp_path / ARCHIVE_LOCK_NAME) == me
    release(tmp_path, me)
    assert not (tmp_path / ARCHIVE_LOCK_NAME).exists()


def test_a_second_writer_is_refused_with_the_owner_named(tmp_path):
    with archive_lock(tmp_path) as me:
        with pytest.raises(ArchiveError) as caught:
            acquire(tmp_path)
        message = str(caught.value)
        assert f"pid {me.pid} on host {me.host}" in message and "\n" not in message
        assert str(tmp_path / ARCHIVE_LOCK_NAME) in message  # says what to remove if wrong
        assert read_owner(tmp_path / ARCHIVE_LOCK_NAME) == me  # the refusal changed nothing
    assert not (tmp_path / ARCHIVE_LOCK_NAME).exists()


def test_the_lock_is_released_when_the_block_fails(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with archive_lock(tmp_path):
            raise KeyboardInterrupt
    assert not (tmp_path / ARCHIVE_LOCK_NAME).exists()


def test_a_stale_lock_is_taken_over_and_reported(tmp_path):
    dead = _dead_pid()
    assert not pid_alive(dead)
    _write_lock(tmp_path, dead)
    notes = []
    me = acquire(tmp_path, notes.append)
    assert read_owner(tmp_path / ARCHIVE_LOCK_NAME) == me
    assert len(notes) == 1 and f"pid {dead} on host" in notes[0] and "stale" in notes[0]
    assert not (tmp_path / (ARCHIVE_LOCK_NAME + TAKEOVER_SUFFIX)).exists()


@pytest.mark.parametrize("case", ["live-pid", "other-host", "unreadable", "takeover-running"])
def test_a_lock_that_cannot_be_proven_stale_is_refused(tmp_path, case):
    if case == "live-pid":
        _write_lock(tmp_path, os.getppid())
    elif case == "other-host":
        _write_lock(tmp_path, _dead_pid(), host="some-other-host.example")
    elif case == "unreadable":
        (tmp_path / ARCHIVE_LOCK_NAME).write_text('{"pid": 12')  # a writer mid-way
    else:  # another process is taking the same stale lock over right now
        _write_lock(tmp_path, _dead_pid())
        (tmp_path / (ARCHIVE_LOCK_NAME + TAKEOVER_SUFFIX)).write_text("{}")
    before = (tmp_path / ARCHIVE_LOCK_NAME).read_text()
    with pytest.raises(ArchiveError, match="another clutch-judder run is writing"):
        acquire(tmp_path)
    assert (tmp_path / ARCHIVE_LOCK_NAME).read_text() == before


def test_release_leaves_a_lock_that_is_not_ours(tmp_path):
    _write_lock(tmp_path, os.getppid())
    release(tmp_path, LockOwner(os.getpid(), socket.gethostname(), "2026-01-01T00:00:00Z"))
    assert (tmp_path / ARCHIVE_LOCK_NAME).exists()


def test_a_missing_archive_directory_is_an_archive_error(tmp_path):
    with pytest.raises(ArchiveError, match="no such archive directory"):
        acquire(tmp_path / "nothing-here")
