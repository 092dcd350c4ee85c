"""What a run of a scene costs, checked before anything is written: memory against this
machine's, the step count against a budget, the dumps against the free disk space.

A scene may be valid and still too big for this machine (a deck for a cluster is never refused
for it: only ``drumgen run`` and ``drumgen sweep`` without ``--job`` check memory and disk).
The step budget guards against runs that would not end in any useful time; ``--allow-long``
lifts it. ``drumgen scene validate`` and ``drumgen scene explain`` print the estimates.

The estimates are orders of magnitude (docs/scene.md, "Resources"):

- memory = :data:`BASE_BYTES` (the Python process with numpy, scipy and pandas, or the engine's
  own process) + particles × :data:`BYTES_PER_PARTICLE` of the engine (per-atom arrays,
  neighbour lists, the packing and the watch's copies);
- dumps = frames × particles × :data:`DUMP_BYTES_PER_VALUE` × columns (``%.17g`` text).
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from drumgen.core.errors import DrumgenError
from drumgen.core.messages import fmt

if TYPE_CHECKING:
    from drumgen.scene import Scene

#: Default budget of steps for one run (``--allow-long`` lifts it): about a day for the
#: paper's 2400-grain bed on one core; the longest committed validation run takes 3.6e7.
STEP_BUDGET = 50_000_000

#: Memory of the process before the scene's particles (bytes).
BASE_BYTES = 400 * 1024**2

#: Memory per particle (bytes) by engine: the reference keeps numpy state, pair lists and the
#: energy ledger; LAMMPS and LIGGGHTS their per-atom arrays and neighbour lists.
BYTES_PER_PARTICLE = {"reference": 6000, "lammps": 2000, "liggghts": 3000}

#: Share of this machine's physical memory a run may plan to use.
MEMORY_SHARE = 0.8

#: Bytes per value in a text dump (17 significant digits, sign, exponent, separator).
DUMP_BYTES_PER_VALUE = 24

#: Free disk space a run keeps untouched (bytes).
DISK_RESERVE = 100 * 1024**2


class ResourceError(DrumgenError):
    """A run this machine cannot or should not do as asked (one line with the figures)."""


@dataclass(frozen=True)
class Estimate:
    """The cost of one run of a scene (SI: bytes, steps)."""

    engine: str
    particles: int
    steps: int
    settle_steps: int
    frames: int
    memory_bytes: float
    dump_bytes: float

    def __post_init__(self) -> None:
        for name in ("memory_bytes", "dump_bytes"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ResourceError(f"resources: the {name.replace('_', ' ')} estimate is "
                                    f"{fmt(value)} (not a finite number)")


def wall_spheres(scene: Scene) -> int:
    """Wall spheres of a rough wall (0 otherwise), as :mod:`drumgen.packing` makes them."""
    if scene.drum.wall != "rough":
        return 0
    assert scene.drum.wall_sphere_radius is not None
    ring = scene.drum.radius + scene.drum.wall_sphere_radius
    return max(3, round(2 * math.pi * ring / scene.drum.ring_spacing))


def particles(scene: Scene) -> int:
    """Spheres of a run: grains (five per clump) and wall spheres."""
    per_grain = 5 if scene.grains.model == "clumps" else 1
    return scene.grains.n_grains() * per_grain + wall_spheres(scene)


def _columns(scene: Scene) -> int:
    return 8 + len(scene.outputs.columns) + 4  # the fixed columns, extras, observables' needs


def estimate(scene: Scene, engine: str = "lammps") -> Estimate:
    """The estimate for ``engine`` (``reference``, ``lammps`` or ``liggghts``)."""
    n = particles(scene)
    steps = scene.run.n_steps
    settle = 0
    if scene.settle is not None:
        settle = round(scene.settle.duration / (scene.settle.dt or scene.run.dt))
    frames = steps // scene.outputs.dump_every + 1
    per = BYTES_PER_PARTICLE.get(engine, max(BYTES_PER_PARTICLE.values()))
    return Estimate(
        engine=engine, particles=n, steps=steps, settle_steps=settle, frames=frames,
        memory_bytes=float(BASE_BYTES + per * n),
        dump_bytes=float(frames) * n * _columns(scene) * DUMP_BYTES_PER_VALUE,
    )


def machine_memory() -> int | None:
    """Physical memory of this machine (bytes), None if unknown."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def free_disk(path: Path) -> int | None:
    """Free bytes on the file system that holds ``path`` (or its nearest existing parent)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return None


def _size(n: float) -> str:
    for unit, scale in (("TB", 1024**4), ("GB", 1024**3), ("MB", 1024**2), ("kB", 1024)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def check(scene: Scene, engine: str, *, out: Path | None = None, allow_long: bool = False,
          local: bool = True, label: str = "run") -> Estimate:
    """Refuse (:class:`ResourceError`) a run whose steps exceed :data:`STEP_BUDGET` (unless
    ``allow_long``) or, when it runs here (``local``), whose memory exceeds
    :data:`MEMORY_SHARE` of this machine's or whose dumps exceed the free space at ``out``."""
    est = estimate(scene, engine)
    if est.steps > STEP_BUDGET and not allow_long:
        field = "run.steps" if scene.run.steps is not None else "run.duration"
        raise ResourceError(
            f"{label}: {field}: {fmt(est.steps)} steps (dt = {fmt(scene.run.dt)} s) exceed the "
            f"step budget of {fmt(STEP_BUDGET)} (pass --allow-long to run them anyway)")
    if not local:
        return est
    total = machine_memory()
    if total is not None and est.memory_bytes > MEMORY_SHARE * total:
        raise ResourceError(
            f"{label}: grains.count: about {_size(est.memory_bytes)} of memory for "
            f"{est.particles} particles ({engine}) exceeds {MEMORY_SHARE:g} of this machine's "
            f"{_size(total)} (write a deck for a bigger machine: drumgen deck ... --job slurm)")
    if out is not None:
        free = free_disk(out)
        if free is not None and est.dump_bytes > free - DISK_RESERVE:
            raise ResourceError(
                f"{label}: outputs.dump_every: about {_size(est.dump_bytes)} of dumps "
                f"({est.frames} frames of {est.particles} particles) exceed the "
                f"{_size(max(free, 0))} free at {out} (raise outputs.dump_every or free space)")
    return est


def summary_lines(scene: Scene, engine: str = "lammps") -> list[str]:
    """The estimates as text for ``validate`` and ``explain``."""
    est = estimate(scene, engine)
    total = machine_memory()
    mem = f"{_size(est.memory_bytes)} ({engine})"
    if total is not None:
        mem += f" of this machine's {_size(total)}"
    budget = "within" if est.steps <= STEP_BUDGET else "beyond (needs --allow-long)"
    lines = [
        f"  particles {est.particles}, steps {fmt(est.steps)} ({budget} the budget of "
        f"{fmt(STEP_BUDGET)})" + (f", settling {fmt(est.settle_steps)} steps"
                                  if est.settle_steps else ""),
        f"  memory about {mem}",
        f"  dumps about {_size(est.dump_bytes)} ({est.frames} frames)",
    ]
    return lines
