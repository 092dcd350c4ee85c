"""``drumgen sweep carry DIR --to DEST``: a sweep's small, resumable state, to continue it on
another machine or later, after its dumps are gone.

A sweep of the paper's size takes tens of hours; a machine's availability (or a cluster allocation
whose scratch is purged) often ends long before. ``carry`` keeps what continuing needs and what the
results need, and nothing of size:

1. every point that is not complete and has frames in its dump gets those frames recorded as a
   segment (:func:`drumgen.observables.run.record_segment`: the rows its observables need),
   so its dumps may go;
2. ``DEST`` receives the plan (``sweep.json``, ``base.toml``, ``scenes/``, the start states),
   and per point:

   * complete: ``observables.csv``, ``summary.json``, ``manifest.json``, ``scene.toml``,
     ``avalanches.csv`` (what ``drumgen sweep collect`` and the report need), and for the
     plan's lowest- and highest-|Ω| points their figures (PNG);
   * not complete: ``manifest.json``, ``scene.toml``, the newest restart file (LAMMPS;
     LIGGGHTS with its seal) or checkpoint (reference) and the ``segments/``;
   * not started: nothing.

   A file that ``DIR`` no longer has but ``DEST`` holds from an earlier carry (a point
   completed before an earlier carry, restored without its figures) is kept, and so are the
   files at ``DEST``'s top that carry does not write (e.g. a diagnostic's table).
3. ``DEST`` is collected (:func:`drumgen.sweep.collect.collect`: ``sweep.csv``, ``fit.json``,
   plots; unfinished points are listed ``incomplete`` or ``pending``), and the figures of the
   lowest- and highest-|Ω| points are copied to ``DEST/figures/{low,high}_<figure>.png``.

``DEST`` is itself a sweep folder: copy it to scratch space and ``drumgen sweep --resume`` it
(complete points are not rerun, partial ones continue from their restart file, and their
final observation joins the carried segments). Everything is written to a temporary folder
moved into place.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from drumgen.core.atomic import atomic_dir
from drumgen.core.errors import DrumgenError
from drumgen.engines import get_engine, rundir
from drumgen.engines.liggghts.restart import SEAL_SUFFIX
from drumgen.observables.run import record_segment
from drumgen.observables.segments import SEGMENTS
from drumgen.sweep import plan as sweep_plan
from drumgen.sweep.collect import collect
from drumgen.sweep.point import point_lock

#: The files of a complete point that the results need.
DONE_FILES = ("observables.csv", "summary.json", "manifest.json", "scene.toml",
              "avalanches.csv")
#: The figures kept for the lowest- and highest-|Ω| points (written by ``drumgen observe``).
FIGURES = ("snapshot.png", "traces.png", "convection.png", "spacetime.png", "theta_speed.png",
           "series.png")
#: The files of an unfinished point besides its restart file and segments.
PARTIAL_FILES = ("manifest.json", "scene.toml")
FIGURES_DIR = "figures"


def _restart_file(engine: str, point_dir: Path) -> str | None:
    mod = get_engine(engine)
    if engine == "lammps":
        try:
            return str(mod.latest_restart(point_dir)[0])
        except DrumgenError:
            return None
    if engine == "liggghts":
        got = mod.latest_restart(point_dir)
        return None if got is None else str(got[0])
    if engine == "reference":
        name = mod.CHECKPOINT_FILE
        return name if (point_dir / name).is_file() else None
    return None


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    if src.is_dir():
        shutil.copytree(src, dst)
    else:
        shutil.copy2(src, dst)


def _first(name: str, *dirs: Path | None) -> Path | None:
    for d in dirs:
        if d is not None and (d / name).exists():
            return d / name
    return None


def carry(sweep_dir: str | Path, dest: str | Path) -> dict[str, Any]:
    """Carry the sweep in ``sweep_dir`` to ``dest`` (module docstring). Returns per point its
    state and what was kept, and the files and bytes written."""
    plan = sweep_plan.load(sweep_dir)
    dest = Path(dest)
    if dest.resolve() == plan.dir.resolve():
        raise DrumgenError(f"--to: {dest} is the sweep folder itself (give another folder)")
    old = sweep_plan.load(dest) if (dest / sweep_plan.PLAN).is_file() else None
    if old is not None and old.data.get("points") != plan.data.get("points"):
        raise DrumgenError(f"--to: {dest} holds another sweep's plan (carry into a new folder)")
    by_omega = sorted(plan.points, key=lambda p: abs(float(p["omega_rad_per_s"])))
    figure_points = {by_omega[0]["name"]: "low", by_omega[-1]["name"]: "high"}
    report: dict[str, Any] = {"points": {}, "segments_recorded": []}
    with atomic_dir(dest) as tmp:
        for name in (sweep_plan.PLAN, sweep_plan.BASE, sweep_plan.SCENES, sweep_plan.START,
                     sweep_plan.STARTS):
            src = _first(name, plan.dir)
            if src is not None:
                _copy(src, tmp / name)
        for p in plan.points:
            state = sweep_plan.point_state(plan, p)
            here = plan.point_dir(p)
            before = dest / p["dir"] if old is not None else None
            out = tmp / p["dir"]
            kept: list[str] = []
            if state == sweep_plan.DONE:
                names = [*DONE_FILES, *(FIGURES if p["name"] in figure_points else ())]
                for n in names:
                    src = _first(n, here, before)
                    if src is not None:
                        _copy(src, out / n)
                        kept.append(n)
            elif state == sweep_plan.PARTIAL:
                with point_lock(plan, p):  # refused while the point runs
                    kept = _carry_partial(plan, p, before, out, report)
            report["points"][p["name"]] = {"state": state, "kept": kept}
        if old is not None:  # what else DEST holds at its top (e.g. a diagnostic's table)
            for f in dest.iterdir():
                if not f.name.startswith(".") and not (tmp / f.name).exists() \
                        and f.name not in (sweep_plan.POINTS, FIGURES_DIR):
                    _copy(f, tmp / f.name)
        collect(tmp)
        figures = tmp / FIGURES_DIR
        for p in plan.points:
            tag = figure_points.get(p["name"])
            if tag is None:
                continue
            for n in FIGURES:
                f = tmp / p["dir"] / n
                if f.is_file():
                    figures.mkdir(exist_ok=True)
                    shutil.copy2(f, figures / f"{tag}_{n}")
    files = [f for f in dest.rglob("*") if f.is_file()]
    report["files"] = len(files)
    report["bytes"] = sum(f.stat().st_size for f in files)
    return report


def _carry_partial(plan: sweep_plan.Plan, p: dict[str, Any], before: Path | None, out: Path,
                   report: dict[str, Any]) -> list[str]:
    """An unfinished point: record its dump's new frames, keep its manifest, scene, segments
    and newest restart file (from ``before``, the earlier carry, where the sweep folder has
    none)."""
    here = plan.point_dir(p)
    kept: list[str] = []
    if _has_frames(here):
        seg = record_segment(here)
        if seg is not None:
            report["segments_recorded"].append(f"{p['dir']}/{SEGMENTS}/{seg.name}")
    restart = _restart_file(plan.engine, here)
    src_dir = here
    if restart is None and before is not None:
        restart, src_dir = _restart_file(plan.engine, before), before
    for n in (*PARTIAL_FILES, SEGMENTS):
        src = _first(n, here, before)
        if src is not None:
            _copy(src, out / n)
            kept.append(n)
    if restart is not None:
        _copy(src_dir / restart, out / restart)
        kept.append(restart)
        seal = src_dir / (restart + SEAL_SUFFIX)  # LIGGGHTS: the sha256 a resume checks
        if seal.is_file():
            _copy(seal, out / seal.name)
            kept.append(seal.name)
    else:
        kept.append("(no restart file: the point starts again)")
    return kept


def _has_frames(run_dir: Path) -> bool:
    """Whether the run directory lists dumps that exist and are not empty."""
    try:
        manifest = rundir.read_manifest(run_dir)
    except DrumgenError:
        return False
    paths = [run_dir / str(d) for d in manifest.get("dumps") or []]
    return bool(paths) and all(p.is_file() and p.stat().st_size > 0 for p in paths)
