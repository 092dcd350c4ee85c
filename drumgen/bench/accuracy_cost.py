"""Cost per particle-step at N = 2400, measured in the same run as the accuracy study.

Two-body runs are dominated by start-up and per-call overhead, so their wall time says little
about what a step costs in a real drum. The study's cost model is therefore
``cost_model_s = force_evaluations × c``, where ``force_evaluations`` counts particle force
evaluations (steps × particles; every method here evaluates the forces once per step) and ``c``
(s per particle-step) is measured for each method on a dense bed of N = 2400 grains: the
``poeschel1995-spheres`` scene (the benchmark scene of :mod:`drumgen.bench.lammps_throughput`,
drum turning) with a bed that needs no settling — monodisperse grains of R̄ on a hexagonal
lattice with a 1e-4 R̄ overlap (six contacts per grain, a little denser in contacts than a
settled bed), the lowest 2400 sites inside the drum. The reference's integrators run it through
the scene path (``build_system``/``build_integrator``) with dt = 2e-7 s (stable for all of them);
LAMMPS runs the generated deck on one rank and ``c`` comes from its own loop time.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.bench.accuracy_cases import integrator_of
from drumgen.bench.accuracy_drum import with_method
from drumgen.bench.lammps_throughput import bench_scene
from drumgen.engines import lammps
from drumgen.engines.reference import build_integrator, build_system
from drumgen.model.packing import Packing, box_for
from drumgen.scene import derived
from reference_impl.simulation import Simulation

#: Grains of the cost bed (the paper's N).
N_COST = 2400
#: Time step of the cost runs (s): below every method's dt_crit on the bed.
DT_COST = 2e-7
#: Relative overlap of lattice neighbours (of R̄).
OVERLAP = 1e-4


def cost_scene(steps: int) -> Any:
    """The N = 2400 benchmark scene run for ``steps`` steps (no dumps in between)."""
    scene = bench_scene(N_COST, steps)
    return scene.model_copy(update={"run": scene.run.model_copy(update={
        "dt": DT_COST, "checkpoint_every": steps + 1})})


def dense_bed(scene: Any) -> Any:
    """The lattice bed of the module docstring as a :class:`drumgen.model.packing.Packing`."""
    r = scene.grains.mean_radius()
    pitch = 2.0 * r * (1.0 - 0.5 * OVERLAP)
    big = scene.drum.radius - r
    rows = int(2 * big / (pitch * math.sqrt(3) / 2)) + 2
    cols = int(2 * big / pitch) + 2
    jj, ii = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    ys = -big + jj * pitch * math.sqrt(3) / 2
    xs = -big + (ii + 0.5 * (jj % 2)) * pitch
    xs, ys = xs.ravel(), ys.ravel()
    inside = np.hypot(xs, ys) <= big
    xs, ys = xs[inside], ys[inside]
    order = np.lexsort((xs, ys))[:N_COST]
    xs, ys = xs[order], ys[order]
    n = xs.size
    zero = np.zeros(n)
    return Packing(id=np.arange(1, n + 1), type=np.ones(n, np.int64), mol=np.zeros(n, np.int64),
                   radius=np.full(n, r), mass=np.full(n, derived.mass(scene, r)), x=xs, y=ys,
                   vx=zero, vy=zero.copy(), omegaz=zero.copy(), fixed=np.zeros(n, bool),
                   wall_types=[], box=box_for(scene))


def reference_costs(methods: tuple[str, ...], *, steps: int = 40, warmup: int = 5,
                    repeats: int = 3) -> dict[str, float]:
    """Seconds per particle-step of the reference with each of ``methods`` on the cost bed:
    the fastest of ``repeats`` blocks of ``steps`` steps, the methods taking turns block by
    block (so that a busy moment of a shared machine does not favour one of them)."""
    sims = {}
    for m in methods:
        scene = with_method(cost_scene(steps), m)
        bed = dense_bed(scene)
        system = build_system(scene, bed, track_energy=False)
        sims[m] = (Simulation(system, build_integrator(scene, DT_COST)), bed.n)
        sims[m][0].run(warmup)
    best = dict.fromkeys(methods, math.inf)
    for _ in range(repeats):
        for m, (sim, n) in sims.items():
            t0 = time.perf_counter()
            sim.run(steps)
            best[m] = min(best[m], (time.perf_counter() - t0) / (steps * n))
    return best


def lammps_cost(work: Path, *, steps: int = 2000, repeats: int = 2) -> float:
    """Seconds per particle-step of LAMMPS (one rank) on the cost bed, from its loop time (the
    fastest of ``repeats`` runs)."""
    scene = cost_scene(steps)
    bed = dense_bed(scene)
    best = math.inf
    for k in range(repeats):
        with contextlib.redirect_stderr(io.StringIO()):
            manifest = lammps.run(scene, work / f"run-{k}", packing=bed, progress=False)
        if not manifest.get("completed"):
            raise RuntimeError(f"LAMMPS cost run incomplete: {manifest.get('failure')}")
        best = min(best, float(manifest["loop_s"]) / (steps * bed.n))
    return best


def measure_costs(methods: tuple[str, ...], work: Path, *, steps: int = 40,
                  lammps_steps: int = 2000) -> dict[str, float]:
    """c (s per particle-step) for every method: the reference's integrators by
    :func:`reference_costs`, LAMMPS from its loop time (``work``: a scratch folder)."""
    ref = tuple(m for m in methods if m != "lammps-verlet")
    by_integrator = reference_costs(tuple(dict.fromkeys(integrator_of(m) for m in ref)),
                                    steps=steps) if ref else {}
    out = {m: by_integrator[integrator_of(m)] for m in ref}
    if "lammps-verlet" in methods:
        out["lammps-verlet"] = lammps_cost(work / "lammps-cost", steps=lammps_steps)
    return {m: out[m] for m in methods}
