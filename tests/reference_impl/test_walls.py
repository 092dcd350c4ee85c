"""Wall geometry and wall velocity in the three conventions, and the rough wall's rigid motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference_impl.walls import RigidRotation, SmoothDrum, ring_positions

R = 0.08
OMEGA = 0.3


def _grain_at_angle(phi, radius=1e-3, xi=2e-5):
    rc = R - radius + xi
    return np.array([rc * math.cos(phi)]), np.array([rc * math.sin(phi)]), np.array([radius])


@pytest.mark.parametrize("phi", [-math.pi / 2, 0.3, 2.5])
def test_exact_drum_contact(phi):
    x, y, r = _grain_at_angle(phi)
    wc = SmoothDrum(R, OMEGA).contacts(x, y, r)
    assert wc.index.tolist() == [0]
    # overlap and normal to round-off of R (1e-16 relative of 0.08 m, compared with ξ = 2e-5)
    assert wc.xi[0] == pytest.approx(2e-5, rel=1e-9)
    assert wc.n[0] == pytest.approx([-math.cos(phi), -math.sin(phi)], abs=1e-14)
    # v = Ω z × (contact point), contact point at R (cos φ, sin φ)
    assert wc.v_wall[0] == pytest.approx(
        [-OMEGA * R * math.sin(phi), OMEGA * R * math.cos(phi)], rel=1e-14
    )


def test_no_contact_away_from_the_wall():
    x, y, r = _grain_at_angle(0.0, xi=-1e-6)
    assert SmoothDrum(R, OMEGA).contacts(x, y, r).index.size == 0


def test_liggghts_primitive_uses_the_grain_centre():
    x, y, r = _grain_at_angle(-math.pi / 2)
    wc = SmoothDrum(R, OMEGA, convention="liggghts_primitive").contacts(x, y, r)
    rc = R - r[0] + 2e-5
    assert wc.v_wall[0, 0] == pytest.approx(OMEGA * rc, rel=1e-14)
    # slower than the exact wall by r/R (docs/engines.md: 1.25 % at r/R = 1/80)
    assert 1 - wc.v_wall[0, 0] / (OMEGA * R) == pytest.approx((r[0] - 2e-5) / R, rel=1e-9)


def test_lammps_region_velocity_is_a_finite_difference_and_zero_at_setup():
    drum = SmoothDrum(R, OMEGA, convention="lammps")
    dt = 1e-5
    x, y, r = _grain_at_angle(-1.0)
    assert np.all(drum.contacts(x, y, r, step=0, dt=dt, setup=True).v_wall == 0.0)
    assert np.all(drum.contacts(x, y, r, step=700, dt=dt, setup=True).v_wall == 0.0)
    exact = SmoothDrum(R, OMEGA).contacts(x, y, r)
    for step in (1, 10, 123456):
        wc = drum.contacts(x, y, r, step=step, dt=dt)
        # (θ_n - θ_{n-1})/dt loses digits as θ grows: relative error ~ 1e-16 n, plus the region
        # transforms' round-off in the contact point (1e-16 relative)
        assert wc.v_wall[0] == pytest.approx(exact.v_wall[0], rel=1e-16 * step + 1e-13)
        assert wc.xi[0] == pytest.approx(exact.xi[0], rel=1e-9)  # ξ from R - r: 1e-16 R / ξ
        assert wc.n[0] == pytest.approx(exact.n[0], abs=1e-13)


def test_drum_rejects_bad_input():
    with pytest.raises(ValueError, match=r"SmoothDrum\.convention"):
        SmoothDrum(R, convention="mesh")
    with pytest.raises(ValueError, match=r"SmoothDrum\.R"):
        SmoothDrum(-1.0)


def test_ring_and_rigid_rotation():
    x0 = ring_positions(R, 1e-3, 300)
    assert np.hypot(x0[:, 0], x0[:, 1]) - 1e-3 == pytest.approx(np.full(300, R), rel=1e-14)
    rot = RigidRotation(np.arange(300), x0, OMEGA)
    x, y, vx, vy, w = rot.at(0.0)
    assert np.array_equal(x, x0[:, 0])  # exact at t = 0
    assert np.array_equal(y, x0[:, 1])
    t = 1.7
    x, y, vx, vy, w = rot.at(t)
    ang = OMEGA * t
    assert x == pytest.approx(x0[:, 0] * math.cos(ang) - x0[:, 1] * math.sin(ang), abs=1e-15)
    assert y == pytest.approx(x0[:, 0] * math.sin(ang) + x0[:, 1] * math.cos(ang), abs=1e-15)
    assert vx == pytest.approx(-OMEGA * y, rel=1e-15)
    assert vy == pytest.approx(OMEGA * x, rel=1e-15)
    assert w == OMEGA
    # one full turn returns to the start (round-off of sin/cos at 2π: 1e-16 × R)
    x, y, *_ = rot.at(2 * math.pi / OMEGA)
    assert np.abs(x - x0[:, 0]).max() < 1e-15
