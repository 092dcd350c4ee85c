"""Reading input files defensively: a regular file of a stated size at most, never a FIFO (which
would block) or a device (``/dev/zero`` never ends); and the checks a TOML text must pass before
the parser sees it (the standard library's parser takes quadratic time on long dotted keys).
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from drumgen.core.errors import DrumgenError
from drumgen.core.messages import escape

#: Largest scene file (bytes): 100 000 explicit grains take about 12 MB.
MAX_SCENE_BYTES = 16 * 1024 * 1024

#: Most parts of one dotted key (``a.b.c`` has 3); a scene's deepest key has 3.
MAX_KEY_PARTS = 32

_KEY_PART = r"(?:[A-Za-z0-9_-]+|\"[^\"\n]*\"|'[^'\n]*')"
_LONG_KEY = re.compile(rf"{_KEY_PART}(?:[ \t]*\.[ \t]*{_KEY_PART}){{{MAX_KEY_PARTS},}}")
#: a line with at least MAX_KEY_PARTS dots: the only lines that can hold a long dotted key
_MANY_DOTS = re.compile(rf"(?m)^(?:[^.\n]*\.){{{MAX_KEY_PARTS}}}[^\n]*")


class InputFileError(DrumgenError):
    """An input file that cannot be read as asked: ``PATH: what is wrong``."""


def read_regular(path: str | Path, limit: int, what: str = "file") -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``limit`` bytes; else
    :class:`InputFileError` (one line naming the path)."""
    path = Path(path)
    label = escape(str(path))
    try:
        info = path.stat()
    except OSError as exc:
        raise InputFileError(f"{label}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(f"{label}: is a folder (expected a {what})")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"{label}: not a regular file (a FIFO, socket or device; expected "
                             f"a {what})")
    if info.st_size > limit:
        raise InputFileError(f"{label}: {info.st_size} bytes (allowed: at most {limit} bytes "
                             f"for a {what})")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise InputFileError(f"{label}: cannot read: {exc.strerror or exc}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # replaced since the stat above
            raise InputFileError(f"{label}: not a regular file (expected a {what})")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise InputFileError(f"{label}: cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise InputFileError(f"{label}: more than {limit} bytes (allowed: at most {limit} bytes "
                             f"for a {what})")
    return data


def long_dotted_key(text: str) -> int | None:
    """The 1-based line of the first dotted key with more than :data:`MAX_KEY_PARTS` parts, or
    None."""
    for line in _MANY_DOTS.finditer(text):
        if _LONG_KEY.search(line.group()) is not None:
            return text.count("\n", 0, line.start()) + 1
    return None
