"""Contact laws against hand computation, and the conservation properties of their pair sums.

Hand computations are scalar Python (``math``) re-statements of each law's docstring formula;
the vectorised law must agree to float64 round-off (rtol 1e-14: a handful of operations, each
rounded to 1.1e-16, and no cancellation in these configurations).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference_impl import laws as L
from reference_impl.system import Particles, System

RTOL = 1e-14  # float64 round-off over ~10 operations (see module docstring)

# one pair: j at the origin, i on +x, overlap 1e-5 m; n = (1, 0), t = (0, 1)
R_I, R_J = 1.0e-3, 1.5e-3
M_I, M_J = 1.0e-5, 2.0e-5
XI = 1.0e-5
V_IJ = (-0.01, 0.02)  # approaching at 0.01 m/s, sliding +t at 0.02 m/s
W_I, W_J = 3.0, -5.0
M_EFF = M_I * M_J / (M_I + M_J)
R_EFF = R_I * R_J / (R_I + R_J)


def _pair(
    law, params, *, xi=XI, v=V_IJ, wi=W_I, wj=W_J, wall=False, R_j=R_J, m_eff=M_EFF, R_eff=R_EFF
):
    return law(
        np.array([xi]),
        np.array([[1.0, 0.0]]),
        np.array([v]),
        np.array([wi]),
        None if wall else np.array([wj]),
        np.array([R_I]),
        np.array([R_j]),
        np.array([m_eff]),
        np.array([R_eff]),
        params,
        wall=wall,
        powers=True,
    )


def _close(a, b):
    assert a == pytest.approx(b, rel=RTOL, abs=0.0)


def _coulomb(v_t, cap, gamma):
    mag = min(gamma * abs(v_t), cap)
    return -math.copysign(mag, v_t), gamma * abs(v_t) > cap


@pytest.mark.parametrize("mu", [10.0, 0.01], ids=["viscous", "coulomb"])
def test_paper_law_by_hand(mu):
    p = L.PaperParams(Y=1e4, gamma_n=1.5e4, gamma_s=3e4, mu=mu)
    res = _pair(L.paper, p)
    Fn = 1e4 * XI**1.5 + 1.5e4 * M_EFF * 0.01  # v_n = +0.01 (approach)
    v_t = 0.02 - (R_I * W_I + R_J * W_J)
    Ft, sliding = _coulomb(v_t, mu * Fn, 3e4 * M_EFF)
    _close(res.F_n[0], Fn)
    _close(res.F_t[0], Ft)
    assert bool(res.sliding[0]) == sliding == (mu < 1)
    _close(res.torque_i[0], -R_I * Ft)
    _close(res.torque_j[0], -R_J * Ft)


@pytest.mark.parametrize("mu", [10.0, 0.01], ids=["viscous", "coulomb"])
def test_lammps_law_by_hand(mu):
    K = 1e4 / math.sqrt(R_EFF)
    p = L.LammpsParams(K=K, eta=1.5e4, x_t=2.0, mu=mu)
    res = _pair(L.lammps, p)
    Fn = K * math.sqrt(XI * R_EFF) * XI + 1.5e4 * M_EFF * 0.01
    v_t = 0.02 - (R_I * W_I + R_J * W_J)
    Ft, sliding = _coulomb(v_t, mu * Fn, 2.0 * 1.5e4 * M_EFF)
    _close(res.F_n[0], Fn)
    _close(res.F_t[0], Ft)
    assert bool(res.sliding[0]) == sliding == (mu < 1)
    _close(res.torque_i[0], -(R_I - XI / 2) * Ft)
    _close(res.torque_j[0], -(R_J - XI / 2) * Ft)


@pytest.mark.parametrize("mu", [10.0, 0.01], ids=["viscous", "coulomb"])
def test_liggghts_law_by_hand(mu):
    p = L.LiggghtsParams(kn=3e5, gamman=2e5, gammat=4e5, mu=mu)
    res = _pair(L.liggghts, p)
    s = math.sqrt(R_EFF * XI)
    Fn = 3e5 * s * XI + 2e5 * s * M_EFF * 0.01
    c_i, c_j = R_I - XI / 2, R_J - XI / 2
    v_t = 0.02 - (c_i * W_I + c_j * W_J)
    Ft, sliding = _coulomb(v_t, mu * Fn, 4e5 * s * M_EFF)
    _close(res.F_n[0], Fn)
    _close(res.F_t[0], Ft)
    assert bool(res.sliding[0]) == sliding == (mu < 1)
    _close(res.torque_i[0], -c_i * Ft)
    _close(res.torque_j[0], -c_j * Ft)


def test_linear_law_by_hand():
    p = L.LinearParams(Y=1e4, gamma_n=1.5e4)
    res = _pair(L.linear, p)
    _close(res.F_n[0], 1e4 * XI + 1.5e4 * M_EFF * 0.01)
    assert res.F_t is None
    assert res.torque_i is None


@pytest.mark.parametrize("mu", [10.0, 0.01], ids=["viscous", "coulomb"])
def test_lammps_wall_by_hand(mu):
    """Wall: R_j = -2 R_drum enters R_eff, m_eff = m_i, torque and velocity arm R_i."""
    R_drum = 0.08
    R_w = -2 * R_drum
    Reff = float(L.wall_effective_radius("lammps", np.array(R_I), R_w))
    _close(Reff, R_I * 2 * R_drum / (2 * R_drum - R_I))
    K = 1e4 / math.sqrt(Reff)
    p = L.LammpsParams(K=K, eta=1.5e4, x_t=2.0, mu=mu)
    res = _pair(L.lammps, p, wall=True, R_j=R_w, m_eff=M_I, R_eff=Reff)
    Fn = K * math.sqrt(XI * Reff) * XI + 1.5e4 * M_I * 0.01
    v_t = 0.02 - R_I * W_I
    Ft, _ = _coulomb(v_t, mu * Fn, 2.0 * 1.5e4 * M_I)
    _close(res.F_n[0], Fn)
    _close(res.F_t[0], Ft)
    _close(res.torque_i[0], -R_I * Ft)
    assert res.torque_j is None


@pytest.mark.parametrize("law", ["paper", "liggghts"])
def test_wall_by_hand_other_laws(law):
    """paper: arm R_i, m_eff = m_i; liggghts: R* = R_i, contact radius R_i - ξ/2."""
    mu = 0.01
    if law == "paper":
        p = L.PaperParams(Y=1e4, gamma_n=1.5e4, gamma_s=3e4, mu=mu)
        res = _pair(L.paper, p, wall=True, R_j=-0.16, m_eff=M_I, R_eff=R_I)
        Fn = 1e4 * XI**1.5 + 1.5e4 * M_I * 0.01
        arm = R_I
        gamma = 3e4 * M_I
    else:
        p = L.LiggghtsParams(kn=3e5, gamman=2e5, gammat=4e5, mu=mu)
        res = _pair(L.liggghts, p, wall=True, R_j=-0.16, m_eff=M_I, R_eff=R_I)
        s = math.sqrt(R_I * XI)
        Fn = 3e5 * s * XI + 2e5 * s * M_I * 0.01
        arm = R_I - XI / 2
        gamma = 4e5 * s * M_I
    v_t = 0.02 - arm * W_I
    Ft, _ = _coulomb(v_t, mu * Fn, gamma)
    _close(res.F_n[0], Fn)
    _close(res.F_t[0], Ft)
    _close(res.torque_i[0], -arm * Ft)


@pytest.mark.parametrize("name", ["paper", "lammps", "liggghts", "linear"])
def test_floor_zero_clamps_total_normal_force(name):
    """Separating fast: the dashpot outweighs the spring; "zero" clamps F_n and so friction."""
    params = {
        "paper": L.PaperParams(1e4, 1.5e4, 3e4, 0.5, floor="zero"),
        "lammps": L.LammpsParams(1e4 / math.sqrt(R_EFF), 1.5e4, 2.0, 0.5, floor="zero"),
        "liggghts": L.LiggghtsParams(3e5, 2e5, 4e5, 0.5, floor="zero"),
        "linear": L.LinearParams(1e4, 1.5e4, floor="zero"),
    }[name]
    none = L.PARAMS[name](**{**params.__dict__, "floor": "none"})
    v = (10.0, 0.02)  # separating at 10 m/s
    r0 = _pair(L.LAWS[name], none, v=v)
    r1 = _pair(L.LAWS[name], params, v=v)
    assert r0.F_n[0] < 0.0
    assert r1.F_n[0] == 0.0
    if r1.F_t is not None:
        assert r0.F_t[0] != 0.0  # "none": cap mu |F_n| of the attractive force
        assert r1.F_t[0] == 0.0
    # the floor dissipates the elastic energy it removes: P = F_el vnnr >= 0
    _close(r1.P_normal[0], r1.F_n_elastic[0] * 10.0)


def _random_contacts(rng, k=500):
    n = rng.standard_normal((k, 2))
    n /= np.linalg.norm(n, axis=1)[:, None]
    R_i = rng.uniform(0.7e-3, 1.3e-3, k)
    R_j = rng.uniform(0.7e-3, 1.3e-3, k)
    return dict(
        xi=rng.uniform(1e-7, 1e-4, k),
        n=n,
        v_ij=rng.standard_normal((k, 2)) * 0.1,
        omega_i=rng.standard_normal(k) * 50,
        omega_j=rng.standard_normal(k) * 50,
        R_i=R_i,
        R_j=R_j,
        m_eff=rng.uniform(1e-6, 1e-5, k),
        R_eff=R_i * R_j / (R_i + R_j),
    )


ALL_TANGENTIAL = {
    "paper": L.PaperParams(1e4, 1.5e4, 3e4, 0.5),
    "lammps": L.LammpsParams(3e5, 1.5e4, 2.0, 0.5),
    "liggghts": L.LiggghtsParams(3e5, 2e5, 4e5, 0.5),
}


@pytest.mark.parametrize("name", sorted(ALL_TANGENTIAL))
@pytest.mark.parametrize("wall", [False, True])
def test_friction_never_injects_energy(name, wall):
    """F_t · v_t <= 0 per contact, with v_t the law's own relative surface velocity."""
    rng = np.random.default_rng(1)
    c = _random_contacts(rng)
    p = ALL_TANGENTIAL[name]
    if wall:
        c["omega_j"] = None
    res = L.LAWS[name](**c, params=p, wall=wall)
    nx, ny = c["n"][:, 0], c["n"][:, 1]
    vt = c["v_ij"][:, 1] * nx - c["v_ij"][:, 0] * ny
    half = 0.5 * c["xi"] if name == "liggghts" else 0.0
    spin = (c["R_i"] - half) * c["omega_i"]
    if not wall:
        spin = spin + (c["R_j"] - half) * c["omega_j"]
    v_t = vt - spin
    assert np.all(res.F_t * v_t <= 0.0)
    assert np.any(res.F_t != 0.0)  # the check is not vacuous
    assert np.any(res.sliding)  # both branches occur
    assert np.any(~res.sliding)


