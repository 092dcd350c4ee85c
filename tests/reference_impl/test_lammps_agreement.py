"""The ``lammps`` law and the ``lammps`` wall convention against the real LAMMPS (pip build).

Tier 1: one force evaluation (``run 0``) on a random packing in a rotating drum with gravity and
friction: forces and torques agree to round-off. Tier 3: 1000 velocity-Verlet steps agree
step by step to 1e-12 R, which needs LAMMPS's order of operations.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
import math
from pathlib import Path

import numpy as np
import pytest

from reference_impl.integrators import VelocityVerlet
from reference_impl.laws import LammpsParams, effective_radius, wall_effective_radius
from reference_impl.simulation import Simulation
from reference_impl.system import Particles, System, lammps_sphere_mass
from reference_impl.walls import SmoothDrum

pytestmark = pytest.mark.lammps

R_DRUM = 0.012
OMEGA = 0.7  # rad/s, counter-clockwise
DT = 2e-6
SKIN = 2e-4


def _load_lammps():
    for f in importlib.metadata.files("mpich") or []:
        if f.name.startswith("libmpi.so."):
            ctypes.CDLL(str(f.locate()), mode=ctypes.RTLD_GLOBAL)
            break
    import lammps

    return lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])


def _packing(seed: int = 3, n: int = 40):
    """Discs in the lower part of the drum, overlapping neighbours and the wall a little."""
    rng = np.random.default_rng(seed)
    pts = []
    a = 1.95e-3
    for iy in range(12):
        for ix in range(-6, 7):
            x = a * (ix + 0.5 * (iy % 2))
            y = -R_DRUM + 1.05e-3 + a * math.sqrt(3) / 2 * iy
            if math.hypot(x, y) < R_DRUM - 0.98e-3:
                pts.append((x, y))
    pts = np.array(pts[:n]) + rng.uniform(-2e-5, 2e-5, (n, 2))
    radius = rng.uniform(0.97e-3, 1.03e-3, n)
    # grains near the wall are moved onto it with an overlap of 1e-5..5e-5 m
    r = np.hypot(pts[:, 0], pts[:, 1])
    near = R_DRUM - r < 1.4e-3
    r_new = R_DRUM - radius[near] + rng.uniform(1e-5, 5e-5, int(near.sum()))
    pts[near] *= (r_new / r[near])[:, None]
    v = rng.standard_normal((n, 2)) * 0.02
    w = rng.standard_normal(n) * 10.0
    return pts, radius, v, w


def _write_data(path: Path, x, radius, v, w, rho=2500.0):
    n = len(radius)
    x, radius, v, w = (np.asarray(a).tolist() for a in (x, radius, v, w))  # plain floats: repr
    lines = [
        "reference_impl agreement test",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
        f"{-2 * R_DRUM!r} {2 * R_DRUM!r} xlo xhi",
        f"{-2 * R_DRUM!r} {2 * R_DRUM!r} ylo yhi",
        "-0.001 0.001 zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    for i in range(n):
        lines.append(f"{i + 1} 1 {2 * radius[i]!r} {rho!r} {x[i][0]!r} {x[i][1]!r} 0.0")
    lines += ["", "Velocities", ""]
    for i in range(n):
        lines.append(f"{i + 1} {v[i][0]!r} {v[i][1]!r} 0.0 0.0 0.0 {w[i]!r}")
    path.write_text("\n".join(lines) + "\n")


def _params(radius):
    Y, eta, x_t, mu = 1e4, 1.5e4, 2.0, 0.5
    Reff = float(effective_radius(np.mean(radius), np.mean(radius)))
    Reff_w = float(wall_effective_radius("lammps", np.array(np.mean(radius)), -2 * R_DRUM))
    return (
        LammpsParams(K=Y / math.sqrt(Reff), eta=eta, x_t=x_t, mu=mu),
        LammpsParams(K=Y / math.sqrt(Reff_w), eta=eta, x_t=x_t, mu=mu),
    )


def _run_lammps(tmp_path: Path, x, radius, v, w, pair, wall, steps):
    data = tmp_path / "in.data"
    _write_data(data, x, radius, v, w)
    lmp = _load_lammps()

    def coeff(p):
        K, eta, x_t, mu = (float(a) for a in (p.K, p.eta, p.x_t, p.mu))
        return (
            f"hertz {K!r} {eta!r} damping mass_velocity tangential linear_nohistory {x_t!r} {mu!r}"
        )

    for cmd in [
        "units si",
        "dimension 2",
        "boundary f f p",
        "atom_style sphere",
        "comm_modify vel yes",
        f"read_data {data}",
        "pair_style granular",
        f"pair_coeff * * {coeff(pair)}",
        f"variable theta equal {OMEGA!r}*time",
        f"region drum cylinder z 0 0 {R_DRUM!r} INF INF side in rotate v_theta 0 0 0 0 0 1",
        "fix nve all nve/sphere disc",
        "fix grav all gravity 9.81 vector 0 -1 0",
        f"fix wall all wall/gran/region granular {coeff(wall)} region drum",
        "fix 2d all enforce2d",
        f"neighbor {SKIN!r} bin",
        "neigh_modify delay 0 every 1 check yes",
        f"timestep {DT!r}",
        f"run {steps}",
    ]:
        lmp.command(cmd)
    n = lmp.get_natoms()
    ids = np.ctypeslib.as_array(lmp.extract_atom("id"), shape=(n,)).copy()
    order = np.argsort(ids)

    def get(name, cols):
        ptr = lmp.extract_atom(name)
        if cols == 1:
            return np.ctypeslib.as_array(ptr, shape=(n,)).copy()[order]
        out = np.array([[ptr[i][c] for c in range(cols)] for i in range(n)])
        return out[order]

    res = {
        "x": get("x", 3)[:, :2],
        "v": get("v", 3)[:, :2],
        "f": get("f", 3)[:, :2],
        "omega": get("omega", 3)[:, 2],
        "torque": get("torque", 3)[:, 2],
        "rmass": get("rmass", 1),
        "radius": get("radius", 1),
    }
    lmp.close()
    return res


def _reference(x, radius, mass, v, w, pair, wall):
    parts = Particles(x=x, radius=radius, mass=mass, v=v, omega=w, inertia_factor=0.5)
    system = System(
        parts,
        contact=pair,
        wall=SmoothDrum(R_DRUM, OMEGA, convention="lammps"),
        wall_contact=wall,
        gravity=(0.0, -9.81),
        skin=SKIN,
    )
    return Simulation(system, VelocityVerlet(DT))


def test_forces_agree_with_lammps_run0(tmp_path):
    x, radius, v, w = _packing()
    pair, wall = _params(radius)
    lm = _run_lammps(tmp_path, x, radius, v, w, pair, wall, 0)
    assert np.array_equal(lm["radius"], radius)  # repr round-trips the data file exactly
    mass = lammps_sphere_mass(radius, 2500.0)
    assert np.array_equal(mass, lm["rmass"])  # the helper reproduces LAMMPS's masses bit for bit
    sim = _reference(x, radius, mass, v, w, pair, wall)
    st = sim.state
    assert "wall:lammps+damping+tangential(lammps)" in sim.system.effects
    walls = sim.system._effects["wall"].drum.contacts(st.X[0], st.X[1], radius)
    assert walls.index.size >= 3  # the wall is exercised
    scale = np.abs(lm["f"]).max()
    # summation order differs (neighbour-list order vs bincount): a few ulps of the largest force
    assert np.abs(st.f - lm["f"]).max() <= 1e-14 * scale
    tscale = np.abs(lm["torque"]).max()
    assert tscale > 0
    assert np.abs(st.T - lm["torque"]).max() <= 1e-14 * tscale


def test_trajectory_agrees_with_lammps_1000_steps(tmp_path):
    x, radius, v, w = _packing(seed=5)
    pair, wall = _params(radius)
    steps = 1000
    lm = _run_lammps(tmp_path, x, radius, v, w, pair, wall, steps)
    sim = _reference(x, radius, lammps_sphere_mass(radius, 2500.0), v, w, pair, wall)
    sim.run(steps)
    st = sim.state
    moved = np.abs(st.x - x).max()
    assert moved > 1e-6  # the grains moved: the comparison is not of a static state
    # step-by-step agreement to 1e-12 R over 1000 steps
    assert np.abs(st.x - lm["x"]).max() <= 1e-12 * radius.min()
    assert np.abs(st.W - lm["omega"]).max() <= 1e-9 * np.abs(lm["omega"]).max()
