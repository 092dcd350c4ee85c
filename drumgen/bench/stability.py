"""The stability suite: hard cases stay numerically stable (``drumgen bench stability --out DIR``).

Every case of ``validation/hard_cases/`` (:mod:`drumgen.bench.stability_cases`) runs on the
reference DEM with Gear and velocity Verlet and on LAMMPS and LIGGGHTS (velocity Verlet; their
Gear rows are ``not_applicable``), each through the engine's own ``run``, so the runtime watch
(:mod:`drumgen.engines.watch`: finite, inside the drum, overlaps, energy within the work bound)
guards
every row, and the named figure of the case is computed from the run's dump
(:mod:`drumgen.bench.stability_figures`).

One row per case × engine × integrator: ``case, engine, integrator, outcome, expected, figure,
figure_expected, passed`` (+ ``figure_ratio``: the figure over its limit, ≤ 1 within it, NaN
where the row has no numeric figure; ``dt_s, steps, wall_s, detail``). ``outcome`` is
``stable`` (the run completed and the watch saw nothing), ``refused`` (the dt guard),
``rejected`` (scene validation), ``not_applicable`` (the engine cannot express the row) or
``unstable`` (the watch or the engine stopped the run); ``passed``: outcome as expected and
the figure within its tolerance. Written to DIR: ``stability.csv``, ``stability.md``,
``stability.json`` and ``summary.md`` (:func:`summary_markdown`: per case the rows, how many
passed and the worst figure against its expected value); run directories under ``DIR/runs/``.

Default size: CI (``full=False``); ``full=True`` runs the full sizes (case 5 at every degree,
case 6 with 200 discs for 1e6 steps). Rows run in parallel on ``$DRUMGEN_BENCH_WORKERS``
processes (default 2).
"""

from __future__ import annotations

import math
import os
import shutil
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_all_start_methods, get_context
from pathlib import Path
from typing import Any

import pandas as pd

from drumgen.bench import stability_figures as fig
from drumgen.bench.stability_cases import (
    GEAR_DT_FRACTION,
    INTEGRATORS,
    OUTCOMES,
    Case,
    cases,
    hard_cases_dir,
    tangential_start,
)
from drumgen.core.atomic import write_json, write_text
from drumgen.core.errors import DtGuardError, EngineError, SceneError
from drumgen.engines import ENGINES, get_engine
from drumgen.engines.lammps import contact as cl
from drumgen.engines.lammps.contact import LawNotExpressible
from drumgen.engines.liggghts import contact as cg
from drumgen.engines.settle import start_state, wall_types_of
from drumgen.model import effects as physics
from drumgen.model.atom_types import atom_types
from drumgen.model.packing import Packing, make_packing
from drumgen.scene import derived, load_scene

TABLE_CSV = "stability.csv"
TABLE_MD = "stability.md"
RESULT_JSON = "stability.json"
SUMMARY_MD = "summary.md"
COLUMNS = ("case", "engine", "integrator", "outcome", "expected", "figure", "figure_expected",
           "passed", "figure_ratio", "dt_s", "steps", "wall_s", "detail")


@dataclass(frozen=True)
class Job:
    """One row to run: a case on one engine with one integrator."""

    key: str
    full: bool
    engine: str
    integrator: str
    start: str | None  # a packing dump (settled start state) or None: the scene's packing

    @property
    def case(self) -> Case:
        return next(c for c in cases(self.full) if c.key == self.key)

    @property
    def slug(self) -> str:
        return f"{self.case.key}-{self.engine}-{self.integrator}"


# --------------------------------------------------------------------------------------
# One row
# --------------------------------------------------------------------------------------


def _row(job: Job, **kw: Any) -> dict[str, Any]:
    row = {"case": job.case.title, "key": job.case.key, "engine": job.engine,
           "integrator": job.integrator, "outcome": "", "expected": job.case.expected,
           "figure": "", "figure_expected": job.case.figure_expected, "passed": False,
           "figure_ratio": math.nan, "dt_s": math.nan, "steps": 0, "wall_s": 0.0, "detail": "",
           "numbers": {}}
    row.update(kw)
    return row


