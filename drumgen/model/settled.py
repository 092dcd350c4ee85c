"""Where the shared settled states live and how a scene finds its own (no computation: the
settling itself is :mod:`drumgen.engines.settle`'s). Below the engines, so that the dt guard
(:func:`drumgen.model.effects.guard_packing`) can judge a scene on its settled state.

Cache: ``$DRUMGEN_CACHE`` (default ``~/.cache/drumgen``) ``/settled/<key>.dump``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from drumgen.core.paths import cache_dir
from drumgen.model.atom_types import atom_types
from drumgen.scene import Scene

#: The engine that settles by default (the cheapest; throughput in docs/engines.md).
DEFAULT_SETTLER = "lammps"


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
    wt = atom_types(scene).sphere_wall_type
    return [wt] if wt else []


def cached_settled(scene: Scene, engine: str = DEFAULT_SETTLER) -> Path | None:
    """The cached settled state of ``scene`` if it exists (no computation)."""
    if scene.settle is None:
        return None
    path = cache_dir() / "settled" / f"{settle_key(scene, engine)}.dump"
    return path if path.exists() else None
