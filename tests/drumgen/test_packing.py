"""The initial packing: no overlaps, inside the drum, deterministic per seed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drumgen.model.packing import (
    CLUMP_BONDS,
    check_packing,
    clump_bonds,
    clump_layout,
    make_packing,
    radius_levels,
)
from drumgen.scene import load_scene, scene_from_dict
from drumgen.scene.presets import NAMES, preset_path


@pytest.fixture(params=NAMES)
def preset_scene(request):  # type: ignore[no-untyped-def]
    return load_scene(str(preset_path(request.param)))


def test_no_overlap_and_inside(preset_scene) -> None:  # type: ignore[no-untyped-def]
    pk = make_packing(preset_scene)
    assert check_packing(pk, preset_scene.drum.radius) == []
    assert pk.grain_mask.sum() == preset_scene.grains.n_grains() * (
        5 if preset_scene.grains.model == "clumps" else 1)


def test_bed_below_a_free_surface(preset_scene) -> None:  # type: ignore[no-untyped-def]
    """Grains fill the drum from the bottom: the centre of mass is below the centre."""
    pk = make_packing(preset_scene)
    g = pk.grain_mask
    assert np.average(pk.y[g], weights=pk.mass[g]) < 0


def test_same_seed_identical_file_other_seed_other_file(small_dict, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    a = make_packing(scene_from_dict(small_dict))
    b = make_packing(scene_from_dict(small_dict))
    small_dict["seed"] = 2
    c = make_packing(scene_from_dict(small_dict))
    for pk, name in ((a, "a"), (b, "b"), (c, "c")):
        pk.write(tmp_path / f"{name}.dump")
    assert (tmp_path / "a.dump").read_bytes() == (tmp_path / "b.dump").read_bytes()
    assert (tmp_path / "a.dump").read_bytes() != (tmp_path / "c.dump").read_bytes()


def test_written_file_round_trips_at_full_precision(small_dict, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from drumgen.model.packing import Packing

    pk = make_packing(scene_from_dict(small_dict))
    pk.write(tmp_path / "p.dump")
    back = Packing.read(tmp_path / "p.dump", pk.wall_types)
    for name in ("x", "y", "radius", "mass"):
        # %.17g is an exact float64 round trip
        assert np.array_equal(getattr(back, name), getattr(pk, name)), name
    assert np.array_equal(back.id, pk.id)


def test_masses_follow_the_shape_rule(small_dict) -> None:  # type: ignore[no-untyped-def]
    pk = make_packing(scene_from_dict(small_dict))
    rho = small_dict["grains"]["density"]
    # float64 round-off of the product: a few ulp
    np.testing.assert_allclose(pk.mass, 4 / 3 * math.pi * pk.radius**3 * rho, rtol=1e-15)
    small_dict["grains"]["shape_2d"] = "disc"
    small_dict["grains"]["thickness"] = 2e-3
    pk = make_packing(scene_from_dict(small_dict))
    np.testing.assert_allclose(pk.mass, math.pi * pk.radius**2 * 2e-3 * rho, rtol=1e-15)


def test_radius_distribution_truncated(small_dict) -> None:  # type: ignore[no-untyped-def]
    small_dict["grains"]["count"] = 400
    small_dict["drum"]["radius"] = 0.04
    scene = scene_from_dict(small_dict)
    pk = make_packing(scene)
    g = scene.grains
    assert np.all(np.abs(pk.radius - g.radius_mean) <= g.radius_truncate_sd * g.radius_sd)
    # statistical: the sample mean of 400 draws lies within 4 standard errors of the mean
    assert abs(pk.radius.mean() - g.radius_mean) < 4 * g.radius_sd / math.sqrt(400)


def test_radius_levels_snap_and_type(small_dict) -> None:  # type: ignore[no-untyped-def]
    small_dict["contact"]["radius_levels"] = 4
    scene = scene_from_dict(small_dict)
    pk = make_packing(scene)
    levels = radius_levels(scene)
    assert levels is not None
    assert levels.size == 4
    assert set(np.unique(pk.radius)) <= set(levels)
    np.testing.assert_array_equal(levels[pk.type - 1], pk.radius)
    assert check_packing(pk, scene.drum.radius) == []


def test_clump_shape_and_bonds() -> None:
    offs, radii = clump_layout(3e-3, 4.0, 0.3)
    # middle sphere touches the corners: r_m + r = L / sqrt 2 (exact up to round-off)
    assert math.isclose(radii[4] + radii[0], 3e-3 / math.sqrt(2), rel_tol=1e-15)
    for a, b, frac in CLUMP_BONDS:
        assert math.isclose(np.linalg.norm(offs[a] - offs[b]), 3e-3 * frac, rel_tol=1e-14)
    scene = load_scene(str(preset_path("poeschel1995-clumps")))
    pk = make_packing(scene)
    bonds = clump_bonds(pk)
    assert bonds.shape == (8 * scene.grains.n_grains(), 3)


def test_rough_wall_ring_touches_the_drum_circle() -> None:
    scene = load_scene(str(preset_path("poeschel1995-clumps")))
    pk = make_packing(scene)
    wall = ~pk.grain_mask
    inner = np.hypot(pk.x[wall], pk.y[wall]) - pk.radius[wall]
    # float64 round-off of cos/sin and a subtraction at 0.13 m: 1e-15 relative
    np.testing.assert_allclose(inner, scene.drum.radius, rtol=1e-14)
    assert pk.wall_types == [3]
    assert np.all(pk.fixed[wall])
