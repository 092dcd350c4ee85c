"""Pair and wall contacts evaluated through one call of the law (a mixed batch) give exactly the
forces, torques and dissipated powers of two separate calls.

Exact equality is the right tolerance: every contact goes through the same IEEE operations in
both evaluations (a per-contact parameter equal to a scalar broadcast gives the same results,
the wall's torque arm R_i - 0 is R_i, a zero spin of the wall adds nothing), and the forces are
summed in the same order (pairs by bincount, then gravity, then the wall). Only the sign of an
exact zero may differ, which ``np.array_equal`` does not see.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference_impl.integrators import Gear, VelocityVerlet
from reference_impl.laws import LammpsParams, LiggghtsParams, PaperParams
from reference_impl.simulation import Simulation
from reference_impl.system import Particles, System
from reference_impl.walls import SmoothDrum

R_DRUM = 0.012


def _bed(n=40, seed=3):
    rng = np.random.default_rng(seed)
    pts = []
    a = 2.02e-3
    for iy in range(10):
        for ix in range(-5, 6):
            p = (a * (ix + 0.5 * (iy % 2)), -R_DRUM + 0.98e-3 + a * math.sqrt(3) / 2 * iy)
            if math.hypot(*p) < R_DRUM - 0.97e-3:
                pts.append(p)
    x = np.array(pts[:n])
    v = rng.standard_normal((n, 2)) * 0.05
    r = rng.uniform(0.95e-3, 1.05e-3, n)
    types = np.where(r > 1e-3, 2, 1)
    return x, r, v, types


def _params(law, friction, scale):
    f = 1.0 if friction else 0.0
    if law == "paper":
        return PaperParams(Y=3e5 * scale, gamma_n=1.5e4, gamma_s=3e4 * f, mu=0.5 * f)
    if law == "lammps":
        return LammpsParams(K=3e5 * scale, eta=1.5e4, x_t=2.0 * f, mu=0.5 * f, floor="zero")
    return LiggghtsParams(kn=3e5 * scale, gamman=4e5, gammat=8e5 * f, mu=0.5 * f)


def _system(law, convention, friction, table):
    x, r, v, types = _bed()
    parts = Particles(x=x, radius=r, mass=4 / 3 * np.pi * r**3 * 2500, v=v, type=types,
                      inertia_factor=0.4)
    pair = _params(law, friction, 1.0)
    if table:  # one value per type pair: per-contact parameter arrays
        pair = {(1, 1): pair, (1, 2): _params(law, friction, 1.3),
                (2, 2): _params(law, friction, 0.8)}
    wall = _params(law, friction, 1.7)  # the wall's own stiffness
    return System(parts, contact=pair, wall=SmoothDrum(R_DRUM, 0.8, convention=convention),
                  wall_contact=wall, gravity=(0.0, -9.81), skin=5e-5, track_energy=True)


def _evaluate(system, st, dt, fused):
    system._kernel = None  # the general evaluation (the batch kernel is tested below)
    system._fused = fused
    system._effects["wall"].fused = fused
    system.compute_forces(st, dt)
    out = {"F": st.F.copy(), "powers": np.array([system.powers[k] for k in sorted(system.powers)])}
    if st.T is not None:
        out["T"] = st.T.copy()
    return out


@pytest.mark.parametrize("table", [False, True], ids=["one-law", "per-type"])
@pytest.mark.parametrize("friction", [True, False], ids=["friction", "frictionless"])
@pytest.mark.parametrize(("law", "convention"), [("paper", "exact"), ("lammps", "lammps"),
                                                 ("liggghts", "liggghts_primitive"),
                                                 ("liggghts", "exact")])
def test_one_law_call_equals_two(law, convention, friction, table):
    system = _system(law, convention, friction, table)
    assert system._fused
    sim = Simulation(system, VelocityVerlet(2e-6))
    wall = system._effects["wall"]
    compared = 0
    for _ in range(20):  # the bed falls onto the turning wall, bounces, settles
        sim.run(20)
        st = sim.state
        touching = wall.drum.contacts(st.X[0, wall.cand], st.X[1, wall.cand], wall.R)
        fused = _evaluate(system, st, sim.dt, True)
        separate = _evaluate(system, st, sim.dt, False)
        for k in fused:
            assert np.array_equal(fused[k], separate[k]), k
        compared += touching.index.size > 0
        system._fused = True
        wall.fused = True
    assert compared > 0  # states with both kinds of contact were compared


# --------------------------------------------------------------------------- the batch kernel


def _kernel_system(convention, friction, table, floor, centre, wall=True, rotation=None,
                   energy=False):
    x, r, v, types = _bed()
    x = x + np.array(centre)
    w = np.random.default_rng(11).standard_normal(r.size) * 30.0
    parts = Particles(x=x, radius=r, mass=4 / 3 * np.pi * r**3 * 2500, v=v, omega=w,
                      type=types, inertia_factor=0.4)
    f = 1.0 if friction else 0.0

    def p(scale):
        return LammpsParams(K=3e5 * scale, eta=1.5e4, x_t=2.0 * f, mu=0.5 * f, floor=floor)

    pair = {(1, 1): p(1.0), (1, 2): p(1.3), (2, 2): p(0.8)} if table else p(1.0)
    wall_p = {1: p(1.7), 2: p(1.5)} if table else p(1.7)
    drum = SmoothDrum(R_DRUM, 0.8, centre=centre, convention=convention) if wall else None
    return System(parts, contact=pair, wall=drum, wall_contact=wall_p if wall else None,
                  gravity=(0.0, -9.81), skin=5e-5, rotation=rotation, track_energy=energy)


KERNEL_CASES = {
    "lammps-wall": dict(convention="lammps", friction=True, table=True, floor="zero",
                        centre=(0.0, 0.0)),
    "lammps-wall-one-law-no-floor": dict(convention="lammps", friction=True, table=False,
                                         floor="none", centre=(0.0, 0.0)),
    "lammps-wall-off-centre": dict(convention="lammps", friction=True, table=True,
                                   floor="zero", centre=(1e-3, -2e-3)),
    "exact-wall": dict(convention="exact", friction=True, table=True, floor="zero",
                       centre=(0.0, 0.0)),
    "exact-wall-off-centre": dict(convention="exact", friction=True, table=False,
                                  floor="none", centre=(-3e-3, 1e-3)),
    "frictionless": dict(convention="lammps", friction=False, table=True, floor="zero",
                         centre=(0.0, 0.0)),
    "frictionless-with-rotation": dict(convention="lammps", friction=False, table=False,
                                       floor="zero", centre=(0.0, 0.0), rotation=True),
    "no-wall": dict(convention="lammps", friction=True, table=True, floor="zero",
                    centre=(0.0, 0.0), wall=False),
    "lammps-wall-energy": dict(convention="lammps", friction=True, table=True, floor="zero",
                               centre=(0.0, 0.0), energy=True),
    "exact-wall-energy-no-floor": dict(convention="exact", friction=True, table=False,
                                       floor="none", centre=(1e-3, 0.0), energy=True),
    "frictionless-energy": dict(convention="lammps", friction=False, table=True, floor="zero",
                                centre=(0.0, 0.0), energy=True),
}


@pytest.mark.parametrize("integrator", ["verlet", "gear"])
@pytest.mark.parametrize("case", list(KERNEL_CASES))
def test_batch_kernel_equals_general_path(case, integrator):
    """:mod:`reference_impl.fused` and the general evaluation (one law call per batch, or pairs
    and wall apart) give the same bytes of x, v, ω, F and τ at every step: a bed falling onto
    the turning wall, contacts forming and breaking, neighbour rebuilds."""
    sims = []
    for kernel in (True, False):
        system = _kernel_system(**KERNEL_CASES[case])
        assert system._kernel is not None
        if not kernel:
            system._kernel = None
        integ = VelocityVerlet(2e-6) if integrator == "verlet" else Gear(5e-7, q=6, q_rot=4)
        sims.append(Simulation(system, integ))
    a, b = sims
    for _ in range(300):
        a.run(1)
        b.run(1)
        for name in ("X", "V", "F", "W", "T"):
            x, y = getattr(a.state, name), getattr(b.state, name)
            assert (x is None) == (y is None)
            if x is not None:
                assert x.tobytes() == y.tobytes(), (name, a.step)
        if a.system.track_energy:
            for key in a.ledger:
                assert repr(a.system.powers[key]) == repr(b.system.powers[key]), (key, a.step)
                assert repr(a.ledger[key]) == repr(b.ledger[key]), (key, a.step)
    if a.system.track_energy:
        assert a.ledger["normal"] > 0.0
    kern = a.system._kernel
    assert kern.in_use
    assert kern.K > 0
    if KERNEL_CASES[case].get("wall", True):
        assert kern.kp < kern.K  # wall contacts were in the batch


@pytest.mark.parametrize("convention", ["exact", "lammps"])
@pytest.mark.parametrize("centre", [(0.0, 0.0), (2e-3, -1e-3)])
@pytest.mark.parametrize(("step", "setup"), [(0, True), (7, False), (123456, False)])
def test_candidate_rows_equal_contact_rows(convention, centre, step, setup):
    """SmoothDrum.candidate_rows gives, for the touching grains, the bytes of contact_rows:
    ξ = R_i - gap, n = delta (1/gap), v_wall."""
    rng = np.random.default_rng(4)
    drum = SmoothDrum(R_DRUM, 0.37, centre=centre, convention=convention)
    k = 500
    phi = rng.uniform(0, 2 * np.pi, k)
    rad = R_DRUM - rng.uniform(-0.2e-3, 1.5e-3, k)
    X = np.vstack([centre[0] + rad * np.cos(phi), centre[1] + rad * np.sin(phi)])
    radius = rng.uniform(0.9e-3, 1.1e-3, k)
    index, xi, n, vw, gap = drum.contact_rows(X, radius, step=step, dt=2e-6, setup=setup)
    assert 0 < index.size < k
    X6 = X[[0, 1, 1, 0, 0, 1]]
    g, d, v = np.empty(k), np.empty((2, k)), np.empty((2, k))
    drum.candidate_rows(X6, g, d, v, step=step, dt=2e-6, setup=setup)
    touch = (g >= 0.0) & (g < radius)
    assert np.array_equal(np.flatnonzero(touch), index)
    assert g[index].tobytes() == gap.tobytes()
    assert (radius[index] - g[index]).tobytes() == xi.tobytes()
    assert (d[:, index] * (1.0 / g[index])).tobytes() == n.tobytes()
    if vw is None:
        assert not v.any()
    else:
        assert v[:, index].tobytes() == vw.tobytes()
