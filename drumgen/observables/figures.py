"""Figure observables: a snapshot coloured by speed (the paper's figs. 1, 3, 6) and traces of
grain paths over a window (figs. 2, 4).

* ``snapshot``: one frame (parameter ``step``: the dumped step to draw; default the last
  frame); ``conclude`` returns one row per grain sphere: ``atom_id``, ``grain``, ``x_m``,
  ``y_m``, ``radius_m``, ``speed_m_per_s`` (the speed of the sphere's grain's centre of mass,
  lab frame).
* ``traces``: the centres of mass of the grains over the last ``window_frames`` frames
  (default 200) in the lab frame, optionally only every ``grain_stride``-th grain (default 1);
  ``conclude`` returns ``step``, ``time_s``, ``grain`` (atom id or mol id), ``x_m``, ``y_m``.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import pandas as pd

from drumgen.observables import plots
from drumgen.observables.base import Context, FrameData, Observable

SNAPSHOT_COLUMNS = ["atom_id", "grain", "x_m", "y_m", "radius_m", "speed_m_per_s"]
TRACE_COLUMNS = ["step", "time_s", "grain", "x_m", "y_m"]


class Snapshot(Observable):
    """The snapshot table of one frame (module docstring)."""

    name = "snapshot"
    required_columns = frozenset({"vx", "vy"})
    series = False
    carry = "last"

    def prepare(self, ctx: Context) -> None:
        super().prepare(ctx)
        self._kept: FrameData | None = None

    def per_frame(self, frame: Any) -> None:
        want = self.params.get("step")
        if want is not None and int(frame.step) != int(want):
            return
        self._kept = FrameData.from_frame(frame, self._require_ctx())

    def conclude(self) -> pd.DataFrame:
        fd = self._kept
        if fd is None:
            self.result = pd.DataFrame(columns=SNAPSHOT_COLUMNS)
            return self.result
        speed = fd.speed()[fd.grain]
        self.result = pd.DataFrame({
            "atom_id": fd.atom_id, "grain": fd.grain_key[fd.grain], "x_m": fd.x, "y_m": fd.y,
            "radius_m": fd.radius, "speed_m_per_s": speed,
        })
        return self.result

    def summary(self) -> dict[str, Any]:
        fd = self._kept
        return {} if fd is None else {"step": fd.step, "time_s": fd.time_s}

    def plot(self, out_dir: str, *, stem: str | None = None) -> list[str]:
        df = self.result if self.result is not None else self.conclude()
        if df.empty or self._kept is None:
            return []
        ctx = self._require_ctx()
        path = plots.out_path(out_dir, stem or "snapshot")
        plots.plot_snapshot(df, ctx.drum_radius_m, path,
                            title=f"step {self._kept.step}, t = {self._kept.time_s:.4g} s")
        return [path]


class Traces(Observable):
    """Grain paths over the last frames (module docstring)."""

    name = "traces"
    required_columns = frozenset()
    series = False
    carry = "last"

    def prepare(self, ctx: Context) -> None:
        super().prepare(ctx)
        self._window: deque[pd.DataFrame] = deque(maxlen=int(self.params.get("window_frames",
                                                                             200)))

    def _frame(self, fd: FrameData) -> None:
        stride = int(self.params.get("grain_stride", 1))
        sel = np.arange(0, fd.ngrains, stride)
        self._window.append(pd.DataFrame({
            "step": fd.step, "time_s": fd.time_s, "grain": fd.grain_key[sel],
            "x_m": fd.gx[sel], "y_m": fd.gy[sel],
        }))

    def conclude(self) -> pd.DataFrame:
        self._rows = []
        self.result = (pd.concat(list(self._window), ignore_index=True) if self._window
                       else pd.DataFrame(columns=TRACE_COLUMNS))
        return self.result

    def summary(self) -> dict[str, Any]:
        df = self.result
        if df is None or df.empty:
            return {"frames": 0}
        return {"frames": int(df["step"].nunique()), "step_start": int(df["step"].min()),
                "step_end": int(df["step"].max())}

    def plot(self, out_dir: str, *, stem: str | None = None) -> list[str]:
        df = self.result if self.result is not None else self.conclude()
        if df.empty:
            return []
        ctx = self._require_ctx()
        path = plots.out_path(out_dir, stem or "traces")
        plots.plot_traces(df, ctx.drum_radius_m, path)
        return [path]
