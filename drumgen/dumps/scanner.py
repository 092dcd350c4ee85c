"""Scanning a dump: one pass over the headers records, per frame, the byte offsets of its atom
block and its header (step, time, atom count, box, column names); gzip is detected from the
file's first bytes; a truncated last frame is reported, not read.
"""

from __future__ import annotations

import gzip
import math
import mmap
import os
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from drumgen.dumps.errors import DumpFormatError, _show
from drumgen.dumps.frame import _readonly

_CHUNK = 1 << 20  # bytes read per call while scanning headers
_GZIP_MAGIC = b"\x1f\x8b"
# --------------------------------------------------------------------------------------------
# Scanning: one pass over the headers
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Entry:
    """Where one frame lives in the (uncompressed) file, and its header."""

    step: int
    time: float | None
    natoms: int
    box: np.ndarray
    boundary: str
    columns: tuple[str, ...]
    header_offset: int  # byte offset of the frame's first ITEM line
    data_offset: int  # byte offset of the first atom line
    data_end: int  # byte offset just past the atom block


def _open(path: Path) -> IO[bytes]:
    """The file's uncompressed bytes as a binary stream (gzip detected by its magic bytes)."""
    with open(path, "rb") as f:
        head = f.read(2)
    if head == _GZIP_MAGIC:
        return gzip.open(path, "rb")
    return open(path, "rb", buffering=_CHUNK)


def _line_at(path: str | Path, offset: int) -> int:
    """1-based line number of the (uncompressed) byte ``offset``: only for error messages."""
    count = 0
    with _open(Path(path)) as f:
        left = offset
        while left > 0:
            try:
                chunk = f.read1(min(_CHUNK, left))  # type: ignore[attr-defined]
            except (EOFError, OSError, zlib.error):
                break
            if not chunk:
                break
            count += chunk.count(b"\n")
            left -= len(chunk)
    return count + 1


