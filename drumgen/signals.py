"""Long runs stop cleanly when asked to, however they were started.

A background job of a non-interactive shell (``nohup drumgen sweep ... &``, a script's
``cmd &``) starts with SIGINT *ignored*, and Python then keeps ignoring it: Ctrl-C,
``timeout -s INT`` and ``drumgen sweep``'s own interruption of its points would do nothing.
A batch scheduler ends a job with SIGTERM (Slurm: then SIGKILL after ``KillWait``).
:func:`interruptible` makes both raise :class:`KeyboardInterrupt` in the main thread, the one
path every engine runner takes to leave a resumable run directory (``completed: false``,
restart files, complete frames).
"""

from __future__ import annotations

import signal
import threading
from typing import Any


def _raise(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def interruptible() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _raise)
