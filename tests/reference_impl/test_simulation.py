"""The driver and the composition of effects: bitwise checkpoint/restore, callbacks at complete
steps, Ctrl-C, only the declared effects, the rough wall and the clumps' bonds."""

from __future__ import annotations

import math
import os
import signal

import numpy as np
import pytest

from reference_impl.bonds import Bonds
from reference_impl.integrators import Gear, VelocityVerlet
from reference_impl.laws import LammpsParams, LinearParams
from reference_impl.simulation import Simulation
from reference_impl.system import PRESCRIBED, Particles, System
from reference_impl.walls import RigidRotation, SmoothDrum, ring_positions

R_DRUM = 0.012
R = 1e-3
M = 4 / 3 * math.pi * R**3 * 2500.0


def _bed(n=30, seed=1):
    rng = np.random.default_rng(seed)
    pts = []
    a = 2.05e-3
    for iy in range(10):
        for ix in range(-5, 6):
            p = (a * (ix + 0.5 * (iy % 2)), -R_DRUM + 1.1e-3 + a * math.sqrt(3) / 2 * iy)
            if math.hypot(*p) < R_DRUM - 1.1e-3:
                pts.append(p)
    x = np.array(pts[:n])
    v = rng.standard_normal((n, 2)) * 0.05
    return x, rng.uniform(0.95e-3, 1.05e-3, n), v


def _system(friction=True, track_energy=False):
    x, r, v = _bed()
    p = LammpsParams(K=3e5, eta=1.5e4, x_t=2.0 if friction else 0.0, mu=0.5 if friction else 0.0)
    pw = LammpsParams(K=3e5, eta=1.5e4, x_t=2.0 if friction else 0.0, mu=0.5 if friction else 0.0)
    parts = Particles(x=x, radius=r, mass=4 / 3 * np.pi * r**3 * 2500, v=v, inertia_factor=0.5)
    return System(
        parts,
        contact=p,
        wall=SmoothDrum(R_DRUM, 0.8, convention="lammps"),
        wall_contact=pw,
        gravity=(0.0, -9.81),
        skin=5e-5,
        track_energy=track_energy,
    )


def _integrator(kind):
    return VelocityVerlet(2e-6) if kind == "verlet" else Gear(5e-7, 6, q_rot=4)


def _arrays(sim):
    st = sim.state
    out = {"X": st.X.copy(), "V": st.V.copy(), "F": st.F.copy()}
    if st.W is not None:
        out["W"] = st.W.copy()
        out["T"] = st.T.copy()
    for k, a in st.extra.items():
        out[k] = a.copy()
    return out


