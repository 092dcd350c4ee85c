"""Logging for the command line: library modules log through :mod:`logging` (``drumgen.*``
loggers) and never print; the ``drumgen`` command calls :func:`configure` once, so their
records reach stderr whether or not it is a terminal."""

from __future__ import annotations

import logging
import os
import sys

#: ``DRUMGEN_LOG=DEBUG`` (or WARNING, ...) changes the level of the command's messages.
ENV_LEVEL = "DRUMGEN_LOG"


def configure(level: int | str | None = None) -> None:
    """Send the ``drumgen`` loggers' records to stderr as ``drumgen: message`` lines (INFO and
    up unless ``level`` or ``$DRUMGEN_LOG`` says otherwise). Idempotent."""
    root = logging.getLogger("drumgen")
    if level is None:
        level = os.environ.get(ENV_LEVEL, "INFO").upper()
    root.setLevel(level)
    if not any(isinstance(h, _Stderr) for h in root.handlers):
        handler = _Stderr()
        handler.setFormatter(logging.Formatter("%(message)s"))
        root.addHandler(handler)
    root.propagate = False


class _Stderr(logging.StreamHandler):  # type: ignore[type-arg]
    """A handler on whatever ``sys.stderr`` is when a record is written (a test's capture, a
    redirected stream), not on the stream of the moment it was made."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)

    @property  # type: ignore[override]
    def stream(self) -> object:
        return sys.stderr

    @stream.setter
    def stream(self, _value: object) -> None:
        pass
