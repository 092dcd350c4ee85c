"""One point of a sweep: ``python -m drumgen.sweep.point DIR --index K``.

The unit of work that ``drumgen sweep`` runs J at a time (one subprocess per point) and that
each task of the Slurm array job runs on a cluster. For point K of the plan in ``DIR``
(:mod:`drumgen.sweep.plan`):

* ``done`` (its manifest says completed): nothing is rerun;
* ``partial`` (interrupted or failed): continued with the engine's resume when the engine can
  (LAMMPS: a restart file exists; LIGGGHTS: an intact sealed restart file exists; reference:
  a checkpoint exists), else its run directory is removed and the point starts again;
* ``new``: run from the sweep's start state (``DIR/start.dump``, the settled packing of the
  base scene shared by every point, or the point's own start) with
  ``engine.run(scene, out, packing=...)``.

After the run the point's manifest gains a ``sweep`` entry (the plan's name for the point and
its varied values), and a completed point is observed (:func:`drumgen.observables.run.
observe_run`, the scene's observables) unless ``--no-observe``.

Progress: while the engine runs, its step count is written to ``DIR/logs/NAME.progress``
(``step total``, at most once a second) so that ``drumgen sweep`` can show one progress bar for
the whole sweep.

Exit codes: 0 the point is complete, 1 it ended incomplete, 2 bad input or an engine error,
75 stopped by SIGINT, SIGTERM or SIGHUP (resumable).
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import drumgen.core.progress as progress_mod
from drumgen.core.atomic import write_text
from drumgen.core.errors import DrumgenError
from drumgen.core.signals import interruptible
from drumgen.engines import get_engine, rundir
from drumgen.lifecycle import INTERRUPTED_EXIT
from drumgen.lifecycle.lock import Busy, hold
from drumgen.model.packing import Packing
from drumgen.observables.run import observe_run
from drumgen.scene import load_scene
from drumgen.sweep import plan as sweep_plan


def can_resume(engine_name: str, engine: ModuleType, out: Path) -> bool:
    """Whether ``engine`` can continue the interrupted run in ``out``."""
    if engine_name == "lammps":
        try:
            engine.latest_restart(out)
        except DrumgenError:
            return False
        return True
    if engine_name == "liggghts":
        return engine.latest_restart(out) is not None
    if engine_name == "reference":
        return (out / engine.CHECKPOINT_FILE).is_file()
    return False


@contextlib.contextmanager
def progress_to_file(path: Path | None, modules: tuple[ModuleType, ...]) -> Iterator[None]:
    """While active, every :class:`drumgen.core.progress.Progress` (also those ``modules`` imported
    by name) also writes ``step total`` to ``path`` (atomically, at most once a second)."""
    if path is None:
        yield
        return

    base = progress_mod.Progress

    class FileProgress(base):  # type: ignore[misc, valid-type]
        def __init__(self, total: int, desc: str, *, enabled: bool = True,
                     initial: int = 0) -> None:
            super().__init__(total, desc, enabled=enabled, initial=initial)
            self._total, self._step, self._t = total, initial, 0.0
            self._write()

        def _write(self) -> None:
            self._t = time.monotonic()
            with contextlib.suppress(OSError):
                write_text(path, f"{self._step} {self._total}\n")

        def update_to(self, step: int) -> None:
            super().update_to(step)
            self._step = max(self._step, int(step))
            if time.monotonic() - self._t >= 1.0:
                self._write()

        def close(self) -> None:
            self._write()
            super().close()

    patched = [m for m in (progress_mod, *modules) if getattr(m, "Progress", None) is base]
    for m in patched:
        m.Progress = FileProgress  # type: ignore[attr-defined]
    try:
        yield
    finally:
        for m in patched:
            m.Progress = base  # type: ignore[attr-defined]


@contextlib.contextmanager
def point_lock(plan: sweep_plan.Plan, p: dict[str, Any]) -> Iterator[None]:
    """Hold the point's lock (``DIR/logs/NAME.lock``, an exclusive ``flock`` through
    :mod:`drumgen.lifecycle.lock`, released by the OS if the holder dies) while running it:
    a second runner of the same point (a ``--resume`` started beside a running sweep) is
    refused with one line instead of writing into the same run directory. (The run folder
    has its own lock too; this one also covers removing a folder that cannot resume.)"""

    path = plan.lock_path(p)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with hold(plan.dir, f"point {p['name']}", path=path):
            yield
    except Busy:
        raise DrumgenError(f"point {p['name']}: being run by another process (lock "
                           f"{path}); wait for it or stop it first") from None


def run_point(
    sweep_dir: str | Path,
    index: int,
    *,
    observe: bool = True,
    progress_file: bool = True,
    ranks: int | None = None,
) -> dict[str, Any]:
    """Run (or continue, or skip) point ``index`` of the sweep in ``sweep_dir`` (module
    docstring); returns the point's manifest. ``ranks`` overrides the plan's. The point runs
    under its lock (:func:`point_lock`)."""
    plan = sweep_plan.load(sweep_dir)
    p = plan.point(index)
    out = plan.point_dir(p)
    state = sweep_plan.point_state(plan, p)
    if state == sweep_plan.DONE:
        manifest = rundir.read_manifest(out)
    else:
        with point_lock(plan, p):
            manifest = _run_locked(plan, p, out, ranks, progress_file)
    if observe and manifest.get("completed") and needs_observe(out):
        observe_run(out)
    return manifest


def _run_locked(plan: sweep_plan.Plan, p: dict[str, Any], out: Path, ranks: int | None,
                progress_file: bool) -> dict[str, Any]:
    state = sweep_plan.point_state(plan, p)  # again, under the lock
    if state == sweep_plan.DONE:
        return rundir.read_manifest(out)
    scene_path = plan.scene_path(p)
    scene = load_scene(scene_path)
    packing = Packing.read(plan.start_path(p), list(p["wall_types"]))
    engine = get_engine(plan.engine)
    resume = state == sweep_plan.PARTIAL and can_resume(plan.engine, engine, out)
    if state == sweep_plan.PARTIAL and not resume:
        shutil.rmtree(out)
    path = plan.progress_path(p) if progress_file else None
    with progress_to_file(path, (engine,)):
        manifest = engine.run(scene, out, scene_path=scene_path,
                              ranks=plan.ranks if ranks is None else ranks, resume=resume,
                              progress=False, packing=packing)
    manifest = dict(manifest)
    manifest["sweep"] = {"point": p["name"], "index": p["index"], "values": p["values"],
                         "sweep_dir": str(plan.dir.resolve())}
    rundir.write_manifest(out, manifest)
    return manifest


def needs_observe(run_dir: Path) -> bool:
    """True if ``observables.csv`` or ``summary.json`` is missing or older than the manifest
    (and the dumps are there to observe)."""
    manifest_path = run_dir / "manifest.json"
    manifest = rundir.read_manifest(run_dir)
    dumps = [run_dir / str(d) for d in manifest.get("dumps") or []]
    if not dumps or not all(d.is_file() for d in dumps):
        return False
    for name in ("observables.csv", "summary.json"):
        f = run_dir / name
        if not f.is_file() or f.stat().st_mtime < manifest_path.stat().st_mtime:
            return True
    return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m drumgen.sweep.point",
                                 description="run one point of a drumgen sweep")
    ap.add_argument("dir", help="the sweep folder (holding sweep.json)")
    ap.add_argument("--index", type=int, required=True, help="the point's index (0-based)")
    ap.add_argument("--ranks", type=int, default=None, help="override the plan's ranks")
    ap.add_argument("--no-observe", action="store_true")
    args = ap.parse_args(argv)

    interruptible()  # stop cleanly on SIGINT/SIGTERM/SIGHUP even when started in the background
    try:
        manifest = run_point(args.dir, args.index, observe=not args.no_observe,
                             ranks=args.ranks)
    except DrumgenError as exc:
        sys.stderr.write(f"error: {str(exc).splitlines()[0] if str(exc) else exc!r}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return INTERRUPTED_EXIT
    if manifest.get("interrupted") and not manifest.get("completed"):
        sys.stderr.write(f"error: point {args.index}: interrupted by "
                         f"{manifest['interrupted'].get('signal')} at step "
                         f"{manifest['interrupted'].get('step')}\n")
        return INTERRUPTED_EXIT
    done = bool(manifest.get("completed"))
    print(f"point {args.index}: {'complete' if done else 'incomplete'}: "
          f"{manifest.get('steps')} steps in {float(manifest.get('wall_s') or 0):.1f} s"
          + ("" if done else f" ({manifest.get('failure')})"))
    return 0 if done else 1


if __name__ == "__main__":
    raise SystemExit(main())
