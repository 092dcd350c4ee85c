"""``drumgen sweep status DIR``: where a sweep stands and what is left of it.

Per point: its state (``done``, ``running``: another process holds its lock, ``partial``:
interrupted or failed, ``new``), steps run of those planned, and the wall seconds its runs
took (summed over resumes, from its manifest). For the sweep: the measured rate, in
particle-steps per second per point (Σ particles × steps run / Σ wall seconds over the points
that ran; each point runs on the plan's ranks), and the time left for ``--jobs`` points at a
time (default: as many as are running now, at least 1), at that rate and at the rate of each
point's latest run (its manifest's last ``runs`` entry: the machine's load now rather than
averaged over every start and resume; None when no manifest lists its runs). Running points
count the steps of their progress file (``logs/NAME.progress``), their wall seconds only once
they stop. A partial point that stopped on a failure, not an interruption (its manifest's
``failure``, e.g. the watch's), is listed with it under the table (``stopped`` in the JSON):
resuming it starts again from its last restart file. ``--runs`` lists every recorded run instead
(:func:`run_log`: the steps and rate of each start or resume). Reads only: safe beside a running
sweep.

The time left is the finish time of the points left when each point's remaining
particle-steps run at the measured rate and the points take ``jobs`` slots in the order a run
takes them (the running ones first, then :func:`drumgen.sweep.plan.run_order`), each the slot
that frees first: so one long point left alone is not divided among idle slots (the
particle-steps left divided by the rate and ``jobs`` is only a lower bound). It assumes the
points left run as fast as those run so far; the rate of a point depends on its Ω (the bed's
state) and on what else the machine runs.
"""

from __future__ import annotations

import heapq
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from drumgen.sweep import plan as sweep_plan

RUNNING = "running"
#: how the engines' manifests begin the ``failure`` of a run stopped by Ctrl-C / SIGTERM
INTERRUPTED = "interrupted"