def _variant(scene: Any, job: Job, packing: Any) -> tuple[Any, dict[str, Any]]:
    """The scene as this row runs it, and what the evaluators need to know."""
    case = job.case
    run = scene.run
    upd: dict[str, Any] = {"integrator": job.integrator}
    with_integrator = scene.model_copy(update={"run": run.model_copy(update=upd)})
    info: dict[str, Any] = {"inertia_factor": derived.inertia_factor(scene), "dt_factor": 1.0}
    rep = physics.critical_time_step(with_integrator, packing)
    info["dt_crit"] = rep.dt_crit
    info["binding"] = rep.binding.effect
    info["omega_max"] = next((lim.rate for lim in rep.limits if lim.effect == "normal_elastic"),
                             0.0)
    dt, steps, every = run.dt, run.n_steps, scene.outputs.dump_every
    if "dt_factor" in case.variant:
        info["dt_factor"] = case.variant["dt_factor"]
        info["dt_limit"] = rep.dt_crit
        dt = case.variant["dt_factor"] * rep.dt_crit
    elif job.integrator == "gear":
        new = min(dt, GEAR_DT_FRACTION * rep.dt_crit)
        if not case.keep_steps and new < dt:
            scale = dt / new
            every = max(1, round(every * scale))
            steps = every * math.ceil(steps * scale / every)
        dt = new
    upd.update(dt=dt, steps=steps, duration=None, checkpoint_every=steps)
    out = scene.model_copy(update={
        "run": run.model_copy(update=upd),
        "outputs": scene.outputs.model_copy(update={"dump_every": every})})
    info.update(dt=dt, steps=steps)
    return out, info


def _k_eff(scene: Any, packing: Any, engine: str) -> tuple[float, float]:
    """The Hertz prefactors (N/m^1.5) the engine applies to a pair of the packing's first radius
    and to that grain on the wall: Y (reference, the paper's law), K sqrt(R_eff) (LAMMPS, its
    own coefficients), kn sqrt(R*) (LIGGGHTS)."""
    r = float(packing.radius[0])
    if engine == "lammps":
        co = cl.coefficients(scene, packing)
        k = co["pairs"][0].K * math.sqrt(cl.effective_radius(r, r))
        kw = co["walls"][0].K * math.sqrt(cl.wall_effective_radius(r, scene.drum.radius))
        return k, kw
    if engine == "liggghts":
        props = cg.pair_coefficients(scene, packing)
        kn = props["kn"]
        nt = kn.shape[0]
        col = (atom_types(scene).wall_type or nt) - 1
        return float(kn[0, 0]) * math.sqrt(r / 2.0), float(kn[0, col]) * math.sqrt(r)
    wc = scene.drum.wall_contact
    return scene.contact.youngs, wc.youngs if wc is not None else scene.contact.youngs


def run_job(job: Job, scene_dir: str, work: str) -> dict[str, Any]:
    """Run one row and judge it (in a worker process)."""
    case = job.case
    t0 = time.perf_counter()
    path = Path(scene_dir) / case.scene
    try:
        scene = load_scene(path)
    except SceneError as exc:
        msg = str(exc).replace(str(Path(scene_dir)) + os.sep, "")
        text, ok, nums = (case.evaluate(msg) if case.evaluate else (msg, True, {}))
        return _row(job, outcome="rejected", figure=text, passed=case.expected == "rejected"
                    and ok, numbers=nums, wall_s=time.perf_counter() - t0)
    if job.engine != "reference" and job.integrator != "verlet":
        return _row(job, outcome="not_applicable", expected="not_applicable", figure="-",
                    figure_expected="-", passed=True,
                    detail=f"{job.engine} integrates with velocity Verlet only")
    try:
        return _run_and_judge(job, scene, Path(work), t0)
    except Exception as exc:
        tb = traceback.format_exc(limit=3).strip().splitlines()[-1]
        return _row(job, outcome="unstable", figure=f"exception: {exc}", passed=False,
                    detail=tb, wall_s=time.perf_counter() - t0)


def _run_and_judge(job: Job, scene: Any, work: Path, t0: float) -> dict[str, Any]:
    case = job.case
    packing = (Packing.read(job.start, wall_types_of(scene)) if job.start
               else make_packing(scene))
    if case.key.startswith("04"):
        packing = tangential_start(scene, packing, job.engine)
    scene_v, info = _variant(scene, job, packing)
    info["engine"] = job.engine
    info["grains"] = packing.grain_mask
    out = work / job.slug
    if out.exists():
        shutil.rmtree(out)
    allow = bool(case.variant.get("allow_unstable"))
    engine = get_engine(job.engine)
    base = {"dt_s": info["dt"], "steps": info["steps"]}
    try:
        extra = {"track_energy": case.rotating} if job.engine == "reference" else {}
        manifest = engine.run(scene_v, out, packing=packing, allow_unstable_dt=allow,
                              progress=False, **extra)
    except DtGuardError as exc:
        msg = str(exc)
        ok = "exceeds the critical time step" in msg and info["binding"] in msg
        return _row(job, outcome="refused", figure=f"guard: {msg}", passed=(
            case.expected == "refused" and ok), wall_s=time.perf_counter() - t0, **base,
            numbers={"dt_crit_s": info["dt_crit"], "binding": info["binding"]})
    except LawNotExpressible as exc:
        return _row(job, outcome="not_applicable", expected="not_applicable", figure="-",
                    figure_expected="-", passed=True, detail=str(exc), **base)
    except EngineError as exc:
        return _row(job, outcome="unstable", figure=str(exc), passed=case.expected == "unstable",
                    wall_s=time.perf_counter() - t0, **base)
    wall = time.perf_counter() - t0
    if not manifest.get("completed"):
        return _row(job, outcome="unstable", figure=str(manifest.get("failure")),
                    passed=case.expected == "unstable", wall_s=wall, **base,
                    detail=f"run directory {out}")
    if case.evaluate is None:
        return _row(job, outcome="stable", figure="-", passed=case.expected == "stable",
                    wall_s=wall, **base)
    if case.key == "10":
        info["k_eff"] = _k_eff(scene_v, packing, job.engine)
    series = fig.load_series(out / manifest["dumps"][0], info["dt"])
    text, ok, nums = case.evaluate(scene_v, series, info)
    nums["watch_states"] = manifest.get("watch", {}).get("states_checked")
    return _row(job, outcome="stable", figure=text, passed=case.expected == "stable" and ok,
                figure_ratio=float(nums.get("ratio", math.nan)), numbers=nums, wall_s=wall,
                **base)


