"""Engines: one module per engine with the same face (:mod:`drumgen.engines.base`).

Every engine module provides ``ENGINE`` (its name), ``version() -> str`` and
``run(scene, out, *, scene_path, ranks, resume, allow_unstable_dt, progress, templates,
packing, force) -> dict`` (the manifest); the deck engines ``render(scene, out, ...) -> Deck``
and ``write_job(...) -> Path``; the engines that settle ``settle(scene, packing, out_path)``.
Every run fills the run directory of :mod:`drumgen.engines.rundir`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, cast

from drumgen.core.errors import DrumgenError

if TYPE_CHECKING:
    from drumgen.engines.base import Engine

#: Every engine drumgen runs.
ENGINES = ("reference", "lammps", "liggghts")
#: The engines that run a deck (drumgen writes their input files).
DECK_ENGINES = ("lammps", "liggghts")


def get_engine(name: str) -> Engine:
    """The engine module ``name`` (one of :data:`ENGINES`), which has the face of
    :class:`drumgen.engines.base.Engine`."""
    if name not in ENGINES:
        raise DrumgenError(f"--engine: unknown engine {name!r} (allowed: {', '.join(ENGINES)})")
    return cast("Engine", importlib.import_module(f"drumgen.engines.{name}"))
