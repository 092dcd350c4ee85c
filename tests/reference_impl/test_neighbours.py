"""Cell-list neighbour search against brute force, including grains exactly on cell borders."""

from __future__ import annotations

import numpy as np
import pytest

from reference_impl.neighbours import NeighbourList, brute_force_pairs, cell_list_pairs


def _same(a, b):
    return np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


@pytest.mark.parametrize("n", [2, 17, 300, 2000])
def test_random_positions_match_brute_force(n):
    rng = np.random.default_rng(n)
    side = 0.0015 * np.sqrt(n)  # dense enough for many candidate pairs
    x = rng.uniform(-side, side, (n, 2))
    r = rng.uniform(0.5e-3, 1.3e-3, n)
    cl = cell_list_pairs(x, r, 2e-4)
    bf = brute_force_pairs(x, r, 2e-4)
    assert bf[0].size > 0 or n == 2
    assert _same(cl, bf)
    assert np.all(cl[0] < cl[1])


def test_grains_exactly_on_cell_borders():
    """A lattice whose spacing equals the cell size puts every grain on a cell border; pairs at
    exactly the cutoff are excluded (strict <), pairs just inside are found across borders."""
    r = np.full(1, 1e-3)
    skin = 2e-4
    size = 2 * r[0] + skin  # the cell size, = the cutoff of equal grains
    g = np.stack(np.meshgrid(np.arange(6), np.arange(6)), -1).reshape(-1, 2).astype(float)
    x = g * size
    radius = np.full(len(x), r[0])
    cl = cell_list_pairs(x, radius, skin, cell_size=size)
    bf = brute_force_pairs(x, radius, skin)
    assert _same(cl, bf)
    # now shrink the spacing by one part in 1e9: every neighbour pair is a candidate
    x2 = g * (size * (1 - 1e-9))
    cl2 = cell_list_pairs(x2, radius, skin, cell_size=size)
    bf2 = brute_force_pairs(x2, radius, skin)
    assert _same(cl2, bf2)
    assert cl2[0].size == 2 * 6 * 5  # horizontal + vertical neighbours of a 6×6 lattice


def test_cell_size_must_cover_the_cutoff():
    x = np.zeros((2, 2))
    with pytest.raises(ValueError, match="cell_size"):
        cell_list_pairs(x, np.full(2, 1e-3), 2e-4, cell_size=1e-3)


def test_exclusions():
    rng = np.random.default_rng(4)
    x = rng.uniform(0, 0.01, (200, 2))
    r = np.full(200, 5e-4)
    wall = np.zeros(200, bool)
    wall[:50] = True
    mol = np.repeat(np.arange(1, 41), 5)
    cl = cell_list_pairs(x, r, 1e-4, exclude_group=wall, mol=mol)
    bf = brute_force_pairs(x, r, 1e-4, exclude_group=wall, mol=mol)
    assert _same(cl, bf)
    assert not np.any(wall[cl[0]] & wall[cl[1]])
    assert not np.any(mol[cl[0]] == mol[cl[1]])


def test_rebuild_only_after_half_skin_and_contacts_never_missed():
    """Move grains randomly; the list is rebuilt exactly when some grain moved > skin/2, and
    between rebuilds every pair within R_i + R_j (a contact) is among the candidates."""
    rng = np.random.default_rng(5)
    n = 400
    x = rng.uniform(0, 0.03, (n, 2))
    r = rng.uniform(0.5e-3, 1e-3, n)
    skin = 2e-4
    nl = NeighbourList(skin)
    nl.build(x, r)
    ref = x.copy()
    rebuilds = 0
    for _ in range(200):
        x = x + rng.normal(0, 1.5e-5, x.shape)
        expect = bool(np.max(np.sum((x - ref) ** 2, axis=1)) > (skin / 2) ** 2)
        rebuilt = nl.update(x, r)
        assert rebuilt == expect
        if rebuilt:
            ref = x.copy()
            rebuilds += 1
        contacts = brute_force_pairs(x, r, 0.0)
        cand = set(zip(nl.i.tolist(), nl.j.tolist(), strict=True))
        assert set(zip(contacts[0].tolist(), contacts[1].tolist(), strict=True)) <= cand
    assert 0 < rebuilds < 200  # both branches taken
    assert nl.builds == rebuilds + 1


def test_non_finite_positions_are_reported():
    nl = NeighbourList(1e-4)
    x = np.array([[0.0, 0.0], [np.nan, 0.0]])
    with pytest.raises(ValueError, match="non-finite"):
        nl.update(x, np.full(2, 1e-3))
