"""Plausibility bounds of a scene's numbers: what a drum of grains can be, so that no number
reaches a derived quantity, an engine or a deck as an overflow, a zero or an endless run.

Every bound has its reason in ``docs/scene.md`` ("Plausibility bounds"). The schema
(:mod:`drumgen.scene`) has already checked types, signs and finiteness; these checks run first
among the scene's cross-checks (before anything derives a quantity from the numbers), so that
``drumgen scene validate`` refuses every scene that ``run``, ``deck``, ``explain`` or ``sweep``
would refuse. A refused bound raises :class:`BoundError` (field, problem), which the scene's
validation turns into ``FILE: FIELD: what is wrong (what is allowed)``.

Numbers in messages are printed by :func:`fmt` (four significant digits), never in full.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drumgen.core.messages import fmt
from reference_impl.neighbours import cell_list_pairs

if TYPE_CHECKING:
    from drumgen.scene import Scene

#: Relative gap between the packing's lattice cells (of the largest grain's diameter); the jitter
#: is half of it (:mod:`drumgen.model.packing` builds the lattice; its capacity is counted here,
#: where the scene is validated).
LATTICE_GAP = 0.05

#: Extra clearance (of the largest reach) between the outermost lattice site and the wall.
WALL_CLEARANCE = 0.02

#: Largest step count of one run or settling phase: LAMMPS's ``run N`` takes N < 2^31.
MAX_STEPS = 2**31 - 1

#: Largest drum radius over the mean grain radius. 10 000 holds a million grains in one percent
#: of the drum; beyond that the bed is a film on the wall, and the packing lattice and the model
#: bed of the dt guard (which scale with the square of the ratio) no longer fit in memory.
MAX_DRUM_OVER_GRAIN = 1.0e4

#: Largest ratio of the largest to the smallest grain radius.
MAX_SIZE_RATIO = 100.0

#: Largest Froude number Ω² R_drum / g: centrifuging starts at Fr = 1; 100 leaves room for
#: tests of the centrifuging regime.
MAX_FROUDE = 100.0

#: Largest speed anywhere in a scene (wall speed |Ω| R_drum, explicit grains' speeds and
#: surface speeds |ω| r), m/s.
MAX_SPEED = 100.0

#: Most explicit grains (they are checked pair by pair and written into the scene file).
MAX_EXPLICIT = 100_000

#: Most wall spheres of a rough wall.
MAX_WALL_SPHERES = 1_000_000

#: Range of the rough wall's sphere radius over the mean grain radius.
WALL_SPHERE_RATIO = (0.01, 100.0)

#: Smallest wall-sphere spacing over the wall-sphere radius.
MIN_WALL_SPACING = 0.05

#: Range of ``engines.liggghts.damping_ref_overlap`` over the mean grain radius.
REF_OVERLAP_RATIO = (1.0e-9, 0.5)

#: Largest neighbour-list skin over the mean grain radius.
MAX_SKIN = 10.0


@dataclass(frozen=True)
class Bound:
    """A closed range [lo, hi] of one field (``path``; ``[]`` runs over a list), in ``unit``."""

    path: str
    lo: float | None
    hi: float | None
    unit: str
    reason: str


#: Absolute bounds of single fields (SI). Reasons in docs/scene.md.
BOUNDS: tuple[Bound, ...] = (
    Bound("gravity", None, 100.0, "m/s^2", "about 10 g; a larger value is a typo"),
    Bound("drum.radius", 1e-4, 100.0, "m", "a laboratory drum or a kiln"),
    Bound("drum.wall_sphere_radius", 1e-6, 1.0, "m", "the grain sizes' range"),
    Bound("drum.wall_contact.youngs", 1e-20, 1e13, "SI", "steel at metre scale is ~1e11"),
    Bound("drum.wall_contact.gamma_n", None, 1e10, "1/s", "faster than any contact"),
    Bound("drum.wall_contact.gamma_s", None, 1e10, "1/s", "faster than any contact"),
    Bound("drum.wall_contact.mu", None, 10.0, "", "real grains: 0.1 to 1"),
    Bound("grains.radius_mean", 1e-6, 1.0, "m", "from a micron powder to a boulder"),
    Bound("grains.side_mean", 1e-6, 1.0, "m", "from a micron powder to a boulder"),
    Bound("grains.radius_truncate_sd", None, 10.0, "sd", "beyond, the truncation is moot"),
    Bound("grains.side_truncate_sd", None, 10.0, "sd", "beyond, the truncation is moot"),
    Bound("grains.side_to_radius", None, 100.0, "", "corner spheres 1/70 of the middle one"),
    Bound("grains.density", 1.0, 1e5, "kg/m^3", "foam to osmium"),
    Bound("grains.thickness", 1e-6, 10.0, "m", "the grain sizes' range"),
    Bound("grains.explicit[].radius", 1e-6, 1.0, "m", "from a micron powder to a boulder"),
    Bound("grains.explicit[].side", 1e-6, 1.0, "m", "from a micron powder to a boulder"),
    Bound("grains.explicit[].angle", -1e3, 1e3, "rad", "an angle is taken modulo 2 pi"),
    Bound("contact.youngs", 1e-20, 1e13, "SI", "steel at metre scale is ~1e11"),
    Bound("contact.gamma_n", None, 1e10, "1/s", "faster than any contact"),
    Bound("contact.gamma_s", None, 1e10, "1/s", "faster than any contact"),
    Bound("contact.mu", None, 10.0, "", "real grains: 0.1 to 1"),
    Bound("bonds.alpha", 1e-20, 1e13, "N/m", "the contact stiffness range"),
    Bound("bonds.gamma_sp", None, 1e10, "1/s", "faster than any contact"),
    Bound("run.dt", 1e-12, 1.0, "s", "a picosecond resolves any grain contact"),
    Bound("run.steps", None, MAX_STEPS, "steps", "LAMMPS's run takes fewer than 2^31"),
    Bound("run.checkpoint_every", None, MAX_STEPS, "steps", "LAMMPS's step range"),
    Bound("settle.dt", 1e-12, 1.0, "s", "a picosecond resolves any grain contact"),
    Bound("outputs.dump_every", None, MAX_STEPS, "steps", "LAMMPS's step range"),
    Bound("outputs.thermo_every", None, MAX_STEPS, "steps", "LAMMPS's step range"),
)


class BoundError(ValueError):
    """A number outside its plausibility bound: ``field`` (dotted path) and ``problem``."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


