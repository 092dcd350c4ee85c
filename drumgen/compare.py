"""``drumgen compare SCENE --engines reference,lammps,liggghts --out DIR [--tiers 1,2,3,4]``:
cross-validate the engines on one scene and write the report.

Every engine starts from the same state (the scene's settled packing, :func:`drumgen.settle.
start_state`) and is compared with the reference running that engine's own law
(:func:`drumgen.crossval.runs.baseline_scene`), tier by tier (``../shared/DESIGN.md``):

1. forces (:mod:`drumgen.crossval.tier1`), 2. analytic few-body cases
(:mod:`drumgen.crossval.tier2`), 3. short trajectories (:mod:`drumgen.crossval.tier3`),
4. ensembles with a power check (:mod:`drumgen.crossval.tier4`).

The tier-4 runs (the long ones: each deck engine, the reference with its law, the engine with
μ halved) run in a pool of worker processes (one per CPU, ``DRUMGEN_COMPARE_WORKERS`` to
override) while tiers 1-3 run in this process; tier 3's horizon is read from the tier-4 runs
(which start from the same state) when tier 4 is selected.

Clump scenes (``grains.model = "clumps"``) go to :mod:`drumgen.compare_clumps` (the tiers that
apply to clumps, and a table of those that do not, with the reasons).

Outputs in DIR: ``comparison.json`` (``{"checks": [...]}``, :mod:`drumgen.crossval.checks`),
``report.md``, ``report.html`` (self-contained), the PNGs, and ``runs/`` (every run directory).
Returns True iff every check passed; bad input raises :class:`~drumgen.errors.DrumgenError`
(the CLI's exit 2), a missing engine binary included (checked before any work).
"""

from __future__ import annotations

import logging
import os
import shutil
import time
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

from drumgen.crossval import checks as C
from drumgen.crossval.results import Results
from drumgen.crossval.runs import ENGINES
from drumgen.errors import DrumgenError
from drumgen.packing import Packing
from drumgen.scene import Scene

COMPARISON_JSON = "comparison.json"
RUNS = "runs"
MARKER = ".drumgen-compare"
ALL_TIERS = (1, 2, 3, 4)

_logger = logging.getLogger(__name__)


def parse_engines(engines: list[str] | str) -> list[str]:
    """The engine list, validated (known names, no repeats, at least one)."""
    names = [e.strip() for e in (engines.split(",") if isinstance(engines, str) else engines)
             if e.strip()]
    if not names:
        raise DrumgenError(f"--engines: empty (allowed: a comma-separated subset of "
                           f"{', '.join(ENGINES)})")
    for e in names:
        if e not in ENGINES:
            raise DrumgenError(f"--engines: {e!r} unknown (allowed: {', '.join(ENGINES)})")
    if len(set(names)) != len(names):
        raise DrumgenError(f"--engines: {','.join(names)} names an engine twice")
    return names


def parse_tiers(tiers: str | list[int]) -> list[int]:
    """The tier list (``"1,2,3,4"``), validated."""
    if isinstance(tiers, str):
        parts = [t.strip() for t in tiers.split(",") if t.strip()]
        try:
            vals = [int(t) for t in parts]
        except ValueError:
            raise DrumgenError(f"--tiers: {tiers!r} (allowed: a comma-separated subset of "
                               "1,2,3,4)") from None
    else:
        vals = list(tiers)
    if not vals or any(t not in ALL_TIERS for t in vals):
        raise DrumgenError(f"--tiers: {tiers!r} (allowed: a comma-separated subset of 1,2,3,4)")
    return sorted(set(vals))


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


def _prepare_out(out: Path) -> Path:
    out = Path(out)
    if out.exists() and any(out.iterdir()) and not (out / MARKER).exists():
        raise DrumgenError(f"--out: {out} exists and is not a drumgen compare folder "
                           "(choose an empty or new folder)")
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("drumgen compare output folder\n")
    runs = out / RUNS
    if runs.exists():
        shutil.rmtree(runs)
    runs.mkdir()
    return out


def _log(msg: str) -> None:
    _logger.info("%s", msg)


