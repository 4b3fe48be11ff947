"""The archive lock: one ``run`` at a time writes an archive directory.

``ARCHIVE_LOCK_NAME`` in the archive directory is created atomically (``O_CREAT | O_EXCL``)
and holds its owner as JSON: pid, host name and start time (UTC). A second writer finds it
and is refused with an ``ArchiveError`` naming the owner. A lock whose owner is gone (same
host, that pid no longer alive) is stale: it is taken over, and the takeover is reported.
A lock from another host cannot be checked and is never taken over.

Takeover is guarded by a second file created the same way, so two writers that find the
same stale lock cannot both take it over: the one that fails to create the guard is
refused. The lock is removed when its owner releases it (normal end, error or Ctrl-C); a
writer killed outright (SIGKILL, power loss) leaves a stale lock for the next one.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import os
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from clutch_judder.errors import ArchiveError

ARCHIVE_LOCK_NAME = "archive.lock"
TAKEOVER_SUFFIX = ".takeover"
MAX_LOCK_BYTES = 4096


@dataclass(frozen=True)
class LockOwner:
    """Who holds a lock: process id, host name, UTC start time (ISO 8601)."""

    pid: int
    host: str
    started_utc: str

    def describe(self) -> str:
        """``pid 123 on host h since 2026-12-16T07:00:00Z``."""
        return f"pid {self.pid} on host {self.host} since {self.started_utc}"


def this_process() -> LockOwner:
    """The current process as a lock owner."""
    started = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return LockOwner(os.getpid(), socket.gethostname(), started)


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this host (one we may not signal counts)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def create_exclusive(path: Path, owner: LockOwner) -> bool:
    """Create ``path`` holding ``owner`` if it does not exist yet; False if it does."""
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump({"pid": owner.pid, "host": owner.host, "started_utc": owner.started_utc},
                      fh)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:  # a full disk: no half-written lock left to look stale later
        with contextlib.suppress(OSError):
            os.unlink(path)
        exc.filename = exc.filename or str(path)
        raise
    return True


def read_owner(path: Path) -> LockOwner | None:
    """The owner recorded in a lock file; None if it is gone or unreadable (half written)."""
    try:
        with path.open("rb") as fh:
            doc = json.loads(fh.read(MAX_LOCK_BYTES).decode("utf-8"))
        return LockOwner(int(doc["pid"]), str(doc["host"]), str(doc["started_utc"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def is_stale(owner: LockOwner, host: str) -> bool:
    """A lock is stale when its owner ran on ``host`` (this one) and is no longer alive."""
    return owner.host == host and not pid_alive(owner.pid)


def _refusal(directory: Path, lock: Path, owner: LockOwner | None) -> ArchiveError:
    who = owner.describe() if owner else "an unknown owner (unreadable lock file)"
    return ArchiveError(f"{directory}: another clutch-judder run is writing this archive "
                        f"({who}); wait for it to end, or remove {lock} if no such run is "
                        "going on")


def _take_over(lock: Path, stale: LockOwner, me: LockOwner) -> bool:
    """Replace a stale lock by ours under the takeover guard; False if someone else is."""
    guard = lock.with_name(lock.name + TAKEOVER_SUFFIX)
    if not create_exclusive(guard, me):
        return False
    try:
        if read_owner(lock) != stale:  # taken over or released meanwhile
            return create_exclusive(lock, me)
        lock.unlink()
        return create_exclusive(lock, me)
    finally:
        guard.unlink()


def acquire(directory: Path, notify: Callable[[str], None] | None = None) -> LockOwner:
    """Lock ``directory`` (which must exist) for this process, or raise ``ArchiveError``.

    A stale lock is taken over and ``notify`` (if given) is told so in one line.
    """
    lock, me = Path(directory) / ARCHIVE_LOCK_NAME, this_process()
    if not Path(directory).is_dir():
        raise ArchiveError(f"{directory}: no such archive directory")
    if create_exclusive(lock, me):
        return me
    owner = read_owner(lock)
    if owner is None or not is_stale(owner, me.host):
        raise _refusal(directory, lock, owner)
    if not _take_over(lock, owner, me):
        raise _refusal(directory, lock, read_owner(lock))
    if notify:
        notify(f"took over the stale lock of {directory} (its owner, {owner.describe()}, "
               "is no longer running)")
    return me


def release(directory: Path, me: LockOwner) -> None:
    """Remove the lock of ``directory`` if it is still ours."""
    lock = Path(directory) / ARCHIVE_LOCK_NAME
    if read_owner(lock) == me:
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()


@contextlib.contextmanager
def archive_lock(directory: Path,
                 notify: Callable[[str], None] | None = None) -> Iterator[LockOwner]:
    """Hold the lock of ``directory`` for the ``with`` block (see ``acquire``)."""
    me = acquire(directory, notify)
    try:
        yield me
    finally:
        release(directory, me)
