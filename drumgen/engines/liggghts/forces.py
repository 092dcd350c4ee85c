"""The tier-1 cross-validation seam: one LIGGGHTS force evaluation (``run 0``) on a packing, and
seeded random velocities to evaluate it with (``drumgen.crossval.forces`` compares it with the
reference)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drumgen.core.errors import EngineError
from drumgen.engines.liggghts.deck import DUMP_FILE, render
from drumgen.engines.liggghts.process import execute, failure_message
from drumgen.model.packing import Packing
from drumgen.scene import Scene

#: Columns of the force-evaluation dump (tier-1 cross-validation).
FORCE_COLUMNS = ("vx", "vy", "vz", "omegaz", "fx", "fy", "fz", "tqz")


def random_state(packing: Packing, seed: int, *, v_range: tuple[float, float] = (1e-3, 1e-1),
                 spin_scale: float = 1.0) -> Packing:
    """The packing with seeded random grain velocities (|v| log-uniform in ``v_range``, m/s,
    random direction) and angular velocities (ω = ±|v'|/r with an independent |v'| from the
    same range, times ``spin_scale``); wall spheres keep theirs."""
    rng = np.random.default_rng(seed)
    g = packing.grain_mask
    n = int(g.sum())
    lo, hi = np.log(v_range[0]), np.log(v_range[1])
    speed = np.exp(rng.uniform(lo, hi, n))
    ang = rng.uniform(0.0, 2.0 * math.pi, n)
    spin = np.exp(rng.uniform(lo, hi, n)) * rng.choice([-1.0, 1.0], n) * spin_scale
    vx, vy, om = packing.vx.copy(), packing.vy.copy(), packing.omegaz.copy()
    vx[g] = speed * np.cos(ang)
    vy[g] = speed * np.sin(ang)
    om[g] = spin / packing.radius[g]
    return packing.with_state(packing.x.copy(), packing.y.copy(), vx, vy, om)


def force_evaluation(scene: Scene, packing: Packing, out: Path, *,
                     templates: Path | None = None) -> Path:
    """Run LIGGGHTS's ``run 0`` on ``packing`` (velocities as given, e.g. from
    :func:`random_state`) and return the dump of that single force evaluation (columns
    ``id type radius mass x y z vx vy vz omegaz fx fy fz tqz``, step 0, full precision). This is
    the LIGGGHTS side of the tier-1 force comparison (``drumgen.crossval.forces``)."""
    out = Path(out)
    deck = render(scene, out, templates=templates, packing=packing, steps=0,
                  extra_columns=FORCE_COLUMNS, dump_every=1, print_fidelity=False)
    ex = execute(out)
    failure = failure_message(ex, deck)
    if failure is not None:
        raise EngineError(failure)
    return out / DUMP_FILE
