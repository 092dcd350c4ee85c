"""The clumps' springs, derived once (drumgen.model.bonds), and their bond types per engine."""

from __future__ import annotations

import numpy as np
from helpers.lammps_scenes import scene_of

from drumgen.model.bonds import clump_bonds, typed
from drumgen.model.effects import active_effects
from drumgen.model.packing import make_packing, rest_shape


def test_bond_damping_uses_the_chosen_mass() -> None:
    """gamma_b = gamma_sp m/2 with the corner mass on edges and the scene's choice on spokes."""
    for choice in ("corner", "middle"):
        scene = scene_of("poeschel1995-clumps", grains__count=10, drum__radius=0.03,
                         grains__side_sd=0.0, grains__spoke_damping_mass=choice)
        pk = make_packing(scene)
        t = typed(clump_bonds(scene, pk, active_effects(scene)), "gamma")
        m_corner = pk.mass[pk.type == 1][0]
        m_mid = pk.mass[pk.type == 2][0]
        gsp = scene.bonds.gamma_sp
        want = {gsp * m_corner / 2.0} | ({gsp * m_mid / 2.0} if choice == "middle" else set())
        assert set(t.gamma) == want
        assert t.rows.shape == (80, 3)




def test_one_spring_list_gives_both_engines_bond_types() -> None:
    """LAMMPS's types by gamma_b (order of appearance), LIGGGHTS's by start length (increasing):
    the same 8 springs per grain, ids in the same order; at the rest shape both rest and start
    lengths are the rest-shape distances (bit for bit: the same operations)."""
    scene = scene_of("poeschel1995-clumps", grains__count=12, drum__radius=0.03)
    pk = make_packing(scene)
    bonds = clump_bonds(scene, pk, active_effects(scene))
    assert bonds.a.size == 8 * 12
    lammps, liggghts = typed(bonds, "gamma"), typed(bonds, "start")
    np.testing.assert_array_equal(lammps.rows[:, :2], liggghts.rows[:, :2])
    np.testing.assert_array_equal(liggghts.rest_lengths[liggghts.rows[:, 2] - 1], bonds.start)
    assert list(liggghts.rest_lengths) == sorted(set(bonds.start.tolist()))
    np.testing.assert_array_equal(np.array(lammps.gamma)[lammps.rows[:, 2] - 1], bonds.gamma)
    xr, yr = rest_shape(scene, pk)
    dx, dy = xr[bonds.index_a] - xr[bonds.index_b], yr[bonds.index_a] - yr[bonds.index_b]
    np.testing.assert_array_equal(bonds.rest, np.sqrt(dx * dx + dy * dy))
    assert liggghts.stiffness == scene.bonds.alpha / 2


def test_without_bond_damping_every_gamma_is_zero() -> None:
    scene = scene_of("poeschel1995-clumps", grains__count=4, drum__radius=0.03,
                     bonds__gamma_sp=0.0)
    bonds = clump_bonds(scene, make_packing(scene), active_effects(scene))
    assert not bonds.gamma.any()
    assert typed(bonds, "gamma").gamma == [0.0]
