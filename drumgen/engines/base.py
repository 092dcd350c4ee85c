"""The face every engine shows (:func:`drumgen.engines.get_engine`).

An engine is a module: the reference DEM (:mod:`drumgen.engines.reference`), LAMMPS
(:mod:`drumgen.engines.lammps`) and LIGGGHTS (:mod:`drumgen.engines.liggghts`). Each runs a
scene into a run folder with the same signature and the same lifecycle
(:mod:`drumgen.lifecycle`: locked, owned, supervised, resumable); the deck engines also render
a deck and a batch job script; the reference and LAMMPS settle a packing. Library code does
not print: progress goes to stderr through :class:`drumgen.core.progress.Progress`, messages
through :mod:`logging`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from drumgen.model.packing import Packing
from drumgen.scene import Scene


@runtime_checkable
class Engine(Protocol):
    """What every engine module provides."""

    #: The engine's name, one of :data:`drumgen.engines.ENGINES`.
    ENGINE: str

    def version(self) -> str:
        """The engine's version string (recorded in every manifest)."""
        ...

    def run(self, scene: Scene, out: Path, *, scene_path: Path | None = None, ranks: int = 1,
            resume: bool = False, allow_unstable_dt: bool = False, progress: bool = True,
            templates: Path | None = None,
            packing: Packing | Callable[[], Packing] | None = None,
            force: bool = False) -> dict[str, Any]:
        """Run ``scene`` into the run folder ``out`` from ``packing`` (default: the generated
        packing; a callable: the start is settled by it in the locked run folder) and return
        the manifest; ``resume`` continues the folder's interrupted
        run, ``force`` empties a folder that holds another run."""
        ...


@runtime_checkable
class DeckEngine(Engine, Protocol):
    """An engine that runs a deck drumgen writes (LAMMPS, LIGGGHTS)."""

    def render(self, scene: Scene, out: Path, *, scene_path: Path | None = None,
               templates: Path | None = None, packing: Packing | None = None) -> Any:
        """Write the deck of ``scene`` into the folder ``out``; return the
        :class:`~drumgen.engines._deck.Deck`."""
        ...

    def write_job(self, scene: Scene, scene_path: Path | None, out: Path,
                  scheduler: str = "slurm", ranks: int = 1,
                  templates: Path | None = None) -> Path:
        """Write a batch job script for ``scheduler`` into ``out``; return its path."""
        ...


@runtime_checkable
class Settler(Protocol):
    """An engine that can settle a packing (the reference, LAMMPS)."""

    def settle(self, scene: Scene, packing: Packing, out_path: Path, *,
               progress: bool = True) -> Path:
        """Settle ``packing`` under gravity with the drum at rest; write the settled state to
        ``out_path`` (a packing dump) and return it."""
        ...
