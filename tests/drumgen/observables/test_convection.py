"""Convection cells counted on velocity fields with a known number of vortices: co-rotating
Gaussian vortices, a 2×2 cellular flow of alternating sense, a rigidly rotating drum, and a
change of the cell count between windows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.observables import make
from drumgen.observables.convection import Grid, accumulate, mean_field, stream_function

R_SAMPLE = 0.0005  # m: sample "grains" of d̄ = 1 mm, so the default grid is 2 mm (40 x 40)


def gaussian_vortices(centres, amp=1e-4, sigma=0.006):
    """ψ = Σ amp exp(-|r - c|²/(2σ²)) and its velocity u = ∂ψ/∂y, v = -∂ψ/∂x."""

    def field(x, y):
        psi = np.zeros_like(x)
        u = np.zeros_like(x)
        v = np.zeros_like(x)
        for cx, cy in centres:
            e = amp * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * sigma**2))
            psi += e
            u += -(y - cy) / sigma**2 * e
            v += (x - cx) / sigma**2 * e
        return psi, u, v

    return field


def cellular(a=0.028, amp=1e-4):
    """ψ = amp sin(π(x+a)/a) sin(π(y+a)/a) on [-a, a]²: 2 × 2 cells of alternating sense."""
    k = math.pi / a

    def field(x, y):
        psi = amp * np.sin(k * (x + a)) * np.sin(k * (y + a))
        u = amp * k * np.sin(k * (x + a)) * np.cos(k * (y + a))
        v = -amp * k * np.cos(k * (x + a)) * np.sin(k * (y + a))
        return psi, u, v

    return field


def sample_frames(synth, field, n_frames=10, n=4000, seed=0, square=None, step0=0, noise=0.0):
    """Frames of points uniform in the drum (or in [-square, square]²) moving with the field."""
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(n_frames):
        if square is None:
            rad = (synth.R_DRUM - R_SAMPLE) * np.sqrt(rng.random(n))
            ang = 2 * np.pi * rng.random(n)
            x, y = rad * np.cos(ang), rad * np.sin(ang)
        else:
            x, y = rng.uniform(-square, square, (2, n))
        _, u, v = field(x, y)
        if noise:
            scale = noise * float(np.max(np.hypot(u, v)))
            u = u + scale * rng.standard_normal(n)
            v = v + scale * rng.standard_normal(n)
        frames.append(synth.make_frame(step0 + k, x, y, R_SAMPLE, vx=u, vy=v))
    return frames


def run(synth, frames, omega=0.2, **params):
    obs = make("convection", **params)
    df = obs.run(synth.trajectory(frames), synth.context(omega))
    return obs, df


@pytest.mark.parametrize("noise", [0.0, 0.5])
def test_three_corotating_vortices(synth, noise):
    centres = [(0.02 * math.cos(a), 0.02 * math.sin(a)) for a in (0.3, 0.3 + 2.094, 0.3 + 4.189)]
    frames = sample_frames(synth, gaussian_vortices(centres), noise=noise)
    obs, df = run(synth, frames, window_frames=10)
    assert df["n_cells"].tolist() == [3]
    assert df["n_ccw_cells"].tolist() == [3]
    # each cell sits in the grid cell holding a vortex centre or a neighbour of it: within
    # one grid diagonal, h sqrt 2 (the extremum of cell averages is in the centre's cell up
    # to sampling noise)
    grid_c = obs.grid.centres()
    found = [(grid_c[c], grid_c[r]) for r, c, _ in obs.fields["cells"]]
    for cx, cy in centres:
        assert min(math.hypot(cx - fx, cy - fy) for fx, fy in found) < math.sqrt(2) * obs.grid.h


def test_stream_function_matches_the_analytic_one(synth):
    centres = [(-0.012, -0.01), (0.014, 0.008)]
    field = gaussian_vortices(centres)
    frames = sample_frames(synth, field, n_frames=10)
    obs, _ = run(synth, frames, window_frames=10)
    psi, mask = obs.fields["psi"], obs.fields["mask"]
    c = obs.grid.centres()
    xx, yy = np.meshgrid(c, c)
    want = field(xx, yy)[0]
    err = np.max(np.abs(psi[mask] - want[mask])) / np.max(np.abs(want))
    # Tolerance 5 %: cell averages of a Gaussian of σ = 3 cells (second-order error
    # ~ h²/(24σ²) ≈ 0.5 %), sampling noise of ~30 samples per cell, and ψ = 0 imposed half a
    # cell beyond the mask where the true ψ is ~0.4 % of its peak; measured 2.3-2.5 % over 3 seeds.
    assert err < 0.05


def test_two_by_two_cells_of_alternating_sense(synth):
    frames = sample_frames(synth, cellular(), square=0.028)
    _, df = run(synth, frames, window_frames=10)
    assert (df["n_cells"].iloc[0], df["n_ccw_cells"].iloc[0], df["n_cw_cells"].iloc[0]) == (4, 2, 2)


@pytest.mark.parametrize("omega", [0.3, -0.3])
def test_rigid_rotation_is_one_cell_of_the_drums_sense(synth, omega):
    def field(x, y):
        return -omega * (x**2 + y**2) / 2, -omega * y, omega * x

    _, df = run(synth, sample_frames(synth, field), omega=omega, window_frames=10)
    assert df["n_cells"].tolist() == [1]
    assert df["n_ccw_cells"].iloc[0] == (1 if omega > 0 else 0)


def test_cells_per_window(synth):
    one = gaussian_vortices([(0.0, -0.005)], sigma=0.01)
    three = gaussian_vortices(
        [(0.02 * math.cos(a), 0.02 * math.sin(a)) for a in (0.3, 0.3 + 2.094, 0.3 + 4.189)])
    frames = (sample_frames(synth, one, n_frames=6, seed=1)
              + sample_frames(synth, three, n_frames=6, seed=2, step0=6))
    obs, df = run(synth, frames, window_frames=6)
    assert df["n_cells"].tolist() == [1, 3]
    assert df["step_start"].tolist() == [0, 6]
    assert df["n_frames"].tolist() == [6, 6]
    assert obs.summary()["n_cells_per_window"] == [1, 3]


def test_drum_frame_subtracts_the_rotation(synth):
    # grains rotating rigidly with the drum: no motion left in the drum's frame
    omega = 0.3

    def field(x, y):
        return -omega * (x**2 + y**2) / 2, -omega * y, omega * x

    _, df = run(synth, sample_frames(synth, field), omega=omega, window_frames=10, frame="drum")
    assert df["n_cells"].tolist() == [0]
    assert df["psi_max_m2_per_s"].iloc[0] < 1e-15  # m²/s: round-off of Ω r ~ 1e-2 m/s


def test_empty_cells_are_outside_the_mask():
    grid = Grid.over_drum(0.01, 0.002)
    sums = accumulate(grid, np.array([0.001]), np.array([0.001]), np.array([1.0]),
                      np.array([0.0]))
    u, v, mask = mean_field(sums)
    assert mask.sum() == 1
    assert np.isnan(u[~mask]).all()
    psi = stream_function(u, v, mask, grid.h)
    assert np.isfinite(psi[mask]).all()
    assert np.isnan(psi[~mask]).all()
