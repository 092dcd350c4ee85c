"""What accuracy costs in time: the work-precision study (``drumgen bench accuracy --out DIR``).

Methods: velocity Verlet (LAMMPS's order) and Gear predictor-correctors with 4, 5 and 6 stored
values from the reference DEM, and LAMMPS's velocity Verlet through generated decks. Each method
runs at steps from its own dt_crit down ``decades`` decades; every run gives one point of error
against cost for each error measure it feeds:

- ``impact_position``, ``impact_extrema``, ``restitution``: two-body impacts
  (:mod:`drumgen.bench.accuracy_cases`);
- ``drum_window``, ``energy_balance``: a small drum (:mod:`drumgen.bench.accuracy_drum`).

Cost: the run's own time loop (``wall_s``) and the cost model ``force_evaluations × c`` with c
measured per method at N = 2400 in the same run (:mod:`drumgen.bench.accuracy_cost`).
Outputs in DIR, each written to a temporary file and moved into place: ``work_precision.csv``,
``work_precision.png``, ``summary.md`` (observed orders with their fits, the cheapest method and
dt per accuracy level) and ``accuracy.json`` (the returned dict).

Library use: :func:`run` (the CLI's entry), :func:`small_study` (one measure, a few dt, seconds;
embedded by ``drumgen compare`` reports), :func:`run_study` with a :class:`StudyConfig`.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_all_start_methods, get_context
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from drumgen.bench import accuracy_cases as cases
from drumgen.bench import accuracy_drum as drum
from drumgen.bench.accuracy_config import MEASURES, StudyConfig
from drumgen.bench.accuracy_cost import measure_costs
from drumgen.bench.accuracy_findings import fit_all, run_checks, summary_info
from drumgen.bench.accuracy_report import UNITS, plot, summary_markdown, write_table
from drumgen.core.atomic import write_json, write_text
from drumgen.core.progress import Progress
from drumgen.core.version import __version__
from drumgen.engines import lammps

TABLE_FILE = "work_precision.csv"
FIGURE_FILE = "work_precision.png"
SUMMARY_FILE = "summary.md"
RESULT_FILE = "accuracy.json"

def dt_grid(dt_crit: float, points: int, decades: float) -> np.ndarray:
    """``points`` steps log-spaced from dt_crit down ``decades`` decades (s)."""
    k = np.arange(points)
    return dt_crit * 10.0 ** (-decades * k / max(points - 1, 1))


def steps_for(t_end: float, dt: float) -> int:
    """Steps so that n dt = t_end with dt no larger than the nominal ``dt``."""
    return max(1, math.ceil(t_end / dt * (1 - 1e-12)))


# --------------------------------------------------------------------------------------
# Jobs (run in worker processes)
# --------------------------------------------------------------------------------------


def _execute(job: dict[str, Any]) -> tuple[int, dict[str, Any] | None, str | None]:
    """Run one job; returns (id, result, error message)."""
    kind = job["kind"]
    work = Path(job["work"]) if job.get("work") else None
    try:
        if kind == "impact-ref":
            out = cases.run_reference(job["task"])
        elif kind == "impact-lammps":
            assert work is not None
            out = cases.run_lammps(job["task"], work)
        elif kind == "drum-ref":
            out = drum.run_reference(job["task"])
        elif kind == "drum-lammps":
            assert work is not None
            out = drum.run_lammps(job["task"], work)
        else:
            raise ValueError(f"unknown job kind {kind!r}")
        return job["id"], out, None
    except Exception as exc:  # reported as a failed row, the study goes on
        return job["id"], None, f"{type(exc).__name__}: {exc}".splitlines()[0]
    finally:
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)


def _estimate(steps: int, particles: int, lammps: bool) -> float:
    """Rough seconds of a job (for ordering and progress): per-step overhead + per particle."""
    if lammps:
        return 1.0 + steps * particles * 3e-7
    return steps * (3e-5 + 3e-6 * particles)


def _run_jobs(jobs: list[dict[str, Any]], workers: int, progress: bool) -> dict[int, Any]:
    total = sum(j["est"] for j in jobs)
    scale = 1000.0 / total if total > 0 else 1.0
    results: dict[int, Any] = {}
    done = 0.0
    order = sorted(jobs, key=lambda j: -j["est"])  # longest first: balances the workers
    if workers <= 1:
        with Progress(total=1000, desc="accuracy study (work)", enabled=progress) as bar:
            for j in order:
                jid, out, err = _execute(j)
                results[jid] = (out, err)
                done += j["est"]
                bar.update_to(int(done * scale))
        return results
    # fork where the platform has it (no main-module guard needed in the caller's script); the
    # pool starts before the progress bar's thread exists
    ctx = get_context("fork" if "fork" in get_all_start_methods() else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futs = {ex.submit(_execute, j): j for j in order}
        with Progress(total=1000, desc="accuracy study (work)", enabled=progress) as bar:
            for fut in as_completed(futs):
                jid, out, err = fut.result()
                results[jid] = (out, err)
                done += futs[fut]["est"]
                bar.update_to(int(done * scale))
    return results


# --------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------


def _row(*, method: str, measure: str, case: str, dt: float, dt_crit: float, t_contact: float,
         binding: str, steps: int, particles: int, err: dict[str, float] | None, wall_s: float,
         cost: dict[str, float], status: str, note: str = "") -> dict[str, Any]:
    c = cost.get(method, math.nan)
    fe = steps * particles
    row = {"method": method, "measure": measure, "case": case, "status": status, "dt": dt,
           "dt_crit": dt_crit, "dt_over_dt_crit": dt / dt_crit, "t_contact": t_contact,
           "dt_over_t_contact": dt / t_contact, "binding": binding, "steps": steps,
           "particles": particles, "force_evaluations": fe, "error_unit": UNITS[measure],
           "wall_s": wall_s, "cost_per_particle_step_s": c, "cost_model_s": fe * c,
           "note": note, "error": math.nan}
    if err:
        row.update(err)
    if status == "ok" and not math.isfinite(row["error"]):
        row["status"] = "unresolved"
    return row


#: Status of a LAMMPS run that drumgen's runtime watch (:mod:`drumgen.engines.watch`) stopped: the
#: product refuses that step (e.g. an energy gain at the stability limit), an outcome of the
#: study rather than a failure of it.
WATCH_STOPPED = "stopped by watch"


def failure_status(message: str | None) -> str:
    """``stopped by watch`` for a run the runtime watch stopped, else ``failed``."""
    return WATCH_STOPPED if message and "incomplete: watch:" in message else "failed"


def _impact_jobs(cfg: StudyConfig, case: cases.ImpactCase, dense: bool, work: Path,
                 start: int) -> list[dict[str, Any]]:
    jobs = []
    for method in cfg.methods:
        for dt_nom in dt_grid(case.dt_crit(method), cfg.points, cfg.decades):
            task = cases.ImpactTask(case, method, steps_for(case.t_end, dt_nom), dense)
            lam = method == "lammps-verlet"
            jid = start + len(jobs)
            jobs.append({"id": jid, "kind": "impact-lammps" if lam else "impact-ref",
                         "task": task, "work": str(work / f"job-{jid:04d}") if lam else None,
                         "est": _estimate(task.n_steps, task.particles, lam)})
    return jobs


def run_study(out: Path, cfg: StudyConfig, *, progress: bool = True) -> dict[str, Any]:
    """Run the study of ``cfg`` and write its outputs into ``out``; returns the result dict."""
    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".accuracy-work-", dir=out))
    try:
        return _study(out, work, cfg, progress, t_start, __version__)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _study(out: Path, work: Path, cfg: StudyConfig, progress: bool, t_start: float,
           version: str) -> dict[str, Any]:
    meas = set(cfg.measures)
    methods = cfg.methods
    lammps_version = "not used"
    if "lammps-verlet" in methods:
        lammps_version = lammps.version()
    # 1. the cost per particle-step at N = 2400 (serially, before the workers start)
    cost = measure_costs(methods, work, steps=cfg.cost_steps,
                         lammps_steps=cfg.lammps_cost_steps)
    # 2. jobs
    jobs: list[dict[str, Any]] = []
    impact = replace(cases.IMPACT, phases=cfg.phases)
    restit = replace(cases.RESTITUTION, phases=cfg.phases)
    info_cases: dict[str, Any] = {}
    if meas & {"impact_position", "impact_extrema"}:
        jobs += _impact_jobs(cfg, impact, "impact_extrema" in meas, work, len(jobs))
        info_cases["impact"] = {"t_contact": impact.t_hertz,
                                "dt_crit": {m: impact.dt_crit(m) for m in methods},
                                "binding": {m: impact.binding(m) for m in methods}}
    e_ref = math.nan
    if "restitution" in meas:
        e_ref, tc_r = cases.restitution_ode(restit)
        jobs += _impact_jobs(cfg, restit, False, work, len(jobs))
        info_cases["restitution"] = {"t_contact": tc_r,
                                     "dt_crit": {m: restit.dt_crit(m) for m in methods},
                                     "binding": {m: restit.binding(m) for m in methods}}
    setup = None
    drum_ids: dict[str, Any] = {}
    if meas & {"drum_window", "energy_balance"} and cfg.drum is not None:
        setup = drum.prepare(cfg.drum, methods)
        info_cases["drum"] = {"t_contact": setup.t_contact, "dt_crit": dict(setup.dt_crit),
                              "binding": dict(setup.binding)}
        window = cfg.drum.window
        study = {m: [steps_for(window, d) for d in dt_grid(setup.dt_crit[m], cfg.drum.points,
                                                            cfg.decades)] for m in methods}
        n_fine = max(max(v) for v in study.values())
        n_ref = 2 * math.ceil(n_fine * cfg.drum.ref_factor / 2)  # even: the check run is n/2
        n_grains = int(setup.packing.grain_mask.sum())
        for key, n, te in (("ref", n_ref, False), ("check", n_ref // 2, False)):
            jid = len(jobs)
            jobs.append({"id": jid, "kind": "drum-ref", "est": _estimate(n, n_grains, False),
                         "task": drum.DrumTask(setup.scene, setup.packing, "gear6", n, window,
                                               track_energy=te)})
            drum_ids[key] = jid
        drum_ids["study"] = []
        for m in methods:
            lam = m == "lammps-verlet"
            for n in study[m]:
                jid = len(jobs)
                jobs.append({"id": jid, "kind": "drum-lammps" if lam else "drum-ref",
                             "est": _estimate(n, n_grains, lam),
                             "work": str(work / f"job-{jid:04d}") if lam else None,
                             "task": drum.DrumTask(setup.scene, setup.packing, m, n, window)})
                drum_ids["study"].append(jid)
    # 3. run them
    results = _run_jobs(jobs, cfg.workers, progress)
    # 4. rows
    rows: list[dict[str, Any]] = []
    failures = []
    for j in jobs:
        if not j["kind"].startswith("impact"):
            continue
        task: cases.ImpactTask = j["task"]
        c = task.case
        res, err = results[j["id"]]
        tcon = c.t_hertz if c.gamma_n == 0 else info_cases["restitution"]["t_contact"]
        if c.gamma_n > 0:
            names = ["restitution"]
        else:
            names = [n for n in ("impact_position", "impact_extrema") if n in meas]
            if not task.dense:
                names = [n for n in names if n != "impact_extrema"]
        for name in names:
            common = {"method": task.method, "measure": name, "case": c.name, "dt": task.dt,
                      "dt_crit": c.dt_crit(task.method), "t_contact": tcon,
                      "binding": c.binding(task.method), "steps": task.n_steps,
                      "particles": task.particles, "cost": cost}
            if res is None:
                status = failure_status(err)
                if status == "failed":
                    failures.append(f"{task.method} {name} dt={task.dt:.3g}: {err}")
                rows.append(_row(**common, err=None, wall_s=math.nan, status=status,
                                 note=err or ""))
                continue
            if name == "impact_position":
                e = cases.position_error(task, res)
            elif name == "impact_extrema":
                e = cases.extrema_error(task, res)
            else:
                e = cases.restitution_error(task, res, e_ref)
            rows.append(_row(**common, err=e, wall_s=res["wall_s"], status="ok"))
    ref_error = math.nan
    lammps_floor = math.nan
    if setup is not None:
        ref_out, ref_err = results[drum_ids["ref"]]
        chk_out, _ = results[drum_ids["check"]]
        grains = setup.packing.grain_mask
        if ref_out is not None and chk_out is not None:
            ref_error = drum.window_error(chk_out["x"], ref_out["x"], grains)
        info_cases["drum"]["reference"] = {
            "method": "gear6", "steps": int(jobs[drum_ids["ref"]]["task"].n_steps),
            "dt": jobs[drum_ids["ref"]]["task"].dt, "error_estimate_m": ref_error,
            "failure": ref_err}
        lam_errs = []
        for jid in drum_ids["study"]:
            task: drum.DrumTask = jobs[jid]["task"]  # type: ignore[no-redef]
            res, err = results[jid]
            lam = task.method == "lammps-verlet"
            common = {"method": task.method, "case": "drum", "dt": task.dt,
                      "dt_crit": setup.dt_crit[task.method], "t_contact": setup.t_contact,
                      "binding": setup.binding[task.method], "steps": task.n_steps,
                      "particles": task.particles, "cost": cost}
            for name in ("drum_window", "energy_balance"):
                if name not in meas:
                    continue
                if lam and name == "energy_balance":
                    rows.append(_row(**common, measure=name, err=None, wall_s=math.nan,
                                     status="not run",
                                     note="the LAMMPS deck keeps no energy ledger"))
                    continue
                if res is None or ref_out is None:
                    msg = err or ref_err or "reference run failed"
                    status = failure_status(err) if ref_out is not None else "failed"
                    if status == "failed":
                        failures.append(f"{task.method} {name} dt={task.dt:.3g}: {msg}")
                    rows.append(_row(**common, measure=name, err=None, wall_s=math.nan,
                                     status=status, note=msg))
                    continue
                if name == "drum_window":
                    ew = drum.window_error(res["x"], ref_out["x"], grains)
                    if lam:
                        lam_errs.append(ew)
                    rows.append(_row(**common, measure=name, err={"error": ew},
                                     wall_s=res["wall_s"], status="law differs" if lam else "ok",
                                     note=("the deck expresses the paper's law approximately "
                                           "(fidelity.json): error includes the law's "
                                           "difference") if lam else ""))
                else:
                    terms = drum.energy_terms(res["e0"], res["e1"])
                    rows.append(_row(**common, measure=name, err={"error": terms["relative"]},
                                     wall_s=res["wall_s"], status="ok",
                                     note=f"residual {terms['residual_J']:.3e} J of "
                                          f"{terms['scale_J']:.3e} J"))
        if lam_errs:
            lammps_floor = float(np.min(lam_errs))
    df = pd.DataFrame(rows)
    fits = fit_all(df, ref_error)
    checks = run_checks(df, fits, failures)
    info = summary_info(cfg, cost, info_cases, fits, df, checks, e_ref, ref_error, lammps_floor,
                 version, lammps_version)
    info["runtime_s"] = time.perf_counter() - t_start
    table = write_table(rows, out / TABLE_FILE)
    figure = out / FIGURE_FILE
    plot(table, [m for m in MEASURES if m in meas and (m in set(table["measure"]))], figure,
         fits)
    summary = out / SUMMARY_FILE

    info["runtime_s"] = time.perf_counter() - t_start
    write_text(summary, summary_markdown(info, table, fits, [m for m in MEASURES if m in meas
                                                            and m in set(table["measure"])],
                                         methods))
    result = {
        "passed": all(c["passed"] for c in checks if c["counts"]),
        "size": cfg.size,
        "runtime_s": info["runtime_s"],
        "table": str(out / TABLE_FILE),
        "figure": str(figure),
        "summary": str(summary),
        "rows": len(rows),
        "failed_runs": len(failures),
        "orders": {f"{m}/{k}": {"order": f.order, "stderr": f.stderr, "n": f.n}
                   for (m, k), f in fits.items()},
        "cost_per_particle_step_s": cost,
        "checks": checks,
        "findings": info["findings"],
    }
    write_json(out / RESULT_FILE, result)
    return result


# --------------------------------------------------------------------------------------
# Entry points
# --------------------------------------------------------------------------------------


def run(out: Path, full: bool = False) -> dict[str, Any]:
    """``drumgen bench accuracy --out DIR [--full]``: the default (≤ 15 min on 2 cores) or the
    full study; returns the result dict (``passed`` False makes the CLI exit 1)."""
    cfg = StudyConfig.full() if full else StudyConfig.default()
    return run_study(Path(out), cfg)


def small_study(out: Path, *, progress: bool = False) -> dict[str, Any]:
    """The small version for ``drumgen compare`` reports (impact_position, Verlet, Gear-6 and
    LAMMPS's Verlet, 5 steps each, < 30 s): writes work_precision.csv/.png and summary.md into
    ``out``; returns the result dict with ``table`` and ``figure`` (paths)."""
    return run_study(Path(out), StudyConfig.small(), progress=progress)
