"""The rough wall's pocket geometry (drumgen.model.rough_wall) against the packing's own ring: a
sphere placed at the pocket radius on a pocket's axis touches both neighbouring wall spheres."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from drumgen.model import rough_wall
from drumgen.model.packing import make_packing
from drumgen.scene import scene_from_dict
from drumgen.scene.presets import preset_text


def _clumps(spacing: float, count: int = 20):  # type: ignore[no-untyped-def]
    data = tomllib.loads(preset_text("poeschel1995-clumps"))
    data["grains"]["count"] = count
    data["drum"]["radius"] = 0.03
    data["drum"]["wall_sphere_spacing"] = spacing
    return scene_from_dict(data, label="<test>")


@pytest.mark.parametrize("spacing", [0.00075, 0.001125, 0.0015])
def test_pocket_sphere_touches_both_neighbours(spacing: float) -> None:
    scene = _clumps(spacing)
    p = make_packing(scene)
    wall = ~p.grain_mask
    wx, wy, rw = p.x[wall], p.y[wall], p.radius[wall]
    n = rough_wall.ring_count(scene)
    assert wx.size == n
    phi = np.arctan2(wy, wx)
    order = np.argsort(phi)
    mid = 0.5 * (phi[order[0]] + phi[order[1]])  # the pocket between two neighbours
    for r in (0.0005, 0.00075, 0.001):
        rho = float(rough_wall.pocket_radius(scene, r))
        gx, gy = rho * math.cos(mid), rho * math.sin(mid)
        d = np.hypot(wx[order[:2]] - gx, wy[order[:2]] - gy)
        # both distances equal R + r_w to float64 round-off on lengths of ~0.03 m
        np.testing.assert_allclose(d, r + rw[0], rtol=1e-12)
        # deeper than the smooth wall's resting radius, never shallower
        assert rho >= scene.drum.radius - r - 1e-15


def test_grain_smaller_than_the_gap_has_no_pocket() -> None:
    scene = _clumps(0.0015)
    # gap between wall sphere surfaces: spacing - 2 r_w = 0 here; choose a wider ring
    wide = _clumps(0.004)
    n = rough_wall.ring_count(wide)
    ring = wide.drum.radius + wide.drum.wall_sphere_radius
    half_gap = ring * math.sin(math.pi / n) - wide.drum.wall_sphere_radius
    assert math.isinf(float(rough_wall.pocket_radius(wide, 0.9 * half_gap)))
    assert math.isfinite(float(rough_wall.pocket_radius(wide, 1.1 * half_gap)))
    assert math.isfinite(float(rough_wall.pocket_radius(scene, 0.0005)))


def test_smooth_wall_limit_is_r_drum_minus_r() -> None:
    data = tomllib.loads(preset_text("small"))
    scene = scene_from_dict(data, label="<test>")
    np.testing.assert_array_equal(rough_wall.outer_limit(scene, np.array([0.001])),
                                  scene.drum.radius - 0.001)
