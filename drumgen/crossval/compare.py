"""``drumgen compare SCENE --engines reference,lammps,liggghts --out DIR [--tiers 1,2,3,4]``:
cross-validate the engines on one scene and write the report.

Every engine starts from the same state (the scene's settled packing, :func:`drumgen.engines.settle.
start_state`) and is compared with the reference running that engine's own law
(:func:`drumgen.crossval.runs.baseline_scene`), tier by tier:

1. forces (:mod:`drumgen.crossval.tier1`), 2. analytic few-body cases
(:mod:`drumgen.crossval.tier2`), 3. short trajectories (:mod:`drumgen.crossval.tier3`),
4. ensembles with a power check (:mod:`drumgen.crossval.tier4`).

The tier-4 runs (the long ones: each deck engine, the reference with its law, the engine with
μ halved) run in a pool of worker processes (one per CPU, ``DRUMGEN_COMPARE_WORKERS`` to
override) while tiers 1-3 run in this process; tier 3's horizon is read from the tier-4 runs
(which start from the same state) when tier 4 is selected.

Clump scenes (``grains.model = "clumps"``) go to :mod:`drumgen.crossval.compare_clumps` (the tiers
that
apply to clumps, and a table of those that do not, with the reasons).

Outputs in DIR: ``comparison.json`` (``{"checks": [...]}``, :mod:`drumgen.crossval.checks`),
``report.md``, ``report.html`` (self-contained), the PNGs, and ``runs/`` (every run directory).
Returns True iff every check passed; bad input raises :class:`~drumgen.core.errors.DrumgenError`
(the CLI's exit 2), a missing engine binary included (checked before any work).
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

from drumgen.core.errors import DrumgenError
from drumgen.crossval import checks as C
from drumgen.crossval import harness, tier4
from drumgen.crossval.compare_clumps import run_compare_clumps
from drumgen.crossval.harness import (
    COMPARISON_JSON,
    RUNS,
)
from drumgen.crossval.lawdiff import law_differences
from drumgen.crossval.report import write
from drumgen.crossval.results import Results
from drumgen.crossval.runs import baseline_scene, engine_scene, preflight, run
from drumgen.crossval.tier1 import random_state_for, run_tier1
from drumgen.crossval.tier2 import run_tier2
from drumgen.crossval.tier3 import HORIZON_STEPS, run_tier3
from drumgen.crossval.tier4 import NEEDED
from drumgen.crossval.tier4 import jobs as tier4_jobs
from drumgen.engines.contact import fidelity
from drumgen.engines.settle import start_state
from drumgen.model.packing import Packing
from drumgen.observables.run import observe_run
from drumgen.scene import Scene, load_scene


def _check_scene(scene: Scene, scene_path: Path) -> None:
    if scene.grains.model not in ("spheres", "clumps"):
        raise DrumgenError(f"{scene_path}: grains.model = {scene.grains.model!r} (allowed: "
                           "spheres, clumps)")
    if scene.grains.explicit is not None:
        raise DrumgenError(f"{scene_path}: grains.explicit: drumgen compare needs a drum of "
                           "grains (count), not hand-placed grains")
    if scene.grains.model == "clumps":  # the scene itself requires the linear law
        return
    if scene.contact.law not in ("paper", "lammps", "liggghts"):
        raise DrumgenError(f"{scene_path}: contact.law = {scene.contact.law!r} (allowed for "
                           "compare: paper, lammps, liggghts)")


def tier4_job(name: str, engine: str, scene: Scene, out: str, packing: Packing
              ) -> tuple[str, float, float, str | None]:
    """One tier-4 run and its observables (in a worker process): (name, wall s, CPU s,
    error)."""
    import warnings


    t0, c0 = time.perf_counter(), harness.cpu_seconds()
    err = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run(engine, scene, Path(out), packing)
            observe_run(Path(out), names=list(NEEDED))
    except DrumgenError as exc:
        err = str(exc)
    return name, time.perf_counter() - t0, harness.cpu_seconds() - c0, err


def run_compare(scene_path: Path, engines: list[str] | str, out: Path,
                tiers: str | list[int] = "1,2,3,4") -> bool:
    """Run the comparison (module docstring); True iff every check passed. Prints the
    checks that did not pass."""
    # the report's code is loaded now, not after the runs: a comparison writes its report with
    # the code it started with, even if the package's files change while it runs

    t_start, c_start = time.perf_counter(), harness.cpu_seconds()
    scene_path = Path(scene_path)
    names = harness.parse_engines(engines)
    tier_list = harness.parse_tiers(tiers)
    if not any(e != "reference" for e in names) and 2 not in tier_list:
        raise DrumgenError(f"--tiers {','.join(map(str, tier_list))} with --engines "
                           f"{','.join(names)}: no check to run (tiers 1, 3 and 4 compare a deck "
                           "engine, lammps or liggghts, with the reference)")
    scene = load_scene(scene_path)
    _check_scene(scene, scene_path)
    if scene.grains.model == "clumps":  # drumgen.crossval.compare_clumps: the tiers that apply
        return run_compare_clumps(scene, scene_path, names, tier_list, Path(out))
    # tier 4's jobs first: this validates the integrator before any work
    t4_jobs = tier4_jobs(scene, names) if 4 in tier_list else []

    versions = preflight(names)
    out = harness.prepare_out(Path(out))
    runs = out / RUNS
    res = Results(scene=scene, scene_path=scene_path, out=out, engines=names, tiers=tier_list,
                  versions=versions)
    t0 = time.perf_counter()
    packing = start_state(scene)
    res.timings_s["start state (settle)"] = time.perf_counter() - t0
    harness.log(f"compare {scene.name}: {packing.n} atoms, engines {', '.join(names)}, "
                f"tiers {','.join(map(str, tier_list))}")

    pool: ProcessPoolExecutor | None = None
    futures: list[Future] = []
    t4_start = time.perf_counter()
    if t4_jobs:
        workers = min(harness.workers(), len(t4_jobs))
        pool = ProcessPoolExecutor(max_workers=workers)
        for name, engine, sc in t4_jobs:
            futures.append(pool.submit(tier4_job, name, engine, sc, str(runs / "tier4" / name),
                                       packing))
        harness.log(f"tier 4: {len(t4_jobs)} runs in {workers} worker processes")
    try:
        _tiers_1_to_3(res, scene, packing, names, tier_list, runs, bool(t4_jobs))
        harness.run_accuracy_study(res)  # while the tier-4 runs go on
        if pool is not None:
            _tier4(res, scene, names, futures, runs, t4_start)
    except KeyboardInterrupt:
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
    _fidelity(res, scene, packing, names)
    res.timings_s["total"] = time.perf_counter() - t_start
    res.cpu_s["total (this process and every child)"] = harness.cpu_seconds() - c_start
    _write(res)
    harness.print_result(res)
    return res.passed


def _tiers_1_to_3(res: Results, scene: Scene, packing: Packing, names: list[str],
                  tiers: list[int], runs: Path, have_t4: bool) -> None:
    if 1 in tiers:
        t0, c0 = time.perf_counter(), harness.cpu_seconds()
        chk, results = run_tier1(scene, packing, names, runs / "tier1")
        res.checks += chk
        res.tier1 = results
        res.timings_s["tier 1"] = time.perf_counter() - t0
        res.cpu_s["tier 1"] = harness.cpu_seconds() - c0
        harness.log(f"tier 1: {harness.counts(chk)} ({res.timings_s['tier 1']:.1f} s)")
    if 2 in tiers:
        t0, c0 = time.perf_counter(), harness.cpu_seconds()
        chk, data = run_tier2(scene, names, runs / "tier2", log=harness.log)
        res.checks += chk
        res.tier2 = data
        res.timings_s["tier 2"] = time.perf_counter() - t0
        res.cpu_s["tier 2"] = harness.cpu_seconds() - c0
        harness.log(f"tier 2: {harness.counts(chk)} ({res.timings_s['tier 2']:.1f} s)")
    if 3 in tiers:
        t0, c0 = time.perf_counter(), harness.cpu_seconds()
        # with tier 4 the horizon comes from its runs (same start, the scene's run length);
        # without, it is searched over the scene's run length (at most HORIZON_STEPS)

        chk, data = run_tier3(scene, packing, names, runs / "tier3",
                              horizon_steps=0 if have_t4 else min(HORIZON_STEPS,
                                                                  scene.run.n_steps),
                              log=harness.log)
        res.checks += chk
        res.tier3 = data
        res.timings_s["tier 3"] = time.perf_counter() - t0
        res.cpu_s["tier 3"] = harness.cpu_seconds() - c0
        harness.log(f"tier 3: {harness.counts(chk)} ({res.timings_s['tier 3']:.1f} s)")


def _tier4(res: Results, scene: Scene, names: list[str], futures: list[Future], runs: Path,
           t4_start: float) -> None:
    errors: dict[str, str] = {}
    dirs: dict[str, Path] = {}
    for f in futures:
        name, wall, cpu, err = f.result()
        dirs[name] = runs / "tier4" / name
        res.timings_s[f"tier 4 run {name}"] = wall
        res.cpu_s[f"tier 4 run {name}"] = cpu
        if err:
            errors[name] = err
        harness.log(f"tier 4 run {name}: {'failed: ' + err if err else 'done'} "
                    f"({wall:.1f} s wall, {cpu:.1f} s CPU)")
    chk, data = tier4.evaluate(names, dirs, errors, log=harness.log)
    res.checks += chk
    res.tier4 = data
    res.timings_s["tier 4 (wall, in parallel with tiers 1-3)"] = time.perf_counter() - t4_start
    if res.tier3 is not None:
        r_bar = scene.grains.mean_radius()
        for e in names:
            if e == "reference":
                continue
            nm = tier4.run_names(e)
            if nm["engine"] in errors or nm["reference"] in errors:
                continue
            try:
                h, steps, d = tier4.horizon(dirs[nm["reference"]], dirs[nm["engine"]], r_bar)
            except (DrumgenError, ValueError) as exc:
                harness.log(f"tier 3 horizon {e}: {exc}")
                continue
            res.tier3.horizon[e] = h
            s0, d0 = res.tier3.curves.get(e, ([], []))
            last = s0[-1] if s0 else 0
            keep = steps > last
            res.tier3.curves[e] = (list(s0) + [int(s) for s in steps[keep]],
                                   list(d0) + [float(x) for x in d[keep]])
            for c in res.checks:
                if c.tier == 3 and c.engine == e:
                    c.details.update(horizon_steps=h, horizon_searched_steps=int(steps[-1]),
                                     horizon_time_s=None if h is None else h * scene.run.dt,
                                     horizon_resolution_steps=int(steps[1] - steps[0])
                                     if steps.size > 1 else None)


def _fidelity(res: Results, scene: Scene, packing: Packing, names: list[str]) -> None:
    for e in names:
        if e == "reference":
            continue
        try:
            res.fidelity[e] = list(fidelity(scene, e, packing))
            state = random_state_for(e, baseline_scene(engine_scene(scene, e), e), packing, 0)
            res.law_differences[e] = law_differences(engine_scene(scene, e), e, state)
        except DrumgenError as exc:
            res.notes.append(f"fidelity of {e}: {exc}")


def _write(res: Results) -> None:
    C.write(res.out / COMPARISON_JSON, res.checks, scene=res.scene.name,
            scene_sha256=res.scene.sha256(), engines=res.engines, tiers=res.tiers,
            versions=res.versions, passed=res.passed, timings_s=res.timings_s,
            cpu_s=res.cpu_s,
            horizon_steps=(res.tier3.horizon if res.tier3 is not None else None))
    write(res)