def _held(plan: sweep_plan.Plan, p: dict[str, Any]) -> bool:
    """True while a process holds the point's lock (:func:`drumgen.sweep.point.point_lock`)."""
    import fcntl

    path = plan.lock_path(p)
    if not path.is_file():
        return False
    with open(path, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def _manifest(plan: sweep_plan.Plan, p: dict[str, Any]) -> dict[str, Any]:
    try:
        return json.loads((plan.point_dir(p) / "manifest.json").read_text())
    except (OSError, ValueError):
        return {}


def _progress_step(plan: sweep_plan.Plan, p: dict[str, Any]) -> int:
    try:
        return int(plan.progress_path(p).read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 0


def _parse_run(entry: Any) -> tuple[int, int, float] | None:
    """(from step, to step, wall time in s) of one manifest ``runs`` entry; None if malformed."""
    try:
        return int(entry["from_step"]), int(entry["to_step"]), float(entry["wall_s"])
    except (KeyError, TypeError, ValueError):
        return None


def _latest_run(manifest: dict[str, Any]) -> tuple[int, float] | None:
    """(steps, wall time in s) of the manifest's last ``runs`` entry if it ran steps in
    measured time, else None."""
    runs = manifest.get("runs") or []
    run = _parse_run(runs[-1]) if runs else None
    if run is None:
        return None
    steps, wall = run[1] - run[0], run[2]
    return (steps, wall) if wall > 0 and steps > 0 else None


def finish_time(durations: Sequence[float], jobs: int) -> float:
    """When the last of ``durations`` (s, in the order they start) ends, on ``jobs`` slots that
    each take the next one as they free (list scheduling); 0 for none."""
    slots = [0.0] * max(jobs, 1)
    for d in durations:
        heapq.heapreplace(slots, slots[0] + d)
    return max(slots)


def status(sweep_dir: str | Path, jobs: int | None = None) -> dict[str, Any]:
    """The state of every point of the sweep in ``sweep_dir`` and the remaining cost, for
    ``jobs`` points at a time (None: as many as are running, at least 1)."""
    plan = sweep_plan.load(sweep_dir)
    points = []
    recorded = 0  # particle-steps of the recorded runs (manifests), for the rate
    latest_steps, latest_wall = 0, 0.0  # the same over each point's latest run
    for p in plan.points:
        state = sweep_plan.point_state(plan, p)
        manifest = _manifest(plan, p)
        planned = int(p["steps"])
        run = min(int(manifest.get("steps") or 0), planned)
        wall = float(manifest.get("wall_s") or 0.0)
        if wall > 0:
            recorded += int(p["particles"]) * run
        last = _latest_run(manifest)
        if last is not None:
            latest_steps += int(p["particles"]) * last[0]
            latest_wall += last[1]
        steps = planned if state == sweep_plan.DONE else run
        if state != sweep_plan.DONE and _held(plan, p):
            state = RUNNING
            steps = max(steps, _progress_step(plan, p))
        failure = manifest.get("failure")
        stopped = (str(failure) if state == sweep_plan.PARTIAL and failure
                   and not str(failure).startswith(INTERRUPTED) else None)
        points.append({"point": p["name"], "state": state, "particles": int(p["particles"]),
                       "planned_steps": planned, "steps": min(steps, planned),
                       "wall_s": wall, "stopped": stopped})
    wall_total = sum(q["wall_s"] for q in points)
    rate = recorded / wall_total if wall_total > 0 else None
    left = sum(q["particles"] * (q["planned_steps"] - q["steps"]) for q in points)
    by_name = {q["point"]: q for q in points}
    order = [q for q in points if q["state"] == RUNNING] + [
        by_name[p["name"]] for p in sweep_plan.run_order(plan)
        if by_name[p["name"]]["state"] != RUNNING]
    if jobs is None:
        jobs = max(1, sum(q["state"] == RUNNING for q in points))
    rate_latest = latest_steps / latest_wall if latest_wall > 0 else None

    def hours_left(r: float | None) -> float | None:
        if not r:
            return None
        return finish_time([q["particles"] * (q["planned_steps"] - q["steps"]) / r
                            for q in order], jobs) / 3600

    return {
        "sweep": str(plan.dir), "engine": plan.engine, "ranks": plan.ranks, "points": points,
        "counts": {s: sum(q["state"] == s for q in points)
                   for s in (sweep_plan.DONE, RUNNING, sweep_plan.PARTIAL, sweep_plan.NEW)},
        "planned_particle_steps": sum(q["particles"] * q["planned_steps"] for q in points),
        "particle_steps_run": sum(q["particles"] * q["steps"] for q in points),
        "wall_s": wall_total,
        "rate_particle_steps_per_s_per_point": rate,
        "remaining_particle_steps": left,
        "jobs": jobs,
        "remaining_hours": hours_left(rate),
        "rate_latest_particle_steps_per_s_per_point": rate_latest,
        "remaining_hours_latest": hours_left(rate_latest),
        "stopped": {q["point"]: q["stopped"] for q in points if q["stopped"]},
    }


def run_log(sweep_dir: str | Path) -> list[dict[str, Any]]:
    """Every run the points' manifests record (their ``runs``: one entry per start or resume),
    ordered by when each ended, then by point: ``point``, ``from_step``, ``to_step``,
    ``wall_s`` (s, start-up and restart included), ``steps_per_s`` and
    ``particle_steps_per_s`` (None where no wall time was measured) and ``ended`` (ISO 8601).
    The log of the rate each start or resume ran at; runs a manifest does not list (written
    before runs were recorded) are not in it."""
    plan = sweep_plan.load(sweep_dir)
    rows = []
    for p in plan.points:
        for r in _manifest(plan, p).get("runs") or []:
            if (run := _parse_run(r)) is None:
                continue
            start, stop, wall = run
            rate = (stop - start) / wall if wall > 0 else None
            rows.append({"point": p["name"], "from_step": start, "to_step": stop,
                         "wall_s": wall, "steps_per_s": rate,
                         "particle_steps_per_s": (None if rate is None
                                                  else rate * int(p["particles"])),
                         "ended": str(r.get("ended") or "")})
    return sorted(rows, key=lambda q: (q["ended"], q["point"]))


def format_run_log(rows: Sequence[dict[str, Any]]) -> str:
    """The run log as a table (one line per run)."""
    if not rows:
        return "no point's manifest records its runs yet"
    width = max(len(q["point"]) for q in rows)
    lines = [f"{'ended':<25}  {'point':<{width}}  {'from step':>12} {'to step':>12} "
             f"{'wall (s)':>9} {'steps/s':>8}"]
    for q in rows:
        rate = "-" if q["steps_per_s"] is None else f"{q['steps_per_s']:.0f}"
        lines.append(f"{q['ended']:<25}  {q['point']:<{width}}  {q['from_step']:>12} "
                     f"{q['to_step']:>12} {q['wall_s']:>9.0f} {rate:>8}")
    return "\n".join(lines)


def format_status(st: dict[str, Any]) -> str:
    """The status as a table and a two-line summary."""
    width = max(len(q["point"]) for q in st["points"])
    lines = [f"{'point':<{width}}  {'state':<8} {'steps':>12} {'of':>12} {'done':>6} "
             f"{'wall (h)':>9}"]
    for q in st["points"]:
        lines.append(f"{q['point']:<{width}}  {q['state']:<8} {q['steps']:>12} "
                     f"{q['planned_steps']:>12} {100 * q['steps'] / q['planned_steps']:>5.1f}% "
                     f"{q['wall_s'] / 3600:>9.2f}")
    c = st["counts"]
    lines.append(f"{st['sweep']}: {c['done']} of {len(st['points'])} points done, "
                 f"{c['running']} running, {c['partial']} interrupted, {c['new']} not started; "
                 f"{100 * st['particle_steps_run'] / st['planned_particle_steps']:.1f} % of "
                 f"{st['planned_particle_steps']:.3g} particle-steps")
    for name, failure in st["stopped"].items():
        lines.append(f"  {name} stopped on a failure, not an interruption: {failure}")
    rate = st["rate_particle_steps_per_s_per_point"]
    if rate:
        lines.append(f"measured {rate:.3g} particle-steps/s per point ({st['ranks']} rank(s) "
                     f"each): about {st['remaining_hours']:.1f} h left at {st['jobs']} "
                     f"point(s) at a time")
        latest = st["rate_latest_particle_steps_per_s_per_point"]
        if latest:
            lines.append(f"each point's latest run: {latest:.3g} particle-steps/s per point, "
                         f"about {st['remaining_hours_latest']:.1f} h left at that rate")
    else:
        lines.append("no point has run yet: no rate to estimate the time left from")
    return "\n".join(lines)
