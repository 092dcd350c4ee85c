"""One dump format for every engine: LAMMPS text dumps, read lazily into float64 and written back.

The format (LAMMPS ``dump custom``, also written by LIGGGHTS and by drumgen's reference engine)::

    ITEM: UNITS                      (optional, first frame only: ``dump_modify units yes``)
    si
    ITEM: TIME                       (optional: ``dump_modify time yes``; simulated time, s)
    0.001
    ITEM: TIMESTEP
    100
    ITEM: NUMBER OF ATOMS
    6
    ITEM: BOX BOUNDS ff ff pp
    xlo xhi
    ylo yhi
    zlo zhi
    ITEM: ATOMS id type radius x y z vx vy
    1 1 0.001 0.006 0.006 0 0.05 0
    ...

Reading (:func:`read`): one pass over the file records, per frame, the byte offsets of its atom
block and its header (step, time, atom count, box, column names); a frame is parsed only when it
is asked for, in one call to pandas' C reader (the tokenizer under ``read_csv``, with correctly
rounded float parsing), so ``traj[k]`` costs the same for every k. Values are float64 in SI
units as written by the engine; atoms are sorted by ``id``; ``id``, ``type`` and ``mol`` come
back as int64. Tolerated: trailing spaces (LIGGGHTS), 2D dumps without ``z``, atom counts that
change between frames, gzip (detected from the file's first bytes, not its name), a truncated
last frame (a killed run: skipped with a warning). Not supported, and reported as errors:
triclinic boxes and ``dump local`` files. A frame's atom block is checked when it is parsed.

Writing (:class:`DumpWriter`, :func:`write`): integers for ``id``/``type``/``mol``, every other
value with ``%.17g`` (17 significant digits, so float64 survives a round trip bitwise), one flush
per frame so a killed run keeps every complete frame.

Malformed input raises :class:`DumpFormatError` with the one-line message
``FILE:LINE: what was wrong (what was expected)``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gzip
import io
import math
import mmap
import os
import warnings
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd

from drumgen.core.atomic import atomic_path
from drumgen.core.errors import DrumgenError

__all__ = [
    "INT_COLUMNS",
    "DumpFormatError",
    "DumpWriter",
    "Frame",
    "Trajectory",
    "read",
    "write",
]

#: Columns stored as int64 (read) and written with ``%d``; every other column is float64.
INT_COLUMNS: frozenset[str] = frozenset({"id", "type", "mol"})

#: Position / velocity / force column triples that become MDAnalysis positions etc.
_POSITION_NAMES = (("x", "y", "z"), ("xu", "yu", "zu"))
_VELOCITY_NAMES = ("vx", "vy", "vz")
_FORCE_NAMES = ("fx", "fy", "fz")

_CHUNK = 1 << 20  # bytes read per call while scanning headers
_GZIP_MAGIC = b"\x1f\x8b"

# pandas >= 3.1 parses floats with one correctly rounded converter; older versions need
# float_precision="round_trip" for that (their default converter can be off by one ulp).
_PD_VERSION = tuple(int(p) for p in pd.__version__.split(".")[:2] if p.isdigit())
_FLOAT_PRECISION = None if _PD_VERSION >= (3, 1) else "round_trip"
_CSV_KW: dict[str, Any] = {"header": None, "engine": "c", "dtype": np.float64}
if _FLOAT_PRECISION is not None:
    _CSV_KW["float_precision"] = _FLOAT_PRECISION

# The C reader under pandas.read_csv, called directly: the same tokenizer and converter
# without read_csv's per-call set-up (about 0.3 ms, a fifth of a 2400-atom frame). It is
# pandas-internal, so any sign of a changed interface switches to read_csv for good.
try:
    from pandas._libs.parsers import STR_NA_VALUES as _NA_VALUES
    from pandas._libs.parsers import TextReader as _TextReader
except ImportError:  # pragma: no cover - depends on the pandas version
    _TextReader = None
_TEXT_READER_KW: dict[str, Any] = {
    "delimiter": " ", "header": None, "dtype": np.dtype(np.float64), "na_filter": True,
    "na_values": set(_NA_VALUES) if _TextReader is not None else set(), "na_fvalues": set(),
    "keep_default_na": True, "skiprows": set(), "converters": {}, "usecols": None,
    "skip_blank_lines": True, "float_precision": _FLOAT_PRECISION, "quoting": 0,
    "quotechar": '"', "doublequote": True, "escapechar": None, "skipinitialspace": False,
    "lineterminator": None, "decimal": ".", "thousands": None, "comment": None,
    "true_values": None, "false_values": None, "allow_leading_cols": True,
    "encoding_errors": "strict", "on_bad_lines": 0, "dtype_backend": "numpy",
}


def _columns_of(block: bytes, sep: str) -> list[np.ndarray]:
    """The whitespace-separated table in ``block`` as float64 columns (pandas' C reader).
    Raises ValueError / pandas ParserError for data it cannot convert."""
    global _TextReader
    if sep == " " and _TextReader is not None:
        try:
            reader = _TextReader(io.BytesIO(block), **_TEXT_READER_KW)
            try:
                table = reader.read()
            finally:
                reader.close()
        except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
            raise  # the data: not a table of numbers
        except Exception:  # pandas changed its internals: use read_csv from now on
            _TextReader = None
        else:
            cols = [np.asarray(table[k]) for k in sorted(table)]
            if all(c.dtype == np.float64 for c in cols):
                return cols
            raise ValueError("not all columns are numbers")
    df = pd.read_csv(io.BytesIO(block), sep=sep, **_CSV_KW)
    return [df[c].to_numpy() for c in df.columns]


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


# --------------------------------------------------------------------------------------------
# Frame
# --------------------------------------------------------------------------------------------


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _as_box(box: Any) -> np.ndarray:
    b = np.array(box, dtype=np.float64)
    if b.shape != (3, 2):
        raise DrumgenError(
            f"box has shape {b.shape} (expected (3, 2): [[xlo, xhi], [ylo, yhi], [zlo, zhi]])"
        )
    return _readonly(b)


def _check_boundary(boundary: str) -> str:
    parts = str(boundary).split()
    if len(parts) != 3 or any(not p.isalnum() for p in parts):
        raise DrumgenError(
            f"boundary {boundary!r} is not three LAMMPS boundary flags (expected e.g. 'ff ff pp')"
        )
    return " ".join(parts)


class Frame:
    """One snapshot: per-atom columns in id order, the box, the step and (optionally) the time.

    ``Frame(step, columns, box, time=None, boundary="ff ff pp")`` with ``columns`` a mapping
    from column name to a 1-D array (all the same length), ``box`` the (3, 2) array
    ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` in m, ``time`` the simulated time in s (the dump's
    ``ITEM: TIME``) or None, ``boundary`` the LAMMPS boundary flags of ``ITEM: BOX BOUNDS``.

    The constructor copies the arrays, stores ``id``/``type``/``mol`` as int64 (they must be
    integral) and every other column as float64, and sorts the atoms by ``id`` when there is an
    ``id`` column (ids must be unique). The arrays handed out by ``frame[name]`` are read-only;
    copy them before modifying.
    """

    __slots__ = ("_box", "_data", "_names", "_natoms", "boundary", "step", "time")

    def __init__(
        self,
        step: int,
        columns: Mapping[str, Any],
        box: Any,
        time: float | None = None,
        boundary: str = "ff ff pp",
    ) -> None:
        names = tuple(str(c) for c in columns)
        for name in names:
            if not name or any(ch.isspace() for ch in name):
                raise DrumgenError(f"column name {name!r} is empty or has spaces (expected a word)")
        arrays = [np.asarray(columns[name]) for name in columns]
        lengths = {a.shape for a in arrays}
        if len(lengths) > 1 or any(a.ndim != 1 for a in arrays):
            shapes = ", ".join(f"{n}: {a.shape}" for n, a in zip(names, arrays, strict=True))
            raise DrumgenError(f"columns differ in shape ({shapes}) (expected 1-D, equal length)")
        natoms = arrays[0].shape[0] if arrays else 0
        data: dict[str, np.ndarray] = {}
        for name, a in zip(names, arrays, strict=True):
            if name in INT_COLUMNS:
                ints = a.astype(np.int64)
                if a.dtype.kind not in "iub" and not np.array_equal(ints, a):
                    raise DrumgenError(
                        f"column {name!r} has non-integer values (expected integers)"
                    )
                data[name] = ints
            else:
                data[name] = a.astype(np.float64)  # a copy, also when a is float64
        if "id" in data and natoms > 1:
            ids = data["id"]
            if not bool(np.all(ids[1:] > ids[:-1])):
                order = np.argsort(ids, kind="stable")
                sorted_ids = ids[order]
                dup = np.flatnonzero(sorted_ids[1:] == sorted_ids[:-1])
                if dup.size:
                    raise DrumgenError(
                        f"atom id {sorted_ids[dup[0]]} appears twice (expected unique ids)"
                    )
                data = {name: a[order] for name, a in data.items()}
        for a in data.values():
            _readonly(a)
        self._init(int(step), names, data, natoms, _as_box(box),
                   None if time is None else float(time), _check_boundary(boundary))

    def _init(self, step: int, names: tuple[str, ...], data: dict[str, np.ndarray], natoms: int,
              box: np.ndarray, time: float | None, boundary: str) -> None:
        self.step = step
        self.time = time
        self.boundary = boundary
        self._box = box
        self._names = names
        self._data = data
        self._natoms = natoms

    @classmethod
    def _trusted(cls, step: int, names: tuple[str, ...], data: dict[str, np.ndarray],
                 natoms: int, box: np.ndarray, time: float | None, boundary: str) -> Frame:
        """Build a frame from arrays already checked, typed, sorted and read-only (the reader)."""
        frame = cls.__new__(cls)
        frame._init(step, names, data, natoms, box, time, boundary)
        return frame

    @property
    def box(self) -> np.ndarray:
        """(3, 2) float64 ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` (m), read-only."""
        return self._box

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names in header order."""
        return self._names

    @property
    def natoms(self) -> int:
        """Number of atoms (rows) in this frame."""
        return self._natoms

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._data[name]
        except KeyError:
            raise KeyError(
                f"column {name!r} not in the frame at step {self.step} "
                f"(columns: {' '.join(self._names)})"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._data

    def get(self, name: str, default: Any = None) -> Any:
        """``frame[name]`` if the column exists, else ``default``."""
        return self._data.get(name, default)

    def as_dataframe(self) -> pd.DataFrame:
        """The atoms as a pandas DataFrame (one row per atom in id order, header column order)."""
        return pd.DataFrame({name: self._data[name] for name in self._names})

    def __repr__(self) -> str:
        return (
            f"Frame(step={self.step}, natoms={self._natoms}, time={self.time}, "
            f"columns={self._names})"
        )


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


# --------------------------------------------------------------------------------------------
# Parsing one atom block
# --------------------------------------------------------------------------------------------


def _parse_block(block: bytes, entry: _Entry, path: str) -> np.ndarray:
    """The atom block as a C-contiguous (ncol, natoms) float64 array (one row per column);
    DumpFormatError names the bad line.

    Fast path: pandas' C tokenizer on single spaces (LAMMPS and LIGGGHTS separate fields by one
    space; a trailing space adds an all-empty last column that is dropped). A NaN in the result
    is either a literal ``nan`` or a missing field, so it sends the block on to the whitespace
    tokenizer plus a token count, and any mismatch to the line-by-line check.
    """
    natoms, ncol = entry.natoms, len(entry.columns)
    if natoms == 0:
        if block.strip():
            return _parse_checked(block, entry, path)
        return np.empty((ncol, 0))
    if block.count(b"\n") != natoms:  # pandas skips blank lines, so count the lines
        return _parse_checked(block, entry, path)
    for sep in (" ", r"\s+"):
        try:
            cols = _columns_of(block, sep)
        except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
            continue
        if len(cols) == ncol + 1 and sep == " " and np.isnan(cols[-1]).all():
            cols.pop()
        if len(cols) != ncol or cols[0].shape[0] != natoms:
            continue
        arr = np.stack(cols)
        if not np.isnan(arr).any():
            return arr
        # NaN: a literal 'nan', a line with fewer fields (pandas fills it), or a token pandas
        # reads as missing ('NA', 'null', 'N/A'): the line-by-line check tells them apart
        break
    return _parse_checked(block, entry, path)


def _parse_checked(block: bytes, entry: _Entry, path: str) -> np.ndarray:
    """Slow, line-by-line parse that raises DumpFormatError at the first bad line."""
    ncol = len(entry.columns)
    lines = block.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()

    def error(i: int, problem: str, expected: str) -> DumpFormatError:
        return DumpFormatError(path, _line_at(path, entry.data_offset) + i, problem, expected)

    import re

    token = re.compile(rb"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|"
                       rb"infinity)", re.IGNORECASE)
    out = np.empty((len(lines), ncol))
    for i, line in enumerate(lines):
        fields = line.split()
        if len(fields) != ncol:
            raise error(i, f"atom line has {len(fields)} fields",
                        f"expected {ncol}: {' '.join(entry.columns)}")
        for j, field in enumerate(fields):
            if token.fullmatch(field) is None:
                raise error(i, f"column {entry.columns[j]!r}: {_show(field)} is not a number",
                            "expected a float or an integer")
            out[i, j] = float(field)
    if len(lines) != entry.natoms:
        raise error(0, f"the frame at step {entry.step} has {len(lines)} atom lines",
                    f"expected {entry.natoms} from its 'ITEM: NUMBER OF ATOMS'")
    return np.ascontiguousarray(out.T)


def _frame_from_block(cols: np.ndarray, entry: _Entry, path: str) -> Frame:
    """Type, sort and wrap a parsed block ((ncol, natoms), atoms in file order)."""
    names = entry.columns
    index = {name: j for j, name in enumerate(names)}

    def line_of(row: int) -> int:
        return _line_at(path, entry.data_offset) + row

    ints: dict[str, np.ndarray] = {}
    for name in INT_COLUMNS.intersection(names):
        values = cols[index[name]]
        as_int = values.astype(np.int64)
        bad = np.flatnonzero(as_int != values)
        if bad.size:
            raise DumpFormatError(path, line_of(int(bad[0])),
                                  f"column {name!r}: {float(values[bad[0]])!r} is not an integer",
                                  "expected an integer")
        ints[name] = as_int
    if "id" in ints and entry.natoms > 1:
        ids = ints["id"]
        if not bool(np.all(ids[1:] > ids[:-1])):
            order = np.argsort(ids, kind="stable")
            sorted_ids = ids[order]
            dup = np.flatnonzero(sorted_ids[1:] == sorted_ids[:-1])
            if dup.size:
                first = np.flatnonzero(ids == sorted_ids[dup[0]])
                raise DumpFormatError(
                    path, line_of(int(first[1])),
                    f"atom id {sorted_ids[dup[0]]} appears again (first at line "
                    f"{line_of(int(first[0]))})", "unique atom ids",
                )
            cols = cols[:, order]
            ints = {name: a[order] for name, a in ints.items()}
    _readonly(cols)
    data = {name: (_readonly(ints[name]) if name in ints else cols[j])
            for j, name in enumerate(names)}
    return Frame._trusted(entry.step, names, data, entry.natoms, entry.box, entry.time,
                          entry.boundary)


# --------------------------------------------------------------------------------------------
# Trajectory
# --------------------------------------------------------------------------------------------


class Trajectory:
    """The frames of a dump (or of frames in memory), in file order.

    ``len(traj)``, ``traj.steps`` (int64 timesteps), ``traj[k]`` (negative k allowed; a slice
    gives a sub-trajectory), iteration, ``traj.columns`` (of the first frame),
    ``traj.frame_at_step(step)``. A file-backed trajectory holds an open file handle while it
    is used; ``close()`` releases it (idempotent) and a later access reopens the file, using the
    offsets found by the first scan. Random access to a gzip file decompresses from the start
    of the file to the frame (sequential iteration does not). ``traj[k]`` parses frame k each
    time it is asked for (no cache: keep the Frame if you need it twice). Also:
    ``traj.natoms`` and ``traj.times`` per frame, ``traj.units`` (``ITEM: UNITS``),
    ``traj.truncated`` (None, or why the last frame was skipped). One Trajectory is not meant
    to be shared between threads; it pickles (without its file handle) for worker processes.
    """

    def __init__(
        self,
        *,
        path: Path | None = None,
        entries: Sequence[_Entry] | None = None,
        frames: Sequence[Frame] | None = None,
        units: str | None = None,
        truncated: str | None = None,
    ) -> None:
        if (entries is None) == (frames is None):
            raise DrumgenError("a Trajectory holds either file entries or frames (use read())")
        self.path = path
        self.units = units
        #: None, or why the file's last frame was skipped (a killed run)
        self.truncated = truncated
        self._entries = list(entries) if entries is not None else None
        self._frames = list(frames) if frames is not None else None
        self._fh: IO[bytes] | None = None
        if self._entries is not None:
            steps = [e.step for e in self._entries]
            self._natoms = np.array([e.natoms for e in self._entries], dtype=np.int64)
            self._times = np.array(
                [math.nan if e.time is None else e.time for e in self._entries], dtype=np.float64
            )
            self._first_columns = self._entries[0].columns if self._entries else ()
        else:
            assert self._frames is not None
            steps = [f.step for f in self._frames]
            self._natoms = np.array([f.natoms for f in self._frames], dtype=np.int64)
            self._times = np.array(
                [math.nan if f.time is None else f.time for f in self._frames], dtype=np.float64
            )
            self._first_columns = self._frames[0].columns if self._frames else ()
        self._steps = _readonly(np.array(steps, dtype=np.int64))
        _readonly(self._natoms)
        _readonly(self._times)

    # -- construction -------------------------------------------------------------------------

    @classmethod
    def from_frames(cls, frames: Sequence[Frame]) -> Trajectory:
        """An in-memory trajectory of ``frames`` (kept in the order given)."""
        frames = list(frames)
        for f in frames:
            if not isinstance(f, Frame):
                raise TypeError(f"from_frames takes Frame objects (got {type(f).__name__})")
        return cls(frames=frames)

    @classmethod
    def from_universe(cls, u: Any, *, origin: Any = None) -> Trajectory:
        """An in-memory trajectory of every frame of the MDAnalysis Universe ``u``.

        Columns: ``id`` (``u.atoms.ids``, else 1..n), ``type`` (integer atom types, else types
        numbered 1.. in sorted order), ``x y z`` (float64 of MDAnalysis's float32 positions
        plus the box origin), ``vx vy vz`` / ``fx fy fz`` when the trajectory has velocities /
        forces, every per-atom array in ``ts.data`` (e.g. LAMMPSDUMP's ``additional_columns``,
        float64), and ``radius`` from ``u.atoms.radii`` when ``ts.data`` has none.

        MDAnalysis's LAMMPSDUMP reader shifts positions so the box starts at 0. ``origin``
        undoes it: None takes the box lows from the dump file itself (LAMMPSDUMP), from
        ``ts.data["box"]`` (a Universe made by :meth:`to_universe`), else 0; or give an array
        of shape (3,) or (n_frames, 3) in m. Positions then agree with the file to float32
        precision, 2**-24 of the box size.
        """
        reader = u.trajectory
        n_frames = len(reader)
        boxes: np.ndarray | None = None
        if origin is not None:
            o = np.asarray(origin, dtype=np.float64)
            origins = np.broadcast_to(o, (n_frames, 3)).copy()
        else:
            origins = np.zeros((n_frames, 3))
            if _is_mda_dump_reader(reader):
                with read(reader.filename, warn=False) as dump:
                    if len(dump) == n_frames:
                        boxes = np.array([e.box for e in dump._entries or []])
                        origins = boxes[:, :, 0].copy()
        atoms = u.atoms
        n = atoms.n_atoms
        ids = np.asarray(atoms.ids, dtype=np.int64) if hasattr(atoms, "ids") else None
        if ids is None:
            ids = np.arange(1, n + 1, dtype=np.int64)
        types = _integer_types(atoms.types) if hasattr(atoms, "types") else None
        radii = np.asarray(atoms.radii, dtype=np.float64) if hasattr(atoms, "radii") else None
        frames: list[Frame] = []
        skip = {"step", "time", "dt", "origin", "box", "dump_time"}
        with warnings.catch_warnings():
            # MDAnalysis's LAMMPSDUMP reader makes up ts.time from a dt it does not have;
            # the time is not taken from it here
            warnings.filterwarnings("ignore", message="Reader has no dt information")
            for k, ts in enumerate(reader):
                data = ts.data
                if "box" in data and origin is None:
                    box = np.asarray(data["box"], dtype=np.float64)
                    o = box[:, 0]
                else:
                    o = origins[k]
                    if boxes is not None:
                        box = boxes[k]
                    else:
                        dims = (np.zeros(3) if ts.dimensions is None
                                else np.asarray(ts.dimensions[:3], dtype=np.float64))
                        box = np.stack([o, o + dims], axis=1)
                pos = np.asarray(ts.positions, dtype=np.float64)
                cols: dict[str, np.ndarray] = {"id": ids}
                if types is not None:
                    cols["type"] = types
                for d, name in enumerate(("x", "y", "z")):
                    cols[name] = pos[:, d] + o[d]
                if ts.has_velocities:
                    v = np.asarray(ts.velocities, dtype=np.float64)
                    cols["vx"], cols["vy"], cols["vz"] = v[:, 0], v[:, 1], v[:, 2]
                if ts.has_forces:
                    f = np.asarray(ts.forces, dtype=np.float64)
                    cols["fx"], cols["fy"], cols["fz"] = f[:, 0], f[:, 1], f[:, 2]
                for key, value in data.items():
                    if key in skip or key in cols:
                        continue
                    arr = np.asarray(value)
                    if arr.shape == (n,) and arr.dtype.kind in "iuf":
                        cols[key] = arr
                if radii is not None and "radius" not in cols:
                    cols["radius"] = radii
                step = int(data["step"]) if "step" in data else int(ts.frame)
                time = data.get("dump_time")
                # Frame copies every array, so MDAnalysis may reuse its buffers
                frames.append(Frame(step, cols, box,
                                    time=None if time is None else float(time)))
        return cls(frames=frames)

    # -- sequence face ------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._steps)

    @property
    def steps(self) -> np.ndarray:
        """Timesteps of the frames (int64, file order, read-only)."""
        return self._steps

    @property
    def natoms(self) -> np.ndarray:
        """Atom count of each frame (int64, read-only)."""
        return self._natoms

    @property
    def times(self) -> np.ndarray:
        """Simulated time of each frame in s (``ITEM: TIME``, or step × dt: see :func:`read`),
        NaN where neither is known."""
        return self._times

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names of the first frame (header order); () for an empty trajectory."""
        return self._first_columns

    def __getitem__(self, k: int | slice) -> Any:
        if isinstance(k, slice):
            if self._frames is not None:
                return Trajectory(frames=self._frames[k], units=self.units)
            assert self._entries is not None
            return Trajectory(path=self.path, entries=self._entries[k], units=self.units)
        try:
            i = int(k)  # numpy integers too
        except TypeError:
            raise TypeError(f"frame index must be an integer or a slice (got {k!r})") from None
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range: the trajectory has {n} frames")
        if i < 0:
            i += n
        if self._frames is not None:
            return self._frames[i]
        return self._load(i)

    def __iter__(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield self[i]

    def frame_at_step(self, step: int) -> Frame:
        """The (first) frame whose timestep is ``step``; KeyError if there is none."""
        hits = np.flatnonzero(self._steps == int(step))
        if not hits.size:
            span = f"{self._steps[0]}..{self._steps[-1]}" if len(self) else "none"
            raise KeyError(f"no frame at step {step} (steps: {span}, {len(self)} frames)")
        return self[int(hits[0])]

    # -- file handling ------------------------------------------------------------------------

    def _load(self, i: int) -> Frame:
        assert self._entries is not None
        assert self.path is not None
        entry = self._entries[i]
        if self._fh is None:
            self._fh = _open(self.path)
        fh = self._fh
        size = entry.data_end - entry.data_offset
        try:
            if fh.tell() != entry.data_offset:
                fh.seek(entry.data_offset)
            block = fh.read(size)
        except (EOFError, OSError, zlib.error) as err:
            raise DumpFormatError(
                self.path, _line_at(self.path, entry.data_offset),
                f"cannot read the frame at step {entry.step} ({err})",
                "the file as it was when read() scanned it",
            ) from None
        if len(block) != size:
            raise DumpFormatError(
                self.path, _line_at(self.path, entry.data_offset),
                f"the frame at step {entry.step} is cut short",
                "the file as it was when read() scanned it",
            )
        return _frame_from_block(_parse_block(block, entry, str(self.path)), entry,
                                 str(self.path))

    def close(self) -> None:
        """Release the file handle (idempotent; a later access reopens the file)."""
        fh, self._fh = self._fh, None
        if fh is not None:
            fh.close()

    def __enter__(self) -> Trajectory:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # at interpreter shutdown
            self.close()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_fh"] = None  # picklable (e.g. for worker processes): reopen on first access
        return state

    def __repr__(self) -> str:
        where = str(self.path) if self.path is not None else "memory"
        return f"<Trajectory {where}: {len(self)} frames, columns {' '.join(self.columns)}>"

    # -- MDAnalysis ---------------------------------------------------------------------------

    def to_universe(self) -> Any:
        """An MDAnalysis Universe over this trajectory (frames parsed lazily, as MDAnalysis
        asks for them).

        Topology (from the first frame): ``ids``, ``types`` (as strings), ``masses`` and
        ``radii`` when the dump has ``mass`` / ``radius`` columns. Per frame: positions,
        velocities (vx vy vz), forces (fx fy fz) as MDAnalysis float32, a missing z column
        as 0; **every other column in** ``ts.data[name]`` (float64, ``id``/``type``/``mol``
        int64), e.g. ``ts.data["radius"]``, ``ts.data["omegaz"]``; ``ts.data["step"]``;
        ``ts.data["box"]`` the (3, 2) box (m) and ``ts.data["origin"]`` its low corner;
        ``ts.data["dump_time"]`` the dump's time (s) when it has one. ``ts.time`` (what
        MDAnalysis analyses record) is that time in s, else the timestep number; MDAnalysis
        calls the unit ps, nothing is converted.

        As MDAnalysis's own LAMMPSDUMP reader does, positions are shifted so the box starts at
        0 (subtract ``ts.data["origin"]``); lengths are taken as they are (m), not converted.
        Needs a constant atom count with the same ids in every frame (ValueError otherwise).
        """
        import MDAnalysis as mda

        if len(self) == 0:
            raise DrumgenError("to_universe: the trajectory has no frames")
        counts = np.unique(self._natoms)
        if counts.size != 1:
            raise DrumgenError(
                f"to_universe: the atom count changes ({counts.min()}..{counts.max()} atoms); "
                "MDAnalysis needs one count: take a slice of frames with a constant count"
            )
        first = self[0]
        if "x" not in first and "xu" not in first:
            raise DrumgenError(f"to_universe: no x/xu column (columns: {' '.join(first.columns)})")
        n = first.natoms
        u = mda.Universe.empty(n, trajectory=False)
        u.add_TopologyAttr("ids", first["id"] if "id" in first else np.arange(1, n + 1))
        if "type" in first:
            u.add_TopologyAttr("types", first["type"].astype(str))
        if "mass" in first:
            u.add_TopologyAttr("masses", np.array(first["mass"]))
        if "radius" in first:
            u.add_TopologyAttr("radii", np.array(first["radius"]))
        name = str(self.path) if self.path is not None else "drumgen-trajectory"
        u.load_new(name, format=_universe_reader_class(), trajectory=self)
        return u


def _is_mda_dump_reader(reader: Any) -> bool:
    try:
        from MDAnalysis.coordinates.LAMMPS import DumpReader
    except ImportError:  # pragma: no cover - MDAnalysis is a dependency
        return False
    return isinstance(reader, DumpReader)


def _integer_types(types: Any) -> np.ndarray:
    """MDAnalysis atom types (strings) as int64: the numbers themselves when all are integers,
    else 1.. in sorted order of the distinct types."""
    t = np.asarray(types)
    try:
        return t.astype(np.int64)
    except ValueError:
        _, inverse = np.unique(t, return_inverse=True)
        return inverse.astype(np.int64) + 1


_READER_CLASS: type | None = None


def _universe_reader_class() -> type:
    """The MDAnalysis reader over a Trajectory (built once: MDAnalysis registers readers by
    class creation, and importing it is slow, so this waits until it is needed)."""
    global _READER_CLASS
    if _READER_CLASS is not None:
        return _READER_CLASS
    from MDAnalysis.coordinates.base import ReaderBase

    class DrumgenTrajectoryReader(ReaderBase):
        """MDAnalysis reader over a :class:`drumgen.dumps.Trajectory` (see ``to_universe``)."""

        format = "DRUMGEN-TRAJECTORY"
        units = {"time": None, "length": None, "velocity": None, "force": None}  # noqa: RUF012

        def __init__(self, filename: str, trajectory: Trajectory, **kwargs: Any) -> None:
            kwargs.pop("n_atoms", None)
            kwargs.pop("format", None)
            kwargs["convert_units"] = False
            super().__init__(filename, **kwargs)
            self._traj = trajectory
            first = trajectory[0]
            self._ids = first.get("id")
            self.n_atoms = first.natoms
            self._pos = next((p for p in _POSITION_NAMES if p[0] in first), _POSITION_NAMES[0])
            self._has_v = all(c in first for c in _VELOCITY_NAMES[:2])
            self._has_f = all(c in first for c in _FORCE_NAMES[:2])
            # reader=self: MDAnalysis asks the reader for dt (_get_dt) instead of warning
            self.ts = self._Timestep(self.n_atoms, velocities=self._has_v, forces=self._has_f,
                                     reader=self, **self._ts_kwargs)
            self._read_frame(0)

        @property
        def n_frames(self) -> int:
            return len(self._traj)

        def _xyz(self, frame: Frame, names: Sequence[str]) -> np.ndarray:
            out = np.zeros((frame.natoms, 3), dtype=np.float32)
            for d, name in enumerate(names):
                if name in frame:
                    out[:, d] = frame[name]
            return out

        def _read_frame(self, frame: int) -> Any:
            fr = self._traj[frame]
            if self._ids is not None and not np.array_equal(fr.get("id"), self._ids):
                raise DrumgenError(
                    f"frame {frame} (step {fr.step}) has other atom ids than frame 0 "
                    "(MDAnalysis needs the same atoms in every frame)"
                )
            ts = self.ts
            ts.frame = frame
            box = fr.box
            origin = box[:, 0]
            pos = np.zeros((fr.natoms, 3), dtype=np.float64)
            for d, name in enumerate(self._pos):
                if name in fr:
                    pos[:, d] = fr[name]
            ts.positions = (pos - origin).astype(np.float32)
            lengths = box[:, 1] - box[:, 0]
            ts.dimensions = np.array([*lengths, 90.0, 90.0, 90.0])
            if self._has_v:
                ts.velocities = self._xyz(fr, _VELOCITY_NAMES)
            if self._has_f:
                ts.forces = self._xyz(fr, _FORCE_NAMES)
            ts.data["step"] = fr.step
            ts.data["box"] = np.array(box)
            ts.data["origin"] = np.array(origin)
            if fr.time is not None:
                ts.data["dump_time"] = fr.time
            else:
                ts.data.pop("dump_time", None)
            ts.data["time"] = float(fr.step) if fr.time is None else fr.time
            taken = set(self._pos)
            if self._has_v:
                taken.update(_VELOCITY_NAMES)
            if self._has_f:
                taken.update(_FORCE_NAMES)
            for name in fr.columns:
                if name not in taken:
                    ts.data[name] = np.array(fr[name])
            return ts

        def _get_dt(self) -> float:
            """Time between the first two frames in s when every frame has a time (its
            ITEM: TIME, or step × dt_s from the manifest: :func:`read`), else in timesteps;
            1.0 for a single frame."""
            traj = self._traj
            if len(traj) < 2:
                return 1.0
            times = traj.times
            if not np.isnan(times).any():
                return float(times[1] - times[0])
            return float(traj.steps[1] - traj.steps[0])

        def _read_next_timestep(self, ts: Any = None) -> Any:
            nxt = self.ts.frame + 1
            if nxt >= self.n_frames:
                raise EOFError("end of trajectory")
            return self._read_frame(nxt)

        def _reopen(self) -> None:
            self.ts.frame = -1

        def close(self) -> None:
            pass  # the Trajectory owns the file handle

    _READER_CLASS = DrumgenTrajectoryReader
    return DrumgenTrajectoryReader


# --------------------------------------------------------------------------------------------
# read
# --------------------------------------------------------------------------------------------


def read(path: str | os.PathLike[str], *, warn: bool = True,
         dt: float | None = None) -> Trajectory:
    """Scan the dump at ``path`` (plain text or gzip) and return its lazy :class:`Trajectory`.

    One pass over the file records each frame's header and byte offsets; no atom block is
    parsed. A truncated last frame (a killed run) is skipped, noted in ``traj.truncated`` and,
    with ``warn``, reported by ``warnings.warn``. Raises :class:`DumpFormatError` for anything
    else that is not the dump layout, FileNotFoundError for a missing file.

    Frame times: a frame's ``ITEM: TIME`` when it has one; else ``step * dt`` with ``dt`` (s)
    given here or, when None, the ``dt_s`` of the run manifest that lists this dump
    (:mod:`drumgen.dumps.frame_time`: drumgen's dumps carry no ``ITEM: TIME``, so that MDAnalysis
    reads them); else no time (``frame.time`` None, ``traj.times`` NaN).
    """
    import stat

    p = Path(path)
    if p.exists() and not stat.S_ISREG(p.stat().st_mode):  # a FIFO would block, a device not end
        raise DumpFormatError(p, 1, "not a regular file (a folder, FIFO, socket or device)",
                              "a dump file")
    lines = _Lines(p)
    try:
        entries, truncated, units = _scan(lines)
    finally:
        lines.close()
    if any(e.time is None for e in entries):
        if dt is None:
            from drumgen.dumps.frame_time import manifest_dt

            dt = manifest_dt(p)
        if dt is not None:
            entries = [e if e.time is not None else dataclasses.replace(e, time=e.step * dt)
                       for e in entries]
    traj = Trajectory(path=p, entries=entries, units=units, truncated=truncated)
    if warn and truncated is not None:
        warnings.warn(
            f"{p}: {truncated}; kept the {len(entries)} complete frames (a killed run?)",
            stacklevel=2,
        )
    if warn and not entries and truncated is None:
        warnings.warn(f"{p}: no frames (an empty file)", stacklevel=2)
    steps = traj.steps
    if warn and steps.size > 1 and not bool(np.all(steps[1:] > steps[:-1])):
        k = int(np.flatnonzero(steps[1:] <= steps[:-1])[0]) + 1
        warnings.warn(
            f"{p}: timesteps are not increasing (frame {k} has step {steps[k]} after "
            f"{steps[k - 1]}); frame_at_step returns the first match",
            stacklevel=2,
        )
    return traj


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def _fmt_float(v: float) -> str:
    return "%.17g" % v  # noqa: UP031 - the exact C format the dump promises


class DumpWriter:
    """Streaming writer of a LAMMPS text dump (a context manager).

    ``DumpWriter(path, columns, *, compress=None, boundary="ff ff pp", units=None)``; then
    ``write_frame(step, box, arrays, time=None)`` per frame. ``compress=None`` gzips when the
    name ends in ``.gz``. Each frame is formatted whole, written with one call and flushed, so
    a killed run leaves every complete frame readable (with gzip, a sync flush per frame; the
    reader accepts the missing end-of-stream marker). ``id``/``type``/``mol`` are written as
    integers, every other column with ``%.17g``. Atoms are written in id order. The file is
    created (truncated) when the writer opens, or appended to with ``append=True`` (a resumed
    run, after :func:`truncate_after`); for an all-or-nothing file use :func:`write`.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        columns: Sequence[str],
        *,
        compress: bool | None = None,
        boundary: str = "ff ff pp",
        units: str | None = None,
        append: bool = False,
    ) -> None:
        self.path = Path(path)
        self.columns = tuple(str(c) for c in columns)
        if not self.columns:
            raise DrumgenError("DumpWriter needs at least one column (expected e.g. id type x y z)")
        for name in self.columns:
            if not name or any(ch.isspace() for ch in name):
                raise DrumgenError(f"column name {name!r} is empty or has spaces (expected a word)")
        if len(set(self.columns)) != len(self.columns):
            raise DrumgenError(f"repeated column names in {self.columns} (expected unique names)")
        self.boundary = _check_boundary(boundary)
        self.units = units
        self.compress = self.path.name.endswith(".gz") if compress is None else bool(compress)
        self._fh: IO[bytes] | None
        mode = "ab" if append else "wb"
        if self.compress:
            self._fh = gzip.open(self.path, mode, compresslevel=6)  # noqa: SIM115 - close()
        else:
            self._fh = open(self.path, mode)  # noqa: SIM115 - closed in close()
        self._row = " ".join("%d" if c in INT_COLUMNS else "%.17g" for c in self.columns) + "\n"
        self._header_tail = "ITEM: ATOMS " + " ".join(self.columns) + "\n"
        self.frames_written = 0

    def write_frame(
        self,
        step: int,
        box: Any,
        arrays: Mapping[str, Any],
        time: float | None = None,
        *,
        boundary: str | None = None,
    ) -> None:
        """Append one frame: ``arrays`` must hold every column of the writer (extra keys are
        ignored), 1-D and of equal length; ``box`` (3, 2) in m; ``time`` in s or None."""
        if self._fh is None:
            raise DrumgenError(f"{self.path}: write_frame on a closed DumpWriter")
        missing = [c for c in self.columns if c not in arrays]
        if missing:
            raise DrumgenError(
                f"write_frame: columns {missing} missing (writer columns: {' '.join(self.columns)})"
            )
        cols = [np.asarray(arrays[c]) for c in self.columns]
        n = cols[0].shape[0] if cols[0].ndim == 1 else -1
        for c, a in zip(self.columns, cols, strict=True):
            if a.ndim != 1 or a.shape[0] != n:
                raise DrumgenError(
                    f"write_frame: column {c!r} has shape {a.shape} (expected ({max(n, 0)},), "
                    "the length of the first column)"
                )
        b = _as_box(box)
        flags = self.boundary if boundary is None else _check_boundary(boundary)
        typed = []
        for c, a in zip(self.columns, cols, strict=True):
            if c in INT_COLUMNS:
                ints = a.astype(np.int64)
                if a.dtype.kind not in "iub" and not np.array_equal(ints, a):
                    raise DrumgenError(
                        f"write_frame: column {c!r} has non-integer values (expected integers)"
                    )
                typed.append(ints)
            else:
                typed.append(a.astype(np.float64, copy=False))
        if "id" in self.columns and n > 1:
            ids = typed[self.columns.index("id")]
            if not bool(np.all(ids[1:] > ids[:-1])):
                order = np.argsort(ids, kind="stable")
                typed = [a[order] for a in typed]
        head = []
        if self.units is not None and self.frames_written == 0:
            head.append(f"ITEM: UNITS\n{self.units}\n")
        if time is not None:
            head.append(f"ITEM: TIME\n{_fmt_float(float(time))}\n")
        head.append(f"ITEM: TIMESTEP\n{int(step)}\nITEM: NUMBER OF ATOMS\n{n}\n")
        head.append(f"ITEM: BOX BOUNDS {flags}\n")
        head.extend(f"{_fmt_float(lo)} {_fmt_float(hi)}\n" for lo, hi in b.tolist())
        head.append(self._header_tail)
        if n > 0:
            table = np.empty((n, len(typed)), dtype=object)
            for j, a in enumerate(typed):
                table[:, j] = a.tolist()  # Python ints / floats: %d and %.17g format them
            head.append((self._row * n) % tuple(table.ravel().tolist()))
        self._fh.write("".join(head).encode("ascii"))
        self._fh.flush()
        self.frames_written += 1

    def close(self) -> None:
        """Close the file (idempotent)."""
        fh, self._fh = self._fh, None
        if fh is not None:
            fh.close()

    def __enter__(self) -> DumpWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write(
    path: str | os.PathLike[str],
    frames: Iterable[Frame],
    columns: Sequence[str] | None = None,
) -> None:
    """Write ``frames`` as one dump, all or nothing (a temporary file beside ``path``, renamed
    into place when every frame is written). ``columns`` defaults to the first frame's; each
    frame must have them. Gzipped when ``path`` ends in ``.gz``."""
    p = Path(path)
    it = iter(frames)
    first = next(it, None)
    if first is None and columns is None:
        raise DrumgenError(f"{p}: no frames and no columns to write (expected at least one)")
    cols = tuple(columns) if columns is not None else first.columns  # type: ignore[union-attr]
    with atomic_path(p) as tmp, DumpWriter(
        tmp, cols, compress=p.name.endswith(".gz"),
        boundary=first.boundary if first is not None else "ff ff pp",
    ) as w:
        for frame in ([first] if first is not None else []):
            w.write_frame(frame.step, frame.box, frame._data, time=frame.time,
                          boundary=frame.boundary)
        for frame in it:
            w.write_frame(frame.step, frame.box, frame._data, time=frame.time,
                          boundary=frame.boundary)


def truncate_after(path: str | os.PathLike[str], step: int) -> int:
    """Cut an uncompressed dump after its last complete frame with timestep <= ``step`` (a run
    resumed from a checkpoint at ``step`` then appends the frames after it). Returns the number
    of frames kept."""
    path = Path(path)
    with read(path, warn=False) as traj:
        entries = traj._entries or []
        keep = [e for e in entries if e.step <= step]
        cut = entries[len(keep)].header_offset if len(keep) < len(entries) else None
        if cut is None and traj.truncated is not None:
            cut = keep[-1].data_end if keep else 0
    if cut is not None:
        with open(path, "r+b") as fh:
            fh.truncate(cut)
    return len(keep)
