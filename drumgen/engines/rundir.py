"""The run directory: one contract for every engine.

Every ``drumgen run ... --out DIR`` leaves
- ``DIR/scene.toml``: a copy of the scene file as given;
- the dumps (LAMMPS text format; paths in the manifest, relative to DIR);
- ``DIR/manifest.json`` with at least ``engine``, ``engine_version``, ``scene_sha256``, ``seed``,
  ``particles``, ``steps``, ``wall_s``, ``particle_steps_per_s``, ``completed``, ``failure``,
  ``dumps``, ``wall_types`` and, for deck engines, ``deck`` (the entry input file);
  ``runs``: one entry per run of the folder (the first and each ``--resume``), with its
  ``from_step``, ``to_step``, ``wall_s`` and ``ended`` (UTC); ``wall_s`` is their sum and
  ``particle_steps_per_s`` is particles × Σ(to_step − from_step) / Σ wall_s over them (the
  run's own parts: a part killed before it recorded itself counts neither its steps nor its
  time); ``run_id``: the run that owns the folder (:mod:`drumgen.lifecycle`); ``interrupted``
  (``signal``, ``step``) when a signal stopped the run.
In every engine and dump the drum's centre is the origin and the box spans the drum's square in
x and y. Later versions add keys; none is ever renamed or removed.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import sys
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_json
from drumgen.core.errors import DrumgenError
from drumgen.core.version import __version__
from drumgen.dumps.frame_time import FRAME_TIME_RULE
from drumgen.scene import Scene

REQUIRED_KEYS = (
    "engine", "engine_version", "scene_sha256", "seed", "particles", "steps", "wall_s",
    "particle_steps_per_s", "completed", "failure", "dumps", "wall_types",
)

MANIFEST = "manifest.json"
SCENE_COPY = "scene.toml"


def new_run_id() -> str:
    """A new run's identity (the owner a folder's manifest names)."""
    import uuid

    return uuid.uuid4().hex


def base_manifest(scene: Scene, engine: str, engine_version: str, **extra: Any) -> dict[str, Any]:
    """The manifest fields known before a run starts (completed = false until it ends)."""
    import numpy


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


def record_run(manifest: dict[str, Any], *, from_step: int, wall_s: float) -> None:
    """Add one run of the folder (``wall_s`` seconds, from step ``from_step`` to the manifest's
    ``steps``) to its ``runs`` and to its summed ``wall_s`` (in place)."""
    manifest["wall_s"] = float(manifest.get("wall_s") or 0.0) + wall_s
    manifest["runs"] = [*manifest.get("runs", []), {
        "from_step": int(from_step), "to_step": int(manifest.get("steps") or 0),
        "wall_s": wall_s,
        "ended": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")}]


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
