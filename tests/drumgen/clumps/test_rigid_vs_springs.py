"""Rigid against deformable grains, measured (slow): 60 clumps of the preset in a drum scaled to
its filling (R = 44 mm), Froude number 0.01 (Ω = −1.49 rad/s), fallen for 0.3 s with the drum
at rest, then a quarter turn (0.53 s) in LAMMPS; mean and sd of Θ and of the translational
kinetic energy over the second half, for the paper's damped springs, rigid grains, and the
springs without their dashpots (what LIGGGHTS's harmonic bonds run).

Measured (LAMMPS 22 Jul 2025), this test's packing (seed 1995): Θ = 7.42 ± 0.10° (springs),
7.82 ± 0.12° (rigid), 7.56 ± 0.10° (undamped springs); KE = 4.7e-7, 4.4e-7, 5.0e-7 J (± are
the time series' sd). Over three packings (seeds 1995, 7, 11): springs 7.42, 6.84, 7.02° (mean
7.09°, sd 0.30°), rigid 7.82, 8.34, 7.94° (mean 8.03°, sd 0.27°): rigid grains incline the bed
by 0.94 ± 0.23° (standard error) more, 13 %; KE springs 4.7, 4.0, 4.1e-7 J, rigid 4.4, 5.0,
5.4e-7 J. Dropping the springs' dashpots (LIGGGHTS's bonds) moved Θ by +0.14° on one packing,
less than the packing-to-packing spread.
"""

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

pytestmark = [pytest.mark.slow, pytest.mark.lammps]

COUNT = 60
FROUDE = 0.01
DT = 2e-6

VARIANTS = {"springs": {}, "rigid": {"grains__clump_body": "rigid"},
            "undamped springs": {"bonds__gamma_sp": 0.0}}


def _measure(name: str, tmp: Path) -> tuple[float, float, float, float]:
    from drumgen.engines import lammps

    radius = 0.129 * 1.4 * math.sqrt(COUNT / 1000)
    omega = -math.sqrt(FROUDE * 9.81 / radius)
    steps = int(0.25 * 2 * math.pi / abs(omega) / DT)
    scene = cs.small_drum(COUNT, steps=steps, drum__omega=omega, outputs__dump_every=5000,
                          outputs__observables=["theta", "kinetic_energy"],
                          outputs__columns=["vx", "vy"], **VARIANTS[name])
    fallen = cs.run_state(scene, make_packing(scene), tmp / "fall", steps=150_000, omega=0.0)
    m = lammps.run(scene, tmp / "run", packing=fallen, progress=False)
    assert m["completed"], m["failure"]
    with dumps.read(tmp / "run" / m["dumps"][0]) as traj:
        frames = [traj[k] for k in range(len(traj))]
    done = compute(frames, Context.from_scene(scene, m["wall_types"]),
                   ["theta", "kinetic_energy"])
    theta = done["theta"].result["theta_deg"].to_numpy()
    ke = done["kinetic_energy"].result["ke_trans_J"].to_numpy()
    late = slice(len(theta) // 2, len(theta))
    return (float(theta[late].mean()), float(theta[late].std()), float(ke[late].mean()),
            float(ke[late].std()))


def test_rigid_against_deformable_grains(tmp_path: Path) -> None:
    rows = {}
    for name in VARIANTS:
        rows[name] = _measure(name, tmp_path / name.replace(" ", "_"))
        th, th_sd, ke, ke_sd = rows[name]
        print(f"{name}: Theta = {th:.3f} +- {th_sd:.3f} deg, KE = {ke:.3g} +- {ke_sd:.2g} J")
    for name, (th, _, ke, _) in rows.items():
        # every variant is dragged into an inclined bed (a bed sliding on the ring would
        # stay near 0; the three measured 7.4-7.8 deg) and keeps moving
        assert 3.0 < th < 20.0, name
        assert ke > 0.0, name
    d_rigid = rows["rigid"][0] - rows["springs"][0]
    d_undamped = rows["undamped springs"][0] - rows["springs"][0]
    print(f"Theta(rigid) - Theta(springs) = {d_rigid:+.3f} deg; Theta(undamped) - "
          f"Theta(springs) = {d_undamped:+.3f} deg")
    assert np.isfinite(d_rigid)
    assert np.isfinite(d_undamped)
