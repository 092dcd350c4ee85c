"""reference_impl.rigid: rigid five-sphere bodies (no drumgen import: the reference stands
alone). Body mass and inertia from the spheres; free motion exact; a collision between two
bodies conserves momentum and angular momentum; contacts inside a body never act; m_eff of the
bodies on request; checkpoints continue bit for bit; Gear and bad inputs are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference_impl.errors import ReferenceImplError
from reference_impl.integrators import Gear, VelocityVerlet
from reference_impl.laws import LinearParams
from reference_impl.rigid import RigidClumpSystem
from reference_impl.simulation import Simulation
from reference_impl.system import PRESCRIBED, Particles, System

L_SIDE = 0.003
R_C = L_SIDE / 4.0
R_M = L_SIDE / math.sqrt(2.0) - R_C
RHO = 2500.0


def clump(cx: float, cy: float, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions (5, 2) and radii (5,) of one clump (corners, then the middle)."""
    h = 0.5 * L_SIDE
    c, s = math.cos(angle), math.sin(angle)
    corners = np.array([[h, h], [-h, h], [-h, -h], [h, -h]]) @ np.array([[c, s], [-s, c]])
    offsets = np.vstack([corners, [[0.0, 0.0]]])
    return offsets + np.array([cx, cy]), np.array([R_C, R_C, R_C, R_C, R_M])


def particles(centres, velocities=None, spins=None, k: float = 0.4, extra=None) -> Particles:  # type: ignore[no-untyped-def]
    xs, rs, mols = [], [], []
    for n, (cx, cy, a) in enumerate(centres):
        x, r = clump(cx, cy, a)
        xs.append(x)
        rs.append(r)
        mols.append(np.full(5, n + 1))
    x, r, mol = np.vstack(xs), np.concatenate(rs), np.concatenate(mols)
    if extra is not None:
        x, r, mol = np.vstack([x, extra[0]]), np.concatenate([r, extra[1]]), np.concatenate(
            [mol, np.zeros(len(extra[1]), int)])
    mass = 4.0 / 3.0 * math.pi * r**3 * RHO
    v = np.zeros_like(x)
    w = np.zeros(len(r))
    for n in range(len(centres)):
        sel = slice(5 * n, 5 * n + 5)
        vx, vy = (velocities[n][:2] if velocities is not None else (0.0, 0.0))
        om = velocities[n][2] if velocities is not None else 0.0
        xc = np.average(x[sel], axis=0, weights=mass[sel])
        v[sel, 0] = vx - om * (x[sel, 1] - xc[1])
        v[sel, 1] = vy + om * (x[sel, 0] - xc[0])
        w[sel] = om if spins is None else spins[n]
    motion = np.zeros(len(r), np.int8)
    if extra is not None and len(extra) > 2:
        motion[-len(extra[1]):] = extra[2]
    return Particles(x=x, radius=r, mass=mass, v=v, omega=w, mol=mol, motion=motion,
                     inertia_factor=k)


def rigid(parts: Particles, **kw) -> RigidClumpSystem:  # type: ignore[no-untyped-def]
    law = kw.pop("contact", LinearParams(Y=1e4, gamma_n=1.5e4))
    return RigidClumpSystem(System(parts, contact=law, exclude_same_mol=True, skin=2e-4),
                            **kw)


def test_mass_and_inertia_from_the_spheres() -> None:
    parts = particles([(0.0, 0.0, 0.3)], k=0.5)
    b = rigid(parts).bodies
    m = parts.mass
    assert b.mass[0] == pytest.approx(m.sum(), rel=1e-15)
    d2 = 2 * (L_SIDE / 2) ** 2  # corners at L/√2 from the centre
    expected = 4 * m[0] * d2 + 0.5 * np.sum(m * parts.radius**2)
    assert b.inertia[0] == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("rotation", ["exact", "richardson"])
def test_free_body_moves_and_turns_uniformly(rotation: str) -> None:
    """No forces: the centre moves at V, the body turns at ω; after n steps every sphere is at
    the rigid motion's exact place (exact: to round-off; Richardson: its O((ω dt)³) per step,
    here (1e-3)³ rad per step)."""
    om, dt, n = 50.0, 2e-5, 1000
    parts = particles([(0.0, 0.0, 0.3)], velocities=[(0.01, -0.02, om)])
    sim = Simulation(rigid(parts, rotation=rotation), VelocityVerlet(dt))
    sim.run(n)
    t = n * dt
    x0 = parts.x
    xc0 = np.average(x0, axis=0, weights=parts.mass)
    ang = om * t
    c, s = math.cos(ang), math.sin(ang)
    d = x0 - xc0
    turned = np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]])
    want = xc0 + np.array([0.01 * t, -0.02 * t]) + turned
    err = np.abs(sim.state.x - want).max()
    bound = 1e-15 if rotation == "exact" else n * (om * dt) ** 3 * L_SIDE
    assert err <= bound + 100 * np.finfo(float).eps * L_SIDE, err


def test_initial_angular_momentum_counts_the_spheres_spin() -> None:
    """L = Σ m (d × v) + Σ I_i ω_i, ω = L/I: spheres spinning with the body (ω_i = Ω) give the
    body Ω; spheres not spinning give Ω Σ m d² / I (fix rigid/small's reading)."""
    om = 10.0
    for spins, expect in ((None, 1.0), ([0.0], None)):
        parts = particles([(0.0, 0.0, 0.0)], velocities=[(0.0, 0.0, om)], spins=spins)
        sysm = rigid(parts)
        st = sysm.initial_state()
        w = float(sysm.omega(st)[0])
        if expect is None:
            b = sysm.bodies
            own = float(np.sum(b.atom_inertia))
            expect = (b.inertia[0] - own) / b.inertia[0]
        assert w == pytest.approx(om * expect, rel=1e-14)


