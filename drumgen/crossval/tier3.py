"""Tier 3 of ``drumgen compare``: short trajectories, step by step.

The scene's drum (50-200 grains, gravity, rotation) from the shared start state, on one rank:
the reference (velocity Verlet, the engine's own law and coefficients) against the engine.

- check: max over grains and over the first 1000 steps (every step dumped) of
  |x_engine − x_ref| ≤ 1e-12 R̄. Both codes compute the same floating-point operations up to
  the order of summation (a few ulp per force evaluation, tier 1); over 1000 steps of a
  settled bed that stays many decades below 1e-12 R̄ (measured: ~1e-15 R̄), while a wrong
  coefficient of even 1e-9 relative moves grains by far more.
- reported: the horizon, the first dumped step at which the trajectories part by 1 % of R̄
  (chaos amplifies the round-off differences exponentially), searched up to
  :data:`HORIZON_STEPS` steps with a dump every :data:`HORIZON_EVERY` steps.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.crossval.checks import Check, bound_check, failed_check
from drumgen.crossval.runs import baseline_scene, engine_scene, frames, run, with_updates
from drumgen.model.packing import Packing
from drumgen.scene import Scene

STEPS = 1000
BOUND = 1e-12
HORIZON_STEPS = 100_000
HORIZON_EVERY = 250
HORIZON_FRACTION = 0.01
TOL_SOURCE = ("round-off bound: 1e-12 R_mean; the same operations in float64 up to the "
              "summation order (tier 1: a few ulp per evaluation)")


@dataclass
class Tier3Data:
    """For the report: per engine, the divergence curve (steps, max |dx| / R̄) and the
    horizon (steps, or None when not reached within :data:`HORIZON_STEPS`)."""

    curves: dict[str, tuple[list[int], list[float]]] = field(default_factory=dict)
    horizon: dict[str, int | None] = field(default_factory=dict)


def _scene(scene: Scene, steps: int, every: int) -> Scene:
    return with_updates(scene, run={"steps": steps, "duration": None, "checkpoint_every": None},
                        outputs={"dump_every": every, "observables": [], "columns": []},
                        settle=None)


def divergence(a: Path, b: Path) -> tuple[np.ndarray, np.ndarray]:
    """(steps, max over grains |x_a − x_b|) (m) of two run directories' common frames."""
    fa, fb = frames(a, columns=("x", "y")), frames(b, columns=("x", "y"))
    if not np.array_equal(fa.id, fb.id):
        raise ValueError(f"{a} and {b} dump other atom ids")
    steps = np.intersect1d(fa.step, fb.step)
    ia = np.searchsorted(fa.step, steps)
    ib = np.searchsorted(fb.step, steps)
    d = np.hypot(fa["x"][ia] - fb["x"][ib], fa["y"][ia] - fb["y"][ib])
    return steps, d.max(axis=1)


def run_tier3(scene: Scene, packing: Packing, engines: list[str], work: Path, *,
              horizon_steps: int | None = HORIZON_STEPS,
              log: Callable[[str], None] = lambda _s: None) -> tuple[list[Check], Tier3Data]:
    """Tier 3 for every deck engine of ``engines`` (module docstring). ``horizon_steps``:
    how far to search the horizon (None: :data:`HORIZON_STEPS`; 0: no horizon runs, the
    caller reads it from longer runs from the same start, e.g. tier 4's)."""
    if horizon_steps is None:
        horizon_steps = HORIZON_STEPS

    r_bar = scene.grains.mean_radius()
    data = Tier3Data()
    checks: list[Check] = []
    metric = f"max over grains and the first {STEPS} steps |dx| / R_mean"
    for engine in engines:
        if engine == "reference":
            continue
        eng = engine_scene(scene, engine)
        base = baseline_scene(eng, engine)
        short_e, short_r = _scene(eng, STEPS, 1), _scene(base, STEPS, 1)
        long_e = _scene(eng, max(horizon_steps, HORIZON_EVERY), HORIZON_EVERY)
        long_r = _scene(base, max(horizon_steps, HORIZON_EVERY), HORIZON_EVERY)
        try:
            run("reference", short_r, work / f"ref-{engine}-short", packing)
            run(engine, short_e, work / f"{engine}-short", packing)
            steps, d = divergence(work / f"ref-{engine}-short", work / f"{engine}-short")
        except (DrumgenError, ValueError) as exc:
            checks.append(failed_check(3, "trajectory", ("reference", engine), metric,
                                       str(exc), BOUND, TOL_SOURCE))
            continue
        horizon = None
        curve_s, curve_d = list(map(int, steps)), list(map(float, d / r_bar))
        try:
            if horizon_steps <= 0:
                raise ValueError("no horizon run")
            run("reference", long_r, work / f"ref-{engine}-long", packing)
            run(engine, long_e, work / f"{engine}-long", packing)
            ls, ld = divergence(work / f"ref-{engine}-long", work / f"{engine}-long")
            apart = np.flatnonzero(ld > HORIZON_FRACTION * r_bar)
            horizon = int(ls[apart[0]]) if apart.size else None
            keep = ls > STEPS
            curve_s += list(map(int, ls[keep]))
            curve_d += list(map(float, ld[keep] / r_bar))
        except (DrumgenError, ValueError) as exc:
            if horizon_steps > 0:
                log(f"tier 3 {engine}: horizon run failed ({exc})")
        data.curves[engine] = (curve_s, curve_d)
        data.horizon[engine] = horizon
        value = float(np.max(d) / r_bar)
        chk = bound_check(3, "trajectory", ("reference", engine), metric, value, BOUND,
                          TOL_SOURCE, grains=int(packing.grain_mask.sum()), steps=int(steps[-1]),
                          horizon_steps=horizon, horizon_searched_steps=horizon_steps,
                          horizon_time_s=None if horizon is None else horizon * scene.run.dt,
                          at_step_1000=value)
        checks.append(chk)
        if horizon_steps > 0:
            where = (f"horizon {horizon} steps" if horizon is not None
                     else f"horizon > {horizon_steps} steps")
        else:
            where = "horizon from the tier-4 runs"
        log(f"tier 3 {engine}: {chk.status} (max |dx| = {value:.3g} R_mean; {where})")
    return checks, data
