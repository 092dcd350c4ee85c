"""Progress and remaining cost of the full-size sweeps carried in validation/paper/full/.

    python validation/paper/full_progress.py [FULL_DIR]      # default validation/paper/full

For each carried sweep folder ``FULL_DIR/<model>/`` (a ``sweep.json`` plan and the points'
manifests): ``drumgen sweep status`` (:func:`drumgen.sweep_status.status`): per point the steps
run of those planned and their wall seconds summed over every session; per model the measured
rate (particle-steps per second per point; one rank per point, so per core, on whatever
machines the sessions had) and the time left at JOBS points at a time (each point left on
the slot that frees first, :func:`drumgen.sweep_status.finish_time`). Writes
``FULL_DIR/progress.json`` (the numbers REPORT.md §5 quotes) and prints the tables; and, for
each model whose manifests record their runs, ``FULL_DIR/<model>/runs.csv``: every such run
(``drumgen sweep status --runs``, :func:`drumgen.sweep_status.run_log`), the steps, wall
time and rate of each session's start or resume, the table behind §5's rates.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from drumgen.sweep.status import format_status, run_log, status

HERE = Path(__file__).resolve().parent
#: run_full.sh's default: points run two at a time, one rank each (the machine's 2 cores)
JOBS = 2
#: the columns of runs.csv (drumgen.sweep_status.run_log's keys, in its order)
RUN_COLUMNS = ["ended", "point", "from_step", "to_step", "wall_s", "steps_per_s",
               "particle_steps_per_s"]


def main(argv: list[str]) -> int:
    full = Path(argv[1]) if len(argv) > 1 else HERE / "full"
    out = {"jobs": JOBS, "models": {}}
    for plan in sorted(full.glob("*/sweep.json")):
        st = status(plan.parent, jobs=JOBS)
        print(format_status(st))
        del st["sweep"]  # the folder's path on this machine
        out["models"][plan.parent.name] = st
        rows = run_log(plan.parent)
        if rows:  # none: the sweep's manifests predate the runs' record (the spheres')
            tmp = plan.parent / "runs.csv.tmp"
            pd.DataFrame(rows, columns=RUN_COLUMNS).to_csv(tmp, index=False,
                                                          float_format="%.6g")
            tmp.replace(plan.parent / "runs.csv")
    tmp = full / "progress.json.tmp"
    tmp.write_text(json.dumps(out, indent=2) + "\n")
    tmp.replace(full / "progress.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
