"""Clump scenes in the cross-validation (:mod:`drumgen.crossval.clumps`): which tiers apply,
tier 1 (forces on a packing with random velocities) and tier 3 (1000 steps step by step) of
the reference against LAMMPS, for the paper's deformable grains and for rigid grains.

The packing: 30 clumps of the preset in a drum scaled to the preset's filling, fallen for 0.2 s
in LAMMPS with the drum at rest (grains on the ring and on each other, spokes compressed).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clump_support as cs

from drumgen.crossval import clumps as C
from drumgen.crossval.forces import BOUND_FACTOR, compare, lammps_forces
from drumgen.model.packing import Packing, make_packing


def test_applicable_tiers_say_why() -> None:
    springs = cs.small_drum(30)
    rigid = cs.small_drum(30, grains__clump_body="rigid")
    for scene in (springs, rigid):
        tiers = C.applicable_tiers(scene, "lammps")
        assert set(tiers) == {1, 3, 4}
        assert set(C.inapplicable_tiers(scene, "lammps")) == {2}
        assert all(isinstance(v, str) and v for v in tiers.values())
    assert "Richardson" in C.applicable_tiers(rigid)[3]
    lig = C.applicable_tiers(springs, "liggghts")
    assert set(lig) == {1, 3, 4}
    assert "harmonic bonds" in C.applicable_tiers(springs, "liggghts")[3]
    assert set(C.applicable_tiers(rigid, "liggghts")) == {1, 3, 4}
    gear = cs.small_drum(30, run__integrator="gear")
    assert 3 not in C.applicable_tiers(gear, "lammps")
    with pytest.raises(ValueError, match=r"grains\.model"):
        C.applicable_tiers(cs.preset("small"))


def _fallen(body: str, tmp: Path) -> tuple:  # type: ignore[type-arg]
    scene = cs.small_drum(30, grains__clump_body=body)
    return scene, cs.run_state(scene, make_packing(scene), tmp / "fall", steps=cs.FALL_STEPS,
                               omega=0.0)


@pytest.fixture(scope="module")
def springs_bed(tmp_path_factory):  # type: ignore[no-untyped-def]
    return _fallen("springs", tmp_path_factory.mktemp("springs"))


@pytest.fixture(scope="module")
def rigid_bed(tmp_path_factory):  # type: ignore[no-untyped-def]
    return _fallen("rigid", tmp_path_factory.mktemp("rigid"))


def _compressed_spokes(pk: Packing) -> int:
    """Corner-middle contacts with positive overlap."""
    n = 0
    for m in np.unique(pk.mol[pk.mol > 0]):
        sel = np.flatnonzero(pk.mol == m)
        d = np.hypot(pk.x[sel[:4]] - pk.x[sel[4]], pk.y[sel[:4]] - pk.y[sel[4]])
        n += int(np.sum(pk.radius[sel[:4]] + pk.radius[sel[4]] - d > 0))
    return n


@pytest.mark.lammps
def test_tier1_springs(springs_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    scene, pk = springs_bed
    res = C.tier1(scene, pk, tmp_path / "forces")
    print(res.check.summary(), f"; {_compressed_spokes(pk)} compressed spokes")
    assert res.check.bonds == 240
    assert res.check.contacts > 100  # between grains and inside them
    assert res.check.wall_contacts > 5
    assert _compressed_spokes(pk) > 10
    assert res.check.passed
    assert res.to_check().passed


@pytest.mark.lammps
def test_tier1_rigid(rigid_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """fix rigid/small's per-sphere forces against the reference's rigid grains with LAMMPS's
    law; the reference with the scene's law (m_eff of the spheres) instead fails the bound,
    so the check sees the dashpot masses."""
    scene, pk = rigid_bed
    res = C.tier1(scene, pk, tmp_path / "forces")
    print(res.check.summary())
    assert res.check.contacts > 10
    assert res.check.wall_contacts > 0
    assert res.check.bonds == 0
    assert res.check.passed
    state = C.rigid_random_state(pk, 0)
    engine = lammps_forces(scene, state, tmp_path / "again")
    from drumgen.engines.reference import build_system

    system = build_system(scene, state, track_energy=False)  # m_eff of the spheres
    st = system.initial_state()
    system.compute_forces(st, scene.run.dt, setup=True)
    ref = C.rigid_reference_forces(scene, state)
    wrong = replace(ref, fx=st.F[0].copy(), fy=st.F[1].copy())
    bad = compare(wrong, state, engine, rotation=False)
    print("with m_eff of the spheres:", bad.summary())
    assert bad.worst_force > 100 * BOUND_FACTOR


@pytest.mark.lammps
def test_tier3_springs(springs_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """1000 steps of the turning drum: |dx| ≤ 1e-12 R throughout (measured 5.8e-16 R)."""
    scene, pk = springs_bed
    res = C.tier3(scene, pk, tmp_path / "traj", steps=1000, dump_every=10)
    print(res.summary())
    assert res.passed
    assert res.horizon is None
    assert res.to_check().passed


@pytest.mark.lammps
def test_tier3_rigid(rigid_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """Rigid grains: the reference turns its bodies by LAMMPS's Richardson iteration, but
    LAMMPS keeps each body's sphere offsets in its principal-axis frame, so the spheres'
    positions round differently (a few ulp per step); the contacts amplify that to 1.6e-12 R
    over 1000 steps (horizon at 1e-12 R: step 960). Bound 1e-11 R: ten times the measured
    worst, far below the 3e-10 R an exact rotation gives (Richardson's O((ω dt)³) per step)."""
    scene, pk = rigid_bed
    res = C.tier3(scene, pk, tmp_path / "traj", steps=1000, dump_every=10)
    print(res.summary())
    assert res.worst <= 1e-11
