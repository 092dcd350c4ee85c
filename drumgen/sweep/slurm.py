"""``drumgen sweep SCENE ... --job slurm``: a Slurm array job for the points of a sweep.

The script (``DIR/sweep_array.slurm``, from ``templates/slurm/sweep_array.sh.j2``) has one array
task per point; task k runs ``python -m drumgen.sweep.point . --index k`` in the sweep folder,
which skips a complete point, continues an interrupted one and observes it when done (so
resubmitting continues a sweep); run with the argument ``collect`` (as a dependent job) it runs
``drumgen sweep collect``. Every value reaching the script passes the ``num`` or ``word``
filter of :mod:`drumgen.templating` (no path or free text: the script works relative to the
folder it is submitted from).

Time limit per task: the largest point's particles × steps over
:data:`RATE_PER_RANK` × ranks, times :data:`SAFETY`, at least 10 minutes.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

from drumgen.core.atomic import write_text
from drumgen.sweep.plan import Plan
from drumgen.templating import render

TEMPLATE = "slurm/sweep_array.sh.j2"
SCRIPT = "sweep_array.slurm"

#: Particle-steps per second per rank assumed for the time limit. LAMMPS: its own job rate
#: (drumgen.engines.lammps.JOB_RATE_PER_RANK, a third of the 6.4e6 measured on one core);
#: LIGGGHTS: a third of the 8.9e6 measured serially (docs/engines.md); reference (numpy,
#: serial): an assumed 2e5, a lower bound of what the tests here see.
RATE_PER_RANK = {"lammps": 2.0e6, "liggghts": 3.0e6, "reference": 2.0e5}
#: Extra factor on the estimate (observe after the run, slower nodes).
SAFETY = 1.5


def time_limit_minutes(plan: Plan) -> int:
    """The array tasks' ``--time`` in minutes (module docstring)."""
    rate = RATE_PER_RANK.get(plan.engine, min(RATE_PER_RANK.values())) * plan.ranks
    worst = max(int(p["particles"]) * int(p["steps"]) for p in plan.points)
    return max(10, math.ceil(SAFETY * worst / rate / 60.0))


def render_array_job(plan: Plan, *, templates: Path | None = None) -> str:
    """The array job script's text for ``plan``."""
    sha = hashlib.sha256((plan.dir / "sweep.json").read_bytes()).hexdigest()
    ctx = {
        "scene_name": plan.data["scene_name"], "n_points": len(plan.points),
        "last_index": len(plan.points) - 1, "engine": plan.engine, "ranks": plan.ranks,
        "plan_sha": sha, "script_name": SCRIPT,
        "job_name": f"drumgen-sweep-{plan.data['scene_name']}"[:64],
        "time_minutes": time_limit_minutes(plan),
        "point_names": [p["name"] for p in plan.points],
    }
    return render(TEMPLATE, ctx, templates)


def write_array_job(plan: Plan, *, templates: Path | None = None) -> Path:
    """Write ``DIR/sweep_array.slurm`` (executable) and return its path."""
    path = plan.dir / SCRIPT
    write_text(path, render_array_job(plan, templates=templates))
    path.chmod(0o755)
    return path
