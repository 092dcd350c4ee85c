"""The reference engine's translation of clump scenes (:func:`drumgen.engines.reference.
build_system`): deformable grains keep the contacts between their own spheres and get 8 springs
each with rest lengths from the rest shape (not from a deformed start state); rigid grains get
neither; the rough wall's spheres meet grains with the wall's own contact law."""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clump_support as cs

from drumgen.engines import reference


def _squeezed(scene):  # type: ignore[no-untyped-def]
    """The grain with its corners pulled 2 % towards the middle sphere (spokes compressed,
    corner-middle overlaps of 2 % of a spoke)."""
    pk = cs.rest_packing(scene)
    out = copy.deepcopy(pk)
    out.x[:4] = pk.x[4] + 0.98 * (pk.x[:4] - pk.x[4])
    out.y[:4] = pk.y[4] + 0.98 * (pk.y[:4] - pk.y[4])
    return out


def _forces(system) -> np.ndarray:  # type: ignore[no-untyped-def]
    st = system.initial_state()
    system.compute_forces(st, 1e-6, setup=True)
    return st.F.copy()


def test_springs_keep_the_contacts_inside_a_grain() -> None:
    """Squeezed: springs and contacts both push the corners out. Their sum is what each alone
    gives added up: the contact's Y ξ along every spoke is there."""
    scene = cs.one_grain(gamma_n=0.0, gamma_sp=0.0)
    pk = _squeezed(scene)
    system = reference.build_system(scene, pk, track_energy=False)
    assert system.neighbours.mol is None  # no exclusion of same-molecule pairs
    bonds = system._effects["bonds"].bonds
    assert bonds.i.size == 8
    # rest lengths from the rest shape: L on edges, L/√2 on spokes (to round-off)
    assert np.allclose(np.sort(bonds.rest), np.sort([cs.SIDE] * 4 + [cs.SIDE / np.sqrt(2)] * 4),
                       rtol=1e-15, atol=0)
    f = _forces(system)
    no_contact = reference.build_system(cs.one_grain(gamma_n=0.0, gamma_sp=0.0, youngs=1e-12),
                                        pk, track_energy=False)
    f_springs = _forces(no_contact)
    d = np.hypot(pk.x[0] - pk.x[4], pk.y[0] - pk.y[4])
    xi = pk.radius[0] + pk.radius[4] - d
    # the difference on a corner: the contact's Y ξ along its spoke (1e-9 relative: the
    # springs' and the contact's forces add in another order)
    extra = np.hypot(*(f[:, 0] - f_springs[:, 0]))
    assert abs(extra / (scene.contact.youngs * xi) - 1.0) < 1e-9


def test_rigid_grains_have_neither() -> None:
    scene = cs.one_grain(body="rigid")
    system = reference.build_system(scene, _squeezed(scene), track_energy=False)
    assert "bonds" not in system.inner._effects
    assert system.inner.neighbours.mol is not None
    assert np.all(_forces(system) == 0.0)


def test_rest_lengths_ignore_a_deformed_start_state() -> None:
    """A settled start state is deformed; the springs' rest lengths come from the rest shape,
    so the squeezed grain is pushed back (rest lengths taken from the packing would make a
    squeezed start its own rest shape)."""
    scene = cs.one_grain(gamma_n=0.0, gamma_sp=0.0, youngs=1e-12)
    pk = _squeezed(scene)
    f = _forces(reference.build_system(scene, pk, track_energy=False))
    outward = (f[0, :4] * (pk.x[:4] - pk.x[4]) + f[1, :4] * (pk.y[:4] - pk.y[4])) > 0
    assert outward.all()


def test_rough_wall_pairs_use_the_wall_contact_law() -> None:
    """The ring's spheres meet grains with drum.wall_contact (here 3x stiffer), as the decks
    have it; grain spheres with each other by contact."""
    drum = {"radius": 0.006, "wall": "rough", "wall_sphere_radius": 0.00075,
            "wall_sphere_spacing": 0.00075, "wall_contact": {"youngs": 3e4, "gamma_n": 0.0}}
    scene = cs.one_grain(drum=drum, grain={"x": 0.0, "y": -0.0025})
    system = reference.build_system(scene, cs.rest_packing(scene), track_energy=False)
    table = system._effects["pair"].table
    assert table[(1, 3)].Y == 3e4
    assert table[(2, 3)].Y == 3e4
    assert scene.contact.youngs == table[(1, 2)].Y
