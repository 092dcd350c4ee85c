"""Kinetic energy of known velocities; coordination of hand-made lattices and clumps; normal
forces and the sliding criterion on hand-computed contacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.observables import make
from drumgen.observables.base import FrameData
from drumgen.observables.contacts import (
    find_contacts,
    normal_forces,
    sliding_mask,
    tangential_slip,
)

REL = 1e-12  # float64 sums over ~1000 terms


# -- kinetic energy ---------------------------------------------------------------------------


@pytest.mark.parametrize("k", [0.4, 0.5])
def test_kinetic_energy_of_a_rigidly_rotating_bed(synth, k):
    omega = 0.7
    x, y = synth.hex_bed(-0.01)
    m = synth.sphere_mass(np.full(x.size, synth.R_GRAIN))
    frame = synth.make_frame(0, x, y, vx=-omega * y, vy=omega * x,
                             omegaz=np.full(x.size, omega))
    df = make("kinetic_energy").run([frame], synth.context(omega, inertia_factor=k))
    # translation ½ Ω² Σ m r²; spin ½ k m R² Ω² per sphere
    assert df["ke_trans_J"].iloc[0] == pytest.approx(
        0.5 * omega**2 * np.sum(m * (x**2 + y**2)), rel=REL)
    assert df["ke_rot_J"].iloc[0] == pytest.approx(
        0.5 * k * x.size * m[0] * synth.R_GRAIN**2 * omega**2, rel=REL)
    assert "ke_grain_cm_J" not in df.columns


def test_rotational_energy_nan_without_inertia_rule(synth):
    frame = synth.make_frame(0, [0.0], [0.0], vx=[1.0], vy=[0.0], omegaz=[3.0])
    df = make("kinetic_energy").run([frame], synth.context(inertia_factor=None))
    m = synth.sphere_mass(np.array([synth.R_GRAIN]))[0]
    assert df["ke_trans_J"].iloc[0] == pytest.approx(0.5 * m, rel=REL)
    assert math.isnan(df["ke_rot_J"].iloc[0])


def test_clump_energy_splits_into_centre_of_mass_and_internal(synth):
    # one clump translating at V and turning rigidly at w about its centre of mass
    side, r_c = 0.004, 0.001
    r_m = side / math.sqrt(2) - r_c
    ang = math.pi / 4 + np.arange(4) * math.pi / 2
    x = np.r_[side / math.sqrt(2) * np.cos(ang), 0.0]
    y = np.r_[side / math.sqrt(2) * np.sin(ang), 0.0]
    r = np.r_[np.full(4, r_c), r_m]
    m = synth.sphere_mass(r)
    big_v, w = np.array([0.02, -0.01]), 5.0
    vx, vy = big_v[0] - w * y, big_v[1] + w * x
    frame = synth.make_frame(0, x, y, r, vx=vx, vy=vy, omegaz=np.full(5, w), mol=np.ones(5))
    df = make("kinetic_energy").run([frame], synth.context(model="clumps"))
    cm = 0.5 * m.sum() * float(big_v @ big_v)
    internal = 0.5 * w**2 * float(np.sum(m * (x**2 + y**2)))
    assert df["ke_grain_cm_J"].iloc[0] == pytest.approx(cm, rel=REL)
    assert df["ke_grain_internal_J"].iloc[0] == pytest.approx(internal, rel=1e-10)
    assert df["ke_trans_J"].iloc[0] == pytest.approx(cm + internal, rel=REL)


# -- coordination -----------------------------------------------------------------------------


def patch(n, m, r=0.001, squeeze=1e-3):
    """An n × m parallelogram of a hexagonal lattice, spacing 2r (1 - squeeze): every
    nearest-neighbour pair overlaps by 2 r squeeze."""
    a = 2 * r * (1 - squeeze)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    x = a * (i + 0.5 * j) - 0.01
    y = a * math.sqrt(3) / 2 * j - 0.01
    return x.ravel(), y.ravel()


@pytest.mark.parametrize(("n", "m"), [(2, 2), (5, 3), (10, 10)])
def test_coordination_of_a_lattice_patch(synth, n, m):
    x, y = patch(n, m)
    # bonds of an n × m parallelogram: (n-1) m + n (m-1) + (n-1)(m-1) = 3nm - 2n - 2m + 1
    bonds = 3 * n * m - 2 * n - 2 * m + 1
    df = make("coordination").run([synth.make_frame(0, x, y)], synth.context())
    assert df["n_sphere_contacts"].iloc[0] == bonds
    assert df["coordination_number"].iloc[0] == pytest.approx(2 * bonds / (n * m), rel=1e-15)


def test_touching_without_overlap_is_no_contact_unless_tolerated(synth):
    x, y = patch(3, 3, squeeze=-1e-6)  # 2 nm gaps
    ctx = synth.context()
    assert make("coordination").run([synth.make_frame(0, x, y)], ctx)["n_sphere_contacts"][0] == 0
    tol = make("coordination", tolerance=1e-8).run([synth.make_frame(0, x, y)], ctx)
    assert tol["n_sphere_contacts"].iloc[0] == 3 * 9 - 12 + 1


def clump(cx, cy, side=0.004, r_c=0.001):
    """Five spheres of one clump; the middle sphere 1 % larger than touching, so it overlaps
    the corners (these contacts inside the clump must not count)."""
    r_m = 1.01 * (side / math.sqrt(2) - r_c)
    ang = math.pi / 4 + np.arange(4) * math.pi / 2
    x = np.r_[cx + side / math.sqrt(2) * np.cos(ang), cx]
    y = np.r_[cy + side / math.sqrt(2) * np.sin(ang), cy]
    return x, y, np.r_[np.full(4, r_c), r_m]


@pytest.mark.parametrize(("gap_x", "pairs"), [(0.0059, 2), (0.0100, 0)])
def test_clump_coordination_excludes_contacts_inside_a_clump(synth, gap_x, pairs):
    # two clumps side by side: at 5.9 mm centre distance the facing corners overlap
    # (2 corner pairs: corner centres 5.9 - 4 = 1.9 mm apart, radii sum 2 mm)
    xa, ya, ra = clump(0.0, 0.0)
    xb, yb, rb = clump(gap_x, 0.0)
    frame = synth.make_frame(0, np.r_[xa, xb], np.r_[ya, yb], np.r_[ra, rb],
                             mol=np.r_[np.full(5, 7), np.full(5, 9)])
    df = make("coordination").run([frame], synth.context(model="clumps"))
    assert df["n_sphere_contacts"].iloc[0] == pairs
    assert df["n_grain_contacts"].iloc[0] == (1 if pairs else 0)
    assert df["coordination_number"].iloc[0] == (1.0 if pairs else 0.0)


# -- forces and sliding -------------------------------------------------------------------------


def pair(synth, xi=1e-5, v_rel=(0.0, 0.0), spins=(0.0, 0.0), r=0.001):
    """Sphere i at +x of sphere j with overlap xi; i moves with v_rel, j rests."""
    x = np.array([2 * r - xi, 0.0])
    return synth.make_frame(0, x, np.zeros(2), r, vx=[v_rel[0], 0.0], vy=[v_rel[1], 0.0],
                            omegaz=list(spins))


def test_normal_force_by_hand(synth):
    xi, vn = 1e-5, -0.01  # approaching at 1 cm/s
    ctx = synth.context()
    fd = FrameData.from_frame(pair(synth, xi, (vn, 0.0)), ctx)
    c = find_contacts(fd)
    m = synth.sphere_mass(np.array([synth.R_GRAIN]))[0]
    want = ctx.youngs * xi**1.5 - ctx.gamma_n_per_s * (m / 2) * vn
    assert normal_forces(fd, c, ctx)[0] == pytest.approx(want, rel=1e-10)  # ξ from 2r - ξ
    lin = synth.context(contact_law="linear")
    assert normal_forces(fd, c, lin)[0] == pytest.approx(
        lin.youngs * xi - lin.gamma_n_per_s * (m / 2) * vn, rel=1e-10)
    # separating fast: the dashpot makes F_n < 0; a "zero" floor clamps it
    fd2 = FrameData.from_frame(pair(synth, xi, (1.0, 0.0)), ctx)
    assert normal_forces(fd2, c, ctx)[0] < 0
    assert normal_forces(fd2, c, synth.context(normal_force_floor="zero"))[0] == 0.0


def test_rolling_contact_has_no_slip(synth):
    # i slides up (+y) at u while spinning at u/R: its surface at the contact (its -x side)
    # moves at u - R (u/R) = 0 against j at rest
    u = 0.03
    fd = FrameData.from_frame(pair(synth, 1e-5, (0.0, u), (u / synth.R_GRAIN, 0.0)),
                              synth.context())
    c = find_contacts(fd)
    assert tangential_slip(fd, c, synth.context())[0] == pytest.approx(0.0, abs=1e-15)


def test_sliding_threshold_and_torque_arm(synth):
    # both spheres spin at w: v_t = -(a_i + a_j) w, a = R (paper) or R - ξ/2 (lammps).
    # Choose w so that γ_S m_eff |v_t| = μ |F_n| falls between the two arms.
    xi = 1e-5
    ctx = synth.context()
    m = synth.sphere_mass(np.array([synth.R_GRAIN]))[0]
    f_n = ctx.youngs * xi**1.5
    w_paper = ctx.mu * f_n / (ctx.gamma_s_per_s * m / 2 * 2 * synth.R_GRAIN)
    w_lammps = ctx.mu * f_n / (ctx.gamma_s_per_s * m / 2 * (2 * synth.R_GRAIN - xi))
    w = 0.5 * (w_paper + w_lammps)  # above the paper's threshold, below the lammps one
    fd = FrameData.from_frame(pair(synth, xi, spins=(w, w)), ctx)
    c = find_contacts(fd)
    assert sliding_mask(fd, c, ctx).tolist() == [True]
    assert sliding_mask(fd, c, synth.context(contact_law="lammps")).tolist() == [False]
    assert sliding_mask(fd, c, synth.context(contact_law="linear")) is None
    assert sliding_mask(fd, c, synth.context(mu=0.0)) is None


def test_sliding_fraction_observable(synth):
    # two separate pairs: one rolling (no slip), one spinning fast (slides)
    r, xi, u = 0.001, 1e-5, 0.03
    x = np.array([2 * r - xi, 0.0, 0.02 + 2 * r - xi, 0.02])
    frame = synth.make_frame(0, x, np.zeros(4), r, vx=np.zeros(4), vy=[u, 0, 0, 0],
                             omegaz=[u / r, 0.0, 50.0, 50.0])
    df = make("sliding_fraction").run([frame], synth.context())
    assert df["sliding_fraction"].iloc[0] == 0.5
    df = make("sliding_fraction").run([frame], synth.context(contact_law="linear"))
    assert math.isnan(df["sliding_fraction"].iloc[0])


def test_normal_force_distribution(synth):
    x, y = patch(6, 6)
    frames = [synth.make_frame(k, x, y, vx=np.zeros(x.size), vy=np.zeros(x.size))
              for k in range(3)]
    obs = make("normal_forces")
    df = obs.run(frames, synth.context())
    # equal overlaps, no motion: every F_n = Y ξ^1.5, f = F/<F> = 1 for all contacts
    xi = 2 * synth.R_GRAIN * 1e-3
    assert df["normal_force_mean_N"].iloc[0] == pytest.approx(3.16e5 * xi**1.5, rel=1e-9)
    dist = obs.distribution()
    width = 0.1
    # f = 1 up to round-off sits on the bin edge 1.0: all the mass is in [0.9, 1.1)
    near = dist[(dist["f_low"] > 0.85) & (dist["f_high"] < 1.15)]
    assert len(near) == 2
    assert near["pdf"].sum() * width == pytest.approx(1.0, rel=1e-12)
    assert dist["pdf"].sum() * width == pytest.approx(1.0, rel=1e-12)
    assert obs.summary()["contacts_counted"] == 3 * (3 * 36 - 24 + 1)
