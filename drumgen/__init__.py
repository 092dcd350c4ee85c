"""drumgen: LAMMPS/LIGGGHTS input generator and cross-validation harness for 2D DEM of
granular flow in a rotating drum (Pöschel & Buchholtz 1995).

Library first: every CLI verb is a call here. The names below are loaded when first used
(PEP 562), so ``import drumgen`` itself imports nothing heavy and no module of the package::

    import drumgen

    scene = drumgen.load_scene("s.toml")                       # the validated scene
    start = drumgen.start_state(scene)                          # settled once, cached
    manifest = drumgen.get_engine("lammps").run(scene, "run/", packing=start)
    traj = drumgen.read_dump("run/dump.drum")                   # frames, float64, times
    table, summary = drumgen.observe_run("run/", names=["theta"])
    ok = drumgen.run_compare("s.toml", ["reference", "lammps"], "cmp/", tiers="1,3")

Library code logs through :mod:`logging` (``drumgen.*`` loggers) and never prints; the
``drumgen`` command sets logging up (:func:`drumgen.core.logs.configure`).
"""

from __future__ import annotations

import importlib
from typing import Any

from drumgen.core.version import __version__

#: name -> (module, attribute or None for the module itself); candidates are tried in order.
_LAZY: dict[str, tuple[tuple[str, str | None], ...]] = {
    "load_scene": (("drumgen.scene", "load_scene"),),
    "scene_from_dict": (("drumgen.scene", "scene_from_dict"),),
    "Scene": (("drumgen.scene", "Scene"),),
    "get_engine": (("drumgen.engines", "get_engine"),),
    "start_state": (("drumgen.engines.settle", "start_state"),),
    "read_dump": (("drumgen.dumps", "read"),),
    "Trajectory": (("drumgen.dumps", "Trajectory"),),
    "observe_run": (("drumgen.observables.run", "observe_run"),),
    "run_compare": (("drumgen.crossval.compare", "run_compare"),),
    "check_time_step": (("drumgen.model.effects", "check_time_step"),),
    "DrumgenError": (("drumgen.core.errors", "DrumgenError"),),
}

__all__ = ["__version__", *sorted(_LAZY)]


def __getattr__(name: str) -> Any:
    try:
        candidates = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'drumgen' has no attribute {name!r}") from None
    error: ImportError | None = None
    for module, attr in candidates:
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name is None or not module.startswith(exc.name):
                raise  # a missing dependency, not a moved module
            error = exc
            continue
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value  # the next access skips __getattr__
        return value
    raise AttributeError(f"drumgen.{name}: none of {[m for m, _ in candidates]} imports "
                         f"({error})")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
