"""Running a scene in LIGGGHTS: a new run, a resumed one, and batch job scripts.

:func:`run` renders the deck into the run folder and runs it under the run lifecycle
(:mod:`drumgen.lifecycle`: the folder locked and owned by the run, LIGGGHTS supervised in its
own process group). The deck writes restart files every ``checkpoint_every`` steps; the runner
seals each once it is whole (:mod:`drumgen.engines.liggghts.restart`). SIGINT, SIGTERM and
SIGHUP end LIGGGHTS at once (this build has no ``fix halt``): the manifest says
``completed: false`` and ``interrupted``, its ``steps`` the newest sealed restart file's step.

``resume=True`` (``drumgen run --resume DIR --engine liggghts``) checks the folder (engine,
scene sha256, the newest intact restart file, the dump up to it; a refusal is one line and
writes nothing), cuts the dump before the restart's step
(:func:`drumgen.dumps.truncate.truncate_from`: no frame twice, no torn frame), renders
``in.resume`` (``read_restart``, the dump appended to, ``run N upto``) and runs it to the
scene's total steps; the manifest's ``runs`` gets one entry per part, ``resumed_from`` the
restart steps, ``logs`` every part's log.

What a resume guarantees: the restart file holds the whole state of drumgen's decks
(positions, velocities, angular velocities, masses, radii, types, groups, bonds, and ``fix
move``'s reference state for the rough wall), and their contact model keeps no history
(``tangential no_history``, also on the wall), so a resumed run equals LIGGGHTS's own restart
at the same step: one deck running ``run K`` then ``run N upto`` in one process, K the
restart's step. Measured (every dump column, 2000 steps after K = 2000): bit for bit for
spheres with the primitive, mesh and rough walls and for bonded clumps, on one rank and (the
primitive wall) on two; rigid clumps within 8.7e-19 m and 1.3e-16 m/s (``fix rigid`` rebuilds
its bodies from the atoms when it is defined again, which rounds differently in the last bit).
It does not equal one uninterrupted ``run N``: each ``run`` repeats LIGGGHTS's setup, whose
force evaluation sees full-step velocities, so the dashpot forces change once at K (measured,
200 grains: positions within 1.1e-8 m, velocities within 3.2e-5 m/s 1000 steps later).
LIGGGHTS 3.8.0 also stores ``fix contacthistory`` in its restart files and says so when it
reads one back, but with ``tangential history`` (not used by drumgen) a resumed run was
measured to leave the split run by 3.2e-7 m within 100 steps: that contact history does not
survive a restart bit for bit.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_text
from drumgen.core.errors import DrumgenError, EngineError
from drumgen.core.templating import render as render_template
from drumgen.dumps.truncate import truncate_from
from drumgen.engines import rundir
from drumgen.engines.liggghts import restart as restarts
from drumgen.engines.liggghts.deck import (
    CHECK_POISSON,
    DUMP_FILE,
    ENGINE,
    ENTRY,
    FIDELITY_FILE,
    RESUME_ENTRY,
    check_materials,
    render,
)
from drumgen.engines.liggghts.log import LogState
from drumgen.engines.liggghts.process import (
    LOG_FILE,
    STDOUT_FILE,
    Execution,
    binary,
    execute,
    failure_message,
    launcher,
    version,
)
from drumgen.engines.watch import EngineMonitor, Watch
from drumgen.lifecycle.folder import RunFolder
from drumgen.lifecycle.stop import signal_name
from drumgen.model.atom_types import atom_types
from drumgen.model.effects import check_time_step
from drumgen.model.packing import Packing, unsettled_start
from drumgen.scene import Scene

_logger = logging.getLogger(__name__)

JOB_TEMPLATES = {"slurm": "liggghts/job_slurm.sh.j2"}

_HINT = "continue with drumgen run --resume"


def run(scene: Scene, out: Path, *, scene_path: Path | None = None, ranks: int = 1,
        resume: bool = False, allow_unstable_dt: bool = False, progress: bool = True,
        templates: Path | None = None,
        packing: Packing | Callable[[], Packing] | None = None,
        force: bool = False) -> dict[str, Any]:
    """Render and run the deck in the run directory ``out`` (module docstring); return the
    manifest. ``packing``: the start state (default: the generated packing), or a callable
    that settles it, called in the locked run folder
    (:func:`drumgen.engines.rundir.settled_start`: a run killed while settling resumes).
    Raises :class:`EngineError` on a LIGGGHTS ERROR (after writing the manifest); a
    run without the completion marker returns a manifest with ``completed = false``. ``force``
    empties a folder holding another run; ``resume`` continues the run in ``out`` from its
    newest intact restart file (a complete run is returned as it is)."""
    binary()
    launcher(ranks)
    return rundir.run_in_folder(
        Path(out), scene, scene_path, engine=ENGINE, engine_version=version, resume=resume,
        force=force, checkpoint=lambda o, m: restarts.check_restart(o, m, scene),
        start=packing, allow_unstable_dt=allow_unstable_dt,
        body=lambda folder, start: _run(scene, folder, ranks=ranks,
                                        allow_unstable_dt=allow_unstable_dt, progress=progress,
                                        templates=templates, packing=start))


def _timestep_check(manifest: dict[str, Any], log: LogState, every: int,
                    coeffs: dict[str, Any]) -> None:
    """Fold one part's time-step check into the manifest (the largest fractions of all parts)."""
    old = manifest.get("timestep_check") or {}
    rows = int(old.get("rows") or 0) + log.check_rows

    def most(key: str, new: float | None) -> float | None:
        have = old.get(key)
        vals = [v for v in (have, new) if v is not None]
        return max(vals) if vals else None

    check = {
        "rayleigh_fraction": most("rayleigh_fraction", log.rayleigh_fraction),
        "hertz_fraction": most("hertz_fraction", log.hertz_fraction),
        "rows": rows,
        "every_steps": every,
        "youngs_modulus_pa": check_materials(coeffs),
        "poisson_ratio": CHECK_POISSON,
        "rule": "LIGGGHTS fix check/timestep/gran: the largest dt/t_Rayleigh and dt/t_Hertz "
                "over the run's thermo rows, for the Hertz material whose normal stiffness "
                "equals the deck's",
    }
    manifest["timestep_check"] = check


