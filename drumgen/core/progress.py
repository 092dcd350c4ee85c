"""Progress for long work: steps done, rate and time left (tqdm on stderr)."""

from __future__ import annotations

import sys
from types import TracebackType

from tqdm import tqdm


class Progress:
    """A step counter. ``update_to(step)`` moves it; shows steps, steps/s and time left."""

    def __init__(self, total: int, desc: str, *, enabled: bool = True, initial: int = 0) -> None:
        self._bar = tqdm(
            total=total, initial=initial, desc=desc, unit="step", unit_scale=True,
            disable=not enabled, file=sys.stderr, dynamic_ncols=True, mininterval=0.5,
            smoothing=0.1,
        )
        self._last = initial

    def update_to(self, step: int) -> None:
        if step > self._last:
            self._bar.update(step - self._last)
            self._last = step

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
        self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
