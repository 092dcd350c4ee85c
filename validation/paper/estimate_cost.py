"""Wall-time estimate of the full-size sweeps from the pilot's measured throughput.

    python validation/paper/estimate_cost.py [PILOT_DIR]     # default validation/paper/pilot

For each model: the full sweep's points (Froude numbers and revolutions of run_sweeps.sh's
``full`` mode, parsed from window.sh so there is one source), the particles of the full
scene (the generated packing, drum-wall spheres included), its time step, hence steps and
particle-steps per point; divided by (a) the pilot's measured particle-steps per second
(sum of particle-steps over sum of wall seconds, as run: see the pilot's manifests for the
ranks) and (b) that rate times the 2-rank speed-up ENGINES.md measured for 2400 discs
(1.21e7 with 2 ranks against 6.4e6 with one). Writes
``PILOT_DIR/full_cost_estimate.json`` and prints a table.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
#: ENGINES.md: 2400 discs, settled: 6.4e6 particle-steps/s on one rank, 1.21e7 with
#: mpirun -np 2 and fix balance.
TWO_RANK_SPEEDUP = 1.21e7 / 6.4e6


def full_plan() -> tuple[list[float], list[float]]:
    """The full mode's Froude numbers and revolutions, read from window.sh (their one source:
    the bash arrays ``FROUDE=(...)`` and, in ``window()``, ``full)  revs=(...)``)."""
    text = (HERE / "window.sh").read_text()
    froude = re.search(r"^FROUDE=\(([^)]*)\)", text, re.M)
    revs = re.search(r"^\s*full\)\s*revs=\(([^)]*)\)", text, re.M)
    if froude is None or revs is None:
        raise SystemExit("window.sh: FROUDE=(...) or full) revs=(...) not found")
    froude_values = [float(x) for x in froude.group(1).split()]
    rev_values = [float(x) for x in revs.group(1).split()]
    if len(froude_values) != len(rev_values):
        raise SystemExit(f"window.sh: {len(froude_values)} Froude numbers but "
                         f"{len(rev_values)} revolutions in full mode")
    return froude_values, rev_values


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(HERE))
    from make_scenes import scene_dicts

    from drumgen.model.packing import make_packing
    from drumgen.scene import scene_from_dict

    pilot = Path(argv[1]) if len(argv) > 1 else HERE / "pilot"
    froude, revs = full_plan()
    scenes = scene_dicts()
    out = {"froude": froude, "revolutions": revs, "models": {}}
    for model in ("spheres", "clumps"):
        table_path = pilot / model / "sweep.csv"
        if not table_path.is_file():
            continue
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