def _run(scene: Scene, folder: RunFolder, *, ranks: int, allow_unstable_dt: bool,
         progress: bool, templates: Path | None, packing: Packing | None) -> dict[str, Any]:
    out = folder.dir
    resume = folder.resume
    if packing is None:
        packing = unsettled_start(scene)
    report, warning = check_time_step(scene, packing, allow_unstable=allow_unstable_dt)
    if warning:
        _logger.warning("warning: %s", warning)
    n_steps = scene.run.n_steps
    if resume:
        assert folder.manifest is not None
        manifest = dict(folder.manifest)
        manifest.setdefault("run_id", rundir.new_run_id())
        got = restarts.latest_restart(out, at_most=n_steps, warn=True)
        assert got is not None  # check_restart found it
        restart_file, start = got
        restarts.clear(out, after=start)
        # a part killed earlier is closed from the folder's file times before this one writes
        rundir.open_part(out, manifest, from_step=start, end=folder.last_write)
        truncate_from(out / DUMP_FILE, start)
        deck = render(scene, out, templates=templates, packing=packing, print_fidelity=False,
                      ranks=ranks, resume=True, restart_file=restart_file)
        part = len(manifest.get("resumed_from", [])) + 1
        entry, log = RESUME_ENTRY, f"log.resume-{part}.liggghts"
        stdout_file = f"liggghts.resume-{part}.out"
        manifest["resumed_from"] = [*manifest.get("resumed_from", []), start]
        manifest["logs"] = [*manifest.get("logs", [LOG_FILE]), log]
        manifest["ranks"] = ranks
    else:
        restarts.clear(out)  # a run started again (nothing to continue) starts clean
        deck = render(scene, out, templates=templates, packing=packing,
                      print_fidelity=progress, ranks=ranks)
        entry, log, stdout_file, start = ENTRY, LOG_FILE, STDOUT_FILE, 0
        wall_types = [t] if (t := atom_types(scene).sphere_wall_type) else []
        manifest = rundir.base_manifest(
            scene, ENGINE, version(), deck=ENTRY, ranks=ranks, particles=packing.n,
            wall_types=wall_types, dt_crit_s=report.dt_crit, fidelity=FIDELITY_FILE,
            log=LOG_FILE, logs=[LOG_FILE], dumps=[DUMP_FILE])
        rundir.carry_over(manifest, folder.manifest)  # the same run, started again from 0
        rundir.open_part(out, manifest, from_step=0, end=folder.last_write)
    manifest["completed"] = False
    rundir.write_manifest(out, manifest)

    # as LAMMPS's: a resumed run's watch reads the dump from where the truncation left it and
    # takes its energy budget from its first frame (the restart's state)
    dump_size = (out / DUMP_FILE).stat().st_size if resume and (out / DUMP_FILE).is_file() else 0
    monitor = EngineMonitor(Watch(scene, packing, guard=report, spring_rest="start"),
                            out / DUMP_FILE, rebase_on_first_frame=resume,
                            start_offset=dump_size)
    kept: list[int] = []

    def on_row(step: int) -> None:
        kept[:] = restarts.seal(out, step)

    t0 = time.perf_counter()
    try:
        ex = execute(out, ranks=ranks, total_steps=n_steps, progress=progress,
                     monitor=monitor, entry=entry, log=log, stdout_file=stdout_file,
                     initial=start, on_row=on_row, desc=f"liggghts {scene.name}")
    except KeyboardInterrupt:  # as LAMMPS's: the cost so far, then the interrupt goes on
        monitor.finish()
        manifest["steps"] = max([start, *kept])
        rundir.record_run(manifest, from_step=start, wall_s=time.perf_counter() - t0)
        rundir.finish(out, manifest, completed=False, failure=f"interrupted ({_HINT})")
        raise
    return _finish(scene, out, manifest, deck, ex, monitor, start=start, kept=kept)


