"""The LAMMPS engine: decks from templates (:mod:`drumgen.engines.lammps.deck`), the runner, the
settling phase and batch job scripts.

- :func:`render` writes a deck folder (``in.drum`` + ``contact.in`` [+ ``bonds.in``] + ``data.drum``
  + ``fidelity.json``) and prints the fidelity table.
- :func:`run` runs it with the pip package's ``lmp`` (``mpirun -np N lmp`` from the mpich wheel for
  N > 1 ranks) in the run directory, streams thermo into a progress bar and fills the run
  directory of :mod:`drumgen.engines.rundir`; a LAMMPS ``ERROR`` becomes an :class:`EngineError`
  quoting the
  deck line; a run without the completion marker is incomplete. ``resume=True`` continues from the
  newer of the two restart files.
- :func:`settle` settles a packing under gravity with the drum at rest and writes the settled state
  (the shared start state of every engine, :mod:`drumgen.engines.settle`).
- :func:`write_job` adds a Slurm batch script for an MPI run of the same deck.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.atomic import write_text
from drumgen.core.errors import DrumgenError, EngineError
from drumgen.core.progress import Progress
from drumgen.core.templating import render as render_template
from drumgen.dumps.truncate import truncate_from
from drumgen.engines import rundir
from drumgen.engines._deck import Deck
from drumgen.engines.lammps.deck import (
    DUMP_FILE,
    ENTRY,
    RESTART_FILES,
    RESUME_ENTRY,
    SETTLE_ENTRY,
    SETTLED_FILE,
    STOP_FILE,
    STOP_RESTART,
    render_deck,
)
from drumgen.engines.lammps.log import LammpsOutput, OutputParser
from drumgen.engines.watch import EngineMonitor, Watch
from drumgen.lifecycle import supervise
from drumgen.lifecycle.folder import Refused, check_dumps
from drumgen.lifecycle.stop import Interrupted, signal_name
from drumgen.model.effects import check_time_step
from drumgen.model.packing import Packing, unsettled_start
from drumgen.model.resolve import settling_stage
from drumgen.scene import Scene

_logger = logging.getLogger(__name__)

ENGINE = "lammps"
LOG_FILE = "log.lammps"
JOB_FILE = "job.slurm"

#: Particle-steps per second per rank assumed for a Slurm job's time limit (6.4e6 measured on
#: one core, docs/engines.md; a third of that leaves room for slower nodes and output).
JOB_RATE_PER_RANK = 2.0e6


# --------------------------------------------------------------------------------------
# Executables and version
# --------------------------------------------------------------------------------------


def lmp_path() -> Path:
    """The ``lmp`` of the environment drumgen runs in (the ``lammps`` pip package)."""
    return Path(sys.executable).parent / "lmp"


def mpirun_path() -> Path:
    """The ``mpirun`` of the ``mpich`` wheel beside ``lmp``."""
    return Path(sys.executable).parent / "mpirun"


def _need(path: Path, what: str) -> Path:
    if not path.exists():
        raise EngineError(f"{what}: {path} not found (install drumgen's dependencies: "
                          "pip install 'lammps[mpi]')")
    return path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


@functools.cache
def version() -> str:
    """The LAMMPS version as LAMMPS prints it (e.g. ``22 Jul 2025 - Update 4``)."""
    lmp = _need(lmp_path(), "LAMMPS")
    try:
        res = subprocess.run([str(lmp), "-h"], capture_output=True, text=True, timeout=60,
                             env=_env(), check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EngineError(f"LAMMPS: cannot run {lmp} -h ({exc})") from None
    for line in res.stdout.splitlines():
        m = re.match(r"^Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)$",
                     line.strip())
        if m:
            return m.group(1).strip()
    raise EngineError(f"LAMMPS: {lmp} -h printed no version banner")


def command(entry: str, *, ranks: int = 1, log: str = LOG_FILE) -> list[str]:
    """The command line that runs deck ``entry`` (relative to the deck folder)."""
    if not isinstance(ranks, int) or ranks < 1:
        raise DrumgenError(f"--ranks: {ranks!r} (allowed: an integer >= 1)")
    lmp = [str(_need(lmp_path(), "LAMMPS")), "-in", entry, "-log", log, "-echo", "screen",
           "-nonbuf", "-nocite"]
    if ranks == 1:
        return lmp
    return [str(_need(mpirun_path(), "mpirun (mpich wheel)")), "-np", str(ranks), *lmp]


# --------------------------------------------------------------------------------------
# Executing a deck
# --------------------------------------------------------------------------------------


def execute(deck: Deck, *, entry: str | None = None, ranks: int = 1, log: str = LOG_FILE,
            total: int = 0, initial: int = 0, progress: bool = True,
            desc: str = "lammps", monitor: Any = None,
            stop_file: str | None = None) -> tuple[LammpsOutput, int, float]:
    """Run LAMMPS on ``deck`` (working directory = the deck folder) and stream its output.
    ``monitor`` (a :class:`drumgen.engines.watch.EngineMonitor`) sees every line and stops LAMMPS at
    its first violation. LAMMPS runs supervised (:func:`drumgen.lifecycle.supervise.engine`:
    its own process group, ended when drumgen dies); a stop request creates ``stop_file``
    (the run deck's halt) or, without one, ends it. Returns (parsed output, exit code, wall
    seconds); the output's ``stopped_by`` is the signal of a stop request, or None."""
    cmd = command(entry or deck.entry.name, ranks=ranks, log=log)
    parser = OutputParser(deck.commands())
    t0 = time.perf_counter()
    with Progress(total=total, desc=desc, enabled=progress, initial=initial) as bar:
        try:
            engine = supervise.engine(cmd, cwd=deck.dir, record_dir=deck.dir,
                                      stop_file=stop_file, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                      text=True, bufsize=1, env=_env())
            sup = engine.__enter__()
        except OSError as exc:
            raise EngineError(f"LAMMPS: cannot start {cmd[0]} ({exc})") from None
        with contextlib.ExitStack() as stack:
            stack.push(engine)
            proc = sup.proc
            assert proc.stdout is not None
            for line in proc.stdout:
                step = parser.feed(line)
                if step is not None:
                    bar.update_to(step)
                if monitor is not None and monitor.feed(line) is not None:
                    sup.terminate()
                    break
            rc = proc.wait()
    out = parser.out
    out.stopped_by = sup.stop_requested
    return out, rc, time.perf_counter() - t0


