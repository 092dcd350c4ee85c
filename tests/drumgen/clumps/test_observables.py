"""The observables treat a clump as one grain, on a real clump trajectory (LAMMPS: 30 clumps
fallen onto the rough ring, then 300 steps of the turning drum): Θ from the centre of mass of
all grain spheres by their own masses, coordination between grains (a pair of clumps touching
through several sphere pairs counts once, spheres of one clump never), grain counts by mol."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clump_support as cs

from drumgen import dumps
from drumgen.model.packing import make_packing
from drumgen.observables import Context, compute

pytestmark = pytest.mark.lammps


@pytest.fixture(scope="module")
def trajectory(tmp_path_factory):  # type: ignore[no-untyped-def]
    from drumgen.engines import lammps

    tmp = tmp_path_factory.mktemp("obs")
    scene = cs.small_drum(30, steps=300, outputs__dump_every=100,
                          outputs__columns=["vx", "vy"])
    fallen = cs.run_state(scene, make_packing(scene), tmp / "fall", steps=cs.FALL_STEPS, omega=0.0)
    m = lammps.run(scene, tmp / "run", packing=fallen, progress=False)
    assert m["completed"], m["failure"]
    with dumps.read(tmp / "run" / m["dumps"][0]) as traj:
        frames = [traj[k] for k in range(len(traj))]
    return scene, m, frames


def _by_hand(frame, wall_type: int) -> tuple[float, int, int, int]:  # type: ignore[no-untyped-def]
    """(Θ rad, grains, distinct touching grain pairs, touching sphere pairs of different
    grains), brute force over all sphere pairs."""
    t = np.asarray(frame["type"])
    g = t != wall_type
    x, y = np.asarray(frame["x"])[g], np.asarray(frame["y"])[g]
    m, r = np.asarray(frame["mass"])[g], np.asarray(frame["radius"])[g]
    mol = np.asarray(frame["mol"])[g]
    xc, yc = float(np.dot(m, x) / m.sum()), float(np.dot(m, y) / m.sum())
    i, j = np.triu_indices(x.size, 1)
    touch = (np.hypot(x[i] - x[j], y[i] - y[j]) < r[i] + r[j]) & (mol[i] != mol[j])
    pairs = {(min(a, b), max(a, b)) for a, b in zip(mol[i][touch], mol[j][touch], strict=True)}
    return math.atan2(-xc, -yc), int(np.unique(mol).size), len(pairs), int(touch.sum())


def test_theta_and_coordination_count_clumps_as_grains(trajectory) -> None:  # type: ignore[no-untyped-def]
    scene, manifest, frames = trajectory
    wall = manifest["wall_types"][0]
    ctx = Context.from_scene(scene, manifest["wall_types"])
    done = compute(frames, ctx, ["theta", "coordination"])
    theta = done["theta"].result
    coord = done["coordination"].result
    sense = -1.0 if scene.drum.omega < 0 else 1.0
    several = 0
    for k, frame in enumerate(frames):
        th, n_grains, n_gg, n_ss = _by_hand(frame, wall)
        assert n_grains == 30
        # Θ from the spheres' own masses: the same sums in another order (1e-12 deg)
        assert theta["theta_deg"].iloc[k] == pytest.approx(math.degrees(-sense * th), abs=1e-12)
        assert coord["n_grain_contacts"].iloc[k] == n_gg
        assert coord["n_sphere_contacts"].iloc[k] == n_ss
        assert coord["coordination_number"].iloc[k] == pytest.approx(2.0 * n_gg / 30, rel=1e-15)
        several += n_ss > n_gg
    print(theta, coord)
    # some pair of clumps touches through more than one pair of spheres: the count by grains
    # is then smaller than the count by spheres
    assert several > 0
    assert coord["n_grain_contacts"].min() > 10