def _values(data: Any, parts: list[str], prefix: str) -> Iterator[tuple[str, Any]]:
    if not parts:
        yield prefix, data
        return
    head, rest = parts[0], parts[1:]
    key = head.removesuffix("[]")
    value = getattr(data, key, None)
    if value is None:
        return
    name = f"{prefix}.{key}" if prefix else key
    if head.endswith("[]"):
        for k, item in enumerate(value):
            yield from _values(item, rest, f"{name}[{k}]")
    else:
        yield from _values(value, rest, name)


def _range_text(b: Bound) -> str:
    unit = f" {b.unit}" if b.unit and b.unit != "SI" else ""
    if b.lo is None:
        return f"at most {fmt(b.hi)}{unit}"
    return f"{fmt(b.lo)} to {fmt(b.hi)}{unit}"


def check_fields(scene: Scene) -> None:
    """The absolute bounds of :data:`BOUNDS`."""
    for b in BOUNDS:
        for name, value in _values(scene, b.path.split("."), ""):
            if value is None or isinstance(value, bool):
                continue
            low = b.lo is not None and value < b.lo
            high = b.hi is not None and value > b.hi
            if low or high:
                word = "below" if low else "above"
                unit = f" {b.unit}" if b.unit and b.unit not in ("SI", "steps", "sd") else ""
                raise BoundError(name, f"{fmt(value)}{unit} is {word} the plausible range "
                                       f"({_range_text(b)}: {b.reason})")


def radius_range(scene: Scene) -> tuple[float, float]:
    """Smallest and largest sphere radius (m) the scene's grains can have (clumps: corner and
    middle spheres)."""
    g = scene.grains
    if g.model == "spheres":
        if g.explicit is not None:
            radii = [e.radius or 0.0 for e in g.explicit]
            return min(radii), max(radii)
        assert g.radius_mean is not None
        t = g.radius_truncate_sd * g.radius_sd
        return g.radius_mean - t, g.radius_mean + t
    assert g.side_to_radius is not None
    if g.explicit is not None:
        sides = [e.side or 0.0 for e in g.explicit]
        lo, hi = min(sides), max(sides)
    else:
        assert g.side_mean is not None
        t = g.side_truncate_sd * g.side_sd
        lo, hi = g.side_mean - t, g.side_mean + t
    r_lo = lo / g.side_to_radius
    mid_hi = hi / math.sqrt(2.0) - hi / g.side_to_radius
    return r_lo, max(hi / g.side_to_radius, mid_hi)


