"""The free surface: its grains, their mean speed v̄(t), its profile and S-shape, and the
space-time field of speed along it (the paper's fig. 7).

Method (column tops in the frame tilted by Θ; works for flat and S-shaped surfaces as long as
the surface is a single-valued height over the tilted axis, i.e. does not overhang):

1. Tilt: with σ = sign(Ω) (+1 for Ω = 0) and Θ the centre-of-mass inclination of the frame
   (:mod:`drumgen.observables.theta`), take the uphill tangent t = (σ cos Θ, sin Θ) and the
   upward normal n = (−σ sin Θ, cos Θ). Every grain sphere i gets s_i = r_i·t (m, along the
   surface, positive uphill, 0 at the foot of the normal through the drum centre) and
   h_i = r_i·n (m, height above the drum centre across the surface). The construction is
   mirror-symmetric, so both senses of rotation give the same numbers for mirrored beds.
2. Only spheres in the bed count: a sphere must have a sphere of another grain within
   r_i + r_j + ``gap`` (default 0.5 R̄; saltating grains above the surface are ignored).
3. Columns of width ``column_width`` (default d̄, the mean grain diameter) along s; in each,
   the top edge E = max(h_i + r_i) of its spheres. Columns whose top sphere reaches within
   ``wall_margin`` (default d̄) of the drum wall (|r_i| + r_i > R_drum − margin) are the ends
   of the surface where it meets the wall, and are dropped; so are such spheres in the kept
   columns.
4. Surface spheres: those with h_i + r_i ≥ E − ``depth`` (default 0.5 d̄: the top layer);
   surface grains are the grains they belong to (a clump counts once).

Profile: the points (s_top, E) of the kept columns (s of each column's top sphere). A linear
least-squares fit gives the surface angle Θ + atan(slope). A cubic fit
h(s) = c0 + c1 s + c2 s² + c3 s³ gives the S-shape measure ``s_shape = −c3 R_drum²``
(dimensionless: the cubic term's height at s = R_drum over R_drum); positive when the profile
is steepest in its middle and flatter at both ends (the cascading S: a rounded shoulder at the
top, a toe at the bottom), ≈ 0 for a flat surface, negative for a profile steepest at its ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from drumgen.observables import plots
from drumgen.observables.base import Context, FrameData, Observable
from drumgen.observables.theta import MIN_COM_FRACTION, frame_theta_rad


@dataclass(frozen=True)
class SurfaceParams:
    """Lengths of the column-top method (m); ``None`` = the default in units of d̄ / R̄."""

    column_width: float | None = None
    depth: float | None = None
    gap: float | None = None
    wall_margin: float | None = None
    min_com_fraction: float = MIN_COM_FRACTION

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> SurfaceParams:
        keys = ("column_width", "depth", "gap", "wall_margin", "min_com_fraction")
        return cls(**{k: params[k] for k in keys if k in params})


@dataclass(frozen=True)
class Surface:
    """The free surface of one frame. ``theta_rad`` the tilt used; ``s``, ``h`` (m) of every
    grain sphere; ``atoms`` indices of surface spheres; ``grains`` indices of surface grains;
    ``col_s``, ``col_top`` (m) the profile points; ``grain_s`` (m) s of every grain's centre
    of mass."""

    theta_rad: float
    sense: float
    s: np.ndarray
    h: np.ndarray
    atoms: np.ndarray
    grains: np.ndarray
    col_s: np.ndarray
    col_top: np.ndarray
    grain_s: np.ndarray

    @property
    def empty(self) -> bool:
        return self.grains.size == 0


def tilt_axes(theta: float, sense: float) -> tuple[np.ndarray, np.ndarray]:
    """Uphill tangent t = (σ cos Θ, sin Θ) and upward normal n = (−σ sin Θ, cos Θ)."""
    t = np.array([sense * math.cos(theta), math.sin(theta)])
    n = np.array([-sense * math.sin(theta), math.cos(theta)])
    return t, n


def in_bed(fd: FrameData, gap: float) -> np.ndarray:
    """Spheres that have a sphere of another grain within r_i + r_j + gap (bool, per atom)."""
    n = fd.natoms
    ok = np.zeros(n, dtype=bool)
    if n < 2:
        return ok
    pts = np.column_stack([fd.x, fd.y])
    tree = cKDTree(pts)
    pairs = tree.query_pairs(2.0 * float(fd.radius.max()) + gap, output_type="ndarray")
    if pairs.size == 0:
        return ok
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(fd.x[i] - fd.x[j], fd.y[i] - fd.y[j])
    near = (d < fd.radius[i] + fd.radius[j] + gap) & (fd.grain[i] != fd.grain[j])
    ok[i[near]] = True
    ok[j[near]] = True
    return ok


def find_surface(
    fd: FrameData, ctx: Context, params: SurfaceParams | None = None, theta: float | None = None
) -> Surface | None:
    """The free surface of ``fd`` by the column-top method (module docstring). ``theta``
    (rad) overrides the tilt; by default the frame's centre-of-mass Θ. ``None`` when Θ is
    undefined (NaN) or the frame has no grains."""
    p = params or SurfaceParams()
    if fd.natoms == 0:
        return None
    if theta is None:
        theta = frame_theta_rad(
            fd, ctx.omega_rad_per_s, ctx.drum_radius_m, min_com_fraction=p.min_com_fraction
        )
    if not math.isfinite(theta):
        return None
    key = ("surface", p, float(theta), ctx.omega_rad_per_s, ctx.drum_radius_m)
    if key not in fd.cache:
        fd.cache[key] = _find_surface(fd, ctx, p, float(theta))
    return fd.cache[key]


def _find_surface(fd: FrameData, ctx: Context, p: SurfaceParams, theta: float) -> Surface:
    d_bar = fd.mean_grain_diameter()
    r_bar = float(np.mean(fd.radius))
    width = p.column_width if p.column_width is not None else d_bar
    depth = p.depth if p.depth is not None else 0.5 * d_bar
    gap = p.gap if p.gap is not None else 0.5 * r_bar
    margin = p.wall_margin if p.wall_margin is not None else d_bar
    sense = ctx.sense
    t, n = tilt_axes(theta, sense)
    s = fd.x * t[0] + fd.y * t[1]
    h = fd.x * n[0] + fd.y * n[1]
    top_edge = h + fd.radius
    eligible = in_bed(fd, gap)
    big_r = ctx.drum_radius_m
    col = np.floor((s + big_r) / width).astype(np.int64)
    idx = np.flatnonzero(eligible)
    empty_i = np.zeros(0, dtype=np.int64)
    grain_s = fd.gx * t[0] + fd.gy * t[1]
    if idx.size == 0:
        e = np.zeros(0)
        return Surface(theta, sense, s, h, empty_i, empty_i, e, e, grain_s)
    # top sphere of every column: sort by (column, top edge) and take the last of each column
    order = idx[np.lexsort((top_edge[idx], col[idx]))]
    cols = col[order]
    last = np.flatnonzero(np.r_[cols[1:] != cols[:-1], True])
    top_atoms = order[last]
    top_cols = cols[last]
    reach = np.hypot(fd.x[top_atoms], fd.y[top_atoms]) + fd.radius[top_atoms]
    keep = reach <= big_r - margin
    top_atoms, top_cols = top_atoms[keep], top_cols[keep]
    col_top = top_edge[top_atoms]
    top_of_col = dict(zip(top_cols.tolist(), col_top.tolist(), strict=True))
    # surface spheres: eligible, in a kept column, within `depth` of its top edge
    e_col = np.array([top_of_col.get(c, math.inf) for c in col[idx].tolist()])
    sel = idx[top_edge[idx] >= e_col - depth]
    sel = sel[np.hypot(fd.x[sel], fd.y[sel]) + fd.radius[sel] <= big_r - margin]
    grains = np.unique(fd.grain[sel])
    return Surface(
        theta_rad=theta,
        sense=sense,
        s=s,
        h=h,
        atoms=sel,
        grains=grains,
        col_s=s[top_atoms],
        col_top=col_top,
        grain_s=grain_s,
    )


@dataclass(frozen=True)
class ProfileFit:
    """Fits of the profile points: ``angle_rad`` (Θ + atan(linear slope)), ``coeffs`` of the
    cubic c0..c3 (m, 1, 1/m, 1/m²), ``s_shape`` = −c3 R_drum², ``rms_m`` residual of the cubic,
    ``n_points``."""

    angle_rad: float
    coeffs: tuple[float, float, float, float]
    s_shape: float
    rms_m: float
    n_points: int


def fit_profile(surface: Surface | None, drum_radius: float) -> ProfileFit:
    """Linear and cubic least-squares fits of the profile (module docstring); NaN with fewer
    than 4 profile points."""
    nan4 = (math.nan,) * 4
    if surface is None or surface.col_s.size < 4:
        n = 0 if surface is None else int(surface.col_s.size)
        return ProfileFit(math.nan, nan4, math.nan, math.nan, n)
    s, e = surface.col_s, surface.col_top
    slope = float(np.polyfit(s, e, 1)[0])
    c3, c2, c1, c0 = (float(c) for c in np.polyfit(s, e, 3))
    resid = e - np.polyval([c3, c2, c1, c0], s)
    return ProfileFit(
        angle_rad=surface.theta_rad + math.atan(slope),
        coeffs=(c0, c1, c2, c3),
        s_shape=-c3 * drum_radius**2,
        rms_m=float(np.sqrt(np.mean(resid**2))),
        n_points=int(s.size),
    )


class SurfaceSpeed(Observable):
    """v̄(t): mean centre-of-mass speed of the surface grains (lab frame). Columns
    ``surface_speed_m_per_s``, ``n_surface_grains``."""

    name = "surface_speed"
    required_columns = frozenset({"vx", "vy"})
    series = True

    def _frame(self, fd: FrameData) -> dict[str, Any]:
        ctx = self._require_ctx()
        surf = find_surface(fd, ctx, SurfaceParams.from_params(self.params))
        if surf is None or surf.empty:
            v, n = math.nan, 0
        else:
            v, n = float(np.mean(fd.speed()[surf.grains])), int(surf.grains.size)
        return {"step": fd.step, "time_s": fd.time_s, "surface_speed_m_per_s": v,
                "n_surface_grains": n}


class SurfaceProfile(Observable):
    """The surface's shape per frame: ``surface_angle_deg`` (Θ + atan of the linear slope in
    the tilted frame), ``surface_s_shape`` (−c3 R_drum², dimensionless), ``surface_rms_m``
    (cubic-fit residual), ``surface_length_m`` (extent of the profile along s). The last
    frame's profile points are kept in :attr:`last_profile` (columns ``s_m``, ``top_m``)."""

    name = "surface_profile"
    required_columns = frozenset()
    series = True

    def prepare(self, ctx: Context) -> None:
        super().prepare(ctx)
        self.last_profile = pd.DataFrame(columns=["s_m", "top_m"])

    def _frame(self, fd: FrameData) -> dict[str, Any]:
        ctx = self._require_ctx()
        surf = find_surface(fd, ctx, SurfaceParams.from_params(self.params))
        fit = fit_profile(surf, ctx.drum_radius_m)
        length = math.nan
        if surf is not None and surf.col_s.size:
            length = float(surf.col_s.max() - surf.col_s.min())
            self.last_profile = pd.DataFrame({"s_m": surf.col_s, "top_m": surf.col_top})
        return {
            "step": fd.step,
            "time_s": fd.time_s,
            "surface_angle_deg": math.degrees(fit.angle_rad),
            "surface_s_shape": fit.s_shape,
            "surface_rms_m": fit.rms_m,
            "surface_length_m": length,
        }


