"""Shared scenes and the linear analysis of one clump (no tests here).

The eigen-analysis is written out here from the model's definition, independently
of :func:`drumgen.model.effects._clump_rates`: one grain's 10 degrees of freedom (x, y of its five
spheres), the mass matrix M, the stiffness K and damping C of its 8 springs (and optionally of
its 4 corner-middle contacts in compression), the continuous modes s of M ẍ + C ẋ + K x = 0,
and the exact eigenvalues of one velocity-Verlet step in LAMMPS's order (the dashpots see the
half-step velocity) on the same linear system.
"""

from __future__ import annotations

import copy
import math
import tomllib
from typing import Any

import numpy as np

from drumgen.model.packing import CLUMP_BONDS, Packing, make_packing
from drumgen.scene import Scene, scene_from_dict
from drumgen.scene.presets import preset_text

#: The clump of the tests: the preset's mean grain (L = 3 mm, L/r = 4).
SIDE = 0.003
CORNER = SIDE / 4.0


def one_grain(*, body: str = "springs", spoke: str = "corner", youngs: float = 1e4,
              gamma_n: float = 1.5e4, gamma_sp: float = 3e4, dt: float = 5e-8, steps: int = 10,
              dump_every: int = 10, columns: tuple[str, ...] = ("vx", "vy", "fx", "fy"),
              grain: dict[str, Any] | None = None, gravity: float = 0.0,
              drum: dict[str, Any] | None = None) -> Scene:
    """One explicit clump (the preset's laws and springs), no wall and no gravity unless
    given."""
    g = {"x": 0.001, "y": -0.002, "side": SIDE, "angle": 0.3}
    g.update(grain or {})
    return scene_from_dict({
        "name": "one-clump", "seed": 1, "gravity": gravity,
        "drum": drum or {"radius": 0.02, "wall": "none"},
        "grains": {"model": "clumps", "density": 2500.0, "side_to_radius": 4.0,
                   "spoke_damping_mass": spoke, "clump_body": body, "explicit": [g]},
        "contact": {"law": "linear", "youngs": youngs, "gamma_n": gamma_n},
        "bonds": {"alpha": 1e4, "gamma_sp": gamma_sp},
        "run": {"dt": dt, "steps": steps},
        "outputs": {"dump_every": dump_every, "columns": list(columns)},
    })


def preset(name: str = "poeschel1995-clumps", *, steps: int | None = 300, settle: bool = False,
           **changes: Any) -> Scene:
    """A preset with changes (``a__b=v`` sets a.b), ``steps`` long, without its settle block
    unless ``settle``."""
    data = copy.deepcopy(tomllib.loads(preset_text(name)))
    if not settle:
        data.pop("settle", None)
    if steps is not None:
        data["run"].pop("duration", None)
        data["run"]["steps"] = steps
    for key, value in changes.items():
        cur = data
        parts = key.split("__")
        for p in parts[:-1]:
            cur = cur.setdefault(p, {})
        cur[parts[-1]] = value
    return scene_from_dict(data)


#: Steps of the fall that makes the small drums' settled beds (30 grains, dt = 2 us): after
#: 100 000 steps (0.2 s) the bed still crashes (rms grain speed 3.7 cm/s, measured), after
#: 200 000 it is at rest (1.6e-4 m/s; 5.6e-5 m/s after 400 000), so contact counts no longer
#: depend on where in a bounce the fall stopped.
FALL_STEPS = 200_000


def small_drum(count: int = 30, *, steps: int = 300, **changes: Any) -> Scene:
    """The clumps preset shrunk to ``count`` grains in a drum scaled to keep the preset's
    filling (radius 0.129 m × 1.4 √(count/1000): the generated lattice is looser)."""
    return preset(steps=steps, grains__count=count,
                  drum__radius=0.129 * 1.4 * math.sqrt(count / 1000.0), **changes)


# --------------------------------------------------------------------------- linear analysis


