"""Engines: one module per engine with the same face.

Each engine module provides
- ``render(scene, out, *, scene_path=None, templates=None) -> Deck`` (deck engines only),
- ``run(scene, out, *, scene_path=None, ranks=1, resume=False, allow_unstable_dt=False,
  progress=True, templates=None) -> dict`` (the manifest),
- ``settle(scene, packing, out_path) -> Path`` (engines that can settle),
- ``write_job(scene, scene_path, out, scheduler, ranks, templates) -> Path`` (deck engines),
- ``version() -> str``.
Every run fills the run directory of :mod:`drumgen.engines.rundir`.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from drumgen.core.errors import DrumgenError

#: Every engine drumgen runs.
ENGINES = ("reference", "lammps", "liggghts")
#: The engines that run a deck (drumgen writes their input files).
DECK_ENGINES = ("lammps", "liggghts")


def get_engine(name: str) -> ModuleType:
    """The engine module ``name`` (one of :data:`ENGINES`)."""
    if name not in ENGINES:
        raise DrumgenError(f"--engine: unknown engine {name!r} (allowed: {', '.join(ENGINES)})")
    return importlib.import_module(f"drumgen.engines.{name}")
