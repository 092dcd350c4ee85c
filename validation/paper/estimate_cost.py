"""Wall-time estimate of the full-size sweeps from the pilot's measured throughput.

    python validation/paper/estimate_cost.py [PILOT_DIR]     # default validation/paper/pilot

For each model: the full sweep's points (Froude numbers and turns of ``study.toml``'s
``full/<model>`` sweep, their one source), the particles of the full
scene (the generated packing, drum-wall spheres included), its time step, hence steps and
particle-steps per point; divided by (a) the pilot's measured particle-steps per second
(sum of particle-steps over sum of wall seconds, as run: see the pilot's manifests for the
ranks) and (b) that rate times the 2-rank speed-up measured for 2400 discs with the pinned
LAMMPS build (1.21e7 with 2 ranks against 6.4e6 with one; docs/engines.md). Writes
``PILOT_DIR/full_cost_estimate.json`` and prints a table.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
#: 2400 discs, settled: 6.4e6 particle-steps/s on one rank, 1.21e7 with mpirun -np 2 and
#: fix balance (the pinned LAMMPS build).
TWO_RANK_SPEEDUP = 1.21e7 / 6.4e6


def full_plan(model: str = "spheres") -> tuple[list[float], list[float]]:
    """The full sweep's Froude numbers and turns, from study.toml (their one source)."""
    sys.path.insert(0, str(HERE))
    import study

    sweep = study.load()[f"full/{model}"]
    return list(sweep.froude), list(sweep.turns)


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(HERE))
    from make_scenes import scene_dicts

    from drumgen.model.packing import make_packing
    from drumgen.scene import scene_from_dict

    pilot = Path(argv[1]) if len(argv) > 1 else HERE / "pilot"
    scenes = scene_dicts()
    out: dict = {"models": {}}
    for model in ("spheres", "clumps"):
        table_path = pilot / model / "sweep.csv"
        if not table_path.is_file():
            continue
        froude, revs = full_plan(model)
        out["froude"], out["revolutions"] = froude, revs
        t = pd.read_csv(table_path)
        measured = float((t["particles"] * t["steps"]).sum() / t["wall_s"].sum())
        scene = scene_from_dict(scenes[model])
        n = make_packing(scene).n
        rows = []
        for fr, rv in zip(froude, revs, strict=True):
            omega = math.sqrt(fr * scene.gravity / scene.drum.radius)
            duration = rv * 2 * math.pi / omega
            steps = round(duration / scene.run.dt)
            rows.append({"froude": fr, "revolutions": rv, "period_s": 2 * math.pi / omega,
                         "duration_s": duration, "steps": steps, "particle_steps": n * steps,
                         "hours_at_pilot_rate": n * steps / measured / 3600,
                         "hours_at_2rank_rate": n * steps / (measured * TWO_RANK_SPEEDUP) / 3600})
        out["models"][model] = {
            "particles": n, "dt_s": scene.run.dt, "pilot_rate_particle_steps_per_s": measured,
            "pilot_ranks": sorted({int(json.loads(p.read_text()).get("ranks", 1))
                                   for p in (pilot / model / "points").glob("*/manifest.json")}),
            "points": rows,
            "total_hours_at_pilot_rate": sum(r["hours_at_pilot_rate"] for r in rows),
            "two_rank_speedup": TWO_RANK_SPEEDUP,
            "total_hours_at_2rank_rate": sum(r["hours_at_2rank_rate"] for r in rows),
        }
        print(f"{model}: {n} particles, pilot rate {measured:.3g} particle-steps/s")
        for r in rows:
            print(f"  Fr {r['froude']:g}: {r['revolutions']:g} turns = {r['duration_s']:.1f} s, "
                  f"{r['steps']:.3g} steps: {r['hours_at_pilot_rate']:.2f} h at the pilot rate, "
                  f"{r['hours_at_2rank_rate']:.2f} h on 2 ranks")
        m = out["models"][model]
        print(f"  total {m['total_hours_at_pilot_rate']:.1f} h (pilot rate), "
              f"{m['total_hours_at_2rank_rate']:.1f} h (2 ranks)")
    (pilot / "full_cost_estimate.json").write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
