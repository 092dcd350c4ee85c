"""Throughput of the generated LAMMPS deck: particle-steps per second of a settled, rotating bed
of ``n`` grains on 1 and 2 MPI ranks (the target: 2 ranks ≥ 1.8 × 1 rank; measured 1.89× with
``fix balance`` on a 2-core machine, docs/engines.md).

The scene is the ``poeschel1995-spheres`` preset (2400 grains, 160 R̄ drum) with the drum radius
scaled by √(n/2400) to keep its filling; its settled state is the shared, cached start state
(:func:`drumgen.settle.start_state`: settling 2400 grains takes a few minutes once). Each rank
count runs the same deck for ``steps`` steps with no dumps in between; the rate is from LAMMPS's
own loop time (``Loop time of ...``), i.e. without start-up and file reading.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Any

from drumgen.engines import lammps
from drumgen.engines.settle import start_state
from drumgen.scene import Scene, scene_from_dict
from drumgen.scene.presets import preset_text

#: Steps per measurement: ~10 s on one core at 6e6 particle-steps/s for 2400 grains.
DEFAULT_STEPS = 25_000


def bench_scene(n: int = 2400, steps: int = DEFAULT_STEPS) -> Scene:
    """The benchmark scene: the spheres preset with ``n`` grains, run for ``steps`` steps."""
    data = copy.deepcopy(tomllib.loads(preset_text("poeschel1995-spheres")))
    data["name"] = f"bench-lammps-{n}"
    data["grains"]["count"] = n
    data["drum"]["radius"] = data["drum"]["radius"] * math.sqrt(n / 2400.0)
    data["run"].pop("duration", None)
    data["run"]["steps"] = steps
    data["outputs"] = {"dump_every": steps, "observables": []}
    return scene_from_dict(data, label="<bench>")


def run(out_dir: Path, n: int = 2400, ranks: tuple[int, ...] = (1, 2), *,
        steps: int = DEFAULT_STEPS, repeats: int = 2, full: bool = False) -> dict[str, Any]:
    """Measure the deck's throughput on each rank count, ``repeats`` times interleaved (the best
    of them counts: other processes on a shared machine only ever slow a run down); writes
    ``out_dir/lammps_throughput.json`` and returns ``{"n", "steps", "results": [{"ranks",
    "particle_steps_per_s", "all_particle_steps_per_s", "cpu_use_percent"}],
    "speedup_2_over_1", "target", "passed"}`` (``passed``: speedup ≥ 1.8 when both 1 and 2 ranks
    were measured). ``full`` runs 4× longer."""
    import shutil


    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    steps = steps * (4 if full else 1)
    scene = bench_scene(n, steps)
    packing = start_state(scene)
    rates: dict[int, list[float]] = {r: [] for r in ranks}
    cpu: dict[int, list[float]] = {r: [] for r in ranks}
    for _ in range(repeats):
        for r in ranks:
            run_dir = out_dir / f"ranks-{r}"
            if run_dir.exists():
                shutil.rmtree(run_dir)
            manifest = lammps.run(scene, run_dir, ranks=r, progress=False, packing=packing)
            loop = float(manifest["loop_s"])
            rates[r].append(int(manifest["particles"]) * steps / loop if loop > 0 else 0.0)
            cpu[r].append(_cpu_use(run_dir / "log.lammps"))
    results = [{"ranks": r, "atoms": packing.n, "particle_steps_per_s": max(rates[r]),
                "all_particle_steps_per_s": rates[r], "cpu_use_percent": cpu[r]}
               for r in ranks]
    by = {row["ranks"]: row["particle_steps_per_s"] for row in results}
    speedup = by[2] / by[1] if 1 in by and 2 in by and by[1] > 0 else None
    out = {"engine": "lammps", "engine_version": lammps.version(), "n": n, "steps": steps,
           "repeats": repeats, "results": results, "speedup_2_over_1": speedup, "target": 1.8,
           "passed": None if speedup is None else bool(speedup >= 1.8)}
    (out_dir / "lammps_throughput.json").write_text(json.dumps(out, indent=2) + "\n")
    return out


def _cpu_use(log: Path) -> float:
    """LAMMPS's "NN% CPU use" of the last run in ``log`` (below 100 % per rank: the rank waited
    for the CPU, i.e. other processes shared the machine)."""
    import re

    found = re.findall(r"^([0-9.]+)% CPU use", log.read_text(), flags=re.M)
    return float(found[-1]) if found else float("nan")
