"""Convection cells: the mean velocity field on a grid, its stream function and the number of
cells per time window.

1. Grid: square cells of side ``spacing`` (m, default 2 d̄) covering the drum's square
   [−R_drum, R_drum]². Each frame adds its grains' centre-of-mass velocities (lab frame; with
   ``frame = "drum"`` the drum's rigid rotation Ω ẑ × r is subtracted first) to the cell
   holding the grain's centre of mass.
2. Windows of ``window_frames`` consecutive frames (default: the frames split into 5
   windows); the paper finds the cells unstable, so windows must be shorter than a cell's
   lifetime. In each window the mean velocity of a cell is the mean over its samples; cells
   with fewer samples than ``min_occupancy_fraction`` (default 0.25) × the 90th percentile of
   the occupied cells' counts are outside the flow (the mask).
3. Stream function ψ (m²/s), u = ∂ψ/∂y, v = −∂ψ/∂x, by least squares on the grid: for every
   pair of neighbouring cells (one at least inside the mask) the difference of ψ must equal the
   flux between them (ψ_E − ψ_W = −h v̄, ψ_N − ψ_S = h ū, with the mean of both cells'
   velocities, or the inside cell's at the edge), with ψ = 0 outside the mask (the mean flow
   has no flux through the drum wall or the free surface). This is the Poisson problem
   ∇²ψ = −ω_z of the field's divergence-free part.
4. Cells: local extrema of ψ inside the mask over a (2k+1)×(2k+1) neighbourhood
   (``neighbourhood`` k = 2 cells) with |ψ| ≥ ``threshold_fraction`` (0.2) × max|ψ| of the
   window, and |ψ| above a round-off floor of 1e-9 |Ω| R_drum² (the stream function of the
   drum's rigid rotation is of order |Ω| R_drum²; without the floor a field at rest counts
   its round-off). A maximum of ψ is a counter-clockwise cell, a minimum a clockwise one
   (ψ = −Ω r²/2 + c is a counter-clockwise rigid rotation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.ndimage import maximum_filter
from scipy.sparse.linalg import spsolve

from drumgen.observables import plots
from drumgen.observables.base import Context, DrumgenError, FrameData, Observable

#: Round-off floor of |ψ| for a cell, in units of |Ω| R_drum² (module docstring, step 4).
PSI_FLOOR = 1e-9


@dataclass(frozen=True)
class Grid:
    """A square grid over [−half, half]²: ``n`` cells per side of side ``h`` (m)."""

    half: float
    h: float
    n: int

    @classmethod
    def over_drum(cls, drum_radius: float, spacing: float) -> Grid:
        if not spacing > 0:
            raise DrumgenError(f"convection: spacing = {spacing} (allowed: > 0 m)")
        n = max(1, math.ceil(2.0 * drum_radius / spacing))
        return cls(half=0.5 * n * spacing, h=spacing, n=n)

    def centres(self) -> np.ndarray:
        return -self.half + (np.arange(self.n) + 0.5) * self.h

    def index(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row = y index, column = x index, inside) of points."""
        col = np.floor((x + self.half) / self.h).astype(np.int64)
        row = np.floor((y + self.half) / self.h).astype(np.int64)
        ok = (col >= 0) & (col < self.n) & (row >= 0) & (row < self.n)
        return row, col, ok


def accumulate(
    grid: Grid, x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray
) -> np.ndarray:
    """Sums (3, n, n): Σu, Σv and the sample count per cell (row = y, column = x)."""
    row, col, ok = grid.index(x, y)
    flat = row[ok] * grid.n + col[ok]
    size = grid.n * grid.n
    out = np.empty((3, grid.n, grid.n))
    out[0] = np.bincount(flat, weights=u[ok], minlength=size).reshape(grid.n, grid.n)
    out[1] = np.bincount(flat, weights=v[ok], minlength=size).reshape(grid.n, grid.n)
    out[2] = np.bincount(flat, minlength=size).reshape(grid.n, grid.n)
    return out


