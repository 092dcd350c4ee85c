"""LIGGGHTS's rigid grains (``fix rigid molecule``, the 3D slab) against the reference's rigid
bodies with LIGGGHTS's own law (``hooke/stiffness``, body masses in m_eff, the deck's dashpots
corrected per type pair):

- tier 1 (:func:`drumgen.crossval.clumps.liggghts_rigid_reference_forces`): per-sphere forces
  of ``run 0``, bound 8 ε Σ|F_term| per grain;
- tier 3: 1000 steps of the turning drum step by step, the reference turning its bodies by
  Richardson's iteration, bound 1e-11 R (:data:`drumgen.crossval.clumps.TIER3_RIGID_TOLERANCE_R`).

The packing: 30 rigid clumps of the preset fallen for 0.2 s in LAMMPS with the drum at rest
(grains on the ring and on each other), with seeded random rigid-body motions.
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
from drumgen.crossval.forces import BOUND_FACTOR, compare
from drumgen.crossval.runs import with_updates
from drumgen.model.packing import make_packing

pytestmark = [pytest.mark.lammps, pytest.mark.liggghts]


@pytest.fixture(scope="module")
def rigid_bed(tmp_path_factory):  # type: ignore[no-untyped-def]
    scene = cs.small_drum(30, grains__clump_body="rigid")
    tmp = tmp_path_factory.mktemp("rigid-liggghts")
    return scene, cs.run_state(scene, make_packing(scene), tmp / "fall", steps=cs.FALL_STEPS,
                               omega=0.0)


def test_tiers_1_and_3_apply_to_liggghts_rigid_grains_at_a_rough_wall() -> None:
    rigid = cs.small_drum(30, grains__clump_body="rigid")
    assert set(C.applicable_tiers(rigid, "liggghts")) == {1, 3, 4}
    assert "fix rigid molecule" in C.applicable_tiers(rigid, "liggghts")[1]
    assert "Richardson" in C.applicable_tiers(rigid, "liggghts")[3]
    disc = cs.small_drum(30, grains__clump_body="rigid", grains__shape_2d="disc",
                        grains__thickness=0.0015)
    assert "2/5 m r^2" in C.inapplicable_tiers(disc, "liggghts")[3]
    smooth = with_updates(rigid, drum={"wall": "smooth", "wall_sphere_radius": None,
                                       "wall_sphere_spacing": None})
    assert "smooth wall" in C.inapplicable_tiers(smooth, "liggghts")[1]


def test_liggghts_rigid_forces_match_the_reference(rigid_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    scene, pk = rigid_bed
    res = C.tier1(scene, pk, tmp_path / "forces", engine="liggghts")
    print(res.check.summary())
    assert res.variant == "rigid"
    assert res.check.contacts > 10  # between grains (inside a grain: excluded)
    assert res.check.wall_contacts > 0
    assert res.check.bonds == 0
    assert res.check.passed
    assert res.to_check().passed
    assert res.force_ratio.size == res.check.grains


def test_the_slab_stays_planar_and_the_check_sees_the_body_masses(  # type: ignore[no-untyped-def]
        rigid_bed, tmp_path: Path) -> None:
    """The 3D slab's bodies lie in z = 0 and no force leaves the plane (exactly 0: every z
    difference is 0), so the in-plane forces are comparable with the 2D reference. With the
    spheres' masses in m_eff (the scene's law) instead of the bodies', the reference misses
    LIGGGHTS by far more than the bound: the check sees which masses the dashpots use."""
    scene, pk = rigid_bed
    d = C.force_comparison(scene, pk, tmp_path / "forces", engine="liggghts")
    assert np.all(d.forces["z"] == 0.0)
    assert np.all(d.forces["fz"] == 0.0)
    from drumgen.engines.reference import build_system

    system = build_system(scene, d.state, track_energy=False)  # m_eff of the spheres
    st = system.initial_state()
    system.compute_forces(st, scene.run.dt, setup=True)
    wrong = replace(d.ref, fx=st.F[0].copy(), fy=st.F[1].copy())
    bad = compare(wrong, d.state, d.forces, rotation=False)
    print("with m_eff of the spheres:", bad.summary())
    assert bad.worst_force > 100 * BOUND_FACTOR


def test_a_wrong_stiffness_in_the_liggghts_deck_fails(rigid_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """LIGGGHTS runs kn = Y (1 + 1e-9), the reference keeps Y: the elastic forces differ by
    1e-9 relative, ~4.5e6 eps of their size, far above the bound of 8."""
    scene, pk = rigid_bed
    wrong = with_updates(scene, contact={"youngs": scene.contact.youngs * (1.0 + 1e-9)})
    res = C.tier1(scene, pk, tmp_path / "forces", engine="liggghts", engine_scene=wrong)
    print(res.check.summary())
    assert not res.check.passed
    assert res.check.worst_force > 1e5


def test_tier3_liggghts_rigid(rigid_bed, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """1000 steps of the turning drum (the ring moved by fix move rotate): LIGGGHTS's fix rigid
    against the reference's bodies turned by Richardson's iteration (measured 1.8e-12 R at step
    1000); an exact rotation would part from it by ~3e-10 R (Richardson's O((omega dt)^3) per
    step), so the check tells the two rotations apart."""
    scene, pk = rigid_bed
    res = C.tier3(scene, pk, tmp_path / "traj", steps=1000, dump_every=10, engine="liggghts")
    print(res.summary())
    assert res.engine == "liggghts"
    assert res.passed
    assert res.tolerance == C.TIER3_RIGID_TOLERANCE_R
    assert res.to_check().engines == ("reference", "liggghts")
    assert res.to_check().passed
