"""Long runs stop cleanly when asked to, however they were started.

A background job of a non-interactive shell (``nohup drumgen sweep ... &``, a script's
``cmd &``) starts with SIGINT *ignored*, and Python then keeps ignoring it: Ctrl-C,
``timeout -s INT`` and ``drumgen sweep``'s own interruption of its points would do nothing.
A batch scheduler ends a job with SIGTERM (Slurm: then SIGKILL after ``KillWait``).
:func:`interruptible` makes both raise :class:`KeyboardInterrupt` in the main thread, the one
path every engine runner takes to leave a resumable run directory (``completed: false``,
restart files, complete frames). It is installed by a sweep point (``python -m
drumgen.sweep.point``, a process of its own, started by ``drumgen sweep`` or a Slurm task);
``drumgen sweep`` itself turns SIGTERM into the same stop while it runs its points.
"""

from __future__ import annotations

import os
import signal
import threading
from typing import Any

_HITS = [0]


def _raise(_signum: int, _frame: Any) -> None:
    """The first signal raises KeyboardInterrupt (the clean stop); a second one while that
    stop runs ends the process at once, without a traceback."""
    _HITS[0] += 1
    if _HITS[0] > 1:
        os._exit(75)  # drumgen.lifecycle.INTERRUPTED_EXIT
    raise KeyboardInterrupt


def interruptible() -> None:
    """SIGINT, SIGTERM and SIGHUP raise KeyboardInterrupt (main thread only; elsewhere a
    no-op). While a run goes on, its lifecycle (:mod:`drumgen.lifecycle.stop`) handles them
    instead: a clean stop at a step boundary after a checkpoint."""
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, _raise)
    signal.signal(signal.SIGTERM, _raise)
    signal.signal(signal.SIGHUP, _raise)
