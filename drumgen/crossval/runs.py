"""Running engines for the cross-validation: the same ``engine.run`` path as ``drumgen run``,
on a given start state, and reading the dumps back as arrays by atom id.

- :func:`baseline_scene`: the scene the reference runs as the baseline of an engine: its law
  swapped to that engine's own (``lammps`` / ``liggghts``), so that the reference computes what
  the deck computes (:func:`drumgen.engines.reference` maps those laws to the decks' very
  coefficients). The clumps' ``linear`` law is every engine's own already.
- :func:`engine_scene`: the scene an engine runs in tiers 1-3: LIGGGHTS with the primitive
  wall (the mesh wall, a polygon, has no reference counterpart).
- :func:`run`: ``get_engine(name).run(scene, out, ...)`` from ``packing``; returns the manifest.
- :func:`positions`: the dumped frames as (steps, x, y, ...) arrays.
- :func:`preflight`: find every engine's binary before any work (a one-line
  :class:`~drumgen.core.errors.EngineError` when one is missing).
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drumgen import dumps
from drumgen.core.errors import DrumgenError, EngineError
from drumgen.engines import get_engine
from drumgen.engines.rundir import read_manifest
from drumgen.model.packing import Packing
from drumgen.scene import Scene, scene_from_dict

#: Hertz laws whose engine-law variant exists for every deck engine.
HERTZ_LAWS = ("paper", "lammps", "liggghts")


def baseline_scene(scene: Scene, engine: str) -> Scene:
    """The scene with ``engine``'s own contact law (``reference``: the scene as it is)."""
    if engine == "reference" or scene.contact.law not in HERTZ_LAWS:
        return scene
    return scene.model_copy(update={"contact": scene.contact.model_copy(update={"law": engine})})


def engine_scene(scene: Scene, engine: str) -> Scene:
    """The scene ``engine`` runs in tiers 1-3 (LIGGGHTS: the primitive wall)."""
    if engine != "liggghts" or scene.drum.wall != "smooth":
        return scene
    if scene.engines.liggghts.wall_style == "primitive":
        return scene
    opts = scene.engines.liggghts.model_copy(update={"wall_style": "primitive"})
    return scene.model_copy(update={"engines": scene.engines.model_copy(
        update={"liggghts": opts})})


def with_updates(scene: Scene, **sections: dict[str, Any]) -> Scene:
    """``scene`` with fields of its sections replaced, e.g. ``run={"steps": 10}``; the result
    is validated again (a bad value raises the scene's own error)."""
    data = scene.model_dump(mode="json")
    for sec, values in sections.items():
        if values is None:
            data[sec] = None
            continue
        cur = dict(data.get(sec) or {})
        cur.update(values)
        data[sec] = cur
    return scene_from_dict(data)


def preflight(engines: list[str]) -> dict[str, str]:
    """Every named engine's version string; raises a one-line :class:`EngineError` when an
    engine's binary is missing or does not start (before any work is done)."""
    out = {}
    for name in engines:
        mod = get_engine(name)
        try:
            out[name] = mod.version()
        except EngineError:
            raise
        except (OSError, ValueError) as exc:  # a binary that is there but does not run
            raise EngineError(f"{name}: cannot run the engine ({str(exc).splitlines()[0]})"
                              ) from None
    return out


def run(engine: str, scene: Scene, out: Path, packing: Packing, *,
        track_energy: bool = False, force: bool = False) -> dict[str, Any]:
    """Run ``scene`` on ``engine`` from ``packing`` into the run directory ``out`` (the
    engines' own ``run``; progress bars and fidelity tables off). ``force``: empty ``out``
    first when it holds another run (the engines' ``force``). Raises
    :class:`~drumgen.core.errors.EngineError` when the engine fails or stops early."""
    mod = get_engine(engine)
    quiet = io.StringIO()
    with contextlib.redirect_stdout(quiet):
        extra = {"track_energy": track_energy} if engine == "reference" else {}
        manifest = mod.run(scene, Path(out), packing=packing, progress=False, force=force,
                           **extra)
    if not manifest.get("completed"):
        raise EngineError(f"{engine}: run in {out} incomplete "
                          f"({manifest.get('failure') or 'no completion marker'})")
    return manifest


@dataclass(frozen=True)
class Frames:
    """Dumped frames of a run, atoms by id: ``step`` (F,), ``id`` (N,), and (F, N) arrays per
    column (``x``, ``y``, ``vx``, ``vy``, ``omegaz``, ... as dumped)."""

    step: np.ndarray
    id: np.ndarray
    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def frames(run_dir: Path, manifest: dict[str, Any] | None = None,
           columns: tuple[str, ...] = ("x", "y", "vx", "vy", "omegaz")) -> Frames:
    """Read every frame of a run directory's dumps (the manifest's ``dumps``)."""
    run_dir = Path(run_dir)
    manifest = manifest or read_manifest(run_dir)
    steps: list[int] = []
    data: dict[str, list[np.ndarray]] = {}
    ids = None
    for rel in manifest["dumps"]:
        with dumps.read(run_dir / rel) as traj:
            for k in range(len(traj)):
                fr = traj[k]
                if steps and fr.step <= steps[-1]:
                    continue
                if ids is None:
                    ids = np.asarray(fr["id"])
                elif not np.array_equal(ids, fr["id"]):
                    raise DrumgenError(f"{run_dir / rel}: frame {fr.step} has other atom ids "
                                       "than the first frame")
                steps.append(int(fr.step))
                for c in columns:
                    if c in fr:
                        data.setdefault(c, []).append(np.asarray(fr[c], dtype=float))
    if ids is None:
        raise DrumgenError(f"{run_dir}: the dumps hold no frame")
    return Frames(np.asarray(steps), ids, {c: np.vstack(v) for c, v in data.items()})