def check_relations(scene: Scene) -> None:
    """Bounds between fields: what fits in the drum, speeds, step counts, the rough wall."""
    g, drum = scene.grains, scene.drum
    r_bar = g.mean_radius()
    if not 1e-6 <= r_bar <= 1.0:
        key = "grains.side_to_radius" if g.model == "clumps" else "grains.radius_mean"
        raise BoundError(key, f"makes the mean sphere radius {fmt(r_bar)} m (plausible: 1e-06 "
                              "to 1 m)")
    ratio = drum.radius / r_bar
    if ratio > MAX_DRUM_OVER_GRAIN:
        raise BoundError("drum.radius", f"{fmt(drum.radius)} m is {fmt(ratio)} mean grain radii "
                                        f"(plausible: at most {fmt(MAX_DRUM_OVER_GRAIN)})")
    r_lo, r_hi = radius_range(scene)
    if r_lo <= 0 or r_hi / r_lo > MAX_SIZE_RATIO:
        key = "grains.explicit" if g.explicit is not None else (
            "grains.radius_sd" if g.model == "spheres" else "grains.side_sd")
        shown = "unbounded" if r_lo <= 0 else fmt(r_hi / r_lo)
        raise BoundError(key, f"the largest sphere is {shown} times the smallest (plausible: "
                              f"at most {fmt(MAX_SIZE_RATIO)})")
    speed = abs(drum.omega) * drum.radius
    if drum.wall != "none" and speed > MAX_SPEED:
        raise BoundError("drum.omega", f"{fmt(drum.omega)} rad/s moves the wall at {fmt(speed)} "
                                       f"m/s (plausible: at most {fmt(MAX_SPEED)} m/s)")
    if drum.wall != "none" and scene.gravity > 0:
        fr = drum.omega**2 * drum.radius / scene.gravity
        if fr > MAX_FROUDE:
            raise BoundError("drum.omega", f"{fmt(drum.omega)} rad/s is Froude number "
                                           f"{fmt(fr)}: far beyond centrifuging at 1 "
                                           f"(plausible: at most {fmt(MAX_FROUDE)})")
    if g.explicit is not None:
        _check_explicit_grains(scene)
    _check_steps(scene)
    if scene.run.skin is not None and scene.run.skin > MAX_SKIN * r_bar:
        raise BoundError("run.skin", f"{fmt(scene.run.skin)} m is {fmt(scene.run.skin / r_bar)} "
                                     f"mean radii (plausible: at most {fmt(MAX_SKIN)})")
    if drum.wall == "rough":
        _check_ring(scene, r_bar, r_lo)
    ref = scene.engines.liggghts.damping_ref_overlap
    if ref is not None:
        lo, hi = REF_OVERLAP_RATIO
        if not lo * r_bar <= ref <= hi * r_bar:
            raise BoundError("engines.liggghts.damping_ref_overlap",
                             f"{fmt(ref)} m is {fmt(ref / r_bar)} mean radii (plausible: "
                             f"{fmt(lo)} to {fmt(hi)})")


def _check_explicit_grains(scene: Scene) -> None:
    g = scene.grains
    assert g.explicit is not None
    if len(g.explicit) > MAX_EXPLICIT:
        raise BoundError("grains.explicit", f"{len(g.explicit)} grains (allowed: at most "
                                            f"{MAX_EXPLICIT}; use grains.count for a packing)")
    half = scene.drum.radius + (2.0 * (scene.drum.wall_sphere_radius or 0.0))
    for k, e in enumerate(g.explicit):
        if abs(e.x) > half or abs(e.y) > half:
            raise BoundError(f"grains.explicit[{k}]",
                             f"centre ({fmt(e.x)}, {fmt(e.y)}) m is outside the simulation box "
                             f"(allowed: |x|, |y| at most {fmt(half)} m, the drum's square)")
        v = math.hypot(e.vx, e.vy)
        if v > MAX_SPEED:
            raise BoundError(f"grains.explicit[{k}].vx",
                             f"speed {fmt(v)} m/s (plausible: at most {fmt(MAX_SPEED)} m/s)")
        size = e.radius if g.model == "spheres" else e.side
        spin = abs(e.omega) * (size or 0.0)
        if spin > MAX_SPEED:
            raise BoundError(f"grains.explicit[{k}].omega",
                             f"{fmt(e.omega)} rad/s spins the surface at {fmt(spin)} m/s "
                             f"(plausible: at most {fmt(MAX_SPEED)} m/s)")


def _check_steps(scene: Scene) -> None:
    run = scene.run
    if run.duration is not None:
        steps = run.duration / run.dt
        if not steps <= MAX_STEPS:
            raise BoundError("run.duration", f"{fmt(run.duration)} s at dt = {fmt(run.dt)} s is "
                                             f"{fmt(steps)} steps (allowed: at most "
                                             f"{fmt(MAX_STEPS)}, LAMMPS's run limit)")
    if scene.settle is not None:
        dt = scene.settle.dt or run.dt
        steps = scene.settle.duration / dt
        if not steps <= MAX_STEPS:
            raise BoundError("settle.duration",
                             f"{fmt(scene.settle.duration)} s at dt = {fmt(dt)} s is "
                             f"{fmt(steps)} steps (allowed: at most {fmt(MAX_STEPS)}, "
                             "LAMMPS's run limit)")


