"""The contact-law catalogue: for each law and engine, the coefficients that express it and a
fidelity verdict.

Each law states its formula once: its numpy force function lives in :mod:`reference_impl.laws`
(the one implementation of the physics). For each engine, a module here maps the scene's law
onto that engine's commands and coefficients (per atom-type pair where needed) and says how
faithful the mapping is, evaluated on the actual packing:

- ``exact``: the engine computes the scene's law to round-off;
- ``exact_with_radius_levels``: exact because radii are snapped to N levels (one type per level);
- ``approximate``: with a measured bound (e.g. the spread of the Hertz prefactor over the
  packing's pairs, or LIGGGHTS's damping over the paper's across the overlap distribution).

Engine modules: :mod:`drumgen.engines.lammps.contact`, :mod:`drumgen.engines.liggghts.contact`.
Each provides
``coefficients(scene, packing) -> dict`` (what its templates need) and
``fidelity(scene, packing) -> list[Fidelity]``.
"""

from __future__ import annotations

import importlib
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drumgen.model.packing import Packing
    from drumgen.scene import Scene

VERDICTS = ("exact", "exact_with_radius_levels", "approximate", "not_expressible")


@dataclass(frozen=True)
class Fidelity:
    """How faithfully an engine expresses one term of the scene's law.

    ``term``: e.g. "normal_elastic", "normal_damping", "tangential", "torque_arm", "wall";
    ``verdict``: one of :data:`VERDICTS`; ``bound``: the largest relative deviation measured on
    the packing (None when exact); ``detail``: how it was measured."""

    term: str
    verdict: str
    bound: float | None
    detail: str

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def engine_module(engine: str):  # type: ignore[no-untyped-def]
    return importlib.import_module(f"drumgen.engines.{engine}.contact")


def coefficients(scene: Scene, engine: str, packing: Packing) -> dict[str, Any]:
    """The coefficients that express the scene's law in ``engine``."""
    return engine_module(engine).coefficients(scene, packing)


def fidelity(scene: Scene, engine: str, packing: Packing) -> list[Fidelity]:
    """The fidelity verdicts of ``engine`` for the scene's law, on ``packing``."""
    return engine_module(engine).fidelity(scene, packing)


def fidelity_table(rows: list[Fidelity]) -> str:
    """A printed table of verdicts."""
    lines = [f"{'term':<22} {'verdict':<26} {'bound':<10} detail"]
    for r in rows:
        bound = "-" if r.bound is None else f"{r.bound:.3g}"
        lines.append(f"{r.term:<22} {r.verdict:<26} {bound:<10} {r.detail}")
    return "\n".join(lines)