@pytest.mark.parametrize("kind", ["verlet", "gear"])
def test_checkpoint_restore_is_bitwise(kind, tmp_path):
    full = Simulation(_system(track_energy=True), _integrator(kind))
    full.run(600)
    a = Simulation(_system(track_energy=True), _integrator(kind))
    a.run(250)
    path = tmp_path / "ck.npz"
    np.savez(path, **a.checkpoint())  # a plain dict of numpy arrays survives .npz
    with np.load(path) as d:
        ck = {k: d[k] for k in d.files}
    builds_before = a.system.neighbours.builds
    b = Simulation.from_checkpoint(_system(track_energy=True), _integrator(kind), ck)
    assert b.step == 250
    b.run(350)
    assert b.system.neighbours.builds > builds_before  # a rebuild happened after the restore
    fa, fb = _arrays(full), _arrays(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        assert np.array_equal(fa[k], fb[k]), k
    assert full.energy() == b.energy()


def test_callback_at_complete_steps_and_ctrl_c():
    # a process started in the background (nohup, `cmd &`) inherits SIGINT ignored: start from
    # Python's own handler, as an interactive run has it, and give the process its own back
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _ctrl_c_after_40_steps()
    finally:
        signal.signal(signal.SIGINT, previous)


def _ctrl_c_after_40_steps() -> None:
    sim = Simulation(_system(), VelocityVerlet(2e-6))
    seen = []

    def cb(s):
        seen.append(s.step)
        if s.step == 40:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        sim.run(100, every=10, callback=cb)
    assert seen == [10, 20, 30, 40]
    assert sim.step == 40
    ref = Simulation(_system(), VelocityVerlet(2e-6))
    ref.run(40)
    assert np.array_equal(ref.state.X, sim.state.X)
    assert np.array_equal(ref.state.V, sim.state.V)
    # the handler is restored: a SIGINT now is a normal KeyboardInterrupt
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_only_declared_effects_run():
    fr = _system(friction=True)
    nofr = _system(friction=False)
    assert fr.effects == [
        "pair:lammps+damping+tangential",
        "gravity",
        "wall:lammps+damping+tangential(lammps)",
        "rotation",
    ]
    assert nofr.effects == ["pair:lammps+damping", "gravity", "wall:lammps+damping(lammps)"]
    st = nofr.initial_state()
    assert st.W is None  # a frictionless scene never allocates ω
    assert st.T is None
    x, r, _v = _bed()
    bare = System(
        Particles(x=x, radius=r, mass=1.0),
        contact=LinearParams(Y=1e3, gamma_n=0.0),
        gravity=(0.0, 0.0),
    )
    assert bare.effects == ["pair:linear"]  # g = 0: no gravity term; no wall: no wall code


def _clump(centre, L=3e-3, r_corner=0.75e-3):
    """The paper's grain: four corner spheres (radius r) on a square of side L and a middle
    sphere of radius L/√2 - r; bonds: 4 edges (rest L) and 4 spokes (rest L/√2)."""
    c = np.asarray(centre)
    corners = c + 0.5 * L * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    x = np.vstack([corners, c])
    radius = np.array([r_corner] * 4 + [L / math.sqrt(2) - r_corner])
    edges = [(0, 1), (1, 2), (2, 3), (3, 0)]
    spokes = [(k, 4) for k in range(4)]
    i, j = np.array(edges + spokes).T
    rest = np.array([L] * 4 + [L / math.sqrt(2)] * 4)
    return x, radius, i, j, rest


def test_clump_at_rest_stays_at_rest_and_bond_force_by_hand():
    x, radius, i, j, rest = _clump((0.0, 0.0))
    mass = 2500 * math.pi * radius**2 * 1e-3
    bonds = Bonds.create(i, j, rest, alpha=1e4, gamma=0.5 * 3e4 * mass[0])
    law = LinearParams(Y=1e4, gamma_n=1.5e4)
    system = System(
        Particles(x=x, radius=radius, mass=mass, mol=1), contact=law, bonds=bonds, skin=1e-4
    )
    assert system.effects == ["pair:linear+damping", "bonds"]
    sim = Simulation(system, VelocityVerlet(1e-6))
    # corner-middle pairs touch exactly (r_m = L/√2 - r): no contact force at rest either
    sim.run(1000)
    assert np.abs(sim.state.X - x.T).max() < 1e-15  # at rest to round-off of the coordinates
    # one stretched, moving bond by hand: F_i = [α (C - r) - γ_b r̂·v_ij] r̂
    b = Bonds.create([0], [1], [1e-3], alpha=2.0, gamma=0.3)
    X = np.array([[0.0, 1.1e-3], [0.0, 0.0]])
    V = np.array([[0.0, 0.01], [0.0, 0.0]])
    fb, dx, _dy = b.forces(X, V)
    expected = 2.0 * (1e-3 - 1.1e-3) - 0.3 * (-1.0) * (-0.01)  # r̂ = -x, r̂·v_ij = 0.01
    # F_i along -x: (dx * fb) with dx = -1.1e-3
    assert dx[0] * fb[0] == pytest.approx(-expected, rel=1e-14)


def test_rough_wall_drags_a_frictionless_grain():
    """Frictionless grain (linear law, no tangential force) on a ring of wall spheres turning
    counter-clockwise: the bumps carry it up the right side (φ grows from -π/2)."""
    R_d, r_w, count = 0.01, 0.5e-3, 80
    ring = ring_positions(R_d, r_w, count)
    omega = 2.0
    grain = np.array([[0.0, -(R_d - R) + 2e-5]])
    x = np.vstack([ring, grain])
    n = len(x)
    motion = np.array([PRESCRIBED] * count + [0])
    radius = np.array([r_w] * count + [R])
    mass = np.array([np.inf] * count + [M])
    rot = RigidRotation(np.arange(count), ring, omega)
    _x0, _y0, vx, vy, _ = rot.at(0.0)
    v = np.zeros((n, 2))
    v[:count, 0], v[:count, 1] = vx, vy
    law = LinearParams(Y=200.0, gamma_n=1.5e4)
    system = System(
        Particles(x=x, radius=radius, mass=mass, v=v, motion=motion),
        contact=law,
        prescribed=rot,
        gravity=(0.0, -9.81),
        skin=1e-4,
        track_energy=True,
    )
    assert "prescribed" in system.effects
    assert not system.rotation
    sim = Simulation(system, VelocityVerlet(2e-6))
    sim.run(50_000)  # 0.1 s: the ring turns by 0.2 rad
    st = sim.state
    phi = math.atan2(st.X[1, -1], st.X[0, -1])
    assert phi + math.pi / 2 > 0.05  # dragged counter-clockwise by > 0.05 rad
    # the ring is where the prescription puts it, exactly
    xr, yr, *_ = rot.at(st.t)
    assert np.array_equal(st.X[0, :count], xr)
    assert np.array_equal(st.X[1, :count], yr)
    assert sim.energy()["wall_work_J"] > 0  # the wall did work on the grain
