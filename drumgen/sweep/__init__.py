"""``drumgen sweep``: one run per point of a parameter sweep, J at a time, resumable, with one
progress bar; Slurm array jobs; ``collect`` gathers the points into one table and Θ(Ω).

Command line (the verb: :mod:`drumgen.cli.commands.sweep`)::

    drumgen sweep SCENE --vary drum.omega=V1,V2,... [--vary ...] --engine E [--ranks N]
                  [--jobs J] --out DIR [--force] [--job slurm]
    drumgen sweep --resume DIR [--jobs J]
    drumgen sweep collect --out DIR          (or: drumgen sweep collect DIR)
    drumgen sweep carry DIR --to DEST        (the resumable state, small: drumgen.sweep.carry)
    drumgen sweep status DIR [--jobs J] [--json]   (steps done and left: drumgen.sweep.status)
    drumgen sweep status DIR --runs [--json]       (every recorded run and its rate)

A new sweep (:func:`drumgen.sweep.plan.create`) validates every point (``--vary`` grammar:
:mod:`drumgen.sweep.spec`), settles the base scene once (:func:`drumgen.engines.settle.start_state`)
and writes each point's scene; every point then starts from that settled packing. Locally
(:func:`execute`) the points run as J subprocesses ``python -m drumgen.sweep.point DIR
--index K`` (each N ranks: J × N processes in all), each logging to ``DIR/logs/NAME.log``; one
progress bar counts the steps of the whole sweep. Each point is observed when it completes;
when every point is complete the sweep is collected (:func:`drumgen.sweep.collect.collect`).
A folder that holds another sweep is refused (exit 2, one line) unless ``--force``, which
empties it first (never while a process runs that sweep or one of its points: their locks
still refuse). ``--resume DIR`` runs what is not complete: finished points are never
rerun, interrupted ones continue through the engine's resume, the furthest along first
(:func:`drumgen.sweep.plan.run_order`). Ctrl-C (or SIGTERM) interrupts the running points,
which leave resumable run directories. ``--job slurm`` writes the plan and
``DIR/sweep_array.slurm`` (:mod:`drumgen.sweep.slurm`) and runs nothing.

Exit codes: 0 every point complete (or the job script / collect written), 1 some point
failed or is incomplete, 2 bad input (one line ``error: ...``: also a sweep folder in use by
another ``drumgen sweep``, or a plan whose point folders resolve outside it), 75 stopped by
SIGINT, SIGTERM or SIGHUP (the points leave resumable run folders).
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from drumgen.core.errors import DrumgenError
from drumgen.core.progress import Progress
from drumgen.sweep import plan as sweep_plan
from drumgen.sweep.plan import Plan

#: Seconds between polls of the running points.
POLL_S = 0.5
#: Seconds a point may take to stop after SIGINT before it is killed.
STOP_TIMEOUT_S = 60.0


def _read_progress(path: Path) -> int:
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 0


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt in the main thread while active (so a killed sweep
    stops its points cleanly)."""
    def handler(_signum: int, _frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGHUP)}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def point_command(plan: Plan, index: int) -> list[str]:
    """The subprocess that runs point ``index``."""
    return [sys.executable, "-m", "drumgen.sweep.point", str(plan.dir), "--index", str(index)]


def execute(plan: Plan, jobs: int = 1, *, progress: bool = True) -> dict[str, str]:
    """Run the points of ``plan`` that are not complete, ``jobs`` at a time; returns each
    point's state afterwards (``done``, ``partial``, ``new``) by name. The points run in their
    own process groups, so a Ctrl-C reaches them once, forwarded by :func:`_stop`."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise DrumgenError(f"--jobs: {jobs!r} (allowed: an integer >= 1)")
    pts = plan.points
    todo = sweep_plan.run_order(plan)
    total = sum(int(p["steps"]) for p in pts)
    finished = total - sum(int(p["steps"]) for p in todo)
    # steps the unfinished points ran before this resume: counted from the start, so the bar's
    # rate and time left are this resume's (a resumed point's progress file starts there)
    before = {p["index"]: min(sweep_plan.steps_run(plan, p), int(p["steps"])) for p in todo}
    skipped = len(pts) - len(todo)
    if skipped:
        sys.stderr.write(f"sweep: {skipped} of {len(pts)} points already complete (not rerun)\n")
    queue = list(todo)
    running: dict[int, tuple[subprocess.Popen[bytes], Any, dict[str, Any]]] = {}
    (plan.dir / sweep_plan.LOGS).mkdir(exist_ok=True)
    bar = Progress(total, f"sweep {plan.data['scene_name']} ({len(pts)} points, "
                          f"{plan.engine})", enabled=progress,
                   initial=finished + sum(before.values()))
    try:
        with _sigterm_as_interrupt():
            while queue or running:
                while queue and len(running) < jobs:
                    p = queue.pop(0)
                    plan.progress_path(p).unlink(missing_ok=True)
                    log = open(plan.log_path(p), "ab")  # noqa: SIM115 - closed when it ends
                    log.write(f"--- {time.strftime('%Y-%m-%dT%H:%M:%S')} "
                              f"{' '.join(point_command(plan, p['index']))}\n".encode())
                    log.flush()
                    proc = subprocess.Popen(point_command(plan, p["index"]), stdout=log,
                                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                            process_group=0)
                    running[p["index"]] = (proc, log, p)
                for idx in list(running):
                    proc, log, p = running[idx]
                    if proc.poll() is not None:
                        log.close()
                        del running[idx]
                        state = sweep_plan.point_state(plan, p)
                        ran = (int(p["steps"]) if state == sweep_plan.DONE
                               else min(sweep_plan.steps_run(plan, p), int(p["steps"])))
                        finished += ran
                        # a point that stopped short: its rest is not done in this run
                        bar.drop(int(p["steps"]) - ran)
                        if state != sweep_plan.DONE:
                            sys.stderr.write(f"sweep: point {p['name']} ended {state} (exit "
                                             f"{proc.returncode}; see {plan.log_path(p)})\n")
                now = finished + sum(before[p["index"]] for p in queue) + sum(
                    max(before[p["index"]],
                        min(_read_progress(plan.progress_path(p)), int(p["steps"])))
                    for _proc, _log, p in running.values())
                bar.update_to(now)
                if queue or running:
                    time.sleep(POLL_S)
    except KeyboardInterrupt:
        _stop(running)
        raise
    finally:
        bar.close()
    return {p["name"]: sweep_plan.point_state(plan, p) for p in pts}


def _stop(running: dict[int, tuple[subprocess.Popen[bytes], Any, dict[str, Any]]]) -> None:
    """Interrupt the running points (SIGINT: the engines save a resumable state), then wait."""
    for proc, _log, _p in running.values():
        if proc.poll() is None:
            with contextlib.suppress(OSError):
                proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + STOP_TIMEOUT_S
    for proc, log, _p in running.values():
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
