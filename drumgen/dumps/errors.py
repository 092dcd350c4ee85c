"""Errors of the dump reader: one line, ``FILE:LINE: what was wrong (what was expected)``.
"""

from __future__ import annotations

import os

from drumgen.core.errors import DrumgenError


class DumpFormatError(DrumgenError):
    """A file that is not a readable LAMMPS text dump.

    The message is one line, ``FILE:LINE: what was wrong (what was expected)``; the parts are
    kept as ``.path``, ``.line`` (1-based), ``.problem`` and ``.expected``.
    """

    def __init__(self, path: str | os.PathLike[str], line: int, problem: str, expected: str):
        self.path = str(path)
        self.line = int(line)
        self.problem = problem
        if not expected.startswith("expected"):
            expected = f"expected {expected}"
        self.expected = expected
        super().__init__(f"{self.path}:{self.line}: {problem} ({expected})")


def _show(raw: bytes | str, limit: int = 60) -> str:
    """A short one-line repr of file content, for error messages."""
    text = raw.decode("utf-8", "replace") if isinstance(raw, bytes) else raw
    text = text.rstrip("\r\n")
    if len(text) > limit:
        text = text[:limit] + "..."
    return repr(text)
