"""Following a dump while an engine writes it: :class:`DumpTail` hands over each frame once all
of its atom lines (each ending in a newline) are in the file. Atom blocks go through the
reader's own parser (:func:`drumgen.dumps.parse._parse_block`), so a frame read here has the
values :func:`drumgen.dumps.read` gives, and a malformed one raises the same
:class:`~drumgen.dumps.errors.DumpFormatError`."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from drumgen.dumps.errors import DumpFormatError
from drumgen.dumps.frame import INT_COLUMNS
from drumgen.dumps.parse import _parse_block
from drumgen.dumps.scanner import _Entry, _line_at

_ITEM_TIMESTEP = b"ITEM: TIMESTEP"
#: The header lines from ``ITEM: TIMESTEP`` to ``ITEM: ATOMS`` (step, count, box, its bounds).
_HEADER_LINES = 9

#: One frame as the tail hands it over: step, simulated time (s; None when the dump has no
#: ``ITEM: TIME``) and the columns (float64; ``id``, ``type``, ``mol`` int64), in file order.
TailFrame = tuple[int, float | None, dict[str, np.ndarray]]


class DumpTail:
    """Reads the complete frames appended to a LAMMPS text dump since the last call.
    ``start_offset``: the byte at which reading starts (a resumed run's first frame: the frames
    before it are neither read nor parsed)."""

    def __init__(self, path: Path, start_offset: int = 0) -> None:
        self.path = Path(path)
        self.start_offset = int(start_offset)
        self._offset = self.start_offset
        self._buf = b""

    def new_frames(self) -> list[TailFrame]:
        """(step, time or None, columns) of each newly completed frame, in file order."""
        try:
            size = os.path.getsize(self.path)
        except OSError:
            return []
        if size < self._offset:  # truncated below where reading began: start over
            self._offset, self._buf = 0, b""
        if size > self._offset:
            with open(self.path, "rb") as fh:
                fh.seek(self._offset)
                self._buf += fh.read(size - self._offset)
            self._offset = size
        frames = []
        while True:
            got = self._one()
            if got is None:
                break
            frames.append(got)
        return frames

    def _error(self, offset: int, problem: str, expected: str) -> DumpFormatError:
        return DumpFormatError(str(self.path), _line_at(self.path, offset), problem, expected)

    def _one(self) -> TailFrame | None:
        buf = self._buf
        base = self._offset - len(buf)  # the file offset of buf[0]
        start = buf.find(_ITEM_TIMESTEP)
        if start < 0:
            return None
        # an ITEM: TIME block (and UNITS) may precede TIMESTEP
        head_start = start
        for item in (b"ITEM: TIME\n", b"ITEM: UNITS\n"):
            k = buf.rfind(item, 0, head_start)
            if k >= 0 and buf.count(b"\n", k, head_start) == 2:
                head_start = k
        pos = start
        header: list[bytes] = []
        for _ in range(_HEADER_LINES):
            nl = buf.find(b"\n", pos)
            if nl < 0:
                return None
            header.append(buf[pos:nl])
            pos = nl + 1
        try:
            step = int(header[1])
            natoms = int(header[3])
        except ValueError:
            raise self._error(base + start, "malformed frame header",
                              "an integer step and atom count") from None
        if not header[4].startswith(b"ITEM: BOX BOUNDS"):
            raise self._error(base + start, f"the frame at step {step} has no ITEM: BOX BOUNDS",
                              "the box after the atom count")
        if not header[8].startswith(b"ITEM: ATOMS"):
            raise self._error(base + start, f"the frame at step {step} has no ITEM: ATOMS line",
                              "ITEM: ATOMS and the column names after the box")
        try:
            box = np.array([[float(v) for v in line.split()[:2]] for line in header[5:8]])
        except ValueError:
            raise self._error(base + start, f"the box of the frame at step {step}",
                              "two numbers per bound line") from None
        names = tuple(header[8].decode(errors="replace").split()[2:])
        end = pos
        for _ in range(natoms):
            nl = buf.find(b"\n", end)
            if nl < 0:
                return None
            end = nl + 1
        t = None
        if head_start < start:
            m = re.search(rb"ITEM: TIME\n([^\n]*)\n", buf[head_start:start])
            if m:
                try:
                    t = float(m.group(1))
                except ValueError:
                    t = None
        entry = _Entry(step=step, time=t, natoms=natoms, box=box,
                       boundary=" ".join(header[4].decode(errors="replace").split()[3:]),
                       columns=names, header_offset=base + head_start, data_offset=base + pos,
                       data_end=base + end)
        table = _parse_block(buf[pos:end], entry, str(self.path))
        self._buf = buf[end:]
        cols = {name: table[k] for k, name in enumerate(names)}
        for name in INT_COLUMNS.intersection(cols):
            cols[name] = cols[name].astype(np.int64)
        return step, t, cols
