"""Θ by the centre-of-mass method on packings tilted by a known angle, in both senses of
rotation. The untilted beds are mirror-symmetric about x = 0, so their centre of mass lies on
the y axis up to float64 round-off, and the tilted bed's Θ equals the tilt exactly up to
round-off (tolerance 1e-12 rad: ~1e4 ulp of angles of order 1, far below any physical
difference; a wrong sign or a wrong axis would be off by the tilt itself)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.observables import Context, make
from drumgen.observables.theta import theta_rad

ROUND_OFF = 1e-12  # rad, see the module docstring


@pytest.mark.parametrize("tilt_deg", [0.0, 8.0, 18.0, 35.0])
@pytest.mark.parametrize("omega", [0.3, -0.3])
def test_tilted_bed_gives_its_tilt_in_both_senses(synth, tilt_deg, omega):
    x, y = synth.hex_bed(-0.01)
    # The bed rises on the side where the wall moves up: counter-clockwise drum (Ω > 0)
    # tilts the bed counter-clockwise, a clockwise drum clockwise.
    angle = math.copysign(math.radians(tilt_deg), omega)
    xr, yr = synth.rotate(x, y, angle)
    df = make("theta").run(synth.trajectory([synth.make_frame(0, xr, yr)]), synth.context(omega))
    assert df["theta_deg"].iloc[0] == pytest.approx(tilt_deg, abs=math.degrees(ROUND_OFF))


def test_tilt_against_the_rotation_is_negative(synth):
    x, y = synth.hex_bed(-0.01)
    xr, yr = synth.rotate(x, y, math.radians(-12.0))  # clockwise tilt in a ccw drum
    th = theta_rad(xr, yr, synth.sphere_mass(np.full(x.size, synth.R_GRAIN)), 0.3, synth.R_DRUM)
    assert th == pytest.approx(math.radians(-12.0), abs=ROUND_OFF)


def test_paper_formula_for_a_clockwise_drum(synth):
    # The paper's drum turns clockwise (Ω < 0 here) and its Θ = arctan((x_cc - x_cm)/(y_cc -
    # y_cm)) is positive when the bed rises on the left (x_cm < 0): compare with arctan.
    x_cm, y_cm = -0.004, -0.02
    th = theta_rad(np.array([x_cm]), np.array([y_cm]), np.array([1.0]), -0.1, synth.R_DRUM)
    assert th == pytest.approx(math.atan((0 - x_cm) / (0 - y_cm)), abs=ROUND_OFF)
    assert th > 0


def test_wall_spheres_are_excluded(synth):
    x, y = synth.hex_bed(-0.01)
    xr, yr = synth.rotate(x, y, math.radians(20.0))
    # a heavy wall sphere on one side only: included, it would move the centre of mass
    xw, yw = np.r_[xr, 0.041], np.r_[yr, 0.0]
    types = np.r_[np.ones(x.size, dtype=int), 2]
    mass = np.r_[synth.sphere_mass(np.full(x.size, synth.R_GRAIN)), 1.0]
    frame = synth.make_frame(0, xw, yw, types=types, mass=mass)
    with_wall = make("theta").run([frame], synth.context(0.3))["theta_deg"].iloc[0]
    without = make("theta").run([frame], synth.context(0.3, wall_types=[2]))["theta_deg"].iloc[0]
    assert without == pytest.approx(20.0, abs=math.degrees(ROUND_OFF))
    assert abs(with_wall - 20.0) > 1.0  # the wall sphere weighs ~100x the bed


def _clump_bed(synth, shift_middles: float = 0.0):
    """Clumps (4 corners of radius L/4 and a heavy middle of radius L/sqrt2 - L/4) at the
    sites of a mirror-symmetric lattice, every second one turned by 45 deg; the middles can be
    shifted sideways to break the symmetry between corner and middle masses."""
    side = 0.004
    r_c = side / 4
    r_m = side / math.sqrt(2) - r_c
    cxs, cys = synth.hex_bed(-0.012, r=0.0045, spacing=0.009)
    xs, ys, rs, mols = [], [], [], []
    for k, (cx, cy) in enumerate(zip(cxs, cys, strict=True)):
        phi = math.pi / 4 + (0.0 if k % 2 == 0 else math.pi / 4)
        for q in range(4):
            a = phi + q * math.pi / 2
            xs.append(cx + side / math.sqrt(2) * math.cos(a))
            ys.append(cy + side / math.sqrt(2) * math.sin(a))
            rs.append(r_c)
            mols.append(k + 1)
        xs.append(cx + shift_middles)
        ys.append(cy)
        rs.append(r_m)
        mols.append(k + 1)
    return np.array(xs), np.array(ys), np.array(rs), np.array(mols)


def test_clumps_tilted_bed(synth):
    x, y, r, mol = _clump_bed(synth)
    xr, yr = synth.rotate(x, y, math.radians(-15.0))  # clockwise drum, bed tilted clockwise
    ctx = synth.context(-0.2, model="clumps")
    got = make("theta").run([synth.make_frame(0, xr, yr, r, mol=mol)], ctx)["theta_deg"].iloc[0]
    assert got == pytest.approx(15.0, abs=math.degrees(ROUND_OFF))


def test_clumps_weighted_by_their_spheres_masses(synth):
    # middles shifted by 1 mm: the mass-weighted and the count-weighted centre differ, and
    # the observable must give the mass-weighted one (middle ~6x a corner's mass)
    x, y, r, mol = _clump_bed(synth, shift_middles=0.001)
    ctx = synth.context(0.2, model="clumps")
    got = math.radians(
        make("theta").run([synth.make_frame(0, x, y, r, mol=mol)], ctx)["theta_deg"].iloc[0])
    m = synth.sphere_mass(r)
    x_cm, y_cm = np.dot(m, x) / m.sum(), np.dot(m, y) / m.sum()
    assert got == pytest.approx(-math.atan2(-x_cm, -y_cm), abs=ROUND_OFF)
    by_count = -math.atan2(-x.mean(), -y.mean())
    assert abs(got - by_count) > 1e-3  # rad: the two weightings are distinguishable here


def test_nan_when_centre_of_mass_is_near_the_centre(synth):
    # a full drum: centre of mass at the centre (centrifuging / full), Theta undefined
    x, y = synth.hex_bed(synth.R_DRUM)
    df = make("theta").run([synth.make_frame(0, x, y)], synth.context(0.3))
    assert math.isnan(df["theta_deg"].iloc[0])
    # the threshold is a parameter: 0 accepts any centre of mass off the exact centre
    one = theta_rad(np.array([1e-6]), np.array([-1e-4]), np.array([1.0]), 0.3, synth.R_DRUM,
                    min_com_fraction=0.0)
    assert math.isfinite(one)


def test_time_from_dt_when_the_frame_has_none(synth):
    x, y = synth.hex_bed(-0.01)
    ctx = Context(drum_radius_m=synth.R_DRUM, omega_rad_per_s=0.1, dt_s=2e-6)
    df = make("theta").run([synth.make_frame(500, x, y), synth.make_frame(1000, x, y, time=7.0)],
                           ctx)
    assert df["time_s"].tolist() == [pytest.approx(1e-3), 7.0]
    assert list(df.columns) == ["step", "time_s", "theta_deg"]