def _random_packing(rng, n=60):
    """Discs on a jittered square lattice with spacing below 2R: many contacts."""
    side = int(np.ceil(np.sqrt(n)))
    g = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:n]
    x = g * 1.9e-3 + rng.uniform(-1e-4, 1e-4, (n, 2)) + 0.01
    radius = rng.uniform(0.95e-3, 1.05e-3, n)
    mass = 2500 * np.pi * radius**2 * 1e-3
    v = rng.standard_normal((n, 2)) * 0.05
    w = rng.standard_normal(n) * 20.0
    return Particles(x=x, radius=radius, mass=mass, v=v, omega=w, inertia_factor=0.5)


@pytest.mark.parametrize("name", sorted(ALL_TANGENTIAL))
def test_newton_third_law_and_angular_momentum(name):
    """Σ F = 0; Σ (r × F + τ) = 0 for arm R - ξ/2 (lammps, liggghts), = -Σ ξ F_t for arm R."""
    rng = np.random.default_rng(2)
    parts = _random_packing(rng)
    system = System(parts, contact=ALL_TANGENTIAL[name], skin=1e-4)
    st = system.initial_state()
    system.compute_forces(st, 1e-6, setup=True)
    F, T, X = st.F, st.T, st.X
    scale_F = float(np.abs(F).sum())
    assert scale_F > 0.0
    # round-off: each component is a sum of ~4 terms of size |F|, each rounded to 1.1e-16
    assert abs(F[0].sum()) <= 1e-14 * scale_F
    assert abs(F[1].sum()) <= 1e-14 * scale_F
    dL = float(np.sum(X[0] * F[1] - X[1] * F[0] + T))
    scale_L = float(np.sum(np.abs(X[0] * F[1]) + np.abs(X[1] * F[0]) + np.abs(T)))
    if name == "paper":
        # the paper's residual: -Σ ξ F_t over the contacts
        e = system._effects["pair"]
        dx = X[:, e.I] - X[:, e.J]
        r = np.sqrt((dx**2).sum(0))
        touch = r < e.radsum
        xi = (e.radsum - r)[touch]
        n = (dx / r)[:, touch]
        vij = (st.V[:, e.I] - st.V[:, e.J])[:, touch]
        res = L.paper(
            xi,
            n.T,
            vij.T,
            st.W[e.I][touch],
            st.W[e.J][touch],
            e.Ri[touch],
            e.Rj[touch],
            e.meff[touch],
            e.Reff[touch],
            ALL_TANGENTIAL[name],
        )
        expected = -float(np.sum(xi * res.F_t))
        assert abs(expected) > 1e-9 * scale_L  # the residual is not round-off
        assert dL == pytest.approx(expected, rel=1e-10, abs=1e-15 * scale_L)
    else:
        # lever arms cancel exactly in exact arithmetic: round-off relative to the terms
        assert abs(dL) <= 1e-14 * scale_L