def _workers() -> int:
    env = os.environ.get("DRUMGEN_COMPARE_WORKERS")
    if env:
        try:
            n = int(env)
        except ValueError:
            raise DrumgenError(f"DRUMGEN_COMPARE_WORKERS = {env!r} (allowed: an integer >= 1)"
                               ) from None
        if n < 1:
            raise DrumgenError(f"DRUMGEN_COMPARE_WORKERS = {env!r} (allowed: an integer >= 1)")
        return n
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and of its finished children."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def tier4_job(name: str, engine: str, scene: Scene, out: str, packing: Packing
              ) -> tuple[str, float, float, str | None]:
    """One tier-4 run and its observables (in a worker process): (name, wall s, CPU s,
    error)."""
    import warnings

    from drumgen.crossval.runs import run
    from drumgen.crossval.tier4 import NEEDED
    from drumgen.observables.run import observe_run

    t0, c0 = time.perf_counter(), cpu_seconds()
    err = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run(engine, scene, Path(out), packing)
            observe_run(Path(out), names=list(NEEDED))
    except DrumgenError as exc:
        err = str(exc)
    return name, time.perf_counter() - t0, cpu_seconds() - c0, err


def run_compare(scene_path: Path, engines: list[str] | str, out: Path,
                tiers: str | list[int] = "1,2,3,4") -> bool:
    """Run the comparison (module docstring); True iff every check passed. Prints the
    checks that did not pass."""
    # the report's code is loaded now, not after the runs: a comparison writes its report with
    # the code it started with, even if the package's files change while it runs
    import drumgen.report.compare  # noqa: F401
    from drumgen.scene import load_scene
    from drumgen.settle import start_state

    t_start, c_start = time.perf_counter(), cpu_seconds()
    scene_path = Path(scene_path)
    names = parse_engines(engines)
    tier_list = parse_tiers(tiers)
    if not any(e != "reference" for e in names) and 2 not in tier_list:
        raise DrumgenError(f"--tiers {','.join(map(str, tier_list))} with --engines "
                           f"{','.join(names)}: no check to run (tiers 1, 3 and 4 compare a deck "
                           "engine, lammps or liggghts, with the reference)")
    scene = load_scene(scene_path)
    _check_scene(scene, scene_path)
    if scene.grains.model == "clumps":  # drumgen.compare_clumps: the tiers that apply
        from drumgen.compare_clumps import run_compare_clumps

        return run_compare_clumps(scene, scene_path, names, tier_list, Path(out))
    if 4 in tier_list:
        from drumgen.crossval.tier4 import jobs as tier4_jobs

        t4_jobs = tier4_jobs(scene, names)  # validates the integrator before any work
    else:
        t4_jobs = []
    from drumgen.crossval.runs import preflight

    versions = preflight(names)
    out = _prepare_out(Path(out))
    runs = out / RUNS
    res = Results(scene=scene, scene_path=scene_path, out=out, engines=names, tiers=tier_list,
                  versions=versions)
    t0 = time.perf_counter()
    packing = start_state(scene)
    res.timings_s["start state (settle)"] = time.perf_counter() - t0
    _log(f"compare {scene.name}: {packing.n} atoms, engines {', '.join(names)}, tiers "
         f"{','.join(map(str, tier_list))}")

    pool: ProcessPoolExecutor | None = None
    futures: list[Future] = []
    t4_start = time.perf_counter()
    if t4_jobs:
        workers = min(_workers(), len(t4_jobs))
        pool = ProcessPoolExecutor(max_workers=workers)
        for name, engine, sc in t4_jobs:
            futures.append(pool.submit(tier4_job, name, engine, sc, str(runs / "tier4" / name),
                                       packing))
        _log(f"tier 4: {len(t4_jobs)} runs in {workers} worker processes")
    try:
        _tiers_1_to_3(res, scene, packing, names, tier_list, runs, bool(t4_jobs))
        _accuracy(res)  # while the tier-4 runs go on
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
    res.cpu_s["total (this process and every child)"] = cpu_seconds() - c_start
    _write(res)
    _print_result(res)
    return res.passed


