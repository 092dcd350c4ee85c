"""The drum as a triangulated cylinder (ASCII STL) for ``fix mesh/surface ... surface_ang_vel``.

The circle of radius R is replaced by a regular n-gon. Its chord sag is
s = R_v (1 − cos(π/n)) for vertices on radius R_v; the segment count is the smallest n with
s ≤ :data:`SAG_FRACTION` × the median overlap ξ_med, i.e. n ≥ π √(R / (2 s)) (small-angle form,
checked exactly), and at least :data:`MIN_SEGMENTS`. The vertices sit on
R_v = 2 R / (1 + cos(π/n)), so the polygon straddles the circle: its distance from the axis runs
from R − s/2 (chord midpoints) to R + s/2 (vertices), a deviation of at most s/2.

Each of the n flat segments spans z ∈ [−h, h] and is cut into the fewest odd number of rows (so
no edge lies in the grains' plane z = 0) whose two triangles per cell have every angle ≥
max(:data:`MIN_ANGLE_DEG`, :data:`ANGLE_OVER_CURVATURE` × curvature) (LIGGGHTS warns below
0.5° and refuses a curvature above an element angle).

``fix mesh/surface`` needs ``curvature`` larger than the angle between neighbouring segments
(360/n degrees): with the default (0.256°) neighbouring segments are separate surfaces and a
grain near a segment edge feels both, up to twice the force (measured here: ×1.24 at a segment
midpoint, ×2.0 at a vertex for n = 400; exact with ``curvature 1``). :func:`curvature_deg`
gives 2 × 360/n, below every triangle angle (another LIGGGHTS error condition).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from drumgen.core.atomic import atomic_path

if TYPE_CHECKING:
    from drumgen.model.packing import Packing
    from drumgen.scene import Scene

#: Chord sag allowed, as a fraction of the median overlap.
SAG_FRACTION = 0.01

#: Fewest segments (at least 360, docs/engines.md).
MIN_SEGMENTS = 360

#: Smallest triangle angle (degrees): LIGGGHTS warns below 0.5°.
MIN_ANGLE_DEG = 1.0

#: Smallest triangle angle over the ``curvature`` setting (LIGGGHTS refuses a curvature larger
#: than an element angle).
ANGLE_OVER_CURVATURE = 1.5

#: Half-height h of the mesh in z, in units of the largest grain radius (grains touch it at
#: z = 0 only; fewer and larger triangles are faster: the wall's cost grows with them).
HALF_HEIGHT_RADII = 1.5


@dataclass(frozen=True)
class MeshSpec:
    """The polygonal drum: ``segments`` n, ``vertex_radius`` R_v (m), ``sag`` s (m),
    ``max_deviation`` s/2 (m), ``half_height`` h (m), ``rows`` in z, ``curvature_deg``,
    ``reference_overlap`` ξ_med (m) the sag was sized for, ``radius`` R (m)."""

    radius: float
    segments: int
    vertex_radius: float
    sag: float
    max_deviation: float
    half_height: float
    rows: int
    curvature_deg: float
    reference_overlap: float

    @property
    def triangles(self) -> int:
        return 2 * self.segments * self.rows


def segment_count(radius: float, sag: float, minimum: int = MIN_SEGMENTS) -> int:
    """Smallest n ≥ ``minimum`` whose chord sag R_v(n) (1 − cos(π/n)) is ≤ ``sag`` (m), with
    R_v(n) = 2R/(1 + cos(π/n)); starts from n = ⌈π √(R/(2 s))⌉."""
    if not (sag > 0 and radius > 0):
        raise ValueError(f"segment_count: radius {radius} and sag {sag} must be > 0 (m)")
    n = max(minimum, math.ceil(math.pi * math.sqrt(radius / (2.0 * sag))))
    while chord_sag(radius, n) > sag:
        n += 1
    return n


def vertex_radius(radius: float, n: int) -> float:
    """R_v = 2R/(1 + cos(π/n)) (m): the polygon's mean of vertex and chord distance is R."""
    return 2.0 * radius / (1.0 + math.cos(math.pi / n))


def chord_sag(radius: float, n: int) -> float:
    """s = R_v (1 − cos(π/n)) (m), the chord midpoint's distance inside the vertex circle."""
    return vertex_radius(radius, n) * (1.0 - math.cos(math.pi / n))


def curvature_deg(n: int) -> float:
    """``curvature`` of fix mesh/surface (degrees): twice the angle between neighbouring
    segments, 2 × 360/n."""
    return 2.0 * 360.0 / n


def mesh_spec(scene: Scene, median_overlap: float, packing: Packing | None = None) -> MeshSpec:
    """The mesh for ``scene`` with its chord sag sized by ``median_overlap`` (m)."""
    radius = scene.drum.radius
    n = segment_count(radius, SAG_FRACTION * median_overlap)
    r_max = _largest_radius(scene, packing)
    half = HALF_HEIGHT_RADII * r_max
    width = 2.0 * vertex_radius(radius, n) * math.sin(math.pi / n)
    min_angle = math.radians(max(MIN_ANGLE_DEG, ANGLE_OVER_CURVATURE * curvature_deg(n)))
    # a row of height H has smallest angle atan(width/H): rows = ceil(2h / (width/tan(min)))
    rows = max(1, math.ceil(2.0 * half * math.tan(min_angle) / width))
    if rows % 2 == 0:
        rows += 1
    sag = chord_sag(radius, n)
    return MeshSpec(radius=radius, segments=n, vertex_radius=vertex_radius(radius, n), sag=sag,
                    max_deviation=0.5 * sag, half_height=half, rows=rows,
                    curvature_deg=curvature_deg(n), reference_overlap=median_overlap)


def _largest_radius(scene: Scene, packing: Packing | None) -> float:
    if packing is not None and packing.n:
        return float(packing.radius[packing.grain_mask].max())
    g = scene.grains
    return g.mean_radius() * 1.5


def write_stl(path: Path, spec: MeshSpec) -> Path:
    """Write the mesh as ASCII STL (normals point to the axis, vertices to 17 digits)."""
    n, rows, h, rv = spec.segments, spec.rows, spec.half_height, spec.vertex_radius
    zs = [-h + 2.0 * h * k / rows for k in range(rows + 1)]
    zs[-1] = h
    pts = [(rv * math.cos(2.0 * math.pi * k / n), rv * math.sin(2.0 * math.pi * k / n))
           for k in range(n)]
    lines = ["solid drum"]
    for k in range(n):
        p0, p1 = pts[k], pts[(k + 1) % n]
        mid = math.pi * (2 * k + 1) / n
        normal = f"facet normal {-math.cos(mid):.17g} {-math.sin(mid):.17g} 0"
        for z0, z1 in itertools.pairwise(zs):
            for tri in (((p0, z0), (p1, z0), (p1, z1)), ((p0, z0), (p1, z1), (p0, z1))):
                lines.append(normal)
                lines.append("  outer loop")
                lines.extend(f"    vertex {x:.17g} {y:.17g} {z:.17g}" for (x, y), z in tri)
                lines.append("  endloop")
                lines.append("endfacet")
    lines.append("endsolid drum")
    with atomic_path(Path(path)) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)