def test_params_are_validated():
    with pytest.raises(ValueError, match=r"LammpsParams\.mu = -0\.5"):
        L.LammpsParams(K=1.0, eta=1.0, x_t=1.0, mu=-0.5)
    with pytest.raises(ValueError, match=r"PaperParams\.floor"):
        L.PaperParams(1.0, 1.0, 1.0, 0.5, floor="clamp")


def test_effective_mass_with_an_immovable_partner():
    assert L.effective_mass(np.array([2.0]), np.array([np.inf]))[0] == 2.0
    _close(float(L.effective_mass(np.array([2.0]), np.array([3.0]))[0]), 6.0 / 5.0)


def test_per_type_pair_coefficients_make_lammps_exact_with_radius_levels():
    """One K = Y / sqrt(R_eff) per pair of radius levels: the lammps law equals the paper's
    Y ξ^{3/2} (docs/engines.md: 'exact with radius levels'); checks the per-type-pair tables."""
    rng = np.random.default_rng(7)
    parts = _random_packing(rng)
    levels = np.array([0.96e-3, 1.0e-3, 1.04e-3])
    kind = rng.integers(0, 3, parts.n)
    parts.radius[:] = levels[kind]
    parts.type[:] = kind + 1
    parts.v[:] = 0.0
    Y = 1e4
    table = {}
    for a in range(3):
        for b in range(a, 3):
            Reff = float(L.effective_radius(levels[a], levels[b]))
            table[(a + 1, b + 1)] = L.LammpsParams(K=Y / math.sqrt(Reff), eta=0.0, x_t=0.0, mu=0.0)
    lam = System(parts, contact=table, skin=1e-4, rotation=False)
    pap = System(parts, contact=L.PaperParams(Y, 0.0, 0.0, 0.0), skin=1e-4)
    s1, s2 = lam.initial_state(), pap.initial_state()
    lam.compute_forces(s1, 1e-6, setup=True)
    pap.compute_forces(s2, 1e-6, setup=True)
    e = lam._effects["pair"]
    d = s1.X[:, e.I] - s1.X[:, e.J]
    touching = np.sqrt((d**2).sum(0)) < e.radsum
    pairs = {tuple(sorted(p)) for p in zip(kind[e.I[touching]], kind[e.J[touching]], strict=True)}
    assert len(pairs) >= 4  # several type pairs are in contact
    scale = np.abs(s2.F).max()
    assert scale > 0
    # K sqrt(R_eff ξ) ξ vs Y ξ sqrt(ξ): equal up to the rounding of Y / sqrt(R_eff) (1e-15)
    assert np.abs(s1.F - s2.F).max() <= 1e-13 * scale