def failure_message(out: LammpsOutput, deck: Deck, rc: int) -> str | None:
    """One line for a failed run: the LAMMPS error and the deck line it came from, or None."""
    if out.errors:
        msg = out.errors[0]
        cmd = out.last_input or out.last_command
        if cmd:
            where = deck.locate(cmd)
            at = f"{where}: {cmd}" if where else cmd
            return f"LAMMPS ERROR: {msg} (deck line {at})"
        return f"LAMMPS ERROR: {msg}"
    if rc != 0:
        last = next((t for t in reversed(out.tail) if t.strip()), "")
        return f"LAMMPS exited with code {rc} without an ERROR line (last output: {last.strip()})"
    return None


def _warn(text: str) -> None:
    _logger.warning("warning: %s", text)


# --------------------------------------------------------------------------------------
# Decks
# --------------------------------------------------------------------------------------


def render(scene: Scene, out: Path, *, scene_path: Path | None = None,
           templates: Path | None = None, packing: Packing | None = None,
           echo: bool = True) -> Deck:
    """Write the run deck of ``scene`` into folder ``out`` (from the shared start state, or
    ``packing`` if given) and log its fidelity table at INFO (``echo``). ``scene_path`` is
    unused by the deck (decks carry the scene's hash, not its path)."""
    del scene_path
    if packing is None:
        packing = unsettled_start(scene)
    deck = render_deck(scene, Path(out), packing, templates=templates)
    if echo:
        _logger.info("fidelity of the LAMMPS deck (%s law):\n%s", scene.contact.law,
                     deck.fidelity_table)
    return deck