def _check_ring(scene: Scene, r_bar: float, r_lo: float) -> None:
    drum = scene.drum
    r_w = drum.wall_sphere_radius
    assert r_w is not None
    lo, hi = WALL_SPHERE_RATIO
    if not lo * r_bar <= r_w <= hi * r_bar:
        raise BoundError("drum.wall_sphere_radius",
                         f"{fmt(r_w)} m is {fmt(r_w / r_bar)} mean grain radii (plausible: "
                         f"{fmt(lo)} to {fmt(hi)})")
    if r_w >= drum.radius:
        raise BoundError("drum.wall_sphere_radius",
                         f"{fmt(r_w)} m is not below drum.radius = {fmt(drum.radius)} m")
    spacing = drum.ring_spacing
    if spacing < MIN_WALL_SPACING * r_w:
        raise BoundError("drum.wall_sphere_spacing",
                         f"{fmt(spacing)} m is {fmt(spacing / r_w)} wall-sphere radii "
                         f"(plausible: at least {fmt(MIN_WALL_SPACING)})")
    gap = spacing - 2.0 * r_w
    # the narrowest grain: a sphere's diameter; a clump's side plus its corner spheres' diameter
    # (its width face-on: the five spheres pass a gap together or not at all)
    g = scene.grains
    width = 2.0 * r_lo if g.model == "spheres" else (
        r_lo * (g.side_to_radius or 0.0) + 2.0 * r_lo)
    if gap >= width:
        raise BoundError("drum.wall_sphere_spacing",
                         f"{fmt(spacing)} m leaves gaps of {fmt(gap)} m between wall spheres, "
                         f"wide enough for the narrowest grain ({fmt(width)} m across) to "
                         "fall out (allowed: spacing - 2 wall_sphere_radius below the narrowest "
                         "grain's width)")
    count = 2.0 * math.pi * (drum.radius + r_w) / spacing
    if count > MAX_WALL_SPHERES:
        raise BoundError("drum.wall_sphere_spacing",
                         f"{fmt(spacing)} m makes {fmt(count)} wall spheres (allowed: at most "
                         f"{fmt(MAX_WALL_SPHERES)})")


def check(scene: Scene) -> None:
    """Every plausibility bound of ``scene`` (raises :class:`BoundError` at the first)."""
    check_fields(scene)
    check_relations(scene)


# --------------------------------------------------------------------------------------
# What fits: the packing lattice
# --------------------------------------------------------------------------------------


def lattice_capacity(drum_radius: float, reach: float, need: int) -> int:
    """Sites of the packing's hexagonal lattice (:func:`drumgen.packing._lattice_sites`, the same
    arithmetic row by row) for grains of ``reach`` (m); counting stops once ``need`` are found.
    0 when the drum leaves no room."""
    pitch = 2.0 * reach * (1.0 + LATTICE_GAP)
    limit = drum_radius - reach * (1.0 + WALL_CLEARANCE)
    if limit <= 0:
        return 0
    row_h = pitch * math.sqrt(3.0) / 2.0
    nrow = int(2 * limit / row_h) + 1
    ncol = int(2 * limit / pitch) + 2
    ii = np.arange(ncol)
    found = 0
    # rows from the middle outwards hold the most sites: the count reaches ``need`` soonest
    middle = nrow // 2
    order = sorted(range(nrow), key=lambda j: abs(j - middle))
    for j in order:
        y = -limit + j * row_h
        xs = -limit + ii * pitch + 0.5 * pitch * (j % 2)
        found += int(np.count_nonzero(np.hypot(xs, y) <= limit))
        if found >= need:
            return found
    return found


def first_overlap(discs: list[tuple[float, float, float]]) -> tuple[int, int] | None:
    """The first overlapping pair (i < j, smallest i, then smallest j) of ``discs`` given as
    (x, y, r) in m, or None; the reference's cell list
    (:func:`reference_impl.neighbours.cell_list_pairs`, pairs sorted by (i, j), O(N))."""
    if len(discs) < 2:
        return None
    a = np.asarray(discs, dtype=float)
    i, j = cell_list_pairs(a[:, :2], a[:, 2], 0.0)
    return (int(i[0]), int(j[0])) if i.size else None
