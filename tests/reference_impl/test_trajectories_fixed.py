"""Trajectories fixed bit for bit: a few hundred steps of small beds give exactly the stored
positions, velocities, spins, forces and torques.

The expectations (``data/trajectories.npz``) were computed by the engine before its per-step
cost was cut (fewer array operations, per-contact constants kept between neighbour rebuilds,
one gather and one test for the pair and wall candidates); every later version must reproduce
them exactly, since a resumed run and the step-by-step LAMMPS agreement rely on the same
floating-point operations in the same order. Scenes: a smooth rotating drum with friction,
damping and per-type parameters (``lammps`` law and wall convention; velocity Verlet and Gear;
frictionless; the ``exact`` wall; the ``paper`` law), a rough wall of prescribed spheres, clumps
held by damped springs on the smooth wall, and rigid clumps.

Regenerate (only when the physics is meant to change): ``python tests/reference_impl/
test_trajectories_fixed.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from reference_impl.bonds import Bonds
from reference_impl.integrators import Gear, VelocityVerlet
from reference_impl.laws import LammpsParams, LinearParams, PaperParams
from reference_impl.rigid import RigidClumpSystem
from reference_impl.simulation import Simulation
from reference_impl.system import PRESCRIBED, Particles, System
from reference_impl.walls import RigidRotation, SmoothDrum, ring_positions

DATA = Path(__file__).resolve().parent / "data" / "trajectories.npz"
R_DRUM = 0.012  # m
OMEGA = 0.8  # rad/s
RHO = 2500.0  # kg/m^3
STEPS = (100, 200, 300)  # recorded after these many steps
DT = 2e-6  # s


def _bed(n: int = 48, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A compressed triangular bed on the bottom of the drum (overlapping neighbours, the outer
    grains overlapping the wall), random velocities: positions (m), radii (m), velocities (m/s),
    types (1 small, 2 large)."""
    rng = np.random.default_rng(seed)
    pts = []
    a = 2.0e-3
    for iy in range(10):
        for ix in range(-6, 7):
            p = (a * (ix + 0.5 * (iy % 2)), -R_DRUM + 0.97e-3 + a * math.sqrt(3) / 2 * iy)
            d = math.hypot(*p)
            if d < R_DRUM - 0.9e-3:
                if d > R_DRUM - 2.2e-3:  # the outer shell pressed onto the wall
                    f = (R_DRUM - 0.97e-3) / d
                    p = (p[0] * f, p[1] * f)
                pts.append(p)
    x = np.array(pts[:n])
    v = rng.standard_normal((x.shape[0], 2)) * 0.05
    r = rng.uniform(0.95e-3, 1.05e-3, x.shape[0])
    types = np.where(r > 1e-3, 2, 1)
    return x, r, v, types


def _mass(r: np.ndarray) -> np.ndarray:
    return 4.0 / 3.0 * np.pi * r**3 * RHO


def _lammps(scale: float, friction: bool = True, floor: str = "zero") -> LammpsParams:
    f = 1.0 if friction else 0.0
    return LammpsParams(K=3e5 * scale, eta=1.5e4, x_t=2.0 * f, mu=0.5 * f, floor=floor)


def _smooth(law: str = "lammps", convention: str = "lammps", friction: bool = True,
            table: bool = True) -> System:
    x, r, v, types = _bed()
    w = np.random.default_rng(5).standard_normal(r.size) * 20.0
    parts = Particles(x=x, radius=r, mass=_mass(r), v=v, omega=w if friction else None,
                      type=types, inertia_factor=0.4)
    if law == "paper":
        f = 1.0 if friction else 0.0
        pair: object = PaperParams(Y=3e5, gamma_n=1.5e4, gamma_s=3e4 * f, mu=0.5 * f)
        wall: object = PaperParams(Y=5e5, gamma_n=1.5e4, gamma_s=3e4 * f, mu=0.5 * f)
    else:
        pair = _lammps(1.0, friction)
        if table:
            pair = {(1, 1): pair, (1, 2): _lammps(1.3, friction), (2, 2): _lammps(0.8, friction)}
        wall = {1: _lammps(1.7, friction), 2: _lammps(1.5, friction)} if table else _lammps(
            1.7, friction)
    return System(parts, contact=pair, wall=SmoothDrum(R_DRUM, OMEGA, convention=convention),
                  wall_contact=wall, gravity=(0.0, -9.81), skin=5e-5)


def _rough() -> System:
    x, r, v, types = _bed()
    ring = ring_positions(R_DRUM, 0.5e-3, 80)
    n, m = r.size, ring.shape[0]
    rr = RigidRotation(np.arange(n, n + m), ring, omega=OMEGA)
    vxw, vyw = rr.at(0.0)[2:4]
    parts = Particles(
        x=np.vstack([x, ring]), radius=np.concatenate([r, np.full(m, 0.5e-3)]),
        mass=np.concatenate([_mass(r), np.full(m, np.inf)]),
        v=np.vstack([v, np.column_stack([vxw, vyw])]), omega=np.concatenate(
            [np.zeros(n), np.full(m, OMEGA)]),
        type=np.concatenate([types, np.full(m, 3)]),
        motion=np.concatenate([np.zeros(n, np.int8), np.full(m, PRESCRIBED, np.int8)]),
        inertia_factor=0.4)
    g = _lammps(1.0)
    table = {(1, 1): g, (1, 2): g, (2, 2): g, (1, 3): _lammps(1.7), (2, 3): _lammps(1.7),
             (3, 3): _lammps(1.7)}
    return System(parts, contact=table, gravity=(0.0, -9.81), prescribed=rr, skin=5e-5)


