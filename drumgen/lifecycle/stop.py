"""Stop requests: SIGINT, SIGTERM and SIGHUP all ask the running engine to stop at a step
boundary after a checkpoint; ``drumgen run`` then exits with :data:`INTERRUPTED_EXIT`.

A background job of a non-interactive shell starts with SIGINT ignored and a batch scheduler
ends a job with SIGTERM (Slurm: then SIGKILL after ``KillWait``); a closed terminal sends
SIGHUP. While a :class:`Stop` is active the three are handled alike. With an engine running,
the first signal is handed to it (:meth:`Stop.deferred`: the reference finishes its step and
writes its checkpoint, LAMMPS halts and writes a restart file, LIGGGHTS, which has no clean
halt, is ended and resumes from its newest sealed restart file; a settling engine is ended and
its settling raises :class:`Interrupted`); elsewhere (the reference settling, rendering) it
raises :class:`Interrupted` at once, since no step has run yet. A second signal while a clean
stop is under way ends the engine at once.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any

#: The exit code of a run stopped by SIGINT, SIGTERM or SIGHUP (sysexits' EX_TEMPFAIL: the run
#: is resumable, continue it with ``drumgen run --resume DIR --engine E``).
INTERRUPTED_EXIT = 75

SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """A stop requested by a signal (a KeyboardInterrupt, so every engine's clean-stop path
    sees it); ``signum`` is the signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal_name(signum))
        self.signum = signum


def signal_name(signum: int | None) -> str:
    if signum is None:
        return "none"
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class Stop:
    """The stop requests of one run (a context manager installing the handlers, main thread
    only; elsewhere inactive). ``signum``: the first signal received, or None."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0
        self._deferred: list[Callable[[int, bool], None]] = []
        self._old: dict[int, Any] = {}

    def __enter__(self) -> Stop:
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        _ACTIVE.append(self)
        return self

    def __exit__(self, *exc: object) -> None:
        _ACTIVE.remove(self)
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old.clear()

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def _handle(self, signum: int, _frame: Any) -> None:
        self.count += 1
        if self.signum is None:
            self.signum = signum
        if self._deferred:
            self._deferred[-1](signum, self.count > 1)
            return
        raise Interrupted(self.signum)

    @contextlib.contextmanager
    def deferred(self, callback: Callable[[int, bool], None]) -> Iterator[None]:
        """While active, a signal calls ``callback(signum, again)`` instead of raising
        (``again``: a stop was already requested). A stop requested before the block is
        handed to ``callback`` at once."""
        self._deferred.append(callback)
        try:
            if self.signum is not None:
                callback(self.signum, False)
            yield
        finally:
            self._deferred.remove(callback)


class _NoStop(Stop):
    """Outside a run: nothing is installed, signals keep their usual effect."""

    @contextlib.contextmanager
    def deferred(self, callback: Callable[[int, bool], None]) -> Iterator[None]:
        yield


_ACTIVE: list[Stop] = []


def current() -> Stop:
    """The innermost active :class:`Stop` (or an inactive one)."""
    return _ACTIVE[-1] if _ACTIVE else _NoStop()
