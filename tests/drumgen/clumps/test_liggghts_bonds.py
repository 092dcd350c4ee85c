"""LIGGGHTS's bonds variant of the paper's deformable grains (``bond_style harmonic``, K = α/2,
rest lengths from the start state, no bond damping) step by step against the reference running
LIGGGHTS's own law (:func:`drumgen.crossval.clumps.liggghts_bonds_system`): tier 3, 1000 steps
of the turning drum, bound 1e-12 R.

The packing: 30 clumps of the preset fallen for 0.2 s in LAMMPS with the drum at rest (grains on
the ring and on each other, spokes compressed).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clump_support as cs

from drumgen.crossval import clumps as C
from drumgen.crossval.runs import frames
from drumgen.model.packing import make_packing

pytestmark = [pytest.mark.lammps, pytest.mark.liggghts]


@pytest.fixture(scope="module")
def springs_bed(tmp_path_factory):  # type: ignore[no-untyped-def]
    scene = cs.small_drum(30)
    tmp = tmp_path_factory.mktemp("bonds-liggghts")
    return scene, cs.run_state(scene, make_packing(scene), tmp / "fall", steps=cs.FALL_STEPS,
                               omega=0.0)


def test_tier3_applies_to_the_bonds_variant() -> None:
    tiers = C.applicable_tiers(cs.small_drum(30), "liggghts")
    assert set(tiers) == {1, 3, 4}
    assert "harmonic bonds" in tiers[3]
    gear = cs.small_drum(30, run__integrator="gear")
    assert "velocity Verlet only" in C.inapplicable_tiers(gear, "liggghts")[3]


def test_tier3_liggghts_bonds(springs_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """|dx| ≤ 1e-12 R over 1000 steps (measured 3.3e-14 R: the same operations in both codes up
    to the summation order). The reference with the scene's own damped springs (what LAMMPS
    runs) parts from LIGGGHTS by far more: the tier sees which springs LIGGGHTS runs."""
    scene, pk = springs_bed
    res = C.tier3(scene, pk, tmp_path / "traj", steps=1000, dump_every=10, engine="liggghts")
    print(res.summary())
    assert res.variant == "bonds"
    assert res.passed
    assert res.tolerance == C.TIER3_TOLERANCE_R
    assert res.to_check().engines == ("reference", "liggghts")
    short = C.short_scene(scene, 1000, 10)
    steps, rx, ry = C.reference_positions(short, pk, 1000, 10, engine="lammps")
    fr = frames(tmp_path / "traj", columns=("x", "y"))
    order = np.argsort(pk.id)
    g = pk.grain_mask[order]
    k = int(np.searchsorted(fr.step, 1000))
    r_bar = scene.grains.mean_radius()
    dx = np.hypot(fr["x"][k] - rx[-1][order], fr["y"][k] - ry[-1][order])[g].max() / r_bar
    print(f"LIGGGHTS against the scene's damped springs at step 1000: {dx:.3g} R")
    assert steps[-1] == 1000
    assert dx > 1e3 * C.TIER3_TOLERANCE_R
