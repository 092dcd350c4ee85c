"""The free surface on synthetic beds: a rigidly rotating bed (speeds = Ω r exactly), flat
beds tilted in both senses (surface angle = tilt), a planted S-shape, a saltating grain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.observables import compute, make
from drumgen.observables.base import FrameData
from drumgen.observables.surface import SurfaceParams, find_surface, fit_profile, tilt_axes

ROUND_OFF = 1e-12  # rad / relative: float64 sums over ~100 grains, see test_theta.py


def rotating_bed(synth, omega: float, tilt_deg: float, top: float = 0.0, step: int = 0):
    """A hexagonal bed whose top row is at ``top``, tilted so it rises on the side the wall
    moves up, rotating rigidly with the drum: v = Ω ẑ × r, spins Ω. The lattice is shifted by
    R/4 sideways (mirrored for Ω < 0), so that no sphere centre sits on an edge of the surface
    columns (edges at -R_drum + k 2R), where round-off would decide the column."""
    sense = math.copysign(1.0, omega)
    x, y = synth.hex_bed(top, x_offset=-sense * synth.R_GRAIN / 4)
    xr, yr = synth.rotate(x, y, math.copysign(math.radians(tilt_deg), omega))
    frame = synth.make_frame(step, xr, yr, vx=-omega * yr, vy=omega * xr,
                             omegaz=np.full(x.size, omega))
    return frame, x, y


@pytest.mark.parametrize("omega", [0.4, -0.4])
def test_rigid_rotation_surface_grains_and_speed(synth, omega):
    frame, x, y = rotating_bed(synth, omega, 20.0)
    ctx = synth.context(omega)
    fd = FrameData.from_frame(frame, ctx)
    surf = find_surface(fd, ctx)
    # the surface grains are exactly the top row, less those within one diameter of the wall
    d = 2 * synth.R_GRAIN
    top_row = np.flatnonzero((y == 0.0) & (np.hypot(x, y) + synth.R_GRAIN <= synth.R_DRUM - d))
    assert sorted(surf.grains.tolist()) == top_row.tolist()
    # v̄ = mean of Ω |r| over the top row (rigid rotation), to round-off
    want = abs(omega) * np.mean(np.hypot(x[top_row], y[top_row]))
    got = make("surface_speed").run([frame], ctx)
    assert got["surface_speed_m_per_s"].iloc[0] == pytest.approx(want, rel=ROUND_OFF)
    assert got["n_surface_grains"].iloc[0] == top_row.size


def test_surface_speed_is_the_same_in_both_senses(synth):
    a = make("surface_speed").run([rotating_bed(synth, 0.4, 20.0)[0]], synth.context(0.4))
    b = make("surface_speed").run([rotating_bed(synth, -0.4, 20.0)[0]], synth.context(-0.4))
    assert a["surface_speed_m_per_s"].iloc[0] == pytest.approx(
        b["surface_speed_m_per_s"].iloc[0], rel=ROUND_OFF)


@pytest.mark.parametrize("omega", [0.4, -0.4])
@pytest.mark.parametrize("tilt_deg", [5.0, 30.0])
def test_flat_surface_angle_equals_tilt_and_no_s_shape(synth, omega, tilt_deg):
    frame, *_ = rotating_bed(synth, omega, tilt_deg, top=-0.006)
    df = make("surface_profile").run([frame], synth.context(omega))
    assert df["surface_angle_deg"].iloc[0] == pytest.approx(tilt_deg, abs=1e-9)
    # a straight row of equal spheres: the cubic coefficient is round-off (|c3| R² ~ 1e-13)
    assert abs(df["surface_s_shape"].iloc[0]) < 1e-9
    assert df["surface_rms_m"].iloc[0] < 1e-12


def s_bed(synth, q: float, sense: float, r: float = 0.0004):
    """A bed of small spheres under the planted profile h(s) = h0 + k s - (q / R²) s³ (s the
    uphill coordinate: x for Ω > 0, -x for Ω < 0): steepest in the middle for q > 0."""
    x, y = synth.hex_bed(synth.R_DRUM, r=r)
    s = sense * x
    h0, k = 0.0, math.tan(math.radians(25.0))
    prof = h0 + k * s - q / synth.R_DRUM**2 * s**3
    keep = y + r <= prof
    return x[keep], y[keep], r


@pytest.mark.parametrize("q", [0.0, 0.3, -0.2, 0.6])
def test_planted_s_shape_is_recovered(synth, q):
    omega = 0.4
    big_r = synth.R_DRUM
    x, y, r = s_bed(synth, q, 1.0)
    ctx = synth.context(omega)
    fd = FrameData.from_frame(synth.make_frame(0, x, y, r), ctx)
    surf = find_surface(fd, ctx)
    fit = fit_profile(surf, big_r)
    # The known answer: the planted continuous curve, expressed in the method's frame (tilted
    # by the bed's centre-of-mass Θ, which differs from the planted 25 deg line when q != 0)
    # and fitted by the same cubic over the same range of s.
    xs = np.linspace(-big_r, big_r, 20001)
    ys = math.tan(math.radians(25.0)) * xs - q / big_r**2 * xs**3
    t, n = tilt_axes(surf.theta_rad, 1.0)
    sp, hp = xs * t[0] + ys * t[1], xs * n[0] + ys * n[1]
    sel = (np.hypot(xs, ys) <= big_r) & (sp >= surf.col_s.min()) & (sp <= surf.col_s.max())
    want = -np.polyfit(sp[sel], hp[sel], 3)[0] * big_r**2
    # Tolerance 0.01: the column tops follow the curve only to within one lattice step
    # (2 r = R_drum/50); measured |error| <= 0.006 at r = 0.4 mm and 0.2 mm for these q.
    assert fit.s_shape == pytest.approx(want, abs=0.01)
    # the sign is the physics: q > 0 (steepest in the middle) is the cascading S
    if q:
        assert math.copysign(1.0, fit.s_shape) == math.copysign(1.0, q)
        assert abs(fit.s_shape) > 0.1


def test_s_shape_mirror_symmetric(synth):
    xa, ya, r = s_bed(synth, 0.3, 1.0)
    xb, yb, _ = s_bed(synth, 0.3, -1.0)
    va = make("surface_profile").run([synth.make_frame(0, xa, ya, r)], synth.context(0.4))
    vb = make("surface_profile").run([synth.make_frame(0, xb, yb, r)], synth.context(-0.4))
    for col in ("surface_angle_deg", "surface_s_shape"):
        # the mirrored bed is the same set of points with x -> -x: the same numbers up to
        # the different order of float64 sums (1e-9 relative is generous)
        assert va[col].iloc[0] == pytest.approx(vb[col].iloc[0], rel=1e-9, abs=1e-12)


def test_saltating_grain_is_not_the_surface(synth):
    frame, x, y = rotating_bed(synth, 0.4, 0.0, top=-0.01)
    ctx = synth.context(0.4)
    base = make("surface_profile").run([frame], ctx)
    # one grain flying 5 mm above the bed, away from everything
    x2, y2 = np.r_[x, 0.0], np.r_[y, -0.005]
    df = make("surface_profile").run([synth.make_frame(0, x2, y2)], ctx)
    assert df["surface_angle_deg"].iloc[0] == pytest.approx(base["surface_angle_deg"].iloc[0],
                                                            abs=0.05)
    assert abs(df["surface_s_shape"].iloc[0]) < 1e-6


def test_spacetime_bins_hold_mean_speeds(synth):
    omega = 0.4
    frames = [rotating_bed(synth, omega, 10.0 + 5 * k, step=100 * k)[0] for k in range(3)]
    ctx = synth.context(omega)
    done = compute(frames, ctx, ["spacetime", "surface_speed"])
    st = done["spacetime"].result
    assert list(st.columns) == ["step", "time_s", "s_m", "speed_m_per_s", "velocity_s_m_per_s"]
    assert sorted(set(st["step"])) == [0, 100, 200]
    # the signed velocity along the surface is a projection of the velocity: never above the
    # speed (float64 round-off)
    assert (st["velocity_s_m_per_s"].abs() <= st["speed_m_per_s"] * (1 + 1e-12)).all()
    for k, frame in enumerate(frames):
        # grains of the top row are one diameter apart and the bins one diameter wide, with
        # no centre on a bin edge: one grain per bin, whose speed is Ω |r| (rigid rotation)
        fd = FrameData.from_frame(frame, ctx)
        surf = find_surface(fd, ctx)
        want = np.sort(omega * np.hypot(fd.gx[surf.grains], fd.gy[surf.grains]))
        got = np.sort(st.loc[st["step"] == 100 * k, "speed_m_per_s"].to_numpy())
        assert got.size == want.size
        np.testing.assert_allclose(got, want, rtol=ROUND_OFF)
        # the mean over bins is v̄ (one grain per bin)
        v = done["surface_speed"].result["surface_speed_m_per_s"].iloc[k]
        assert got.mean() == pytest.approx(v, rel=ROUND_OFF)
    t, s_centres, v = done["spacetime"].matrix()
    assert v.shape == (3, s_centres.size)
    assert t.tolist() == [0.0, 100 * ctx.dt_s, 200 * ctx.dt_s]


def test_clump_surface_counts_each_grain_once(synth):
    # clumps (4 corners + a middle, L = 4 mm) on a lattice with a flat top row of clumps,
    # rotating rigidly: the surface grains are top-row clumps, each counted once, and v̄ is
    # the mean of Ω |r_cm| over them (centre-of-mass speeds, not the spheres')
    omega = 0.4
    side, r_c = 0.004, 0.001
    r_m = side / math.sqrt(2) - r_c
    # lattice spacing 6.2 mm: neighbouring clumps nearly touch (corner gaps 0.2 mm), as in a bed
    cxs, cys = synth.hex_bed(-0.004, r=0.0039, spacing=0.0062, x_offset=0.001)
    ang = math.pi / 4 + np.arange(4) * math.pi / 2
    xs, ys, rs, mols = [], [], [], []
    for k, (cx, cy) in enumerate(zip(cxs, cys, strict=True)):
        xs += [*(cx + side / math.sqrt(2) * np.cos(ang)), cx]
        ys += [*(cy + side / math.sqrt(2) * np.sin(ang)), cy]
        rs += [r_c] * 4 + [r_m]
        mols += [k + 1] * 5
    x, y, r = np.array(xs), np.array(ys), np.array(rs)
    frame = synth.make_frame(0, x, y, r, vx=-omega * y, vy=omega * x, mol=np.array(mols))
    ctx = synth.context(omega, model="clumps")
    fd = FrameData.from_frame(frame, ctx)
    top = np.flatnonzero(cys == cys.max())
    # with no wall margin every top-row clump is a surface grain, each once
    surf = find_surface(fd, ctx, SurfaceParams(wall_margin=0.0))
    assert surf.grains.tolist() == top.tolist()
    # with the default margin (one clump diameter) only spheres away from the wall count:
    # still only top-row clumps (here all of them: each end clump has a sphere inside)
    surf = find_surface(fd, ctx)
    assert set(surf.grains.tolist()) <= set(top.tolist())
    assert surf.grains.size >= top.size - 2
    v = make("surface_speed").run([frame], ctx)["surface_speed_m_per_s"].iloc[0]
    g = surf.grains
    assert v == pytest.approx(omega * np.mean(np.hypot(cxs[g], cys[g])), rel=ROUND_OFF)
