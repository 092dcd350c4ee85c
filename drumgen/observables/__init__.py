"""Observables of a drum run: the paper's measurements as pandas DataFrames and PNG plots.

Each observable is a small unit over a trajectory (``prepare(ctx)`` / ``per_frame(frame)`` /
``conclude() -> DataFrame``, :mod:`drumgen.observables.base`), with units in column names.

>>> from drumgen.observables import NAMES, REQUIRED_COLUMNS, make
>>> sorted(REQUIRED_COLUMNS["surface_speed"])
['vx', 'vy']

Library use over a trajectory::

    from drumgen import dumps
    from drumgen.observables import Context, compute
    ctx = Context(drum_radius_m=0.08, omega_rad_per_s=0.01, dt_s=1e-6)
    done = compute(dumps.read("dump.txt"), ctx, ["theta", "surface_speed"])
    done["theta"].result          # DataFrame: step, time_s, theta_deg

A run directory (scene copy, manifest, dumps): :func:`drumgen.observables.run.observe_run`.
Θ against Ω over several runs: :func:`drumgen.observables.steady.theta_vs_omega`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from drumgen.observables.avalanches import Avalanches
from drumgen.observables.base import Context, DrumgenError, FrameData, FrameLike, Observable
from drumgen.observables.contacts import Coordination, NormalForces, SlidingFraction
from drumgen.observables.convection import Convection
from drumgen.observables.energy import KineticEnergy
from drumgen.observables.figures import Snapshot, Traces
from drumgen.observables.steady import (
    block_average,
    fit_log_linear,
    fit_power_law,
    fit_theta_omega,
    steady_mean,
    theta_vs_omega,
)
from drumgen.observables.surface import SpaceTime, SurfaceProfile, SurfaceSpeed
from drumgen.observables.theta import Theta
from drumgen.scene import OBSERVABLE_COLUMNS, OBSERVABLE_NAMES

#: Every observable, in a fixed order: the scene schema's list (one source of truth; the scene's
#: ``outputs.observables`` choose from these).
NAMES: tuple[str, ...] = OBSERVABLE_NAMES

REGISTRY: dict[str, type[Observable]] = {
    cls.name: cls
    for cls in (Theta, SurfaceSpeed, SurfaceProfile, SpaceTime, Snapshot, Traces, Convection,
                Avalanches, KineticEnergy, Coordination, SlidingFraction, NormalForces)
}
assert tuple(REGISTRY) == NAMES

#: Dump columns each observable needs beyond ``id type radius mass x y z`` (+ ``mol`` for
#: clumps, always dumped); the deck generators take the union over a scene's observables.
REQUIRED_COLUMNS: dict[str, frozenset[str]] = {n: REGISTRY[n].required_columns for n in NAMES}
assert REQUIRED_COLUMNS == OBSERVABLE_COLUMNS, "observables and the scene's column table differ"


def make(name: str, **params: Any) -> Observable:
    """A new observable by name; unknown names raise :class:`drumgen.core.errors.DrumgenError`."""
    if name not in REGISTRY:
        raise DrumgenError(f"observable {name!r} unknown (allowed: {', '.join(NAMES)})")
    return REGISTRY[name](**params)


def required_columns(names: Iterable[str]) -> frozenset[str]:
    """Union of :data:`REQUIRED_COLUMNS` over ``names``."""
    out: set[str] = set()
    for n in names:
        make(n)  # validates the name
        out |= REQUIRED_COLUMNS[n]
    return frozenset(out)


def compute(
    trajectory: Iterable[FrameLike],
    ctx: Context,
    names: Iterable[str],
    params: Mapping[str, Mapping[str, Any]] | None = None,
    carried: Mapping[str, Any] | None = None,
    conclude: bool = True,
) -> dict[str, Observable]:
    """Run the named observables over ``trajectory`` in one pass (each frame's grain view is
    built once); returns the concluded observables by name (``.result`` is the DataFrame).

    ``carried``: what earlier segments of the run left (:mod:`drumgen.observables.segments`):
    per observable name, the rows to put before this pass's (``carry = "rows"``) or the
    tables of their windows (``"windows"``). ``conclude=False`` returns the observables after
    the pass, unconcluded (a segment records their rows)."""
    params = params or {}
    carried = carried or {}
    obs = {n: make(n, **dict(params.get(n, {}))) for n in names}
    for o in obs.values():
        o.prepare(ctx)
    for frame in trajectory:
        fd = FrameData.from_frame(frame, ctx)
        for o in obs.values():
            o.per_frame(fd)
    if not conclude:
        return obs
    for n, o in obs.items():
        if o.carry == "rows" and n in carried:
            o.prepend_rows(carried[n])
        o.conclude()
        if o.carry == "windows" and n in carried:
            o.prepend_windows(carried[n])  # type: ignore[attr-defined]
    return obs


__all__ = [
    "NAMES",
    "REGISTRY",
    "REQUIRED_COLUMNS",
    "Context",
    "FrameData",
    "Observable",
    "block_average",
    "compute",
    "fit_log_linear",
    "fit_power_law",
    "fit_theta_omega",
    "make",
    "required_columns",
    "steady_mean",
    "theta_vs_omega",
]
