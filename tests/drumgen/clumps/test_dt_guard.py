"""The dt guard's per-grain modes (:func:`drumgen.model.effects._clump_rates`) against a real
perturbation of one grain in the reference: stable just below the guard's limit, unstable not
far above it; a guard on the springs alone would have allowed an unstable dt.

Measure of growth: the largest |r − C| over the grain's 8 bonds (internal: rigid motion does
not count), relative to its value at the start (a random displacement of 1e-6 L, at rest).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clump_support as cs

from drumgen.core.errors import DrumgenError
from drumgen.engines import reference
from drumgen.model import effects as physics
from drumgen.model.packing import CLUMP_BONDS
from reference_impl.errors import ReferenceImplError

_A = np.array([a for a, _, _ in CLUMP_BONDS])
_B = np.array([b for _, b, _ in CLUMP_BONDS])
_REST = np.array([cs.SIDE * f for _, _, f in CLUMP_BONDS])


def _strain(x: np.ndarray) -> float:
    return float(np.abs(np.hypot(*(x[_A] - x[_B]).T) - _REST).max())


def _growth(scene, dt: float, steps: int, seed: int = 0) -> float:  # type: ignore[no-untyped-def]
    """max over checkpoints (every 1000 steps) of the bond strain / its initial value; inf
    when the run blows up (non-finite positions)."""
    from reference_impl.integrators import VelocityVerlet
    from reference_impl.simulation import Simulation

    pk = cs.rest_packing(scene)
    rng = np.random.default_rng(seed)
    start = cs.perturbed(pk, np.concatenate([rng.normal(size=10) * 1e-6 * cs.SIDE,
                                             np.zeros(10)]))
    sim = Simulation(reference.build_system(scene, start, track_energy=False),
                     VelocityVerlet(dt))
    s0 = _strain(sim.state.x)
    worst = 0.0
    with np.errstate(all="ignore"):
        for _ in range(steps // 1000):
            try:
                sim.run(1000)
            except (ReferenceImplError, DrumgenError, FloatingPointError):
                return math.inf
            s = _strain(sim.state.x)
            if not math.isfinite(s):
                return math.inf
            worst = max(worst, s)
    return worst / s0


def _bonds_limit(scene) -> float:  # type: ignore[no-untyped-def]
    limits = {lim.effect: lim for lim in physics.critical_time_step(scene).limits}
    return limits["bonds"].dt_crit


def test_damped_grain_is_stable_below_the_guard_and_not_far_above() -> None:
    """The preset's grain (springs, dashpots, contacts): at 0.97 dt_crit every seed decays; at
    1.25 dt_crit it blows up (measured: stable to 1.1, unstable from 1.2). The springs' own
    limit 2/ω_springs (a guard on the springs alone, 2.43e-5 s) lies above the blow-up."""
    scene = cs.one_grain()
    dt_crit = _bonds_limit(scene)
    pk = cs.rest_packing(scene)
    M, K, _ = cs.grain_matrices(scene, pk)
    springs_only = 2.0 / math.sqrt(max(np.linalg.eigvals(K / M[:, None]).real))
    print(f"guard dt_crit (bonds) = {dt_crit:.4g} s; springs alone: {springs_only:.4g} s")
    for seed in range(2):
        # decays by far more than 2x in 10 000 steps (σ ≥ 4.6e3/s over 0.15 s)
        assert _growth(scene, 0.97 * dt_crit, 10_000, seed) < 0.5
    assert _growth(scene, 1.25 * dt_crit, 10_000) > 1e3
    assert springs_only > 1.25 * dt_crit


def test_undamped_grain_at_the_guard_stays_bounded() -> None:
    """No dashpots (γ_Sp = γ_N = 0): the guard allows 0.2 of 2/ω_max (the contacts switching
    at every oscillation pump energy into Verlet nearer its linear limit). At dt_crit the
    strain stays within 2× its start (energy is conserved to O((ω dt)²) and the initial strain
    is shared among modes: measured ≤ 1.5×); at 0.7 of 2/ω_max it grows by ≥ 1e3 in 20 000
    steps (measured 1e4 - 4e4)."""
    scene = cs.one_grain(gamma_n=0.0, gamma_sp=0.0)
    dt_crit = _bonds_limit(scene)
    assert _growth(scene, dt_crit, 20_000) < 2.0
    assert _growth(scene, 3.5 * dt_crit, 20_000) > 1e3


@pytest.mark.parametrize("body", ["rigid"])
def test_rigid_grains_have_no_own_modes(body: str) -> None:
    scene = cs.one_grain(body=body)
    names = {lim.effect for lim in physics.critical_time_step(scene).limits}
    assert "bonds" not in names
    assert "bond_damping" not in names
