"""Exclusive folder locks: one holder at a time, released by the operating system when the
holding process dies (``flock`` on ``DIR/.drumgen.lock`` through :mod:`filelock`)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

from filelock import FileLock, Timeout

from drumgen.core.errors import DrumgenError

LOCK_FILE = ".drumgen.lock"


class Busy(DrumgenError):
    """The folder is locked by another process."""


def _lock(path: Path) -> FileLock:
    # no soft (existence-file) fallback: such a lock would outlive a killed holder
    return FileLock(str(path), timeout=0, thread_local=False, fallback_to_soft=False,
                    preserve_lock_file=True)


@contextlib.contextmanager
def hold(folder: Path, what: str, *, path: Path | None = None) -> Iterator[FileLock]:
    """Hold the exclusive lock of ``folder`` (an existing folder; lock file ``path``, default
    ``folder/.drumgen.lock``) while the block runs; :class:`Busy` (one line) if another
    process holds it."""
    target = Path(path) if path is not None else Path(folder) / LOCK_FILE
    lock = _lock(target)
    try:
        lock.acquire()
    except Timeout:
        raise Busy(f"{folder}: {what} is in use by another drumgen process (lock {target}); "
                   "wait for it to end or stop it first") from None
    try:
        yield lock
    finally:
        lock.release()


def is_held(folder: Path, *, path: Path | None = None) -> bool:
    """Whether another process holds the lock of ``folder`` now (never creates the folder)."""
    target = Path(path) if path is not None else Path(folder) / LOCK_FILE
    if not target.exists():
        return False
    lock = _lock(target)
    try:
        lock.acquire()
    except Timeout:
        return True
    lock.release()
    return False
