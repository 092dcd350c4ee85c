"""The initial packing: seeded radii (or clump sides) placed without overlap in the drum, under
the free surface, written once so that every engine starts from the same state.

The packing is a :class:`Packing` of per-sphere arrays (SI). It is stored as a single-frame dump
(``packing.dump``, 17 significant digits, the same format every engine writes) so one reader
reads it; engine-specific data files are written from it by the deck generators.

Atom types: grains use types 1..T (one per radius level with ``contact.radius_levels``, else 1;
clumps: 1 = corner sphere, 2 = middle sphere); wall spheres of a rough wall use type T+1.
``mol`` is the clump index (1-based) of a sphere, 0 for single spheres and wall spheres.

Placement: grains sit on a hexagonal lattice of pitch 2 a (1 + gap), a = the largest grain's
reach, filled from the bottom of the drum upwards (lowest sites first, ties broken by x), so the
bed has a level free surface; each grain is jittered inside its cell by a seeded amount that
keeps every pair apart. Deterministic for a given scene and seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from drumgen import dumps
from drumgen.core.atomic import atomic_path
from drumgen.core.errors import SceneError
from drumgen.model.atom_types import atom_types
from drumgen.scene import Scene, derived

# the lattice's cell gap and wall clearance: defined with the scene's bounds, which count the
# lattice's sites when a scene is validated
from drumgen.scene.bounds import LATTICE_GAP, WALL_CLEARANCE


@dataclass
class Packing:
    """Per-sphere arrays of an initial state (SI). ``fixed`` spheres (explicit fixed grains and
    rough-wall spheres) are moved by prescription, not by forces."""

    id: np.ndarray
    type: np.ndarray
    mol: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    omegaz: np.ndarray
    fixed: np.ndarray
    wall_types: list[int] = field(default_factory=list)
    box: np.ndarray = field(default_factory=lambda: np.zeros((3, 2)))

    COLUMNS = ("id", "type", "mol", "radius", "mass", "x", "y", "z", "vx", "vy", "vz", "omegaz",
               "fixed")

    @property
    def n(self) -> int:
        return int(self.id.size)

    @property
    def grain_mask(self) -> np.ndarray:
        """True for spheres that belong to grains (not wall spheres)."""
        return ~np.isin(self.type, self.wall_types)

    def columns(self) -> dict[str, np.ndarray]:
        z = np.zeros(self.n)
        return {
            "id": self.id, "type": self.type, "mol": self.mol, "radius": self.radius,
            "mass": self.mass, "x": self.x, "y": self.y, "z": z, "vx": self.vx, "vy": self.vy,
            "vz": z, "omegaz": self.omegaz, "fixed": self.fixed.astype(np.int64),
        }

    def write(self, path: str | Path, step: int = 0) -> None:
        """Write as a single-frame dump (atomically: temp file, then rename)."""
        with atomic_path(Path(path)) as tmp:
            frame = dumps.Frame(step=step, columns=self.columns(), box=self.box)
            dumps.write(tmp, [frame], columns=list(self.COLUMNS))

    @classmethod
    def read(cls, path: str | Path, wall_types: list[int], frame: int = -1) -> Packing:
        """Read a packing (or any dump with the packing's columns; missing velocities are 0)."""
        with dumps.read(path) as traj:
            f = traj[frame]
            n = f.natoms
            zero = np.zeros(n)

            def col(name: str, default: np.ndarray) -> np.ndarray:
                return np.array(f[name]) if name in f else default

            return cls(
                id=np.asarray(f["id"], dtype=np.int64), type=np.asarray(f["type"], dtype=np.int64),
                mol=np.asarray(col("mol", np.zeros(n)), dtype=np.int64),
                radius=col("radius", zero), mass=col("mass", zero), x=col("x", zero),
                y=col("y", zero), vx=col("vx", zero), vy=col("vy", zero),
                omegaz=col("omegaz", zero),
                fixed=np.asarray(col("fixed", np.zeros(n)), dtype=bool),
                wall_types=list(wall_types), box=np.array(f.box, dtype=float),
            )

    def with_state(self, x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray,
                   omegaz: np.ndarray) -> Packing:
        return replace(self, x=x, y=y, vx=vx, vy=vy, omegaz=omegaz)


def box_for(scene: Scene) -> np.ndarray:
    """The dump box: the drum's square in x and y (plus the rough wall's ring), and a z slab of
    ± the largest sphere's diameter (periodic in 2D)."""
    half = scene.drum.radius
    if scene.drum.wall == "rough":
        assert scene.drum.wall_sphere_radius is not None
        half += 2.0 * scene.drum.wall_sphere_radius
    zhalf = 4.0 * scene.grains.mean_radius() * (scene.grains.side_to_radius or 1.0)
    return np.array([[-half, half], [-half, half], [-zhalf, zhalf]], dtype=float)


def radius_levels(scene: Scene) -> np.ndarray | None:
    """The N snapped radii (m) of ``contact.radius_levels``: equally spaced over the truncated
    range [mean − t sd, mean + t sd] (their centres), or None when levels are off."""
    g = scene.grains
    n = scene.contact.radius_levels
    if n == 0 or g.model != "spheres" or g.radius_mean is None:
        return None
    lo = g.radius_mean - g.radius_truncate_sd * g.radius_sd
    hi = g.radius_mean + g.radius_truncate_sd * g.radius_sd
    if n == 1 or hi == lo:
        return np.full(n, g.radius_mean)
    edges = np.linspace(lo, hi, n + 1)
    return 0.5 * (edges[:-1] + edges[1:])


def truncated_gaussian(rng: np.random.Generator, n: int, mean: float, sd: float,
                       trunc: float) -> np.ndarray:
    """n draws of N(mean, sd²) truncated to |x − mean| ≤ trunc·sd by redrawing the rejects."""
    out = rng.normal(mean, sd, n) if sd > 0 else np.full(n, mean)
    if sd == 0:
        return out
    bad = np.abs(out - mean) > trunc * sd
    while bad.any():
        out[bad] = rng.normal(mean, sd, int(bad.sum()))
        bad = np.abs(out - mean) > trunc * sd
    return out


def make_packing(scene: Scene, *, label: str = "<scene>") -> Packing:
    """Build the initial packing of a scene (deterministic for ``scene.seed``)."""
    rng = np.random.default_rng(scene.seed)
    if scene.grains.model == "spheres":
        spheres = _sphere_grains(scene, rng, label)
    else:
        spheres = _clump_grains(scene, rng, label)
    spheres = _append_wall_ring(scene, spheres)
    n = spheres["x"].size
    spheres["id"] = np.arange(1, n + 1, dtype=np.int64)
    mass = np.array([derived.mass(scene, r) for r in spheres["radius"]])
    return Packing(
        id=spheres["id"], type=spheres["type"], mol=spheres["mol"], radius=spheres["radius"],
        mass=mass, x=spheres["x"], y=spheres["y"], vx=spheres["vx"], vy=spheres["vy"],
        omegaz=spheres["omegaz"], fixed=spheres["fixed"],
        wall_types=[t] if (t := atom_types(scene).sphere_wall_type) else [], box=box_for(scene),
    )


def _empty() -> dict[str, np.ndarray]:
    return {k: np.zeros(0) for k in ("x", "y", "vx", "vy", "omegaz", "radius")} | {
        "type": np.zeros(0, np.int64), "mol": np.zeros(0, np.int64), "fixed": np.zeros(0, bool)
    }


def _sphere_grains(scene: Scene, rng: np.random.Generator, label: str) -> dict[str, np.ndarray]:
    g = scene.grains
    out = _empty()
    if g.explicit is not None:
        out["x"] = np.array([e.x for e in g.explicit], float)
        out["y"] = np.array([e.y for e in g.explicit], float)
        out["vx"] = np.array([e.vx for e in g.explicit], float)
        out["vy"] = np.array([e.vy for e in g.explicit], float)
        out["omegaz"] = np.array([e.omega for e in g.explicit], float)
        out["radius"] = np.array([e.radius for e in g.explicit], float)
        out["fixed"] = np.array([e.fixed for e in g.explicit], bool)
        n = out["x"].size
    else:
        assert g.count is not None
        assert g.radius_mean is not None
        n = g.count
        radii = truncated_gaussian(rng, n, g.radius_mean, g.radius_sd, g.radius_truncate_sd)
        reach = g.radius_mean + g.radius_truncate_sd * g.radius_sd
        xs, ys = _lattice_sites(scene, n, reach, rng, label)
        out.update(x=xs, y=ys, radius=radii, vx=np.zeros(n), vy=np.zeros(n), omegaz=np.zeros(n),
                   fixed=np.zeros(n, bool))
    out["mol"] = np.zeros(n, np.int64)
    levels = radius_levels(scene)
    if levels is None:
        out["type"] = np.ones(n, np.int64)
    else:
        idx = np.argmin(np.abs(out["radius"][:, None] - levels[None, :]), axis=1)
        out["radius"] = levels[idx]
        out["type"] = idx.astype(np.int64) + 1
    return out


def clump_layout(side: float, side_to_radius: float, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (m, shape (5, 2)) and radii (m, shape (5,)) of one clump of side L at ``angle``
    (rad): corners 0..3 counter-clockwise at (±L/2, ±L/2) rotated, then the middle sphere of
    radius L/√2 − r at the centre (the paper's eq. for r_m)."""
    r = side / side_to_radius
    half = 0.5 * side
    corners = np.array([[half, half], [-half, half], [-half, -half], [half, -half]])
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    offs = np.vstack([corners @ rot.T, np.zeros((1, 2))])
    radii = np.array([r, r, r, r, side / math.sqrt(2.0) - r])
    return offs, radii


#: The eight springs of a clump as (sphere a, sphere b, rest length / L) in the sphere order of
#: :func:`clump_layout`: 4 edges (rest length L) and 4 spokes to the middle (L/√2).
CLUMP_BONDS: tuple[tuple[int, int, float], ...] = (
    (0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 0, 1.0),
    (0, 4, 1.0 / math.sqrt(2.0)), (1, 4, 1.0 / math.sqrt(2.0)),
    (2, 4, 1.0 / math.sqrt(2.0)), (3, 4, 1.0 / math.sqrt(2.0)),
)


def rest_shape(scene: Scene, packing: Packing) -> tuple[np.ndarray, np.ndarray]:
    """Rest-shape positions (m) of every atom: each clump rebuilt at its rest shape
    (:func:`clump_layout` with its side L = r · side_to_radius) on its middle
    sphere, at the mean orientation of its corners; other atoms where they are."""
    g = scene.grains
    x, y = packing.x.copy(), packing.y.copy()
    if g.model != "clumps":
        return x, y
    assert g.side_to_radius is not None
    base, _ = clump_layout(1.0, g.side_to_radius, 0.0)
    base_angle = np.arctan2(base[:4, 1], base[:4, 0])
    for m in np.unique(packing.mol[packing.mol > 0]):
        idx = np.flatnonzero(packing.mol == m)
        idx = idx[np.argsort(packing.id[idx])]
        cx, cy = packing.x[idx[4]], packing.y[idx[4]]
        ang = np.arctan2(packing.y[idx[:4]] - cy, packing.x[idx[:4]] - cx) - base_angle
        angle = math.atan2(float(np.sin(ang).mean()), float(np.cos(ang).mean()))
        side = float(packing.radius[idx[0]]) * g.side_to_radius
        offs, _ = clump_layout(side, g.side_to_radius, angle)
        x[idx] = cx + offs[:, 0]
        y[idx] = cy + offs[:, 1]
    return x, y


def clump_bonds(packing: Packing) -> np.ndarray:
    """Bonds of the packing's clumps: array (n_bonds, 3) of (id_a, id_b, kind) with kind 1 for
    edges and 2 for spokes; rest lengths follow from the packing's positions (grains are built at
    rest shape)."""
    rows = []
    for m in np.unique(packing.mol[packing.mol > 0]):
        ids = packing.id[packing.mol == m]
        for a, b, frac in CLUMP_BONDS:
            rows.append((ids[a], ids[b], 1 if frac == 1.0 else 2))
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


def _clump_grains(scene: Scene, rng: np.random.Generator, label: str) -> dict[str, np.ndarray]:
    g = scene.grains
    assert g.side_to_radius is not None
    if g.explicit is not None:
        centres = np.array([[e.x, e.y] for e in g.explicit], float)
        sides = np.array([e.side for e in g.explicit], float)
        angles = np.array([e.angle for e in g.explicit], float)
        vel = np.array([[e.vx, e.vy, e.omega] for e in g.explicit], float)
        fixed = np.array([e.fixed for e in g.explicit], bool)
    else:
        assert g.count is not None
        assert g.side_mean is not None
        n = g.count
        sides = truncated_gaussian(rng, n, g.side_mean, g.side_sd, g.side_truncate_sd)
        largest = g.side_mean + g.side_truncate_sd * g.side_sd
        reach = largest / math.sqrt(2.0) + largest / g.side_to_radius
        xs, ys = _lattice_sites(scene, n, reach, rng, label)
        centres = np.column_stack([xs, ys])
        angles = rng.uniform(0.0, 0.5 * math.pi, n)
        vel = np.zeros((n, 3))
        fixed = np.zeros(n, bool)
    out = _empty()
    parts: dict[str, list[np.ndarray]] = {k: [] for k in out}
    for k in range(centres.shape[0]):
        offs, radii = clump_layout(sides[k], g.side_to_radius, angles[k])
        pos = centres[k] + offs
        # rigid-body velocity of the clump's spheres: v + omega x r
        vx = vel[k, 0] - vel[k, 2] * offs[:, 1]
        vy = vel[k, 1] + vel[k, 2] * offs[:, 0]
        parts["x"].append(pos[:, 0])
        parts["y"].append(pos[:, 1])
        parts["vx"].append(vx)
        parts["vy"].append(vy)
        parts["omegaz"].append(np.full(5, vel[k, 2]))
        parts["radius"].append(radii)
        parts["type"].append(np.array([1, 1, 1, 1, 2], np.int64))
        parts["mol"].append(np.full(5, k + 1, np.int64))
        parts["fixed"].append(np.full(5, fixed[k]))
    return {k: np.concatenate(v) if v else out[k] for k, v in parts.items()}


def _lattice_sites(scene: Scene, n: int, reach: float, rng: np.random.Generator,
                   label: str) -> tuple[np.ndarray, np.ndarray]:
    """n jittered hexagonal-lattice sites for grains of reach ``reach`` (m), lowest first."""
    pitch = 2.0 * reach * (1.0 + LATTICE_GAP)
    limit = scene.drum.radius - reach * (1.0 + WALL_CLEARANCE)
    if limit <= 0:
        raise SceneError(label, "drum.radius", f"{scene.drum.radius} m leaves no room for grains")
    row_h = pitch * math.sqrt(3.0) / 2.0
    nrow = int(2 * limit / row_h) + 1
    ncol = int(2 * limit / pitch) + 2
    jj, ii = np.meshgrid(np.arange(nrow), np.arange(ncol), indexing="ij")
    ys = -limit + jj * row_h
    xs = -limit + ii * pitch + 0.5 * pitch * (jj % 2)
    xs, ys = xs.ravel(), ys.ravel()
    inside = np.hypot(xs, ys) <= limit
    xs, ys = xs[inside], ys[inside]
    if xs.size < n:
        raise SceneError(
            label, "grains.count",
            f"{n} grains do not fit on the packing lattice ({xs.size} sites; too many grains "
            "for the drum)",
        )
    order = np.lexsort((xs, ys))[:n]
    xs, ys = xs[order], ys[order]
    # Jitter within the gap: every pair keeps a distance of at least 2 reach.
    amp = 0.5 * (pitch - 2.0 * reach) * 0.999
    ang = rng.uniform(0.0, 2.0 * math.pi, n)
    rad = amp * np.sqrt(rng.uniform(0.0, 1.0, n))
    xs = xs + rad * np.cos(ang)
    ys = ys + rad * np.sin(ang)
    # Keep every grain inside the drum after the jitter.
    dist = np.hypot(xs, ys)
    over = dist > limit
    if over.any():
        xs[over] *= limit / dist[over]
        ys[over] *= limit / dist[over]
    return xs, ys


def _append_wall_ring(scene: Scene, spheres: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Append the rough wall: wall spheres of radius r_w with centres on the circle of radius
    R_drum + r_w, ``wall_sphere_spacing`` apart (rounded to a whole number around the ring), so
    their inner surfaces touch the circle R_drum."""
    if scene.drum.wall != "rough":
        return spheres
    r_w = scene.drum.wall_sphere_radius
    assert r_w is not None
    ring = scene.drum.radius + r_w
    count = max(3, round(2 * math.pi * ring / scene.drum.ring_spacing))
    phi = 2 * math.pi * np.arange(count) / count
    wt = atom_types(scene).sphere_wall_type
    assert wt is not None
    wall = {
        "x": ring * np.cos(phi), "y": ring * np.sin(phi),
        "vx": -scene.drum.omega * ring * np.sin(phi), "vy": scene.drum.omega * ring * np.cos(phi),
        "omegaz": np.full(count, scene.drum.omega), "radius": np.full(count, r_w),
        "type": np.full(count, wt, np.int64), "mol": np.zeros(count, np.int64),
        "fixed": np.ones(count, bool),
    }
    return {k: np.concatenate([spheres[k], wall[k]]) for k in spheres}


def check_packing(packing: Packing, drum_radius: float, *, tol: float = 0.0) -> list[str]:
    """Problems of a packing: overlapping grain pairs (of different clumps) and grains outside
    the drum. Brute force O(N²) in blocks; for tests and validation."""
    problems: list[str] = []
    g = packing.grain_mask
    x, y, r, mol = packing.x[g], packing.y[g], packing.radius[g], packing.mol[g]
    out = np.hypot(x, y) + r > drum_radius + tol
    problems += [f"grain id {i} outside the drum" for i in packing.id[g][out]]
    n = x.size
    for start in range(0, n, 512):
        sl = slice(start, min(n, start + 512))
        d = np.hypot(x[sl, None] - x[None, :], y[sl, None] - y[None, :])
        gap = d - (r[sl, None] + r[None, :])
        same = (mol[sl, None] == mol[None, :]) & (mol[sl, None] > 0)
        idx = np.arange(n)
        upper = idx[None, :] > idx[sl, None]
        bad = (gap < -tol) & ~same & upper
        for a, b in zip(*np.nonzero(bad), strict=True):
            problems.append(f"ids {packing.id[g][start + a]} and {packing.id[g][b]} overlap")
    return problems


def unsettled_start(scene: Scene) -> Packing:
    """The start state of a scene without a ``[settle]`` block: its generated packing.

    A scene with a ``[settle]`` block starts from its settled packing, which an engine settles:
    the caller passes it (:func:`drumgen.engines.settle.start_state`), so that no engine runs
    another engine behind its back."""
    if scene.settle is not None:
        raise SceneError(str(scene.name), "settle",
                         "the start state is the settled packing: pass it to the engine "
                         "(drumgen.engines.settle.start_state)")
    return make_packing(scene)