def _finish(scene: Scene, out: Path, manifest: dict[str, Any], deck: Any, ex: Execution,
            monitor: EngineMonitor, *, start: int, kept: list[int]) -> dict[str, Any]:
    watched = monitor.finish()
    manifest["watch"] = monitor.describe("the deck's thermo_modify lost error: a lost atom is "
                                         "an ERROR")
    ctx = deck.extra["context"]
    _timestep_check(manifest, ex.log, ctx["thermo_every"], deck.extra["side"]["coefficients"])
    manifest["warnings"] = [*manifest.get("warnings", []), *ex.log.warnings]
    manifest["loop_s"] = float(manifest.get("loop_s") or 0.0) + sum(lp[0] for lp in ex.log.loops)
    failure = watched or failure_message(ex, deck)
    if ex.stopped_by is not None and not ex.log.completed:
        at = max([start, *kept])
        manifest["steps"] = at
        manifest["interrupted"] = {"signal": signal_name(ex.stopped_by), "step": at}
        rundir.record_run(manifest, from_step=start, wall_s=ex.wall_s)
        return rundir.finish(out, manifest, completed=False,
                             failure=f"interrupted at step {at} by {signal_name(ex.stopped_by)} "
                                     f"({_HINT})")
    loops = sum(lp[2] for lp in ex.log.loops)
    manifest["steps"] = start + loops if ex.log.loops else (ex.log.step or start)
    if watched is not None:
        manifest["steps"] = monitor.watch.last_step or manifest["steps"]
    completed = failure is None
    if completed:
        manifest["steps"] = scene.run.n_steps
    rundir.record_run(manifest, from_step=start, wall_s=ex.wall_s)
    done = rundir.finish(out, manifest, completed=completed, failure=failure)
    if failure is not None and not failure.startswith("incomplete") and watched is None:
        raise EngineError(failure)
    return done


def write_job(scene: Scene, scene_path: Path | None, out: Path, scheduler: str = "slurm",
              ranks: int = 1, templates: Path | None = None) -> Path:
    """Render the deck into ``out`` and a batch job script beside it (``job.slurm``) that runs
    it on ``ranks`` MPI ranks (the deck's processor grid is for that many)."""
    if scheduler not in JOB_TEMPLATES:
        raise DrumgenError(f"--job: {scheduler!r} (allowed: {', '.join(JOB_TEMPLATES)})")
    if not isinstance(ranks, int) or ranks < 1:
        raise DrumgenError(f"--ranks: {ranks!r} (allowed: an integer >= 1)")
    deck = render(scene, Path(out), scene_path=scene_path,
                  templates=Path(templates) if templates else None, ranks=ranks)
    text = render_template(JOB_TEMPLATES[scheduler], {
        "scene_name": scene.name, "ranks": ranks, "entry": deck.entry.name,
        "log": LOG_FILE, "steps": scene.run.n_steps}, Path(templates) if templates else None)
    path = Path(out) / f"job.{scheduler}"
    write_text(path, text)
    return path