def _tiers_1_to_3(res: Results, scene: Scene, packing: Packing, names: list[str],
                  tiers: list[int], runs: Path, have_t4: bool) -> None:
    if 1 in tiers:
        from drumgen.crossval.tier1 import run_tier1

        t0, c0 = time.perf_counter(), cpu_seconds()
        chk, results = run_tier1(scene, packing, names, runs / "tier1")
        res.checks += chk
        res.tier1 = results
        res.timings_s["tier 1"] = time.perf_counter() - t0
        res.cpu_s["tier 1"] = cpu_seconds() - c0
        _log(f"tier 1: {_counts(chk)} ({res.timings_s['tier 1']:.1f} s)")
    if 2 in tiers:
        from drumgen.crossval.tier2 import run_tier2

        t0, c0 = time.perf_counter(), cpu_seconds()
        chk, data = run_tier2(scene, names, runs / "tier2", log=_log)
        res.checks += chk
        res.tier2 = data
        res.timings_s["tier 2"] = time.perf_counter() - t0
        res.cpu_s["tier 2"] = cpu_seconds() - c0
        _log(f"tier 2: {_counts(chk)} ({res.timings_s['tier 2']:.1f} s)")
    if 3 in tiers:
        from drumgen.crossval.tier3 import run_tier3

        t0, c0 = time.perf_counter(), cpu_seconds()
        # with tier 4 the horizon comes from its runs (same start, the scene's run length);
        # without, it is searched over the scene's run length (at most HORIZON_STEPS)
        from drumgen.crossval.tier3 import HORIZON_STEPS

        chk, data = run_tier3(scene, packing, names, runs / "tier3",
                              horizon_steps=0 if have_t4 else min(HORIZON_STEPS,
                                                                  scene.run.n_steps),
                              log=_log)
        res.checks += chk
        res.tier3 = data
        res.timings_s["tier 3"] = time.perf_counter() - t0
        res.cpu_s["tier 3"] = cpu_seconds() - c0
        _log(f"tier 3: {_counts(chk)} ({res.timings_s['tier 3']:.1f} s)")


def _tier4(res: Results, scene: Scene, names: list[str], futures: list[Future], runs: Path,
           t4_start: float) -> None:
    from drumgen.crossval import tier4

    errors: dict[str, str] = {}
    dirs: dict[str, Path] = {}
    for f in futures:
        name, wall, cpu, err = f.result()
        dirs[name] = runs / "tier4" / name
        res.timings_s[f"tier 4 run {name}"] = wall
        res.cpu_s[f"tier 4 run {name}"] = cpu
        if err:
            errors[name] = err
        _log(f"tier 4 run {name}: {'failed: ' + err if err else 'done'} ({wall:.1f} s wall, "
             f"{cpu:.1f} s CPU)")
    chk, data = tier4.evaluate(names, dirs, errors, log=_log)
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
                _log(f"tier 3 horizon {e}: {exc}")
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
    from drumgen.contact import fidelity
    from drumgen.crossval.lawdiff import law_differences
    from drumgen.crossval.runs import baseline_scene, engine_scene
    from drumgen.crossval.tier1 import random_state_for

    for e in names:
        if e == "reference":
            continue
        try:
            res.fidelity[e] = list(fidelity(scene, e, packing))
            state = random_state_for(e, baseline_scene(engine_scene(scene, e), e), packing, 0)
            res.law_differences[e] = law_differences(engine_scene(scene, e), e, state)
        except DrumgenError as exc:
            res.notes.append(f"fidelity of {e}: {exc}")


def _accuracy(res: Results) -> None:
    t0, c0 = time.perf_counter(), cpu_seconds()
    try:
        from drumgen.bench.accuracy import small_study  # type: ignore[attr-defined]
    except ImportError:
        res.accuracy_note = ("The small accuracy study (drumgen.bench.accuracy.small_study, the "
                             "accuracy issue) is not built yet.")
        return
    try:
        res.accuracy = small_study(res.out / "accuracy")
    except DrumgenError as exc:
        res.accuracy_note = f"The small accuracy study failed: {exc}"
    res.timings_s["accuracy study"] = time.perf_counter() - t0
    res.cpu_s["accuracy study"] = cpu_seconds() - c0
    _log(f"accuracy study: {res.timings_s['accuracy study']:.1f} s")


def _counts(checks: list[C.Check]) -> str:
    n = {s: sum(c.status == s for c in checks) for s in C.STATUSES}
    return ", ".join(f"{v} {k}" for k, v in n.items() if v) or "no checks"


def _write(res: Results) -> None:
    from drumgen.report.compare import write

    C.write(res.out / COMPARISON_JSON, res.checks, scene=res.scene.name,
            scene_sha256=res.scene.sha256(), engines=res.engines, tiers=res.tiers,
            versions=res.versions, passed=res.passed, timings_s=res.timings_s,
            cpu_s=res.cpu_s,
            horizon_steps=(res.tier3.horizon if res.tier3 is not None else None))
    write(res)


def _print_result(res: Results) -> None:
    bad = [c for c in res.checks if not c.passed]
    for c in bad:
        print(c.line())
    n = len(res.checks)
    cpu = next(iter(v for k, v in res.cpu_s.items() if k.startswith("total")), float("nan"))
    print(f"{res.out}: {n - len(bad)} of {n} checks passed; report {res.out / 'report.html'} "
          f"({res.timings_s['total']:.0f} s wall, {cpu:.0f} s CPU)")
