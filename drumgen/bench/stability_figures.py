"""The named figures of the stability suite (:mod:`drumgen.bench.stability`), as pure functions
of a run's frames (SI units).

Frames come from :func:`load_series`: per column an array (n_frames, n_atoms) in atom-id order,
plus ``step`` and ``time`` (n_frames,). Every function here is engine-independent: the same
numbers are computed from the reference's, LAMMPS's and LIGGGHTS's dumps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drumgen import dumps

EPS = float(np.finfo(float).eps)

COLUMNS = ("id", "type", "radius", "mass", "x", "y", "vx", "vy", "omegaz")


@dataclass(frozen=True)
class Series:
    """Stacked frames: ``cols[name]`` (n_frames, n_atoms); ``step``, ``time`` (n_frames,)."""

    step: np.ndarray
    time: np.ndarray
    cols: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.cols[name]

    @property
    def n_frames(self) -> int:
        return int(self.step.size)


def load_series(path: Path, dt: float) -> Series:
    """All frames of the dump at ``path`` (equal atom counts required); ``time`` from the dump's
    ``ITEM: TIME`` or step × ``dt``."""
    with dumps.read(path, warn=False) as traj:
        steps = np.array(traj.steps, dtype=np.int64)
        times = np.array(traj.times, dtype=float)
        frames = [traj[k] for k in range(len(traj))]
    if not frames:
        return Series(steps, times, {})
    names = [c for c in COLUMNS if c in frames[0].columns]
    cols = {c: np.vstack([np.asarray(f[c]) for f in frames]) for c in names}
    times = np.where(np.isfinite(times), times, steps * dt)
    return Series(steps, times, cols)


# --------------------------------------------------------------------------------------
# Energies
# --------------------------------------------------------------------------------------


def kinetic(s: Series, inertia_factor: float, mask: np.ndarray | None = None) -> np.ndarray:
    """Kinetic energy (J) per frame, translation + rotation (I = k m R²), of atoms ``mask``."""
    m = s["mass"]
    e = 0.5 * m * (s["vx"] ** 2 + s["vy"] ** 2)
    if "omegaz" in s.cols:
        e = e + 0.5 * inertia_factor * m * s["radius"] ** 2 * s["omegaz"] ** 2
    if mask is not None:
        e = e[:, mask]
    return e.sum(axis=1)


def pair_overlap(s: Series, i: int, j: int) -> np.ndarray:
    """Overlap R_i + R_j − d (m) of atoms at indices i, j, per frame."""
    d = np.hypot(s["x"][:, i] - s["x"][:, j], s["y"][:, i] - s["y"][:, j])
    return s["radius"][:, i] + s["radius"][:, j] - d


def hertz_energy(youngs: float, xi: np.ndarray) -> np.ndarray:
    """Elastic energy 2/5 Y ξ^{5/2} (J) of Hertz contacts (0 where ξ ≤ 0)."""
    return 0.4 * youngs * np.maximum(xi, 0.0) ** 2.5


# --------------------------------------------------------------------------------------
# Case figures
# --------------------------------------------------------------------------------------


def block_maxima(values: np.ndarray, blocks: int) -> np.ndarray:
    """Maxima of ``values`` over ``blocks`` consecutive blocks of equal length (the tail that
    does not fill a block is dropped)."""
    n = values.size // blocks
    if n == 0:
        return values.copy()
    return values[: n * blocks].reshape(blocks, n).max(axis=1)


def rises(maxima: np.ndarray, floor: float) -> int:
    """Number of blocks whose maximum exceeds the previous block's, not counting blocks at or
    below ``floor`` (round-off)."""
    up = (maxima[1:] > maxima[:-1]) & (maxima[1:] > floor)
    return int(up.sum())


def largest_rise(maxima: np.ndarray, floor: float) -> float:
    """Largest ratio of a block maximum to the previous one, over blocks above ``floor``
    (round-off); 0 when every block is at round-off. ≤ 1: no rise (the counterpart of
    :func:`rises` as one number)."""
    prev, cur = maxima[:-1], maxima[1:]
    keep = cur > floor
    if not keep.any():
        return 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(prev[keep] > 0, cur[keep] / prev[keep], np.inf)
    return float(np.max(r))


def roundoff_ke(mass: np.ndarray, drum_radius: float, omega_max: float) -> float:
    """Kinetic energy (J) of round-off: every grain moving at the speed ``ulp(R_drum) ω_max``
    that one unit in the last place of a position gives at the fastest contact frequency
    ``omega_max`` (rad/s), times 10 for the few ulps a sum of contact forces rounds to
    (measured: the bed of 30 discs of 0.25 mm of case 6 freezes at 9.4e-33 J; this gives
    1.1e-30 J there)."""
    v = 10.0 * float(np.spacing(drum_radius)) * omega_max
    return float(0.5 * np.sum(mass) * v * v)


def pocket_reach(radius: np.ndarray, drum_radius: float, wall_radius: float,
                 count: int) -> np.ndarray:
    """Largest distance (m) from the axis of a grain of ``radius`` resting in a pocket of a
    rough wall: ``count`` wall spheres of ``wall_radius`` evenly on the circle R_ring =
    R_drum + r_w; the grain touches two neighbours, angle α = 2π/count apart:
    D = R_ring cos(α/2) − sqrt((R_i + r_w)² − R_ring² sin²(α/2))."""
    ring = drum_radius + wall_radius
    half = math.pi / count
    return ring * math.cos(half) - np.sqrt((radius + wall_radius) ** 2
                                           - (ring * math.sin(half)) ** 2)


def wall_slip(s: Series, index: int, omega: float, drum_radius: float,
              convention: str = "surface") -> np.ndarray:
    """Slip (m/s) of atom ``index`` on a smooth drum wall turning at ``omega``, per frame, as the
    engine's law sees it: the grain's contact velocity along the wall, v·t̂ + a ω (t̂ = ẑ × n̂,
    n̂ the outward radial direction), minus the wall's speed there. ``surface`` (the reference's
    exact wall, LAMMPS's region): a = R, wall speed Ω R_drum (at the surface point);
    ``liggghts_primitive``: a = R − ξ/2, wall speed Ω |x| (at the grain centre)."""
    x, y = s["x"][:, index], s["y"][:, index]
    d = np.hypot(x, y)
    r = s["radius"][:, index]
    vt = s["vx"][:, index] * (-y / d) + s["vy"][:, index] * (x / d)
    if convention == "liggghts_primitive":
        xi = d + r - drum_radius
        return vt + (r - xi / 2) * s["omegaz"][:, index] - omega * d
    return vt + r * s["omegaz"][:, index] - omega * drum_radius


def corotating_fraction(s: Series, omega: float, frame: int, tol: float = 0.05,
                        mask: np.ndarray | None = None) -> float:
    """Fraction of grains with |v − Ω ẑ × r| ≤ tol |Ω| |r| in frame ``frame``."""
    x, y = s["x"][frame], s["y"][frame]
    vx, vy = s["vx"][frame], s["vy"][frame]
    if mask is not None:
        x, y, vx, vy = x[mask], y[mask], vx[mask], vy[mask]
    dvx, dvy = vx - (-omega * y), vy - omega * x
    ok = np.hypot(dvx, dvy) <= tol * abs(omega) * np.hypot(x, y)
    return float(ok.mean()) if ok.size else math.nan


def momentum_drift(s: Series) -> float:
    """max over frames |Σ m v − (Σ m v)_0| / Σ m |v|_0 (dimensionless)."""
    px = (s["mass"] * s["vx"]).sum(axis=1)
    py = (s["mass"] * s["vy"]).sum(axis=1)
    scale = float((s["mass"][0] * np.hypot(s["vx"][0], s["vy"][0])).sum())
    return float(np.max(np.hypot(px - px[0], py - py[0])) / scale)


def com(s: Series, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass (m) per frame of atoms ``mask``."""
    m = s["mass"] if mask is None else s["mass"][:, mask]
    x = s["x"] if mask is None else s["x"][:, mask]
    y = s["y"] if mask is None else s["y"][:, mask]
    tot = m.sum(axis=1)
    return (m * x).sum(axis=1) / tot, (m * y).sum(axis=1) / tot


