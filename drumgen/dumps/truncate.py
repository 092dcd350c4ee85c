"""Cutting a dump for a resumed run: :func:`truncate_from`, the one routine every engine uses.

A resumed run writes again the frames from its checkpoint's step on, so the dump is cut before
the first frame with timestep ≥ that step, and a partial last frame (a killed run's) goes too.
A run's dump holds its frames in step order (every resume cut it so), so the frames to cut are
the file's last ones: the file is read backwards, ``block`` bytes at a time, until a complete
frame before ``step``. Memory stays at one block and the time at the frames cut, whatever the
dump's size (a paper-size run's dump reaches gigabytes).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import BinaryIO

#: :func:`truncate_from` reads the dump backwards in blocks of this many bytes (1 MiB).
TRUNCATE_BLOCK = 1 << 20
_TIMESTEP = b"ITEM: TIMESTEP\n"
_STEP_LINE = re.compile(rb"(\d+)\n")
_COUNT = re.compile(rb"ITEM: NUMBER OF ATOMS\n(\d+)\n")
#: a frame's optional lines before its TIMESTEP line (``ITEM: UNITS`` / ``ITEM: TIME`` and their
#: values), anchored to the end of the bytes just before that line
_FRAME_PREFIX = re.compile(rb"(?m)^(?:ITEM: UNITS\n[^\n]*\n)?(?:ITEM: TIME\n[^\n]*\n)?\Z")
#: bytes looked at before a TIMESTEP line for that prefix, and after it for the step's digits
_PREFIX_MAX = 512
_STEP_MAX = 32
#: lines of a frame from its TIMESTEP line to its ATOMS line, both included
_HEADER_LINES = 9


def _frame_end(f: BinaryIO, start: int, size: int) -> int | None:
    """The offset just past the frame whose TIMESTEP line starts at ``start`` in the open file
    ``f`` of ``size`` bytes: its nine header lines and atom lines, each ending in a newline;
    None when the file ends before that (a partial frame)."""
    f.seek(start)
    data = f.read(size - start)
    count = _COUNT.match(data, data.find(b"\n", len(_TIMESTEP)) + 1)
    if count is None:
        return None
    pos = 0
    for _ in range(_HEADER_LINES + int(count.group(1))):
        nl = data.find(b"\n", pos)
        if nl < 0:
            return None
        pos = nl + 1
    return start + pos


def truncate_from(path: str | os.PathLike[str], step: int, *,
                  block: int = TRUNCATE_BLOCK) -> None:
    """Cut the dump ``path`` before its first frame with timestep ≥ ``step`` and drop a
    partial last frame (module docstring). A missing file is left missing."""
    path = Path(path)
    if not path.exists():
        return
    size = path.stat().st_size
    cut = size
    with open(path, "rb") as f:
        end = size
        while end > 0:
            start = max(0, end - block)
            lo = max(0, start - _PREFIX_MAX)
            f.seek(lo)
            buf = f.read(min(size, end + len(_TIMESTEP) + _STEP_MAX) - lo)
            # TIMESTEP lines beginning in [start, end), last first
            right = end - lo + len(_TIMESTEP) - 1
            while (q := buf.rfind(_TIMESTEP, start - lo, right)) >= 0:
                right = q + len(_TIMESTEP) - 1
                if q > 0 and buf[q - 1:q] != b"\n":
                    continue  # not at a line start
                head = _FRAME_PREFIX.search(buf, max(0, q - _PREFIX_MAX), q)
                frame_start = lo + (head.start() if head is not None else q)
                m = _STEP_LINE.match(buf, q + len(_TIMESTEP))
                if m is None:  # the step line itself is cut: the partial last frame
                    cut = frame_start
                    continue
                if int(m.group(1)) < step:
                    if cut == size:  # the last frame kept: complete, and nothing after it?
                        frame_end = _frame_end(f, lo + q, size)
                        if frame_end is None:
                            cut = frame_start  # partial
                            continue
                        cut = frame_end  # drops a partial next frame's UNITS/TIME lines
                    end = 0  # the frames from here back are kept
                    break
                cut = frame_start
            else:
                end = start
    if cut < size:
        with open(path, "r+b") as f:
            f.truncate(cut)
