"""The run directory: one contract for every engine.

Every ``drumgen run ... --out DIR`` leaves
- ``DIR/scene.toml``: a copy of the scene file as given;
- the dumps (LAMMPS text format; paths in the manifest, relative to DIR);
- ``DIR/manifest.json`` with at least ``engine``, ``engine_version``, ``scene_sha256``, ``seed``,
  ``particles``, ``steps``, ``wall_s``, ``particle_steps_per_s``, ``completed``, ``failure``,
  ``dumps``, ``wall_types`` and, for deck engines, ``deck`` (the entry input file);
  ``runs``: one entry per part of the run (the first and each ``--resume``), with its
  ``from_step``, ``to_step``, ``wall_s``, ``started`` and ``ended`` (UTC) and ``completed``
  (the part recorded its own end): written when the part starts its steps (``completed:
  false``, ``ended: null``), brought up to date at each reference checkpoint, and closed when
  it ends. A part killed (SIGKILL, a crash) is closed by the next resume (``killed: true``):
  ``to_step`` is the step that resume continues from (the part's last checkpoint), ``ended``
  the time of the part's last write in the folder (the newest file time), ``wall_s`` from its
  start to then. ``wall_s`` is the parts' sum and ``particle_steps_per_s`` is particles ×
  Σ(to_step − from_step) / Σ wall_s over them (the steps a killed part ran after its last
  checkpoint are redone: they cost time and add no steps); ``run_id``: the run that owns the
  folder (:mod:`drumgen.lifecycle`); ``interrupted`` (``signal``, ``step``, and ``stage`` =
  ``"settling"`` when it came while settling) when a signal stopped the run; ``stage``:
  ``"settling"`` while the start state is settled in the folder, ``"run"`` from the first
  step on.
In every engine and dump the drum's centre is the origin and the box spans the drum's square in
x and y. Later versions add keys; none is ever renamed or removed.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import sys
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy

from drumgen.core.atomic import write_json
from drumgen.core.errors import DrumgenError, DtGuardError
from drumgen.core.version import __version__
from drumgen.dumps.frame_time import FRAME_TIME_RULE
from drumgen.lifecycle.folder import RunFolder, last_write, open_run
from drumgen.lifecycle.stop import Interrupted, signal_name
from drumgen.model.effects import check_time_step
from drumgen.model.packing import Packing
from drumgen.scene import Scene

REQUIRED_KEYS = (
    "engine", "engine_version", "scene_sha256", "seed", "particles", "steps", "wall_s",
    "particle_steps_per_s", "completed", "failure", "dumps", "wall_types",
)

MANIFEST = "manifest.json"
SCENE_COPY = "scene.toml"


def new_run_id() -> str:
    """A new run's identity (the owner a folder's manifest names)."""
    return uuid.uuid4().hex


def base_manifest(scene: Scene, engine: str, engine_version: str, **extra: Any) -> dict[str, Any]:
    """The manifest fields known before a run starts (completed = false until it ends)."""
    return {
        "run_id": new_run_id(),
        "engine": engine,
        "engine_version": engine_version,
        "scene_name": scene.name,
        "scene_sha256": scene.sha256(),
        "seed": scene.seed,
        "particles": 0,
        "steps": 0,
        "dt_s": scene.run.dt,
        # a dump frame's time (s): its timestep times dt_s (the dumps carry no ITEM: TIME)
        "frame_time": FRAME_TIME_RULE,
        "wall_s": 0.0,
        "particle_steps_per_s": 0.0,
        "completed": False,
        "failure": None,
        "dumps": [],
        "wall_types": [],
        "drumgen_version": __version__,
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "platform": platform.platform(),
        "started": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        **extra,
    }


#: What a run carries over from an earlier manifest of its folder when it starts again from
#: step 0 (a resume with nothing to continue from): it is the same run, its parts go on.
CARRIED = ("run_id", "started", "runs", "wall_s")


def carry_over(manifest: dict[str, Any], earlier: dict[str, Any] | None) -> dict[str, Any]:
    """``manifest`` (in place) with the identity and the parts of the ``earlier`` manifest of
    the same folder (:data:`CARRIED`), when there is one."""
    if earlier:
        for key in CARRIED:
            if key in earlier:
                manifest[key] = earlier[key]
    return manifest


def _utc(t: float) -> str:
    return _dt.datetime.fromtimestamp(t, _dt.UTC).isoformat(timespec="seconds")


def _sum_wall(manifest: dict[str, Any]) -> None:
    manifest["wall_s"] = sum(float(r.get("wall_s") or 0.0) for r in manifest.get("runs") or []
                             if isinstance(r, dict))


def close_killed(out: Path, manifest: dict[str, Any], *, to_step: int,
                 end: float | None = None) -> None:
    """Close the parts a killed run left open (``ended: null``; in place): to ``to_step`` (the
    step the resume continues from, the killed part's last checkpoint), ended at ``end``, the
    folder's last write before the resume wrote in it (``RunFolder.last_write``; default: the
    folder's last write now, :func:`drumgen.lifecycle.folder.last_write`)."""
    if end is None:
        end = last_write(out)
    for r in manifest.get("runs") or []:
        if not isinstance(r, dict) or r.get("ended") is not None:
            continue
        start = float(r.get("started_unix") or end or time.time())
        stop = max(start, end if end is not None else start)
        r["to_step"] = max(int(r.get("from_step") or 0), int(to_step))
        r["wall_s"] = stop - start
        r["ended"] = _utc(stop)
        r["completed"] = False
        r["killed"] = True
    _sum_wall(manifest)


def open_part(out: Path, manifest: dict[str, Any], *, from_step: int,
              end: float | None = None) -> None:
    """Record that a part of the run starts its steps at ``from_step`` (in place, and write
    the manifest): the parts a killed run left open are closed first (:func:`close_killed`),
    then this one is added open (``completed: false``, ``ended: null``)."""
    close_killed(out, manifest, to_step=from_step, end=end)
    now = time.time()
    manifest["runs"] = [*manifest.get("runs", []), {
        "from_step": int(from_step), "to_step": int(from_step), "wall_s": 0.0,
        "started": _utc(now), "started_unix": now, "ended": None, "completed": False}]
    manifest["stage"] = "run"
    _sum_wall(manifest)
    write_manifest(out, manifest)


def _open(manifest: dict[str, Any]) -> dict[str, Any] | None:
    runs = manifest.get("runs") or []
    last = runs[-1] if runs else None
    return last if isinstance(last, dict) and last.get("ended", "") is None else None


def progress_part(out: Path, manifest: dict[str, Any], *, step: int, wall_s: float) -> None:
    """Bring the open part up to date at a checkpoint (step ``step`` saved after ``wall_s``
    seconds) and write the manifest: a part killed later keeps at least this."""
    part = _open(manifest)
    if part is None:
        return
    part["to_step"] = int(step)
    part["wall_s"] = wall_s
    manifest["steps"] = int(step)
    _sum_wall(manifest)
    write_manifest(out, manifest)


def record_run(manifest: dict[str, Any], *, from_step: int, wall_s: float) -> None:
    """Close the part of the run that ends now (``wall_s`` seconds, from step ``from_step`` to
    the manifest's ``steps``; in place): the open one :func:`open_part` added, else a new
    entry. The manifest's ``wall_s`` is the parts' sum."""
    part = _open(manifest)
    if part is None:
        part = {}
        manifest["runs"] = [*manifest.get("runs", []), part]
    part.update({"from_step": int(from_step), "to_step": int(manifest.get("steps") or 0),
                 "wall_s": wall_s, "completed": True,
                 "ended": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")})
    _sum_wall(manifest)


def settled_start(folder: Any, scene: Scene, engine: str, engine_version: Callable[[], str],
                  start: Packing | Callable[[], Packing] | None, *,
                  allow_unstable_dt: bool = False) -> Packing | None:
    """The run's start state: ``start`` itself, or, when it is a callable (the start must be
    settled first), its result, settled in the locked run folder (``engine_version`` is called
    only then: it may launch the engine). A run that is not continuing
    from a checkpoint writes its manifest first (``stage: "settling"``, ``completed: false``)
    and keeps it as ``folder.manifest``, so that a run killed while settling resumes (settling
    again from scratch: it is deterministic, the result the same); a stop request while
    settling records ``interrupted`` with ``stage: "settling"`` and is raised again. The dt
    guard then judges the settled state; its refusal is the manifest's ``failure`` too (the
    one case where a refused run leaves its folder written: the state it judges had to be
    settled first)."""
    if not callable(start):
        return start
    manifest = None
    if not folder.resume:
        manifest = carry_over(base_manifest(scene, engine, engine_version(), stage="settling"),
                              folder.manifest)
        write_manifest(folder.dir, manifest)
        folder.manifest = manifest
    try:
        packing = start()
        check_time_step(scene, packing, allow_unstable=allow_unstable_dt)
        return packing
    except DtGuardError as exc:
        if manifest is not None:
            finish(folder.dir, manifest, completed=False, failure=str(exc))
        raise
    except Interrupted as stop:
        if manifest is not None:
            manifest["interrupted"] = {"signal": signal_name(stop.signum), "step": 0,
                                       "stage": "settling"}
            finish(folder.dir, manifest, completed=False,
                   failure="interrupted while settling (continue with drumgen run --resume)")
        raise


def run_in_folder(out: Path, scene: Scene, scene_path: Path | None, *, engine: str,
                  engine_version: Callable[[], str], resume: bool, force: bool,
                  checkpoint: Callable[[Path, dict[str, Any]], bool],
                  start: Packing | Callable[[], Packing] | None, allow_unstable_dt: bool,
                  body: Callable[[RunFolder, Packing | None], dict[str, Any]]
                  ) -> dict[str, Any]:
    """The part of a run every engine shares: open the run folder ``out`` for ``scene``
    (:func:`drumgen.lifecycle.folder.open_run`: locked, owned, ``resume`` checked by
    ``checkpoint``, ``force`` empties a folder holding another run), return a complete run's
    manifest as it is, else settle the start in the locked folder (:func:`settled_start`) and
    hand folder and start to the engine's ``body``, whose manifest is returned."""
    with open_run(Path(out), scene, scene_path, engine=engine, resume=resume, force=force,
                  checkpoint=checkpoint) as folder:
        if folder.manifest is not None and folder.manifest.get("completed"):
            return folder.manifest
        return body(folder, settled_start(folder, scene, engine, engine_version, start,
                                          allow_unstable_dt=allow_unstable_dt))


def write_manifest(out: Path, manifest: dict[str, Any]) -> None:
    """Write ``manifest.json`` atomically (checked for the contract's keys)."""
    missing = [k for k in REQUIRED_KEYS if k not in manifest]
    if missing:
        raise AssertionError(f"manifest lacks {missing}")
    write_json(Path(out) / MANIFEST, manifest)


def finish(out: Path, manifest: dict[str, Any], *, completed: bool, failure: str | None) -> dict:
    """Mark the run finished (or failed) and write the manifest."""
    manifest = dict(manifest)
    manifest["completed"] = completed
    manifest["failure"] = failure
    manifest["finished"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    manifest["particle_steps_per_s"] = throughput(manifest)
    write_manifest(out, manifest)
    return manifest


def throughput(manifest: dict[str, Any]) -> float:
    """Particle-steps per second over the run's own parts (its ``runs`` entries: steps each
    part ran over the time it took); a manifest without them: its steps over its wall time."""
    particles = int(manifest.get("particles") or 0)
    parts = [r for r in manifest.get("runs") or [] if isinstance(r, dict)]
    if parts:
        try:
            steps = sum(max(0, int(r["to_step"]) - int(r["from_step"])) for r in parts)
            wall = sum(float(r["wall_s"]) for r in parts)
        except (KeyError, TypeError, ValueError):
            steps, wall = 0, 0.0
    else:
        steps, wall = int(manifest.get("steps") or 0), float(manifest.get("wall_s") or 0.0)
    return particles * steps / wall if wall > 0 else 0.0


def read_manifest(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / MANIFEST
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DrumgenError(f"{path}: cannot read the run manifest ({exc})") from None
