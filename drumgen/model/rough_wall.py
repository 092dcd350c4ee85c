"""Geometry of the rough wall: a ring of ``n`` wall spheres of radius r_w with centres on the
circle of radius R_ring = R_drum + r_w (:func:`drumgen.model.packing._append_wall_ring`), so that
their inner surfaces touch the circle R_drum.

A grain sphere of radius R resting in the pocket between two neighbouring wall spheres (at
angles ±π/n from the pocket's axis) touches both when its centre is at the distance

    ρ_pocket(R) = R_ring cos(π/n) − sqrt((R + r_w)² − R_ring² sin²(π/n))       (m)

from the drum axis (the two circles of radius R + r_w around the wall-sphere centres meet on
the axis of the pocket). This is the deepest resting position; it exceeds R_drum − R (the
smooth wall's) by the pocket depth. When R + r_w ≤ R_ring sin(π/n) the grain fits through the
gap: there is no pocket bottom and the function returns ``inf``.
"""

from __future__ import annotations

import math

import numpy as np

from drumgen.scene import Scene


def ring_count(scene: Scene) -> int:
    """Number of wall spheres around the ring (the packing's rounding of the spacing)."""
    r_w = scene.drum.wall_sphere_radius
    if scene.drum.wall != "rough" or r_w is None:
        raise ValueError("drum.wall: ring_count needs a rough wall")
    ring = scene.drum.radius + r_w
    return max(3, round(2 * math.pi * ring / scene.drum.ring_spacing))


def pocket_radius_of(ring_radius: float, wall_radius: float, count: int,
                     radius: np.ndarray | float) -> np.ndarray:
    """ρ_pocket(R) of the module docstring (m): ring of ``count`` wall spheres of radius
    ``wall_radius`` (m) with centres on the circle ``ring_radius`` (m); grain spheres of radius
    ``radius`` (m). ``inf`` where the grain would pass between two wall spheres."""
    ring, r_w = ring_radius, wall_radius
    half = math.pi / count
    reach = np.asarray(radius, float) + r_w
    lateral = ring * math.sin(half)
    inside = reach**2 - lateral**2
    out = np.full(reach.shape, np.inf)
    ok = inside > 0
    out[ok] = ring * math.cos(half) - np.sqrt(inside[ok])
    return out


def pocket_radius(scene: Scene, radius: np.ndarray | float) -> np.ndarray:
    """ρ_pocket(R) (m) of the scene's rough wall for grain spheres of radius ``radius`` (m):
    the largest distance from the drum axis at which a sphere of that radius rests against the
    rough wall without overlap; ``inf`` where it would pass between two wall spheres."""
    r_w = scene.drum.wall_sphere_radius
    assert r_w is not None
    return pocket_radius_of(scene.drum.radius + r_w, r_w, ring_count(scene), radius)


def outer_limit(scene: Scene, radius: np.ndarray | float) -> np.ndarray:
    """The contact-free outer limit of a grain centre (m): R_drum − R for the smooth wall (and
    the rough wall where its pocket is shallower), the pocket bottom ρ_pocket(R) for the rough
    wall. The runtime watch adds its overlap allowance to this."""
    r = np.asarray(radius, float)
    smooth = scene.drum.radius - r
    if scene.drum.wall != "rough":
        return smooth
    return np.maximum(smooth, pocket_radius(scene, r))