def test_collision_conserves_momentum_and_angular_momentum() -> None:
    """Two bodies collide off-centre: total momentum and angular momentum about the origin
    are conserved (pair forces are equal and opposite along the line of centres of the two
    touching spheres) to round-off; the bodies separate."""
    parts = particles([(-0.0035, 0.0004, 0.2), (0.0035, -0.0004, -0.5)],
                      velocities=[(0.3, 0.0, 5.0), (-0.3, 0.0, -2.0)])
    sysm = rigid(parts)
    sim = Simulation(sysm, VelocityVerlet(1e-6))

    def totals() -> tuple[np.ndarray, float]:
        e = sim.state.extra
        b = sysm.bodies
        p = (b.mass * e["body_v"]).sum(axis=1)
        lz = float(np.sum(b.mass * (e["body_x"][0] * e["body_v"][1]
                                    - e["body_x"][1] * e["body_v"][0]) + e["body_L"]))
        return p, lz

    p0, l0 = totals()
    touched = False
    for _ in range(40):
        sim.run(100)
        touched |= bool(np.any(sim.state.f != 0.0))
    p1, l1 = totals()
    assert touched
    scale_p = float(np.sum(sysm.bodies.mass) * 0.3)
    assert np.abs(p1 - p0).max() <= 1e-13 * scale_p
    assert abs(l1 - l0) <= 1e-12 * scale_p * 0.004
    e = sim.state.extra
    assert e["body_x"][0, 0] < e["body_x"][0, 1]
    assert e["body_v"][0, 0] < 0.0 < e["body_v"][0, 1]  # they bounced


def test_no_contact_inside_a_body() -> None:
    """A body whose corners overlap its middle sphere feels nothing: no contact inside."""
    parts = particles([(0.0, 0.0, 0.0)])
    parts.x[:4] *= 0.9  # corners pushed into the middle sphere
    sysm = rigid(parts)
    st = sysm.initial_state()
    sysm.compute_forces(st, 1e-6, setup=True)
    assert np.all(st.F == 0.0)


def test_meff_of_the_bodies() -> None:
    """A corner of a body moving onto a fixed, infinitely heavy sphere: the dashpot force is
    γ_N m_eff v_n with m_eff the body's mass ("bodies") or the corner's ("spheres")."""
    from reference_impl.walls import RigidRotation

    h = 0.5 * L_SIDE
    r_w = 0.9 * R_C
    below = np.array([[-h, -h - (R_C + r_w) + 1e-6]])  # 1 µm overlap with corner 2
    out = {}
    for meff in ("spheres", "bodies"):
        parts = particles([(0.0, 0.0, 0.0)], velocities=[(0.0, -0.1, 0.0)],
                          extra=(below, np.array([r_w]), np.array([PRESCRIBED])))
        parts.mass[-1] = np.inf
        inner = System(parts, contact=LinearParams(Y=0.0, gamma_n=1.0), exclude_same_mol=True,
                       skin=2e-4, prescribed=RigidRotation(np.array([5]), below, omega=0.0))
        sysm = RigidClumpSystem(inner, meff=meff)
        st = sysm.initial_state()
        sysm.compute_forces(st, 1e-6, setup=True)
        out[meff] = float(st.F[1, 2])
    m = particles([(0.0, 0.0, 0.0)]).mass
    # the line of centres is vertical: F_y = γ_N m_eff |v_n| = 1 × m_corner × 0.1 (upwards)
    assert out["spheres"] == pytest.approx(m[2] * 0.1, rel=1e-12)
    assert out["bodies"] / out["spheres"] == pytest.approx(float(m.sum()) / m[2], rel=1e-12)


def test_checkpoint_continues_bit_for_bit() -> None:
    parts = particles([(-0.0035, 0.0004, 0.2), (0.0035, -0.0004, -0.5)],
                      velocities=[(0.3, 0.0, 5.0), (-0.3, 0.0, -2.0)])
    a = Simulation(rigid(parts), VelocityVerlet(1e-6))
    a.run(1500)
    ck = a.checkpoint()
    a.run(1500)
    b = Simulation.from_checkpoint(rigid(parts), VelocityVerlet(1e-6), ck)
    b.run(1500)
    assert np.array_equal(a.state.X, b.state.X)
    assert np.array_equal(a.state.V, b.state.V)
    assert np.array_equal(a.state.extra["body_q"], b.state.extra["body_q"])


def test_refusals() -> None:
    parts = particles([(0.0, 0.0, 0.0)])
    with pytest.raises(ReferenceImplError, match="exclude_same_mol"):
        RigidClumpSystem(System(parts, contact=LinearParams(Y=1e4, gamma_n=0.0)))
    with pytest.raises(ReferenceImplError, match="meff"):
        rigid(parts, meff="atoms")
    with pytest.raises(ReferenceImplError, match="rotation"):
        rigid(parts, rotation="euler")
    sim = Simulation(rigid(parts), Gear(1e-6, q=6))
    with pytest.raises(ReferenceImplError, match="velocity Verlet"):
        sim.run(1)