class _Lines:
    """Line access to the uncompressed bytes of a dump, by byte offset.

    A plain file is memory-mapped whole, so skipping an atom block is one ``find`` over the
    map (no copies); a gzip file is decompressed in chunks. Lines must end in ``\\n``: a last
    line without one counts as cut (a killed run).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._stream: IO[bytes] | None = None
        self._map: mmap.mmap | None = None
        self._buf: bytes | mmap.mmap = b""
        self._pos = 0  # index of the current position in _buf
        self._base = 0  # file offset of _buf[0]
        self.eof = False
        self.gzip_cut = False  # a gzip stream that ends before its end-of-stream marker
        with open(path, "rb") as f:
            if f.read(2) == _GZIP_MAGIC:
                self._stream = gzip.open(path, "rb")  # noqa: SIM115 - closed in close()
            else:
                if os.fstat(f.fileno()).st_size:
                    self._map = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
                    self._buf = self._map
                self.eof = True  # the whole file is in _buf

    def close(self) -> None:
        if self._map is not None:
            self._map.close()
            self._map = None
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    @property
    def offset(self) -> int:
        return self._base + self._pos

    def error(self, offset: int, problem: str, expected: str) -> DumpFormatError:
        return DumpFormatError(self.path, _line_at(self.path, offset), problem, expected)

    def _more(self) -> bool:
        """Append the next chunk of a stream to the buffer (dropping what was consumed)."""
        if self.eof or self._stream is None:
            return False
        try:
            # read1: one decompression step at a time, so that the EOFError of a cut stream
            # does not swallow the data decompressed before it (as read(n) does)
            data = self._stream.read1(_CHUNK)  # type: ignore[attr-defined]
        except EOFError:  # gzip: the compressed stream was cut (a killed run)
            data = b""
            self.gzip_cut = True
        except (OSError, zlib.error) as err:
            raise self.error(self.offset, f"unreadable gzip data ({err})",
                             "a valid gzip stream") from None
        if not data:
            self.eof = True
            return False
        self._base += self._pos
        self._buf = self._buf[self._pos :] + data
        self._pos = 0
        return True

    def readline(self) -> bytes | None:
        """The next complete line without its newline, or None at the end of the data (a last
        line without a newline is not returned)."""
        while True:
            j = self._buf.find(b"\n", self._pos)
            if j >= 0:
                line = self._buf[self._pos : j]
                self._pos = j + 1
                return bytes(line)
            if not self._more():
                return None

    def head(self, n: int) -> bytes:
        """The first ``n`` bytes of the data (fewer if it is shorter); call before reading."""
        while len(self._buf) < n and self._more():
            pass
        return bytes(self._buf[:n])

    def rest_is_partial(self) -> bool:
        """At the end of the data: is there a last line without a newline?"""
        return self._pos < len(self._buf)

    def _drop_lines_before(self, end: int) -> int:
        """Stream mode: consume the complete lines in _buf[_pos:end]; return their count."""
        last_nl = self._buf.rfind(b"\n", self._pos, end)
        if last_nl < 0:
            return 0
        n = self._buf.count(b"\n", self._pos, last_nl + 1)
        self._pos = last_nl + 1
        return n

    def skip_block(self) -> tuple[int, bool]:
        """Advance to the next line that starts with ``ITEM:``, or to the end of the data.

        Returns (lines passed, or -1 when an ITEM line follows and they were not counted;
        whether an ITEM line follows). Lines are counted only for the last block, whose
        completeness decides whether the run was cut; the other blocks are checked when they
        are parsed. ``ITEM:`` is found by its first byte (``memchr``), which numbers never
        contain."""
        counted = 0
        while True:
            buf = self._buf
            j = buf.find(b"I", self._pos)
            cut_item = False
            while j >= 0:
                if j + 5 > len(buf) and not self.eof:
                    cut_item = True  # maybe 'ITEM:' split across two chunks
                    break
                if buf[j : j + 5] == b"ITEM:":
                    if j > 0 and buf[j - 1] != 0x0A:
                        raise self.error(self._base + j, "'ITEM:' in the middle of a line",
                                         "one item per line")
                    self._pos = j
                    return -1, True
                j = buf.find(b"I", j + 1)
            if self.eof:
                end = len(buf)
                last_nl = buf.rfind(b"\n", self._pos, end)
                if last_nl >= 0:
                    counted += bytes(buf[self._pos : last_nl + 1]).count(b"\n")
                    self._pos = last_nl + 1
                return counted, False
            counted += self._drop_lines_before(j if cut_item else len(buf))
            self._more()


def _item(line: bytes) -> str | None:
    """The item name of an ``ITEM: NAME ...`` line (stripped), else None."""
    if line.startswith(b"ITEM:"):
        return line[5:].decode("utf-8", "replace").strip()
    return None


class _Truncated(Exception):
    """The data ended inside a frame header."""


#: Largest header integers: a timestep fits int64; a billion atoms is tens of GB of text per
#: frame, far beyond any drum's bed.
_MAX_HEADER_INT = {"timestep": 2**63 - 1, "atom count": 10**9}

def _scan(lines: _Lines) -> tuple[list[_Entry], str | None, str | None]:
    """One pass over a dump: the frames' entries, a truncation note (or None) and the units.

    Raises DumpFormatError for anything that is not the dump layout."""
    entries: list[_Entry] = []
    units: str | None = None
    truncation: str | None = None

    def next_line() -> tuple[bytes, int]:
        off = lines.offset
        raw = lines.readline()
        if raw is None:
            raise _Truncated
        return raw, off

    def value_line(what: str, expected: str) -> tuple[bytes, int]:
        raw, off = next_line()
        if _item(raw) is not None:
            raise lines.error(off, f"{_show(raw)} where the {what} belongs", expected)
        return raw, off

    def number(raw: bytes, off: int, kind: type, what: str, expected: str) -> Any:
        import re

        pattern = rb"\s*\+?[0-9]{1,30}\s*" if kind is int else (
            rb"(?i)\s*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:e[+-]?[0-9]+)?|nan|inf|infinity)\s*")
        if re.fullmatch(pattern, raw) is None:
            raise lines.error(off, f"{what} {_show(raw)} is not a number", expected)
        value = kind(raw)
        # header numbers must fit the int64 arrays they go to, and be finite
        if kind is int and value > _MAX_HEADER_INT.get(what, 2**63 - 1):
            raise lines.error(off, f"{what} {_show(raw)} is absurdly large",
                              f"{expected} up to {_MAX_HEADER_INT.get(what, 2**63 - 1)}")
        if kind is float and not math.isfinite(value):
            raise lines.error(off, f"{what} {_show(raw)} is not finite", expected)
        return value

    def header_item(name: str, after: str) -> tuple[str, bytes, int]:
        raw, off = next_line()
        item = _item(raw) or ""
        if item.split()[: len(name.split())] != name.split():
            raise lines.error(
                off, f"unknown header item {_show(raw)}", f"expected 'ITEM: {name}' {after}"
            )
        return item, raw, off

    head = lines.head(200)
    if head and not b"ITEM:".startswith(head[:5]):  # not even a cut first item: say so early
        first_line = head.split(b"\n")[0]
        raise lines.error(
            0, f"not a LAMMPS text dump: first line is {_show(first_line)}",
            "expected 'ITEM: TIMESTEP', 'ITEM: TIME' or 'ITEM: UNITS'",
        )
    while True:
        header_offset = lines.offset
        raw = lines.readline()
        if raw is None:
            if lines.rest_is_partial() or lines.gzip_cut:
                truncation = f"the file ends inside the header of frame {len(entries)}"
            break
        try:
            item = _item(raw)
            if item is None:
                if not entries and header_offset == 0:
                    raise lines.error(
                        0, f"not a LAMMPS text dump: first line is {_show(raw)}",
                        "expected 'ITEM: TIMESTEP', 'ITEM: TIME' or 'ITEM: UNITS'",
                    )
                raise lines.error(
                    header_offset, f"{_show(raw)} where a frame header belongs",
                    "expected 'ITEM: TIMESTEP'",
                )
            time: float | None = None
            off = header_offset
            while item in ("UNITS", "TIME"):
                if item == "UNITS":
                    u, _ = value_line("units", "a LAMMPS unit style such as 'si'")
                    units = u.decode("utf-8", "replace").strip()
                else:
                    t, toff = value_line("time", "the simulated time, a float")
                    time = number(t, toff, float, "time", "a float")
                raw, off = next_line()
                item = _item(raw)
            if item != "TIMESTEP":
                raise lines.error(
                    off, f"unknown header item {_show(raw)}",
                    "expected 'ITEM: TIMESTEP' (optionally after 'ITEM: TIME'/'ITEM: UNITS')",
                )
            t, toff = value_line("timestep", "an integer")
            step = number(t, toff, int, "timestep", "an integer")
            header_item("NUMBER OF ATOMS", "after the timestep; 'dump local' files are not "
                        "atom dumps")
            t, toff = value_line("atom count", "an integer")
            natoms = number(t, toff, int, "atom count", "a non-negative integer")
            if natoms < 0:
                raise lines.error(toff, f"atom count {natoms}", "a non-negative integer")
            item, raw, off = header_item("BOX BOUNDS", "after the atom count")
            flags = item[len("BOX BOUNDS") :].split()
            if len(flags) != 3:
                raise lines.error(
                    off, f"box header {_show(raw)} is not an orthogonal box",
                    "expected 'ITEM: BOX BOUNDS' and three boundary flags such as 'ff ff pp'; "
                    "triclinic boxes are not supported",
                )
            box = np.empty((3, 2))
            for d in range(3):
                b, boff = value_line("box bounds", "two floats: lo hi")
                parts = b.split()
                if len(parts) != 2:
                    raise lines.error(
                        boff, f"box bounds {_show(b)} have {len(parts)} values",
                        "two floats: lo hi",
                    )
                box[d] = [number(p, boff, float, "box bound", "a float") for p in parts]
                if box[d, 0] > box[d, 1]:
                    raise lines.error(boff, f"box bounds {_show(b)} have lo above hi",
                                      "two floats: lo <= hi")
            item, raw, off = header_item("ATOMS", "and the column names after the box bounds")
            columns = tuple(item.split()[1:])
            if not columns:
                raise lines.error(off, "no column names", "'ITEM: ATOMS id type ...'")
            if len(set(columns)) != len(columns):
                raise lines.error(off, f"repeated column names in {_show(raw)}", "unique names")
        except _Truncated:
            truncation = f"the file ends inside the header of frame {len(entries)}"
            break

        data_offset = lines.offset
        n, more = lines.skip_block()
        data_end = lines.offset
        if not more:  # the last block: complete, cut, or too long
            if n < natoms:
                truncation = f"frame {len(entries)} (step {step}) has {n} of {natoms} atom lines"
                break
            if n > natoms:
                raise lines.error(
                    data_offset, f"frame at step {step} has {n} atom lines",
                    f"expected {natoms} from 'ITEM: NUMBER OF ATOMS'",
                )
        entries.append(_Entry(
            step=step, time=time, natoms=natoms, box=_readonly(box), boundary=" ".join(flags),
            columns=columns, header_offset=header_offset, data_offset=data_offset,
            data_end=data_end,
        ))
        if not more and (lines.rest_is_partial() or lines.gzip_cut):
            truncation = "the file ends in a cut line after the last complete frame"
            break
    return entries, truncation, units