def _clump_parts(n_clumps: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Five-sphere square clumps (side 3 mm) in two rows of three on the drum's bottom."""
    side, rc = 3e-3, 0.75e-3
    rm = side / math.sqrt(2.0) - rc
    h = 0.5 * side
    xs, rs, mol = [], [], []
    for k in range(n_clumps):
        cx = 4.45e-3 * (k % 3 - 1)
        # the lowest corner spheres overlap the wall by 0.05 mm, the rows overlap slightly
        cy = h - math.sqrt((R_DRUM + 0.05e-3 - rc) ** 2 - (abs(cx) + h) ** 2) + 4.45e-3 * (k // 3)
        xs.append(np.array([[cx + h, cy + h], [cx - h, cy + h], [cx - h, cy - h],
                            [cx + h, cy - h], [cx, cy]]))
        rs.append(np.array([rc, rc, rc, rc, rm]))
        mol.append(np.full(5, k + 1))
    return np.vstack(xs), np.concatenate(rs), np.concatenate(mol)


def _springs() -> System:
    x, r, mol = _clump_parts()
    v = np.random.default_rng(7).standard_normal(x.shape) * 0.05
    parts = Particles(x=x, radius=r, mass=_mass(r), v=v, mol=mol, inertia_factor=0.4)
    i, j = [], []
    for k in range(mol.max()):
        b = 5 * k
        for a, c in ((0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 4), (2, 4), (3, 4)):
            i.append(b + a)
            j.append(b + c)
    i, j = np.array(i), np.array(j)
    rest = np.hypot(*(x[i] - x[j]).T)
    bonds = Bonds.create(i, j, rest, alpha=2e4, gamma=0.05)
    lin = LinearParams(Y=1e4, gamma_n=1.5e4)
    return System(parts, contact=lin, wall=SmoothDrum(R_DRUM, OMEGA, convention="exact"),
                  wall_contact=LinearParams(Y=2e4, gamma_n=1.5e4), gravity=(0.0, -9.81),
                  bonds=bonds, skin=5e-5)


def _rigid() -> RigidClumpSystem:
    x, r, mol = _clump_parts()
    v = np.random.default_rng(9).standard_normal(x.shape) * 0.05
    parts = Particles(x=x, radius=r, mass=_mass(r), v=v, omega=np.zeros(r.size), mol=mol,
                      inertia_factor=0.4)
    inner = System(parts, contact=_lammps(0.5), wall=SmoothDrum(R_DRUM, OMEGA,
                                                                  convention="lammps"),
                   wall_contact=_lammps(0.9), gravity=(0.0, -9.81), skin=5e-5,
                   exclude_same_mol=True, rotation=True)
    return RigidClumpSystem(inner, meff="spheres", rotation="exact")


SCENES = {
    "smooth-lammps-verlet": (lambda: _smooth(), lambda: VelocityVerlet(DT)),
    "smooth-lammps-one-law": (lambda: _smooth(table=False), lambda: VelocityVerlet(DT)),
    "smooth-lammps-gear": (lambda: _smooth(), lambda: Gear(DT / 4, q=6, q_rot=4, c0=3 / 20)),
    "smooth-lammps-frictionless": (lambda: _smooth(friction=False), lambda: VelocityVerlet(DT)),
    "smooth-lammps-exact-wall": (lambda: _smooth(convention="exact"), lambda: VelocityVerlet(DT)),
    "smooth-paper": (lambda: _smooth(law="paper", convention="exact"),
                     lambda: VelocityVerlet(DT)),
    "rough-wall": (_rough, lambda: VelocityVerlet(DT)),
    "clumps-springs": (_springs, lambda: VelocityVerlet(DT)),
    "clumps-rigid": (_rigid, lambda: VelocityVerlet(DT)),
}


def trajectory(name: str) -> dict[str, np.ndarray]:
    """The recorded arrays of scene ``name``: ``{step}.{X,V,F,W,T}`` after each of ``STEPS``."""
    make_system, make_integrator = SCENES[name]
    sim = Simulation(make_system(), make_integrator())
    out: dict[str, np.ndarray] = {}
    for step in STEPS:
        sim.run(step - sim.step)
        st = sim.state
        arrays = {"X": st.X, "V": st.V, "F": st.F, "W": st.W, "T": st.T}
        for k, a in arrays.items():
            if a is not None:
                out[f"{step}.{k}"] = np.array(a)
    return out


@pytest.mark.parametrize("name", list(SCENES))
def test_trajectory_is_unchanged(name: str) -> None:
    with np.load(DATA) as d:
        expected = {k.split("/", 1)[1]: d[k] for k in d.files if k.startswith(name + "/")}
    assert expected, f"no stored trajectory for {name}"
    got = trajectory(name)
    assert sorted(got) == sorted(expected)
    for k, a in got.items():
        # bitwise: the same bytes (np.array_equal would accept -0.0 for 0.0)
        assert a.tobytes() == expected[k].tobytes(), (
            f"{name} {k}: max |diff| {np.max(np.abs(a - expected[k])):.3g}")


def test_scenes_have_contacts() -> None:
    """The stored scenes exercise what they are meant to: pair and wall contacts, rotation."""
    with np.load(DATA) as d:
        for name in SCENES:
            assert np.any(d[f"{name}/300.F"] != 0.0)
        assert np.any(d["smooth-lammps-verlet/300.T"] != 0.0)
        assert np.any(d["rough-wall/300.T"] != 0.0)


def main() -> None:  # pragma: no cover - regenerates the expectations
    out = {}
    for name in SCENES:
        for k, a in trajectory(name).items():
            out[f"{name}/{k}"] = a
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **out)
    print(f"wrote {DATA} ({len(out)} arrays)")


if __name__ == "__main__":  # pragma: no cover
    main()