def grain_matrices(scene: Scene, packing: Packing, *, contacts: bool = False
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M (10,), K (10, 10), C (10, 10)) of the packing's first grain at its positions: the 8
    springs α, γ_b = γ_Sp m/2 (m: the corner's on edges, the scene's choice on spokes) along the
    bond directions; with ``contacts`` the 4 corner-middle contacts compressed (Y and
    γ_N m_eff added along each spoke)."""
    assert scene.bonds is not None
    sel = np.flatnonzero(packing.mol == packing.mol[packing.grain_mask][0])
    x = np.column_stack([packing.x[sel], packing.y[sel]])
    m = packing.mass[sel]
    k_mat = np.zeros((10, 10))
    c_mat = np.zeros((10, 10))
    for a, b, frac in CLUMP_BONDS:
        d = x[a] - x[b]
        n = d / np.linalg.norm(d)
        nn = np.outer(n, n)
        spoke = frac != 1.0
        mi = m[4] if spoke and scene.grains.spoke_damping_mass == "middle" else m[a]
        k = scene.bonds.alpha
        c = scene.bonds.gamma_sp * mi / 2.0
        if spoke and contacts:
            k += scene.contact.youngs
            c += scene.contact.gamma_n * m[a] * m[b] / (m[a] + m[b])
        for mat, coef in ((k_mat, k), (c_mat, c)):
            for p, q, sgn in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
                mat[2 * p:2 * p + 2, 2 * q:2 * q + 2] += sgn * coef * nn
    return np.repeat(m, 2), k_mat, c_mat


def continuous_modes(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The 20 eigenvalues s (1/s) of M ẍ + C ẋ + K x = 0 (state-space form)."""
    a = np.block([[np.zeros((10, 10)), np.eye(10)], [-K / M[:, None], -C / M[:, None]]])
    return np.linalg.eigvals(a)


def verlet_map(M: np.ndarray, K: np.ndarray, C: np.ndarray, dt: float) -> np.ndarray:
    """The 30×30 matrix of one velocity-Verlet step (LAMMPS's order) on the scaled state
    y = (x, dt v, dt² f/M) (all in m, so that the matrix is well conditioned):
    v' = v + dt/2 f/M; x1 = x + dt v'; f1 = −K x1 − C v'; v1 = v' + dt/2 f1/M."""
    out = np.zeros((30, 30))
    for k, e in enumerate(np.eye(30)):
        x, v, f = e[:10], e[10:20] / dt, e[20:] * M / dt**2
        vh = v + 0.5 * dt * f / M
        x1 = x + dt * vh
        f1 = -K @ x1 - C @ vh
        out[:, k] = np.concatenate([x1, dt * (vh + 0.5 * dt * f1 / M), dt**2 * f1 / M])
    return out


def scaled_state(dx: np.ndarray, v: np.ndarray, f: np.ndarray, M: np.ndarray,
                 dt: float) -> np.ndarray:
    """Rows (x − x_rest, dt v, dt² f/M) for arrays of shape (n, 10): the variables of
    :func:`verlet_map`."""
    return np.hstack([dx, dt * v, dt**2 * f / M])


