"""The shared settling phase: the packing settles under gravity with the drum at rest, once per
scene and seed, cached by a hash of everything that decides the settled state; every engine's
run then starts from that state, so all engines start identically.

Cache: ``$DRUMGEN_CACHE`` (default ``~/.cache/drumgen``) ``/settled/<key>.dump``, a single-frame
dump with the packing's columns (see :mod:`drumgen.model.packing`).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from drumgen.engines import get_engine
from drumgen.model.packing import Packing, make_packing
from drumgen.model.settled import (  # the cache's keys and lookups (re-exported here)
    DEFAULT_SETTLER,
    cache_dir,
    cached_settled,
    settle_key,
    wall_types_of,
)
from drumgen.scene import Scene

__all__ = ["DEFAULT_SETTLER", "cache_dir", "cached_settled", "settle", "settle_key",
           "start_state", "wall_types_of"]

_logger = logging.getLogger(__name__)

def settle(scene: Scene, *, scene_path: Path | None = None, out: Path | None = None,
           engine: str = DEFAULT_SETTLER, force: bool = False) -> Path:
    """Settle the scene's packing (or reuse the cached result) and return the dump's path.
    Without a ``[settle]`` block the packing itself is the start state."""
    key = settle_key(scene, engine)
    target = Path(out) if out else cache_dir() / "settled" / f"{key}.dump"
    if target.exists() and not force:
        _logger.info("settled state of %s: %s (computed earlier, reused)", scene.name, target)
        return target
    packing = make_packing(scene)
    if scene.settle is None:
        packing.write(target)
        return target
    dt = scene.settle.dt or scene.run.dt
    stop = (f"; stops once the kinetic energy per grain is below {scene.settle.ke_per_grain:g} J"
            if scene.settle.ke_per_grain is not None else "")
    _logger.info("settling %s with %s: %d grains under gravity, the drum at rest, at most %g s "
                 "(%d steps of %g s%s)", scene.name, engine, packing.n, scene.settle.duration,
                 round(scene.settle.duration / dt), dt, stop)
    t0 = time.perf_counter()
    get_engine(engine).settle(scene, packing, target)
    _logger.info("settled %s in %.1f s: %s", scene.name, time.perf_counter() - t0, target)
    return target


def start_state(scene: Scene, *, engine: str = DEFAULT_SETTLER) -> Packing:
    """The state every engine's run starts from: the settled packing if the scene has a
    ``[settle]`` block (computed once and cached), else the generated packing."""
    if scene.settle is None:
        return make_packing(scene)
    path = settle(scene, engine=engine)
    settled = Packing.read(path, wall_types_of(scene))
    return settled