def _guard(scene: Scene, packing: Packing, allow_unstable: bool) -> None:
    _report, warning = check_time_step(scene, packing, allow_unstable=allow_unstable)
    if warning:
        _warn(warning)


# --------------------------------------------------------------------------------------
# Restart files
# --------------------------------------------------------------------------------------


def restart_info(path: Path) -> tuple[int, int | None] | None:
    """(timestep, atom count) stored in a LAMMPS restart file (``lmp -restart2info``), None if
    unreadable. ``-log none``: without it LAMMPS writes its default ``log.lammps`` in the run
    directory, over the run's own log."""
    try:
        res = subprocess.run([str(_need(lmp_path(), "LAMMPS")), "-log", "none",
                              "-restart2info", path.name],
                             cwd=path.parent, capture_output=True, text=True, timeout=120,
                             env=_env(), check=False, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired):
        return None
    m = re.search(r"Current timestep number\s*=\s*(\d+)", res.stdout)
    if not m or res.returncode != 0:
        return None
    atoms = re.search(r"^Atoms\s*=\s*(\d+)", res.stdout, re.MULTILINE)
    return int(m.group(1)), (int(atoms.group(1)) if atoms else None)


def restart_step(path: Path) -> int | None:
    """The timestep stored in a LAMMPS restart file (``lmp -restart2info``), None if unreadable.
    ``-log none``: without it LAMMPS writes its default ``log.lammps`` in the run directory,
    over the run's own log."""
    try:
        res = subprocess.run([str(_need(lmp_path(), "LAMMPS")), "-log", "none",
                              "-restart2info", path.name],
                             cwd=path.parent, capture_output=True, text=True, timeout=120,
                             env=_env(), check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    m = re.search(r"Current timestep number\s*=\s*(\d+)", res.stdout)
    return int(m.group(1)) if m and res.returncode == 0 else None


def latest_restart(run_dir: Path) -> tuple[str, int]:
    """The newest readable restart file of a run directory and its step."""
    found = []
    for name in RESTART_FILES:
        p = run_dir / name
        if p.exists() and (step := restart_step(p)) is not None:
            found.append((step, name))
    if not found:
        raise EngineError(f"--resume: {run_dir} has no readable restart file "
                          f"({' or '.join(RESTART_FILES)}); the run wrote none before it stopped")
    step, name = max(found)
    return name, step


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------


def check_restart(out: Path, manifest: dict[str, Any], scene: Scene) -> bool:
    """Whether ``out`` has a restart file to continue from: False when the run stopped before
    writing one (killed while settling or before its first restart: it starts again); a
    one-line error when none is readable although the run got further, when the newest
    readable one does not match the run (atom count, step), or when the dump lacks frames up
    to it (:func:`drumgen.lifecycle.folder.check_dumps`). A damaged file beside a readable one
    (killed while writing it) is passed over: the two alternate for that reason."""
    present = [out / n for n in RESTART_FILES if (out / n).exists()]
    if not present and int(manifest.get("steps") or 0) == 0:
        return False
    name, step = latest_restart(out)
    info = restart_info(out / name)
    atoms = info[1] if info else None
    want = manifest.get("particles")
    if want is not None and atoms is not None and atoms != int(want):
        raise Refused(f"--resume: {out / name} holds {atoms} atoms, the run {want}")
    if step > scene.run.n_steps:
        raise Refused(f"--resume: {out / name} is at step {step}, beyond the run's "
                      f"{scene.run.n_steps}")
    every = scene.outputs.dump_every
    check_dumps(out, manifest, (step // every) * every)
    return True


def run(scene: Scene, out: Path, *, scene_path: Path | None = None, ranks: int = 1,
        resume: bool = False, allow_unstable_dt: bool = False, progress: bool = True,
        templates: Path | None = None,
        packing: Packing | Callable[[], Packing] | None = None,
        force: bool = False) -> dict[str, Any]:
    """Run the scene in LAMMPS into run directory ``out``; returns the manifest. ``packing``:
    the start state (default: the generated packing), or a callable that settles it, called in
    the locked run folder (:func:`drumgen.engines.rundir.settled_start`).

    Raises :class:`EngineError` for a LAMMPS ``ERROR`` (one line, quoting the deck line) and
    :class:`DtGuardError` when dt exceeds the critical time step (unless ``allow_unstable_dt``).
    A run that ends without the completion marker is returned with ``completed = false``.
    The folder's lifecycle (:mod:`drumgen.lifecycle`): locked and owned by this run, ``force``
    empties a folder holding another run, ``resume`` continues from the newest restart file
    after checking it; LAMMPS runs supervised, and SIGINT, SIGTERM and SIGHUP halt it at a
    step boundary where it writes a restart file (``completed: false``, ``interrupted``)."""
    out = Path(out)
    command("in.drum", ranks=ranks)  # validates ranks and finds the binaries before any work
    return rundir.run_in_folder(
        out, scene, scene_path, engine=ENGINE, engine_version=version, resume=resume,
        force=force, checkpoint=lambda o, m: check_restart(o, m, scene), start=packing,
        allow_unstable_dt=allow_unstable_dt,
        body=lambda folder, start: _run(scene, folder, ranks=ranks,
                                        allow_unstable_dt=allow_unstable_dt, progress=progress,
                                        templates=templates, packing=start))


def _run(scene: Scene, folder: Any, *, ranks: int, allow_unstable_dt: bool, progress: bool,
         templates: Path | None, packing: Packing | None) -> dict[str, Any]:
    out = folder.dir
    resume = folder.resume
    if packing is None:
        packing = unsettled_start(scene)
    _guard(scene, packing, allow_unstable_dt)
    n_steps = scene.run.n_steps
    if resume:
        manifest = dict(folder.manifest)
        manifest.setdefault("run_id", rundir.new_run_id())
        restart_file, start = latest_restart(out)
        # a part killed earlier is closed from the folder's file times before this one writes
        rundir.open_part(out, manifest, from_step=start, end=folder.last_write)
        truncate_from(out / DUMP_FILE, start)
        deck = render_deck(scene, out, packing, templates=templates, resume=True,
                           restart_file=restart_file)
        entry = RESUME_ENTRY
        segment = len(manifest.get("resumed_from", [])) + 1
        log = f"log.resume-{segment}.lammps"
        manifest["resumed_from"] = [*manifest.get("resumed_from", []), start]
        manifest["logs"] = [*manifest.get("logs", [LOG_FILE]), log]
        manifest["ranks"] = ranks
    else:
        for name in RESTART_FILES:  # a run started again (nothing to continue) starts clean
            (out / name).unlink(missing_ok=True)
        deck = render_deck(scene, out, packing, templates=templates)
        if progress:
            _logger.info("fidelity of the LAMMPS deck (%s law):\n%s", scene.contact.law,
                         deck.fidelity_table)
        entry, start, log = ENTRY, 0, LOG_FILE
        manifest = rundir.base_manifest(
            scene, ENGINE, version(), deck=ENTRY, ranks=ranks, logs=[LOG_FILE],
            fidelity="fidelity.json", particles=packing.n, steps=0, dumps=[DUMP_FILE],
            wall_types=list(packing.wall_types))
        rundir.carry_over(manifest, folder.manifest)  # the same run, started again from 0
        rundir.open_part(out, manifest, from_step=0, end=folder.last_write)
    manifest["completed"] = False
    rundir.write_manifest(out, manifest)

    # A fresh run's energy budget starts at the packing (step 0) and adds the wall's work frame
    # by frame. A resumed run's starts at its first frame, the restart's state (Watch.rebase):
    # the frames before it were checked by the runs that wrote them, and the dump may not hold
    # them anyway (a run carried to another machine keeps only the frames since its restart
    # file). The watch reads the dump from where it ends after the truncation above.
    dump_size = (out / DUMP_FILE).stat().st_size if resume and (out / DUMP_FILE).is_file() else 0
    monitor = EngineMonitor(Watch(scene, packing), out / DUMP_FILE,
                            rebase_on_first_frame=resume, start_offset=dump_size)
    t0 = time.perf_counter()
    try:
        result, rc, wall = execute(deck, entry=entry, ranks=ranks, log=log, total=n_steps,
                                   initial=start, progress=progress, desc=f"lammps {scene.name}",
                                   monitor=monitor, stop_file=STOP_FILE)
    except KeyboardInterrupt:
        # the cost so far: its wall time and the dump's last complete frame (a resume
        # restarts from the newest restart file, at or before that step)
        wall = time.perf_counter() - t0
        monitor.finish()
        manifest["steps"] = max(start, monitor.watch.last_step or 0)
        rundir.record_run(manifest, from_step=start, wall_s=wall)
        rundir.finish(out, manifest, completed=False,
                      failure="interrupted (continue with drumgen run --resume)")
        raise
    for w in result.warnings:
        _warn(f"LAMMPS {w}")
    if result.version:
        manifest["engine_version"] = result.version
    manifest["warnings"] = [*manifest.get("warnings", []), *result.warnings]
    manifest["loop_s"] = float(manifest.get("loop_s") or 0.0) + result.loop_s
    manifest["steps"] = start + result.loop_steps if result.loop_steps else (result.step or start)
    watched = monitor.finish()
    manifest["watch"] = monitor.describe(
        "LAMMPS thermo_modify lost error (LAMMPS's default): a lost atom is an ERROR")
    if watched is not None:
        manifest["steps"] = monitor.watch.last_step or manifest["steps"]
    failure = watched or failure_message(result, deck, rc)
    completed = failure is None and result.completed
    if result.stopped_by is not None and not completed:
        stopped = restart_step(out / STOP_RESTART) if (out / STOP_RESTART).exists() else None
        at = stopped if stopped is not None else max(start, monitor.watch.last_step or 0)
        manifest["steps"] = at
        manifest["interrupted"] = {"signal": signal_name(result.stopped_by), "step": at}
        failure = (f"interrupted at step {at} by {signal_name(result.stopped_by)} (continue "
                   "with drumgen run --resume)")
        rundir.record_run(manifest, from_step=start, wall_s=wall)
        return rundir.finish(out, manifest, completed=False, failure=failure)
    if failure is None and not completed:
        failure = (f"incomplete: LAMMPS stopped at step {manifest['steps']} of {n_steps} without "
                   "the completion marker")
    if completed:
        manifest["steps"] = n_steps
    rundir.record_run(manifest, from_step=start, wall_s=wall)
    manifest = rundir.finish(out, manifest, completed=completed, failure=failure)
    if result.errors and watched is None:
        raise EngineError(failure)
    return manifest


# --------------------------------------------------------------------------------------
# Settling
# --------------------------------------------------------------------------------------


def settle(scene: Scene, packing: Packing, out_path: Path, *, ranks: int = 1,
           progress: bool | None = None) -> Path:
    """Settle ``packing`` under gravity with the drum at rest for at most
    ``scene.settle.duration`` (stopping once the mean kinetic energy per grain is below
    ``scene.settle.ke_per_grain``) and write the settled state to ``out_path`` as a packing dump
    (:meth:`Packing.write`, velocities included). Wall spheres keep their packing state."""
    out_path = Path(out_path)
    if scene.settle is None:
        packing.write(out_path)
        return out_path
    stage = settling_stage(scene)
    assert stage is not None
    dt = stage.dt
    settle_scene = scene.model_copy(update={"run": scene.run.model_copy(update={"dt": dt})})
    _guard(settle_scene, packing, False)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".settle-", dir=out_path.parent))
    deck = render_deck(scene, work, packing, phase="settle")
    steps = deck.extra["n_steps"]
    show = True if progress is None else progress  # a bar on a terminal, else lines
    result, rc, _wall = execute(deck, entry=SETTLE_ENTRY, ranks=ranks, total=steps,
                                progress=show, desc=f"settle {scene.name}")
    if result.stopped_by is not None:  # a stop request ended it: nothing settled, nothing kept
        shutil.rmtree(work, ignore_errors=True)
        raise Interrupted(result.stopped_by)
    failure = failure_message(result, deck, rc)
    if failure is None and not result.completed:
        failure = "settling incomplete: no completion marker"
    if failure is not None:
        raise EngineError(f"{failure} (settling deck kept in {work})")
    settled = Packing.read(work / SETTLED_FILE, list(packing.wall_types))
    if not np.array_equal(settled.id, packing.id):
        raise EngineError(f"settling: {work / SETTLED_FILE} has other atom ids than the packing")
    g = packing.grain_mask
    merged = replace(
        packing,
        x=np.where(g, settled.x, packing.x), y=np.where(g, settled.y, packing.y),
        vx=np.where(g, settled.vx, packing.vx), vy=np.where(g, settled.vy, packing.vy),
        omegaz=np.where(g, settled.omegaz, packing.omegaz),
    )
    merged.write(out_path)
    shutil.rmtree(work, ignore_errors=True)
    return out_path


# --------------------------------------------------------------------------------------
# Batch jobs
# --------------------------------------------------------------------------------------


def job_time_limit(particles: int, steps: int, ranks: int) -> str:
    """A Slurm ``--time`` (HH:MM:SS) for ``particles`` × ``steps`` on ``ranks`` ranks at
    :data:`JOB_RATE_PER_RANK`, at least 10 minutes."""
    seconds = max(600.0, particles * steps / (JOB_RATE_PER_RANK * ranks))
    minutes = math.ceil(seconds / 60.0)
    return f"{minutes // 60:02d}:{minutes % 60:02d}:00"


def write_job(scene: Scene, scene_path: Path | None, out: Path, scheduler: str = "slurm",
              ranks: int = 1, templates: Path | str | None = None,
              packing: Packing | None = None) -> Path:
    """Render the deck into ``out`` and a batch job script (``job.slurm``) that runs it on
    ``ranks`` MPI ranks; returns the script's path."""
    if scheduler != "slurm":
        raise DrumgenError(f"--job: unknown scheduler {scheduler!r} (allowed: slurm)")
    if not isinstance(ranks, int) or ranks < 1:
        raise DrumgenError(f"--ranks: {ranks!r} (allowed: an integer >= 1)")
    tdir = Path(templates) if templates else None
    deck = render(scene, Path(out), scene_path=scene_path, templates=tdir, packing=packing)
    ctx = {
        "scene_name": scene.name, "sha": scene.sha256(), "ranks": ranks,
        "entry": deck.entry.name, "log": LOG_FILE, "job_name": f"drumgen-{scene.name}",
        "time_limit": job_time_limit(deck.extra["n_atoms"], scene.run.n_steps, ranks),
        "version": version(),
    }
    path = Path(out) / JOB_FILE
    write_text(path, render_template("slurm/lammps.sh.j2", ctx, tdir))
    path.chmod(0o755)
    return path


# --------------------------------------------------------------------------------------
# python -m drumgen.engines.lammps --regen-golden
# --------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    """``python -m drumgen.engines.lammps --regen-golden``: regenerate the golden decks
    (tests/data/golden/lammps/) by running their test with ``DRUMGEN_REGEN_GOLDEN=1``."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m drumgen.engines.lammps")
    ap.add_argument("--regen-golden", action="store_true",
                    help="rewrite tests/data/golden/lammps/ from the current templates")
    args = ap.parse_args(argv)
    if not args.regen_golden:
        ap.print_help()
        return 2
    root = Path(__file__).resolve().parents[3]
    test = root / "tests" / "drumgen" / "engines" / "test_lammps_golden.py"
    env = dict(os.environ, DRUMGEN_REGEN_GOLDEN="1")
    return subprocess.call([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                            str(test)], cwd=root, env=env)


if __name__ == "__main__":
    raise SystemExit(main())
