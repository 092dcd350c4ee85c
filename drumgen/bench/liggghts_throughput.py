"""Throughput of the generated LIGGGHTS deck: particle-steps per second of wall time at n grains
(default 2400, the paper's spheres) on 1 and 2 MPI ranks.

The scene is the ``poeschel1995-spheres`` preset with ``n`` grains (the drum radius scaled to
keep the paper's filling) and a short settling phase, so the measured run is a rotating settled
bed, started from the shared settled state (:func:`drumgen.engines.settle.start_state`; the LAMMPS
settler, cached). Each measurement runs ``steps`` steps with one dump frame and sparse thermo;
the rate is n × steps / LIGGGHTS's own loop time (setup and start-up excluded), and also given
per wall time of the whole process. ``run`` returns the rows and writes them to
``liggghts_throughput.json`` and ``.csv`` in ``out_dir``.
"""

from __future__ import annotations

import csv
import math
import shutil
import tomllib
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_json
from drumgen.engines import liggghts
from drumgen.engines.settle import start_state
from drumgen.scene import scene_from_dict
from drumgen.scene.presets import preset_text

#: Settling before the measurement (s): the bed falls a few centimetres and comes to rest.
SETTLE_S = 0.3


def bench_scene(n: int = 2400, steps: int = 20000, wall_style: str = "primitive"):  # type: ignore[no-untyped-def]
    """The benchmark scene: the paper's spheres preset with ``n`` grains."""
    data = tomllib.loads(preset_text("poeschel1995-spheres"))
    data["name"] = f"bench-liggghts-{n}"
    data["grains"]["count"] = n
    data["drum"]["radius"] = data["drum"]["radius"] * math.sqrt(n / 2400.0)
    data["settle"] = {"duration": SETTLE_S, "ke_per_grain": 1e-9}
    data["run"].pop("duration", None)
    data["run"]["steps"] = steps
    data["outputs"] = {"dump_every": steps, "observables": [], "thermo_every": max(1, steps // 4)}
    data.setdefault("engines", {}).setdefault("liggghts", {})["wall_style"] = wall_style
    return scene_from_dict(data)


def run(out_dir: Path, n: int = 2400, ranks: tuple[int, ...] = (1, 2), *, steps: int = 20000,
        wall_styles: tuple[str, ...] = ("primitive",), full: bool = False) -> dict[str, Any]:
    """Measure particle-steps/s of the LIGGGHTS deck at ``n`` grains on each of ``ranks``
    (and each wall style). ``full`` runs 5× more steps."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    steps = steps * (5 if full else 1)
    rows: list[dict[str, Any]] = []
    for style in wall_styles:
        scene = bench_scene(n, steps, style)
        packing = start_state(scene)
        for r in ranks:
            target = out_dir / f"liggghts-{style}-{r}rank"
            if target.exists():
                shutil.rmtree(target)
            manifest = liggghts.run(scene, target, ranks=r, progress=False, packing=packing)
            loop = float(manifest.get("loop_s") or 0.0)
            atoms = int(manifest["particles"])
            rows.append({
                "engine": "liggghts", "wall_style": style, "ranks": r, "grains": n,
                "particles": atoms, "steps": int(manifest["steps"]),
                "loop_s": loop, "wall_s": float(manifest["wall_s"]),
                "particle_steps_per_s": atoms * int(manifest["steps"]) / loop if loop else 0.0,
                "particle_steps_per_s_wall": float(manifest["particle_steps_per_s"]),
                "completed": bool(manifest["completed"]),
            })
    result: dict[str, Any] = {"engine": "liggghts", "grains": n, "steps": steps, "rows": rows,
                              "passed": all(row["completed"] for row in rows)}
    for style in wall_styles:
        by_rank = {row["ranks"]: row for row in rows if row["wall_style"] == style}
        if 1 in by_rank and 2 in by_rank and by_rank[1]["particle_steps_per_s"]:
            result[f"speedup_2_over_1_{style}"] = (
                by_rank[2]["particle_steps_per_s"] / by_rank[1]["particle_steps_per_s"])
    write_json(out_dir / "liggghts_throughput.json", result)
    with open(out_dir / "liggghts_throughput.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["engine"])
        writer.writeheader()
        writer.writerows(rows)
    return result
