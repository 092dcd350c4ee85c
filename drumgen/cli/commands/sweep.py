"""``drumgen sweep ...``: new sweeps, resumes and the sweep actions (collect, status, carry);
the sweep itself is :mod:`drumgen.sweep`'s, this module reads the arguments and prints."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from drumgen.core.errors import DrumgenError
from drumgen.lifecycle import INTERRUPTED_EXIT
from drumgen.lifecycle.lock import hold
from drumgen.model import resources
from drumgen.sweep import execute
from drumgen.sweep import plan as sweep_plan
from drumgen.sweep.carry import carry
from drumgen.sweep.collect import FIT_JSON, SWEEP_CSV, collect
from drumgen.sweep.plan import Plan
from drumgen.sweep.slurm import write_array_job
from drumgen.sweep.status import format_run_log, format_status, run_log, status


def main(args: argparse.Namespace) -> int:
    """Run the sweep verb; an interrupt ends it with the resumable exit code."""
    try:
        return run_sweep(args)
    except KeyboardInterrupt:
        sys.stderr.write("error: sweep interrupted (continue with drumgen sweep --resume)\n")
        return INTERRUPTED_EXIT


def main_carry(sweep_dir: str, dest: str | None) -> int:
    """The verb: carry and print one line per point, then the size."""
    if not dest:
        raise DrumgenError("sweep carry: give the destination (--to DEST)")
    rep = carry(sweep_dir, dest)
    for name, info in rep["points"].items():
        print(f"  {name}: {info['state']}: {', '.join(info['kept']) or 'nothing'}")
    for s in rep["segments_recorded"]:
        print(f"  recorded {s}")
    print(f"{dest}: {rep['files']} files, {rep['bytes'] / 1e6:.2f} MB "
          f"(resume: copy it to scratch space, then drumgen sweep --resume COPY)")
    return 0


def _report(plan: Plan, states: dict[str, str]) -> int:
    bad = [n for n, s in states.items() if s != sweep_plan.DONE]
    done = len(states) - len(bad)
    print(f"{plan.dir}: {done} of {len(states)} points complete")
    if bad:
        sys.stderr.write(f"error: sweep: {len(bad)} point(s) not complete: {', '.join(bad)} "
                         f"(logs in {plan.dir / sweep_plan.LOGS}; continue with "
                         f"drumgen sweep --resume {plan.dir})\n")
        return 1
    return 0


def _collect(sweep_dir: Path) -> int:
    table, fit = collect(sweep_dir)
    n_ok = len(fit.get("points_used", []))
    if fit["status"] == "ok":
        msg = (f"Theta_c = {fit['theta_c_deg']:.3g} +- {fit['theta_c_deg_err']:.2g} deg, "
               f"m = {fit['m']:.3g} +- {fit['m_err']:.2g}")
    else:
        msg = f"fit {fit['status']}: {fit.get('message', '')}"
    lin = fit.get("log_linear", {})
    if lin.get("status") == "ok":
        msg += (f"; log-linear: {lin['slope_deg_per_decade']:.3g} +- "
                f"{lin['slope_deg_per_decade_err']:.2g} deg per decade of |Omega|")
    left = fit.get("left_out_not_stationary", [])
    out = (f"{sweep_dir}: {SWEEP_CSV} ({len(table)} points, {n_ok} stationary ones fitted), "
           f"{FIT_JSON}: {msg}")
    if left:
        out += "; not stationary, left out: " + "; ".join(
            f"{p['point']} ({p['reason']})" for p in left)
    print(out)
    return 0


def run_sweep(args: argparse.Namespace) -> int:
    """The ``drumgen sweep`` verb (:mod:`drumgen.sweep`). ``args``: ``scene``, ``vary``,
    ``engine``, ``ranks``, ``jobs``, ``out``, ``resume``, ``job`` (and ``dir``, the folder
    after ``collect``, if the parser has it)."""
    scene = getattr(args, "scene", None)
    jobs = getattr(args, "jobs", None)  # None: status counts the running points; a run takes 1
    if scene == "collect":
        target = getattr(args, "dir", None) or args.out or args.resume
        if not target:
            raise DrumgenError("sweep collect: give the sweep folder (--out DIR)")
        return _collect(Path(target))
    if scene == "carry":
        target = getattr(args, "dir", None) or args.out or args.resume
        if not target:
            raise DrumgenError("sweep carry: give the sweep folder (drumgen sweep carry DIR "
                               "--to DEST)")

        return main_carry(target, getattr(args, "to", None))
    if scene == "status":
        target = getattr(args, "dir", None) or args.out or args.resume
        if not target:
            raise DrumgenError("sweep status: give the sweep folder (drumgen sweep status DIR)")

        as_json = getattr(args, "json", False)
        if getattr(args, "runs", False):
            rows = run_log(target)
            print(json.dumps(rows, indent=2) if as_json else format_run_log(rows))
            return 0
        st = status(target, jobs=jobs)
        print(json.dumps(st, indent=2) if as_json else format_status(st))
        return 0
    if getattr(args, "runs", False):
        raise DrumgenError("--runs: only with `drumgen sweep status DIR`")
    if getattr(args, "json", False):
        raise DrumgenError("--json: only with `drumgen sweep status DIR`")
    if getattr(args, "to", None):
        raise DrumgenError("--to: only with `drumgen sweep carry DIR --to DEST`")
    if getattr(args, "dir", None):
        raise DrumgenError(f"sweep: unexpected argument {args.dir!r} (a folder follows only "
                           "'collect'; a new sweep takes --out DIR)")
    force = bool(getattr(args, "force", False))
    if args.resume:
        if scene or args.vary:
            raise DrumgenError("--resume DIR continues a sweep as planned (give no SCENE or "
                               "--vary with it)")
        if force:
            raise DrumgenError("sweep: --force empties a folder for a new sweep; it does not "
                               "go with --resume")
        plan = sweep_plan.load(args.resume)
    else:
        if not scene or not args.out:
            raise DrumgenError("sweep: give SCENE, --vary KEY=V1,V2,... and --out DIR "
                               "(or --resume DIR)")
        local = not getattr(args, "job", None)  # a cluster's job is not this machine's size
        allow_long = bool(getattr(args, "allow_long", False))

        def check_point(point_scene: Any, name: str) -> None:
            resources.check(point_scene, args.engine, out=Path(args.out), allow_long=allow_long,
                            local=local, label=f"sweep point {name}")

        plan = sweep_plan.create(scene, args.vary, args.engine, args.ranks, args.out,
                                 check_point=check_point, force=force)
        print(f"{plan.dir}: {len(plan.points)} points of {plan.data['scene_name']} planned "
              f"({plan.engine}, {plan.ranks} rank(s) each)")
    if getattr(args, "job", None):
        if args.job != "slurm":
            raise DrumgenError(f"--job: {args.job!r} (allowed: slurm)")

        path = write_array_job(plan)
        print(f"wrote {path}: submit from {plan.dir} with\n"
              f"  jid=$(sbatch --parsable {path.name})\n"
              f"  sbatch --dependency=afterany:$jid --array=0 --ntasks=1 {path.name} collect")
        return 0
    jobs = 1 if jobs is None else jobs
    cores = os.cpu_count() or 1
    if isinstance(jobs, int) and jobs * plan.ranks > cores:
        sys.stderr.write(f"warning: --jobs {jobs} x {plan.ranks} rank(s) = {jobs * plan.ranks} "
                         f"processes on {cores} cores (the points will share cores)\n")
    with hold(plan.dir, "the sweep folder"):  # one drumgen sweep at a time runs its points
        states = execute(plan, jobs)
    rc = _report(plan, states)
    if rc == 0:
        _collect(plan.dir)
    return rc