class SpaceTime(Observable):
    """Speed along the surface against time (fig. 7): surface grains binned by s (bins of
    ``bin_width`` m, default d̄, edges from −R_drum), mean speed per bin and frame.
    ``conclude`` returns a long table ``step, time_s, s_m, speed_m_per_s`` (bin centre;
    bins without surface grains omitted); :meth:`matrix` gives (times, s centres, speeds)."""

    name = "spacetime"
    required_columns = frozenset({"vx", "vy"})
    series = False

    def prepare(self, ctx: Context) -> None:
        super().prepare(ctx)
        self._width: float | None = self.params.get("bin_width")

    def _frame(self, fd: FrameData) -> pd.DataFrame:
        ctx = self._require_ctx()
        surf = find_surface(fd, ctx, SurfaceParams.from_params(self.params))
        cols = ["step", "time_s", "s_m", "speed_m_per_s"]
        if surf is None or surf.empty:
            return pd.DataFrame(columns=cols)
        if self._width is None:
            self._width = fd.mean_grain_diameter()
        w = float(self._width)
        big_r = ctx.drum_radius_m
        sg = surf.grain_s[surf.grains]
        vg = fd.speed()[surf.grains]
        b = np.floor((sg + big_r) / w).astype(np.int64)
        ub, inv = np.unique(b, return_inverse=True)
        mean_v = np.bincount(inv, weights=vg) / np.bincount(inv)
        return pd.DataFrame({
            "step": fd.step,
            "time_s": fd.time_s,
            "s_m": -big_r + (ub + 0.5) * w,
            "speed_m_per_s": mean_v,
        })

    def conclude(self) -> pd.DataFrame:
        cols = ["step", "time_s", "s_m", "speed_m_per_s"]
        parts = [r for r in self._rows if len(r)]
        self.result = (
            pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)
        )
        return self.result

    def rows_table(self) -> pd.DataFrame:
        """The long table of the frames so far (frames without surface bins leave no row)."""
        cols = ["step", "time_s", "s_m", "speed_m_per_s"]
        parts = [r for r in self._rows if len(r)]
        return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)

    def rows_from_table(self, table: pd.DataFrame) -> list[Any]:
        return [g.reset_index(drop=True) for _, g in table.groupby("step", sort=True)]

    def matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(time_s (T,), s_m (S,), speed (T, S) with NaN for empty bins) from the result."""
        df = self.result if self.result is not None else self.conclude()
        if df.empty:
            return np.zeros(0), np.zeros(0), np.zeros((0, 0))
        table = df.pivot_table(index="time_s", columns="s_m", values="speed_m_per_s")
        return (table.index.to_numpy(float), table.columns.to_numpy(float),
                table.to_numpy(float))

    def plot(self, out_dir: str, *, stem: str | None = None) -> list[str]:
        t, s, v = self.matrix()
        if v.size == 0:
            return []
        path = plots.out_path(out_dir, stem or "spacetime")
        plots.plot_spacetime(t, s, v, path)
        return [path]
