"""The shared settling phase: the packing settles under gravity with the drum at rest, once per
scene and seed, cached by a hash of everything that decides the settled state; every engine's
run then starts from that state, so all engines start identically.

Cache: ``$DRUMGEN_CACHE`` (default ``~/.cache/drumgen``) ``/settled/<key>.dump``, a single-frame
dump with the packing's columns (see :mod:`drumgen.model.packing`).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from drumgen.engines import get_engine
from drumgen.model.packing import Packing, make_packing, wall_type
from drumgen.scene import Scene

#: The engine that settles by default (the cheapest; throughput in docs/engines.md).
DEFAULT_SETTLER = "lammps"


def cache_dir() -> Path:
    return Path(os.environ.get("DRUMGEN_CACHE", Path.home() / ".cache" / "drumgen"))


def settle_key(scene: Scene, engine: str) -> str:
    """Hash of what decides the settled state: grains, drum geometry and wall, contact law,
    bonds, gravity, settle block, the time step and integrator of settling, seed, engine."""
    data = scene.model_dump(mode="json")
    relevant = {
        "seed": data["seed"], "gravity": data["gravity"], "grains": data["grains"],
        "drum": {k: v for k, v in data["drum"].items() if k != "omega"},
        "contact": data["contact"], "bonds": data["bonds"], "settle": data["settle"],
        "effects": data["effects"], "run_dt": data["run"]["dt"],
        "integrator": [data["run"]["integrator"], data["run"]["gear_values"]],
        "engine": engine, "format": 1,
    }
    blob = json.dumps(relevant, sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def wall_types_of(scene: Scene) -> list[int]:
    wt = wall_type(scene)
    return [wt] if wt else []


def cached_settled(scene: Scene, engine: str = DEFAULT_SETTLER) -> Path | None:
    """The cached settled state of ``scene`` if it exists (no computation)."""
    if scene.settle is None:
        return None
    path = cache_dir() / "settled" / f"{settle_key(scene, engine)}.dump"
    return path if path.exists() else None


def settle(scene: Scene, *, scene_path: Path | None = None, out: Path | None = None,
           engine: str = DEFAULT_SETTLER, force: bool = False) -> Path:
    """Settle the scene's packing (or reuse the cached result) and return the dump's path.
    Without a ``[settle]`` block the packing itself is the start state."""
    key = settle_key(scene, engine)
    target = Path(out) if out else cache_dir() / "settled" / f"{key}.dump"
    if target.exists() and not force:
        return target
    packing = make_packing(scene)
    if scene.settle is None:
        packing.write(target)
        return target
    get_engine(engine).settle(scene, packing, target)
    return target


def start_state(scene: Scene, *, engine: str = DEFAULT_SETTLER) -> Packing:
    """The state every engine's run starts from: the settled packing if the scene has a
    ``[settle]`` block (computed once and cached), else the generated packing."""
    if scene.settle is None:
        return make_packing(scene)
    path = settle(scene, engine=engine)
    settled = Packing.read(path, wall_types_of(scene))
    return settled
