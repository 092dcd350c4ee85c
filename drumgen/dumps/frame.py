"""One frame of a dump: the step, time, box and per-atom columns (float64; ``id``, ``type`` and
``mol`` int64), read-only.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from drumgen.core.errors import DrumgenError

#: Columns stored as int64 (read) and written with ``%d``; every other column is float64.
INT_COLUMNS: frozenset[str] = frozenset({"id", "type", "mol"})

#: Position / velocity / force column triples that become MDAnalysis positions etc.
_POSITION_NAMES = (("x", "y", "z"), ("xu", "yu", "zu"))
_VELOCITY_NAMES = ("vx", "vy", "vz")
_FORCE_NAMES = ("fx", "fy", "fz")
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
