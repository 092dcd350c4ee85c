"""Writing dumps: :class:`DumpWriter` (one flush per frame, ``%.17g`` so float64 survives a
round trip bitwise) and :func:`write`.
"""

from __future__ import annotations

import gzip
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from drumgen.core.atomic import atomic_path
from drumgen.core.errors import DrumgenError
from drumgen.dumps.frame import INT_COLUMNS, Frame, _as_box, _check_boundary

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
    run, after :func:`drumgen.dumps.truncate.truncate_from`); for an all-or-nothing file use
    :func:`write`.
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