def mean_field(
    sums: np.ndarray, min_occupancy_fraction: float = 0.25
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ū, v̄, mask) from accumulated sums; NaN outside the mask."""
    count = sums[2]
    occupied = count[count > 0]
    if occupied.size == 0:
        nan = np.full(count.shape, np.nan)
        return nan, nan.copy(), np.zeros(count.shape, dtype=bool)
    floor = min_occupancy_fraction * float(np.percentile(occupied, 90))
    mask = (count > 0) & (count >= floor)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(mask, sums[0] / count, np.nan)
        v = np.where(mask, sums[1] / count, np.nan)
    return u, v, mask


def stream_function(u: np.ndarray, v: np.ndarray, mask: np.ndarray, h: float) -> np.ndarray:
    """ψ (m²/s) by least squares (module docstring, step 3); NaN outside ``mask``.

    Equations: between two masked neighbours ψ_E − ψ_W = −h (v_W + v_E)/2 and
    ψ_N − ψ_S = h (u_S + u_N)/2; from a masked cell to a neighbour outside the mask or the grid
    (ψ = 0 there) the same with the masked cell's velocity. Solved through the normal
    equations (a Dirichlet Laplacian, symmetric positive definite)."""
    ny, nx = mask.shape
    n_unknown = int(mask.sum())
    psi = np.full(mask.shape, np.nan)
    if n_unknown == 0:
        return psi
    index = -np.ones((ny + 2, nx + 2), dtype=np.int64)  # padded: the border is outside
    index[1:-1, 1:-1][mask] = np.arange(n_unknown)
    uu = np.zeros((ny + 2, nx + 2))
    vv = np.zeros((ny + 2, nx + 2))
    uu[1:-1, 1:-1][mask] = u[mask]
    vv[1:-1, 1:-1][mask] = v[mask]
    inside = index >= 0
    eq_rows: list[np.ndarray] = []
    eq_cols: list[np.ndarray] = []
    eq_vals: list[np.ndarray] = []
    rhs: list[np.ndarray] = []
    n_eq = 0
    # pairs (a, b) with b = a + (0, 1) (east) or a + (1, 0) (north), at least one inside
    for dr, dc, field, sign in ((0, 1, vv, -1.0), (1, 0, uu, 1.0)):
        a_in = inside[: ny + 2 - dr, : nx + 2 - dc]
        b_in = inside[dr:, dc:]
        pair = a_in | b_in
        ia = index[: ny + 2 - dr, : nx + 2 - dc][pair]
        ib = index[dr:, dc:][pair]
        fa = field[: ny + 2 - dr, : nx + 2 - dc][pair]
        fb = field[dr:, dc:][pair]
        both = a_in[pair] & b_in[pair]
        vel = np.where(both, 0.5 * (fa + fb), fa + fb)  # outside cells hold 0
        k = np.arange(n_eq, n_eq + ia.size)
        n_eq += ia.size
        for idx, coef in ((ib, 1.0), (ia, -1.0)):
            ok = idx >= 0
            eq_rows.append(k[ok])
            eq_cols.append(idx[ok])
            eq_vals.append(np.full(int(ok.sum()), coef))
        rhs.append(sign * h * vel)
    a_mat = sp.csr_matrix(
        (np.concatenate(eq_vals), (np.concatenate(eq_rows), np.concatenate(eq_cols))),
        shape=(n_eq, n_unknown),
    )
    b_vec = np.concatenate(rhs)
    normal = (a_mat.T @ a_mat).tocsc()
    psi[mask] = spsolve(normal, a_mat.T @ b_vec)
    return psi


def count_cells(
    psi: np.ndarray,
    mask: np.ndarray,
    *,
    threshold_fraction: float = 0.2,
    neighbourhood: int = 2,
    floor: float = 0.0,
) -> tuple[int, int, list[tuple[int, int, int]]]:
    """(counter-clockwise cells, clockwise cells, [(row, col, ±1)]) by the extremum rule of
    the module docstring; extrema with |ψ| ≤ ``floor`` (m²/s) are not cells."""
    if not mask.any():
        return 0, 0, []
    filled = np.where(mask, psi, 0.0)
    peak = float(np.max(np.abs(filled)))
    if peak == 0:
        return 0, 0, []
    size = 2 * neighbourhood + 1
    thr = max(threshold_fraction * peak, floor * (1.0 + 1e-12))
    found: list[tuple[int, int, int]] = []
    for sign in (1, -1):
        f = sign * filled
        local = (f == maximum_filter(f, size=size, mode="constant", cval=-np.inf)) & mask
        local &= f >= thr
        found += [(int(r), int(c), sign) for r, c in zip(*np.nonzero(local), strict=True)]
    n_ccw = sum(1 for *_, s in found if s > 0)
    return n_ccw, len(found) - n_ccw, found


class Convection(Observable):
    """Cells per window (module docstring). ``conclude`` returns one row per window:
    ``window``, ``step_start``, ``step_end``, ``time_start_s``, ``time_end_s``, ``n_frames``,
    ``n_cells``, ``n_ccw_cells``, ``n_cw_cells``, ``psi_max_m2_per_s``. The last window's field
    is kept in :attr:`fields` for the plot."""

    name = "convection"
    required_columns = frozenset({"vx", "vy"})
    series = False
    carry = "windows"  # a window's grid sums are too large to keep per frame

    def prepare(self, ctx: Context) -> None:
        super().prepare(ctx)
        self.grid: Grid | None = None
        self.fields: dict[str, Any] = {}

    def _frame(self, fd: FrameData) -> tuple[int, float, np.ndarray]:
        ctx = self._require_ctx()
        if fd.gvx is None or fd.gvy is None:
            raise DrumgenError(f"convection: frame at step {fd.step} has no vx/vy columns")
        if self.grid is None:
            spacing = self.params.get("spacing") or 2.0 * fd.mean_grain_diameter()
            self.grid = Grid.over_drum(ctx.drum_radius_m, float(spacing))
        u, v = fd.gvx, fd.gvy
        frame = self.params.get("frame", "lab")
        if frame == "drum":
            om = ctx.omega_rad_per_s
            u, v = u + om * fd.gy, v - om * fd.gx
        elif frame != "lab":
            raise DrumgenError(f"convection: frame = {frame!r} (allowed: lab, drum)")
        return fd.step, fd.time_s, accumulate(self.grid, fd.gx, fd.gy, u, v)

    def windows(self) -> list[slice]:
        n = len(self._rows)
        w = self.params.get("window_frames")
        w = max(1, math.ceil(n / 5)) if w is None else int(w)
        if w < 1:
            raise DrumgenError(f"convection: window_frames = {w} (allowed: >= 1)")
        return [slice(k, min(k + w, n)) for k in range(0, n, w)]

    def conclude(self) -> pd.DataFrame:
        cols = ["window", "step_start", "step_end", "time_start_s", "time_end_s", "n_frames",
                "n_cells", "n_ccw_cells", "n_cw_cells", "psi_max_m2_per_s"]
        out = []
        occ = float(self.params.get("min_occupancy_fraction", 0.25))
        thr = float(self.params.get("threshold_fraction", 0.2))
        k = int(self.params.get("neighbourhood", 2))
        ctx = self._require_ctx()
        floor = PSI_FLOOR * abs(ctx.omega_rad_per_s) * ctx.drum_radius_m**2
        for w, sl in enumerate(self.windows()):
            chunk = self._rows[sl]
            sums = np.sum([c[2] for c in chunk], axis=0)
            u, v, mask = mean_field(sums, occ)
            assert self.grid is not None
            psi = stream_function(u, v, mask, self.grid.h)
            n_ccw, n_cw, where = count_cells(psi, mask, threshold_fraction=thr, neighbourhood=k,
                                             floor=floor)
            out.append({
                "window": w, "step_start": chunk[0][0], "step_end": chunk[-1][0],
                "time_start_s": chunk[0][1], "time_end_s": chunk[-1][1], "n_frames": len(chunk),
                "n_cells": n_ccw + n_cw, "n_ccw_cells": n_ccw, "n_cw_cells": n_cw,
                "psi_max_m2_per_s": float(np.nanmax(np.abs(psi))) if mask.any() else math.nan,
            })
            self.fields = {"u": u, "v": v, "psi": psi, "mask": mask, "cells": where,
                           "window": w}
        self.result = pd.DataFrame(out, columns=cols)
        return self.result

    def prepend_windows(self, tables: list[pd.DataFrame]) -> None:
        """Put the windows of earlier segments (their ``convection.csv`` rows) before this
        pass's, renumbered (after :meth:`conclude`)."""
        parts = [t for t in (*tables, self.result) if t is not None and len(t)]
        if parts:
            df = pd.concat(parts, ignore_index=True)
            df["window"] = np.arange(len(df))
            self.result = df

    def summary(self) -> dict[str, Any]:
        df = self.result
        if df is None or df.empty:
            return {"windows": 0}
        return {
            "windows": len(df),
            "window_frames": int(df["n_frames"].iloc[0]),
            "n_cells_mean": float(df["n_cells"].mean()),
            "n_cells_median": float(df["n_cells"].median()),
            "n_cells_per_window": [int(x) for x in df["n_cells"]],
            "grid_spacing_m": None if self.grid is None else self.grid.h,
        }

    def plot(self, out_dir: str, *, stem: str | None = None) -> list[str]:
        if not self.fields or self.grid is None:
            return []
        ctx = self._require_ctx()
        path = plots.out_path(out_dir, stem or "convection")
        plots.plot_stream(self.grid.centres(), self.fields, ctx.drum_radius_m, path)
        return [path]
