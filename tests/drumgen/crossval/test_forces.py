"""Tier 1 (forces) for LAMMPS: LAMMPS ``run 0`` of the generated deck against the reference with
the deck's own law and coefficients, per grain |ΔF| ≤ 8 ε Σ|F_term| (and the same for torques),
on settled packings with seeded random velocities; and the comparison itself, on a case that
must fail."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from drumgen.crossval import forces as F
from drumgen.engines import lammps
from drumgen.model.packing import Packing, make_packing

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "engines"))
from test_lammps_support import ROUGH, scene_of

pytestmark = pytest.mark.lammps

#: Settling for 0.05 s (25 000 steps) lets the lattice fall into a bed with a few hundred
#: contacts (about 1 s in LAMMPS for 200 grains).
SETTLE = {"settle__duration": 0.05, "settle__ke_per_grain": None}


def _settled(scene, tmp: Path) -> Packing:  # type: ignore[no-untyped-def]
    pk = make_packing(scene)
    return Packing.read(lammps.settle(scene, pk, tmp / "settled.dump", progress=False),
                        pk.wall_types)


def _check(scene, tmp: Path, seed: int = 0) -> F.ForceCheck:  # type: ignore[no-untyped-def]
    chk = F.lammps_tier1(scene, _settled(scene, tmp), tmp / "forces", seed=seed)
    print(chk.summary())  # the counts are part of the report (pytest -s shows them)
    return chk


def _assert_passed(chk: F.ForceCheck) -> None:
    assert chk.worst_force <= F.BOUND_FACTOR, chk.summary()
    assert chk.worst_torque <= F.BOUND_FACTOR, chk.summary()
    assert chk.passed


def test_rough_wall_with_friction_agrees_to_round_off(tmp_path: Path) -> None:
    """Spheres with friction in a rough drum (grain-grain and grain-wall-sphere contacts, both
    Coulomb branches at >= 20 %)."""
    scene = scene_of("small", 10, settle=True, contact__law="lammps", **ROUGH, **SETTLE)
    chk = _check(scene, tmp_path)
    assert chk.contacts > 100
    assert chk.wall_contacts > 5
    assert chk.branches_ok
    assert min(chk.sliding, chk.viscous) >= 0.2 * (chk.sliding + chk.viscous)
    _assert_passed(chk)


def test_smooth_wall_levels_floor_frictionless_agrees_to_round_off(tmp_path: Path) -> None:
    """The smooth rotating region with one wall fix per radius level, limit_damping, no friction:
    the normal law everywhere (own K per type pair and per level at the wall)."""
    scene = scene_of("small", 10, settle=True, contact__law="lammps", contact__radius_levels=3,
                     contact__normal_force_floor="zero", contact__mu=0.0,
                     drum__wall_contact__mu=0.0, **SETTLE)
    chk = _check(scene, tmp_path)
    assert chk.contacts > 100
    assert chk.wall_contacts > 5
    assert chk.sliding == chk.viscous == 0
    _assert_passed(chk)


def test_clumps_agree_to_round_off(tmp_path: Path) -> None:
    """Clumps: the linear law inside and between grains, bpm/spring bonds with rest lengths from
    the rest shape (not the settled, deformed one), the rough ring."""
    scene = scene_of("poeschel1995-clumps", 10, settle=True, grains__count=40,
                     drum__radius=0.03, **SETTLE)
    chk = _check(scene, tmp_path)
    assert chk.bonds == 320
    assert chk.contacts > 20
    _assert_passed(chk)


def test_smooth_wall_with_friction_agrees_to_round_off(tmp_path: Path) -> None:
    """The smooth rotating region with friction: at setup the region's wall velocity is 0, so a
    wall grain's whole velocity enters v_r; the reference forms the tangential force in LAMMPS's
    vector form (v_t = v_r - (v_r.n) n, f_s = -(min(..)/|v_tr|) v_tr), which rounds as LAMMPS
    does (measured 0.69 eps forces, 0.92 eps torques; the scalar form gave 57 eps)."""
    scene = scene_of("small", 10, settle=True, contact__law="lammps", **SETTLE)
    chk = _check(scene, tmp_path)
    assert chk.branches_ok
    assert chk.wall_contacts > 5
    _assert_passed(chk)


def test_a_wrong_coefficient_fails(tmp_path: Path) -> None:
    """The check can fail: LAMMPS given Y larger by 1e-9 (relative) against the reference with
    the right Y: forces differ by ~1e-9 relative, 1e6 times the bound."""
    from drumgen.crossval.forces import compare, lammps_forces, lammps_reference_forces

    scene = scene_of("small", 10, settle=True, contact__law="lammps", **ROUGH, **SETTLE)
    wrong = scene.model_copy(update={"contact": scene.contact.model_copy(
        update={"youngs": scene.contact.youngs * (1 + 1e-9)})})
    state = F.random_state(_settled(scene, tmp_path), 0)
    chk = compare(lammps_reference_forces(scene, state), state,
                  lammps_forces(wrong, state, tmp_path / "wrong"))
    assert not chk.passed
    assert chk.worst_force > 1e4 * F.BOUND_FACTOR


def test_compare_bound_on_synthetic_forces() -> None:
    """compare() passes 7 eps and fails 9 eps of sum|F| (not of the net force, which is 0)."""
    pk = make_packing(scene_of("small", 10))
    n = pk.n
    scale = np.full(n, 2.0)
    zero = np.zeros(n)
    ref = F.ReferenceForces(zero, zero, zero, scale, scale, 0, 0, 0, 0, 0)
    ids = np.sort(pk.id)
    for k, ok in ((7.0, True), (9.0, False)):
        eng = {"id": ids, "fx": np.full(n, k * F.EPS * 2.0), "fy": zero, "tqz": zero}
        assert F.compare(ref, pk, eng).passed is ok


def test_random_state_is_seeded_and_in_range() -> None:
    """v_i = V + dv_i with |V| in [1e-3, 1e-1] m/s and |dv_i|, |omega_i R_i| log-uniform within
    two decades of NOISE_CENTRE * contact_speed (here 1e-4 m/s: [1e-6, 1e-2])."""
    pk = make_packing(scene_of("small", 10))
    a = F.random_state(pk, 7, contact_speed=1e-3)
    b = F.random_state(pk, 7, contact_speed=1e-3)
    c = F.random_state(pk, 8, contact_speed=1e-3)
    assert np.array_equal(a.vx, b.vx)
    assert not np.array_equal(a.vx, c.vx)
    assert np.array_equal(a.x, pk.x)
    assert np.array_equal(a.y, pk.y)
    # V is the one velocity every grain shares; recover it as the median (noise is symmetric)
    vx0, vy0 = np.median(a.vx), np.median(a.vy)
    assert 1e-3 * 0.9 < np.hypot(vx0, vy0) < 1e-1 * 1.1  # 0.9 / 1.1: the median's noise
    dv = np.hypot(a.vx - vx0, a.vy - vy0)
    spin = np.abs(a.omegaz * pk.radius)
    assert spin.min() >= 1e-6 * (1 - 1e-12)
    assert spin.max() <= 1e-2 * (1 + 1e-12)
    assert dv.max() <= 2e-2  # |dv_i| <= 1e-2 plus the median's offset
    # log-uniform over four decades: about half of the spins below the centre 1e-4
    assert 0.3 < np.mean(spin < 1e-4) < 0.7
