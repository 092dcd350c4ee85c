"""The MDAnalysis bridge: a reader class that lets an MDAnalysis ``Universe`` read a
:class:`drumgen.dumps.Trajectory` lazily (``Trajectory.to_universe``), and the helpers that
turn a Universe's frames back into drumgen frames (``Trajectory.from_universe``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.dumps.frame import _FORCE_NAMES, _POSITION_NAMES, _VELOCITY_NAMES, Frame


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

        def __init__(self, filename: str, trajectory: Sequence[Frame], **kwargs: Any) -> None:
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