def discrete_modes(M: np.ndarray, K: np.ndarray, C: np.ndarray, dt: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s_d = log μ / dt, right eigenvectors, left eigenvectors) of :func:`verlet_map`, the
    non-physical eigenvalues μ = 0 (the stored force is a function of x and v) dropped."""
    a = verlet_map(M, K, C, dt)
    mu, right = np.linalg.eig(a)
    mu_l, left = np.linalg.eig(a.T)
    order = [int(np.argmin(np.abs(mu_l - m))) for m in mu]
    left = left[:, order]
    keep = np.abs(mu) > 1e-8
    return np.log(mu[keep]) / dt, right[:, keep], left[:, keep]


def deformation_modes(s: np.ndarray, *, min_rate: float = 1.0) -> np.ndarray:
    """Indices of one member (Im s ≥ 0) of every deformation mode (|s| > ``min_rate``: the
    rigid-body modes have s = 0, in Verlet's map too)."""
    return np.flatnonzero((np.abs(s) > min_rate) & (s.imag >= 0))


def fit_rates(t: np.ndarray, z: np.ndarray) -> complex:
    """s = σ + iω of a complex modal coordinate z(t) ≈ z0 e^{s t}: least-squares slopes of
    log|z| and of the unwrapped phase."""
    sig = np.polyfit(t, np.log(np.abs(z)), 1)[0]
    om = np.polyfit(t, np.unwrap(np.angle(z)), 1)[0]
    return complex(sig, om)


def rest_packing(scene: Scene) -> Packing:
    return make_packing(scene)


def perturbed(packing: Packing, y0: np.ndarray) -> Packing:
    """``packing`` (one grain) displaced by y0[:10] (m) and moving with y0[10:20] (m/s)."""
    pk = copy.deepcopy(packing)
    g = np.flatnonzero(pk.grain_mask)
    pk.x[g] += y0[0:10:2]
    pk.y[g] += y0[1:10:2]
    pk.vx[g] = y0[10:20:2]
    pk.vy[g] = y0[11:20:2]
    return pk


def initial_state(packing: Packing, speed: float, seed: int = 0) -> np.ndarray:
    """(x, v) (20,) of a kick: the grain at its rest shape, its spheres moving with seeded
    random velocities of scale ``speed`` (m/s) from which the rigid-body motion (the centre of
    mass's velocity and the rotation about it) is removed, so that only deformation modes are
    excited. (Starting at rest shape keeps the runs' energy budget, which counts the initial
    kinetic energy, exact.)"""
    rng = np.random.default_rng(seed)
    g = np.flatnonzero(packing.grain_mask)
    m = packing.mass[g]
    x = np.column_stack([packing.x[g], packing.y[g]])
    v = rng.normal(size=(g.size, 2)) * speed
    v -= (m[:, None] * v).sum(axis=0) / m.sum()
    d = x - (m[:, None] * x).sum(axis=0) / m.sum()
    w = (m * (d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0])).sum() / (m * (d * d).sum(axis=1)).sum()
    v -= w * np.column_stack([-d[:, 1], d[:, 0]])
    return np.concatenate([np.zeros(2 * g.size), v.ravel()])


def modal_series(states: np.ndarray, left: np.ndarray, k: int) -> np.ndarray:
    """w_kᴴ y_n of states y_n = (x − x_rest, v, f) (rows), w_k a left eigenvector of the step's
    map: it is orthogonal to the right eigenvectors of every other eigenvalue, so for n ≥ 1
    (after the setup's force has left the map's μ = 0 modes) the series is μ_k^n times a
    constant, degenerate modes included."""
    return states @ left[:, k]


def run_state(scene: Scene, start: Packing, out: Any, *, steps: int,
              omega: float | None = None) -> Packing:
    """The state of ``start`` after ``steps`` steps of ``scene`` in LAMMPS (drum at Ω =
    ``omega`` if given), as a packing (wall spheres where the run left them, with their
    velocities)."""
    from pathlib import Path

    from drumgen import dumps
    from drumgen.crossval.runs import with_updates
    from drumgen.engines import lammps

    drum = {} if omega is None else {"omega": omega}
    sc = with_updates(scene, run={"steps": steps, "duration": None}, drum=drum,
                      outputs={"dump_every": steps, "observables": [],
                               "columns": ["vx", "vy", "omegaz"]})
    m = lammps.run(sc, Path(out), packing=start, progress=False)
    assert m["completed"], m["failure"]
    with dumps.read(Path(out) / m["dumps"][0]) as traj:
        f = traj[len(traj) - 1]
    order = np.argsort(start.id)
    inv = np.empty_like(order)
    inv[order] = np.arange(order.size)

    def col(name: str) -> np.ndarray:
        return np.asarray(f[name], dtype=float)[inv]

    return start.with_state(col("x"), col("y"), col("vx"), col("vy"), col("omegaz"))
