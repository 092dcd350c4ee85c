"""Progress for long work: steps done, rate and time left.

On a terminal, a tqdm bar on stderr. Without one (a pipe, a log file, a batch job), the same
figures as log lines (``drumgen.core.progress`` logger, INFO) every :data:`LINE_EVERY_S` seconds and
at the end, e.g. ``settle small: 40.0k of 200k steps (20 %), 5.2k steps/s, 31 s left``.
"""

from __future__ import annotations

import logging
import sys
import time
from types import TracebackType

from tqdm import tqdm

_logger = logging.getLogger(__name__)

#: Seconds between two progress lines when stderr is not a terminal.
LINE_EVERY_S = 30.0


def _si(n: float) -> str:
    """A count with a k/M/G suffix (3 significant digits)."""
    for div, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(n) >= div:
            return f"{n / div:.3g}{suffix}"
    return f"{n:.3g}"


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


class Progress:
    """A step counter. ``update_to(step)`` moves it; shows steps, steps/s and time left: a bar
    on a terminal, log lines otherwise (``tty`` None: whether stderr is a terminal)."""

    def __init__(self, total: int, desc: str, *, enabled: bool = True, initial: int = 0,
                 tty: bool | None = None, unit: str = "step",
                 every_s: float = LINE_EVERY_S) -> None:
        tty = sys.stderr.isatty() if tty is None else tty
        self._lines = bool(enabled) and not tty
        self._bar = tqdm(
            total=total, initial=initial, desc=desc, unit=unit, unit_scale=True,
            disable=not enabled or self._lines, file=sys.stderr, dynamic_ncols=True,
            mininterval=0.5, smoothing=0.1,
        )
        self._desc = desc
        self._unit = unit
        self._every = float(every_s)
        self._start = initial
        self._last = initial
        self._t0 = time.monotonic()
        self._t_line = self._t0
        self._closed = False

    def update_to(self, step: int) -> None:
        if step > self._last:
            self._bar.update(step - self._last)
            self._last = step
            if self._lines:
                now = time.monotonic()
                if now - self._t_line >= self._every:
                    self._t_line = now
                    _logger.info("%s", self.line(now))

    def line(self, now: float | None = None, *, final: bool = False) -> str:
        """The progress as one line: done of total, percent, rate, time left (``final``: the
        time it took instead, also when the work ended before its total)."""
        now = time.monotonic() if now is None else now
        elapsed = max(now - self._t0, 1e-9)
        done = self._last - self._start
        rate = done / elapsed
        total = self.total
        text = f"{self._desc}: {_si(self._last)}"
        if total:
            text += f" of {_si(total)} {self._unit}s ({100.0 * self._last / total:.0f} %)"
        else:
            text += f" {self._unit}s"
        text += f", {_si(rate)} {self._unit}s/s"
        if final or (total and self._last >= total):
            text += f", done in {_duration(elapsed)}"
        elif total and rate > 0:
            text += f", {_duration((total - self._last) / rate)} left"
        return text

    def drop(self, steps: int) -> None:
        """Take ``steps`` out of the total: work that will not be done in this run (a point of a
        sweep that stopped short), so the bar's fraction and time left stay those of the work
        still to come."""
        if steps > 0 and self._bar.total is not None:
            self._bar.total = max(self._bar.total - steps, self._last)
            self._bar.refresh()

    @property
    def total(self) -> int:
        return int(self._bar.total or 0)

    @property
    def done(self) -> int:
        return self._last

    def close(self) -> None:
        """End the progress: the final line (work done, time it took) unless the work failed
        inside the ``with`` block (a refused or failed command prints its one error line,
        nothing else)."""
        failed = getattr(self, "_failed", False)
        if self._lines and not self._closed and self._last > self._start and not failed:
            _logger.info("%s", self.line(final=True))
        self._closed = True
        self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._failed = exc_type is not None
        self.close()