# --------------------------------------------------------------------------------------
# The table
# --------------------------------------------------------------------------------------

#: Relative cost of a row (for scheduling the longest first).
_COST = {"06": 60, "08": 40, "10": 12, "09b": 12, "02": 8, "03": 8, "07c": 6, "05": 3, "01": 3,
         "09a": 2, "04a": 1, "04b": 1, "04c": 1}


def _jobs(selected: list[Case], starts: dict[str, str | None], full: bool) -> list[Job]:
    jobs = [Job(c.key, full, e, i, starts.get(c.key)) for c in selected for e in ENGINES
            for i in INTEGRATORS]

    def cost(j: Job) -> float:
        c = _COST.get(j.key, 1)
        if j.engine != "reference":
            c *= 0.1 if j.integrator == "verlet" else 0.0
        elif j.integrator == "gear":
            c *= 3
        return -c

    return sorted(jobs, key=cost)


def _starts(selected: list[Case], scene_dir: Path, work: Path) -> dict[str, str | None]:
    """Settle the scenes that have a [settle] block once (shared by all their rows)."""
    out: dict[str, str | None] = {}
    done: dict[str, str] = {}
    for c in selected:
        try:
            scene = load_scene(scene_dir / c.scene)
        except SceneError:
            out[c.key] = None
            continue
        if scene.settle is None:
            out[c.key] = None
            continue
        if c.scene not in done:
            path = work / "starts" / f"{Path(c.scene).stem}.dump"
            path.parent.mkdir(parents=True, exist_ok=True)
            start_state(frictionless(scene) if c.settle_frictionless else scene).write(path)
            done[c.scene] = str(path)
        out[c.key] = done[c.scene]
    return out


def frictionless(scene: Any) -> Any:
    """``scene`` with μ = γ_S = 0 for grains and wall (for settling a bed that can rest)."""
    c = scene.contact.model_copy(update={"mu": 0.0, "gamma_s": 0.0})
    wc = scene.drum.wall_contact
    drum = scene.drum if wc is None else scene.drum.model_copy(
        update={"wall_contact": wc.model_copy(update={"mu": 0.0, "gamma_s": 0.0})})
    return scene.model_copy(update={"contact": c, "drum": drum})


def markdown(df: pd.DataFrame, summary: dict[str, Any]) -> str:
    """The table as Markdown, with a one-line summary above it."""
    cols = ["case", "engine", "integrator", "outcome", "expected", "figure", "figure_expected",
            "passed"]
    lines = [
        "# drumgen bench stability",
        "",
        f"{summary['rows']} rows, {summary['passed_rows']} passed, {summary['failed_rows']} "
        f"failed; size {summary['size']}; wall time {summary['wall_s']:.0f} s on "
        f"{summary['workers']} workers.",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    for _, r in df.iterrows():
        cells = [str(r[c]).replace("|", "\\|") for c in cols]
        cells[-1] = "yes" if r["passed"] else "**no**"
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "outcome: `stable` (completed, the runtime watch saw no NaN/inf, no grain outside the "
        "drum, no overlap deeper than 0.25 R, kinetic energy within the work put in), "
        "`refused` (dt guard), `rejected` (scene validation), `not_applicable` (LAMMPS and "
        "LIGGGHTS have no Gear), `unstable` (the watch or the engine stopped the run). "
        "Scenes and what each figure means: validation/hard_cases/README.md.",
    ]
    return "\n".join(lines) + "\n"


def _passed(col: pd.Series) -> pd.Series:
    """The ``passed`` column as booleans (bools, or the strings of a CSV read as text)."""
    if col.dtype == bool:
        return col
    return col.astype(str).str.strip().str.lower().isin(("true", "yes", "1"))