def single_file_overlaps(s: Series, frame: int, drum_radius: float) -> np.ndarray:
    """Overlaps (m) of a single file of grains in frame ``frame``, from the top: contact k
    (k = 1..n−1) between the k-th and (k+1)-th grain from the top, then the wall contact."""
    y = s["y"][frame]
    x = s["x"][frame]
    r = s["radius"][frame]
    order = np.argsort(-y)
    xo, yo, ro = x[order], y[order], r[order]
    d = np.hypot(xo[:-1] - xo[1:], yo[:-1] - yo[1:])
    pairs = ro[:-1] + ro[1:] - d
    wall = np.hypot(xo[-1], yo[-1]) + ro[-1] - drum_radius
    return np.append(pairs, wall)


def max_overlap_fraction(s: Series, frame: int, drum_radius: float | None) -> float:
    """Deepest overlap in frame ``frame`` over the smaller radius (pairs, and the wall when
    ``drum_radius`` is given)."""
    from scipy.spatial import cKDTree

    x, y, r = s["x"][frame], s["y"][frame], s["radius"][frame]
    best = 0.0
    if x.size > 1:
        pairs = cKDTree(np.column_stack([x, y])).query_pairs(2 * r.max(), output_type="ndarray")
        if pairs.size:
            i, j = pairs[:, 0], pairs[:, 1]
            xi = r[i] + r[j] - np.hypot(x[i] - x[j], y[i] - y[j])
            best = max(best, float(np.max(xi / np.minimum(r[i], r[j]))))
    if drum_radius is not None:
        best = max(best, float(np.max((np.hypot(x, y) + r - drum_radius) / r)))
    return best
