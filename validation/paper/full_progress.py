"""Progress and remaining cost of the full-size sweeps carried in validation/paper/full/.

    python validation/paper/full_progress.py [FULL_DIR]      # default validation/paper/full

For each carried sweep folder ``FULL_DIR/<model>/`` (a ``sweep.json`` plan and the collected
``sweep.csv``): per point the planned steps (``sweep.json``), the steps run so far and their
wall seconds summed over every session (``sweep.csv``, from the points' manifests); per model
the measured rate in particle-steps per second per point (Σ particle-steps run / Σ wall
seconds: each point runs on one rank, so this is per core, on whatever machines the sessions
had) and the remaining particle-steps divided by it, on one core and on ``--jobs`` points at a
time. Writes ``FULL_DIR/progress.json`` (the numbers REPORT.md §5 quotes) and prints a table.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
#: run_full.sh's default: points run two at a time, one rank each (the machine's 2 cores)
JOBS = 2


def model_progress(sweep_dir: Path, jobs: int = JOBS) -> dict:
    """Planned and done steps per point of one carried sweep, and the remaining cost."""
    plan = json.loads((sweep_dir / "sweep.json").read_text())
    table = pd.read_csv(sweep_dir / "sweep.csv").set_index("point")
    points = []
    for p in plan["points"]:
        row = table.loc[p["name"]] if p["name"] in table.index else None
        done = int(row["steps"]) if row is not None and pd.notna(row["steps"]) else 0
        wall = float(row["wall_s"]) if row is not None and pd.notna(row["wall_s"]) else 0.0
        status = str(row["status"]) if row is not None else "pending"
        points.append({"point": p["name"], "froude": p["froude"], "status": status,
                       "particles": int(p["particles"]), "planned_steps": int(p["steps"]),
                       "done_steps": done, "wall_s": wall,
                       "fraction_done": done / int(p["steps"])})
    done_ps = sum(q["particles"] * q["done_steps"] for q in points)
    wall = sum(q["wall_s"] for q in points)
    left_ps = sum(q["particles"] * max(q["planned_steps"] - q["done_steps"], 0) for q in points)
    rate = done_ps / wall if wall > 0 else None
    return {
        "points": points,
        "complete": sum(q["status"] == "ok" for q in points),
        "planned_particle_steps": sum(q["particles"] * q["planned_steps"] for q in points),
        "done_particle_steps": done_ps,
        "wall_s": wall,
        "rate_particle_steps_per_s_per_core": rate,
        "remaining_particle_steps": left_ps,
        "remaining_core_hours": left_ps / rate / 3600 if rate else None,
        "jobs": jobs,
        "remaining_hours_at_jobs": left_ps / rate / 3600 / jobs if rate else None,
    }


def main(argv: list[str]) -> int:
    full = Path(argv[1]) if len(argv) > 1 else HERE / "full"
    out = {"models": {}}
    for plan in sorted(full.glob("*/sweep.json")):
        if not (plan.parent / "sweep.csv").is_file():
            continue
        m = model_progress(plan.parent)
        out["models"][plan.parent.name] = m
        rate = m["rate_particle_steps_per_s_per_core"]
        print(f"{plan.parent.name}: {m['complete']} of {len(m['points'])} points complete, "
              f"{m['done_particle_steps']:.3g} of {m['planned_particle_steps']:.3g} "
              f"particle-steps in {m['wall_s'] / 3600:.2f} h of point wall time")
        for q in m["points"]:
            print(f"  {q['point']}: {q['status']}, {q['done_steps']} of {q['planned_steps']} "
                  f"steps ({100 * q['fraction_done']:.0f} %)")
        if rate:
            print(f"  rate {rate:.3g} particle-steps/s per core; remaining "
                  f"{m['remaining_core_hours']:.1f} core-hours = "
                  f"{m['remaining_hours_at_jobs']:.1f} h at {m['jobs']} points at a time")
    tmp = full / "progress.json.tmp"
    tmp.write_text(json.dumps(out, indent=2) + "\n")
    tmp.replace(full / "progress.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