def _worst(rows: pd.DataFrame) -> pd.Series:
    """The row of one case to show: the first that failed, else the one with the largest
    figure_ratio, else the first with a figure."""
    failed = rows[~_passed(rows["passed"])]
    if len(failed):
        return failed.iloc[0]
    if "figure_ratio" in rows:
        ratio = pd.to_numeric(rows["figure_ratio"], errors="coerce")
        if ratio.notna().any():
            return rows.loc[ratio.idxmax()]
    with_figure = rows[rows["figure"].astype(str) != "-"]
    return (with_figure if len(with_figure) else rows).iloc[0]


def summary_markdown(table: pd.DataFrame) -> str:
    """A short Markdown summary of a stability table (the CSV's columns; ``figure_ratio`` is
    used when present): one line per case with its rows, how many passed, and its worst row
    (the first failure, else the largest figure/limit ratio) with that row's figure against the
    case's expected figure. For the CI log and the ``drumgen compare`` report."""
    n = len(table)
    passed = int(_passed(table["passed"]).sum()) if n else 0
    lines = [
        f"**Stability: {passed}/{n} rows passed**"
        + ("" if passed == n else f" ({n - passed} failed)") + ".",
        "",
        "| case | rows | passed | worst row | outcome | figure | expected | figure/limit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for case, rows in table.groupby("case", sort=False):
        r = _worst(rows)
        ok = int(_passed(rows["passed"]).sum())
        ratio = pd.to_numeric(pd.Series([r.get("figure_ratio", math.nan)]),
                              errors="coerce").iloc[0]
        cells = [str(case), str(len(rows)), str(ok) if ok == len(rows) else f"**{ok}**",
                 f"{r['engine']}/{r['integrator']}", str(r["outcome"]), str(r["figure"]),
                 str(r["figure_expected"]), "-" if pd.isna(ratio) else f"{ratio:.3g}"]
        lines.append("| " + " | ".join(c.replace("|", "\\|").replace("\n", " ")
                                        for c in cells) + " |")
    lines += ["", "figure/limit: the worst row's figure over its limit (<= 1 is within it)."]
    return "\n".join(lines) + "\n"


def run(out: Path, full: bool = False, *, keys: list[str] | None = None,
        workers: int | None = None) -> dict[str, Any]:
    """Run the suite into ``out``; returns the result (``passed``: every row passed).
    ``keys``: only these cases (e.g. ``["01", "04a"]``); ``workers``: processes."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    scene_dir = hard_cases_dir()
    selected = [c for c in cases(full) if keys is None or c.key in keys]
    work = out / "runs"
    work.mkdir(exist_ok=True)
    starts = _starts(selected, scene_dir, work)
    jobs = _jobs(selected, starts, full)
    n_workers = workers or int(os.environ.get("DRUMGEN_BENCH_WORKERS", "2"))
    rows: list[dict[str, Any]] = []
    if n_workers <= 1:
        rows = [run_job(j, str(scene_dir), str(work)) for j in jobs]
    else:
        ctx = get_context("fork" if "fork" in get_all_start_methods() else "spawn")
        with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx) as ex:
            futures = [ex.submit(run_job, j, str(scene_dir), str(work)) for j in jobs]
            rows = [f.result() for f in futures]
    unknown = sorted({r["outcome"] for r in rows} - set(OUTCOMES))
    if unknown:
        raise AssertionError(f"stability rows with outcomes {unknown} (allowed: {OUTCOMES})")
    order = {c.key: k for k, c in enumerate(selected)}
    rows.sort(key=lambda r: (order[r["key"]], ENGINES.index(r["engine"]),
                             INTEGRATORS.index(r["integrator"])))
    df = pd.DataFrame(rows)
    wall = time.perf_counter() - t0
    n_pass = int(df["passed"].sum()) if len(df) else 0
    summary = {"rows": len(df), "passed_rows": n_pass, "failed_rows": len(df) - n_pass,
               "size": "full" if full else "ci", "wall_s": wall, "workers": n_workers}
    table = df[list(COLUMNS)]
    tmp = out / f".{TABLE_CSV}.tmp"
    table.to_csv(tmp, index=False)
    tmp.replace(out / TABLE_CSV)
    write_text(out / TABLE_MD, markdown(df, summary))
    write_text(out / SUMMARY_MD, summary_markdown(table))
    result = {"passed": bool(len(df) and n_pass == len(df)), **summary,
              "table": str(out / TABLE_CSV), "markdown": str(out / TABLE_MD),
              "summary": str(out / SUMMARY_MD),
              "rows_detail": [{k: v for k, v in r.items()} for r in rows]}
    write_json(out / RESULT_JSON, result)
    return result
