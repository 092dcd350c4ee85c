"""A dump file as a lazy sequence of frames (:class:`Trajectory`) and :func:`read`, the reader's
entry point.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import warnings
import zlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.dumps.errors import DumpFormatError
from drumgen.dumps.frame import Frame, _readonly
from drumgen.dumps.frame_time import manifest_dt
from drumgen.dumps.mdanalysis import _integer_types, _is_mda_dump_reader, _universe_reader_class
from drumgen.dumps.parse import _frame_from_block, _parse_block
from drumgen.dumps.scanner import _Entry, _line_at, _Lines, _open, _scan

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
