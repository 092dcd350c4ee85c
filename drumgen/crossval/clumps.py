"""Cross-validation of clump scenes (issue 12), for the ``drumgen compare`` harness.

- :func:`applicable_tiers` / :func:`inapplicable_tiers`: which of the four tiers apply to a
  clump scene in an engine, and why.
- :func:`tier1`: forces and torques of one force evaluation on a packing with seeded random
  velocities, the reference against LAMMPS (springs: :func:`drumgen.crossval.forces.lammps_tier1`;
  rigid grains: per-sphere forces of ``fix rigid/small`` against
  :class:`reference_impl.rigid.RigidClumpSystem` with LAMMPS's own law: m_eff of the bodies and
  the deck's per-type-pair dashpots). Bound: per grain |ΔF| ≤ 8 ε Σ|F_term|.
- :func:`tier3`: a short trajectory step by step, the reference (the scene's translation by
  :func:`drumgen.engines.reference.build_system`, with LAMMPS's m_eff for rigid grains) against
  LAMMPS's dumps: the largest |Δx| over the spheres of grains per dumped step, in units of the
  mean corner radius, against 1e-12 R; the horizon is the first step beyond it.

Each returns a result with ``to_check()`` giving a :class:`drumgen.crossval.checks.Check`.
"""

from __future__ import annotations

import contextlib
import io
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.crossval.forces import (
    BOUND_FACTOR,
    EPS,
    SPEED_RANGE,
    ForceCheck,
    ReferenceForces,
    compare,
    lammps_forces,
    lammps_tier1,
)
from drumgen.errors import DrumgenError
from drumgen.packing import Packing
from drumgen.scene import Scene

#: Tier 3: the largest allowed |Δx| between the reference and LAMMPS over the run, in mean
#: corner radii (issue 12: 1e-12 R; the spheres model reaches 4.5e-16 R after 1000 steps).
TIER3_TOLERANCE_R = 1e-12

TIER1_SOURCE = ("issue 6 bound: per grain 8 eps sum|F_term| (a few roundings per term in both "
                "codes plus a different summation order)")
TIER3_SOURCE = ("issue 12: |dx| <= 1e-12 R over the run (both codes compute the same "
                "operations; what differs is the summation order of contacts and bonds)")


def _rigid(scene: Scene) -> bool:
    return scene.grains.model == "clumps" and scene.grains.clump_body == "rigid"


def _require_clumps(scene: Scene) -> None:
    if scene.grains.model != "clumps":
        raise DrumgenError(f"grains.model: {scene.grains.model!r} (drumgen.crossval.clumps "
                           "checks clump scenes; allowed: clumps)")


# --------------------------------------------------------------------------------------
# Which tiers apply
# --------------------------------------------------------------------------------------


def applicable_tiers(scene: Scene, engine: str = "lammps") -> dict[int, str]:
    """The tiers that apply to the clump scene ``scene`` in ``engine`` (``lammps`` or
    ``liggghts``), each with the reason; the others are in :func:`inapplicable_tiers`."""
    return {t: why for t, (ok, why) in _tiers(scene, engine).items() if ok}


def inapplicable_tiers(scene: Scene, engine: str = "lammps") -> dict[int, str]:
    """The tiers that do not apply, each with the reason."""
    return {t: why for t, (ok, why) in _tiers(scene, engine).items() if not ok}


def _tiers(scene: Scene, engine: str) -> dict[int, tuple[bool, str]]:
    _require_clumps(scene)
    rigid = _rigid(scene)
    if engine == "lammps":
        if scene.run.integrator != "verlet":
            same = (False, f"run.integrator = {scene.run.integrator!r}: LAMMPS runs velocity "
                    "Verlet only, the reference would run another integrator")
        else:
            same = (True, "")
        t1 = (True, ("rigid grains: fix rigid/small's per-sphere forces against the reference's "
                     "rigid bodies with LAMMPS's law (m_eff of the bodies, the deck's dashpots "
                     "per type pair); bound 8 eps sum|F_term|") if rigid else
              ("bpm/spring bonds (rest lengths from the rest shape), the linear law inside and "
               "between grains, the rough ring; bound 8 eps sum|F_term|"))
        if rigid and scene.grains.shape_2d == "disc" and same[0]:
            same = (False, "shape_2d = 'disc': fix rigid/small gives each sphere 2/5 m r^2 of "
                    "own inertia, the scene 1/2 m r^2; the bodies turn differently")
        t3 = (same[0], same[1] or (
            "the same operations in both codes (the reference turns its rigid bodies by "
            "fix rigid/small's Richardson iteration and puts the bodies' masses in m_eff)"
            if rigid else
            "the same operations in both codes; only the summation order of contacts and "
            "bonds differs"))
        return {
            1: t1,
            2: (False, "the harness's tier-2 cases are sphere pairs and single spheres (head-on, "
                "restitution, oblique with friction, drag with friction); the clumps' analytic "
                "cases (one grain's modes against the eigen-analysis of its springs, a grain "
                "carried by the rough wall) are tests/drumgen/clumps"),
            3: t3,
            4: (True, "statistical observables (Theta, surface speed) of long runs; a clump "
                "counts as one grain"),
        }
    if engine == "liggghts":
        from drumgen.engines.liggghts_clumps import clump_model

        variant = clump_model(scene)
        if variant == "rigid":
            t1 = (False, "LIGGGHTS's fix rigid molecule: not compared (its 3D slab bodies have "
                  "no tier-1 path in this harness yet; the reference's rigid bodies exist)")
            t3 = (False, "fix rigid molecule runs the 3D slab and another rigid-body "
                  "integrator: no step-by-step counterpart")
        else:
            t1 = (True, "LIGGGHTS's own law (harmonic bonds K = alpha/2, no bond damping, "
                  "hooke/stiffness contacts): drumgen.engines.liggghts_crossval")
            t3 = (False, "the scene's damped springs are not expressible (no damped bond "
                  "style): trajectories differ from the first step")
        return {
            1: t1,
            2: (False, "no clump cases in the harness's tier 2 (see the LAMMPS entry)"),
            3: t3,
            4: (True, f"statistical observables; LIGGGHTS's {variant} variant approximates the "
                "scene (fidelity.json): expect differences of the size the variant's "
                "measured effect shows"),
        }
    raise DrumgenError(f"engine: {engine!r} (allowed: lammps, liggghts)")


# --------------------------------------------------------------------------------------
# Tier 1
# --------------------------------------------------------------------------------------


def rigid_random_state(packing: Packing, seed: int, *,
                       speeds: tuple[float, float] = SPEED_RANGE) -> Packing:
    """``packing`` with seeded random rigid-body motions of its grains: per grain a velocity
    of log-uniform speed in ``speeds`` (m/s), random direction, and a spin ω of log-uniform
    |ω| L/2 in ``speeds`` with a random sign; each sphere moves with v + ω ẑ × (x − x_cm) and
    spins at ω (fix rigid/small would reset any other motion of a body's spheres)."""
    rng = np.random.default_rng(seed)
    vx, vy, w = packing.vx.copy(), packing.vy.copy(), packing.omegaz.copy()
    lo, hi = math.log(speeds[0]), math.log(speeds[1])
    for m in np.unique(packing.mol[packing.mol > 0]):
        sel = np.flatnonzero(packing.mol == m)
        mass = packing.mass[sel]
        xc = float(np.dot(mass, packing.x[sel]) / mass.sum())
        yc = float(np.dot(mass, packing.y[sel]) / mass.sum())
        reach = float(np.max(np.hypot(packing.x[sel] - xc, packing.y[sel] - yc)))
        speed = math.exp(rng.uniform(lo, hi))
        phi = rng.uniform(0.0, 2.0 * math.pi)
        omega = math.exp(rng.uniform(lo, hi)) / reach * rng.choice([-1.0, 1.0])
        vx[sel] = speed * math.cos(phi) - omega * (packing.y[sel] - yc)
        vy[sel] = speed * math.sin(phi) + omega * (packing.x[sel] - xc)
        w[sel] = omega
    return replace(packing, vx=vx, vy=vy, omegaz=w)


def rigid_reference_forces(scene: Scene, packing: Packing) -> ReferenceForces:
    """One setup force evaluation of the reference's rigid grains with LAMMPS's law (m_eff of
    the bodies, the deck's dashpots per type pair), per sphere, and the scales of the bound:
    Σ|F_n| over the sphere's contacts (spheres of other grains and the ring) plus m g."""
    from drumgen.contact.lammps import coefficients, lammps_params
    from drumgen.engines.lammps_deck import rigid_coefficients
    from drumgen.engines.reference import build_system
    from reference_impl import laws as L
    from reference_impl.neighbours import cell_list_pairs

    system = build_system(scene, packing, track_energy=False, rigid_meff="bodies")
    st = system.initial_state()
    system.compute_forces(st, scene.run.dt, setup=True)
    fx, fy = st.F[0].copy(), st.F[1].copy()
    n = packing.n
    g = packing.grain_mask
    x = np.column_stack([packing.x, packing.y])
    v = np.column_stack([packing.vx, packing.vy])
    i, j = cell_list_pairs(x, packing.radius, 0.0, exclude_group=~g, mol=packing.mol)
    d = np.hypot(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
    touch = d < packing.radius[i] + packing.radius[j]
    i, j, d = i[touch], j[touch], d[touch]
    sf = np.zeros(n)
    wall_contacts = 0
    if i.size:
        coeffs = rigid_coefficients(scene, coefficients(scene, packing))
        params = lammps_params(coeffs, packing.type[i], packing.type[j])
        body = np.where(g, 0.0, np.inf)
        for m in np.unique(packing.mol[packing.mol > 0]):
            sel = packing.mol == m
            body[sel] = packing.mass[sel].sum()
        mi, mj = body[i], body[j]
        with np.errstate(invalid="ignore"):
            meff = np.where(np.isinf(mi), mj, np.where(np.isinf(mj), mi, mi * mj / (mi + mj)))
        nvec = (x[i] - x[j]) / d[:, None]
        res = L.LAWS["linear"](packing.radius[i] + packing.radius[j] - d, nvec, v[i] - v[j],
                               None, None, packing.radius[i], packing.radius[j], meff,
                               L.effective_radius(packing.radius[i], packing.radius[j]), params)
        mag = np.abs(res.F_n)
        sf += np.bincount(i, mag, n) + np.bincount(j, mag, n)
        wall_contacts = int((~g[i] | ~g[j]).sum())
    if scene.gravity > 0 and scene.effects.gravity is not False:
        sf += np.where(g, packing.mass * scene.gravity, 0.0)
    return ReferenceForces(fx, fy, np.zeros(n), sf, np.zeros(n), int(i.size) - wall_contacts,
                           wall_contacts, 0, 0, 0)


@dataclass(frozen=True)
class Tier1Result:
    """A tier-1 comparison of a clump scene: the :class:`ForceCheck`, the variant and the
    engine."""

    engine: str
    variant: str
    check: ForceCheck

    def to_check(self) -> Any:
        from drumgen.crossval.checks import bound_check

        c = self.check
        return bound_check(
            1, f"clump forces ({self.variant})", ("reference", self.engine),
            "max over grains of |dF| / (eps sum|F_term|)",
            max(c.worst_force, c.worst_torque), c.factor, TIER1_SOURCE, **c.as_dict())


def tier1(scene: Scene, packing: Packing, work: Path, *, seed: int = 0,
          templates: Path | None = None) -> Tier1Result:
    """Tier 1 of a clump scene in LAMMPS (module docstring). ``work``: a folder for the deck."""
    _require_clumps(scene)
    if not _rigid(scene):
        return Tier1Result("lammps", "springs",
                           lammps_tier1(scene, packing, work, seed=seed, templates=templates))
    state = rigid_random_state(packing, seed)
    engine = lammps_forces(scene, state, Path(work), templates=templates)
    ref = rigid_reference_forces(scene, state)
    return Tier1Result("lammps", "rigid", compare(ref, state, engine, factor=BOUND_FACTOR,
                                                  rotation=False))


# --------------------------------------------------------------------------------------
# Tier 3
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tier3Result:
    """A step-by-step comparison: ``steps`` (dumped steps), ``dx_over_R`` (the largest |Δx| over
    grain spheres at each, in mean corner radii R), ``worst`` (its maximum), ``horizon`` (the
    first step with |Δx| > ``tolerance`` R, None if none), ``tolerance``, ``passed``,
    ``variant``, ``atoms``, ``grains``."""

    steps: np.ndarray
    dx_over_R: np.ndarray
    worst: float
    horizon: int | None
    tolerance: float
    passed: bool
    variant: str
    atoms: int
    grains: int

    def summary(self) -> str:
        last = int(self.steps[-1]) if self.steps.size else 0
        hz = "none" if self.horizon is None else f"step {self.horizon}"
        return (f"tier 3 ({self.variant}, {self.grains} grains, {self.atoms} atoms, {last} "
                f"steps): worst |dx| = {self.worst:.3g} R; horizon ({self.tolerance:g} R): {hz}")

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["steps"] = self.steps.tolist()
        d["dx_over_R"] = self.dx_over_R.tolist()
        return d

    def to_check(self) -> Any:
        from drumgen.crossval.checks import bound_check

        return bound_check(3, f"clump trajectory ({self.variant})", ("reference", "lammps"),
                           "max |dx| / R over the run", self.worst, self.tolerance,
                           TIER3_SOURCE, horizon=self.horizon, steps=int(self.steps[-1]),
                           grains=self.grains, atoms=self.atoms)


def short_scene(scene: Scene, steps: int, dump_every: int) -> Scene:
    """``scene`` shortened to ``steps`` steps, dumping x, y, vx, vy every ``dump_every`` steps
    (no observables: the comparison reads positions only)."""
    from drumgen.crossval.runs import with_updates

    return with_updates(scene, run={"steps": steps, "duration": None},
                        outputs={"dump_every": dump_every, "observables": [],
                                 "columns": ["vx", "vy"]})


def reference_positions(scene: Scene, packing: Packing, steps: int, every: int
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, x, y) of the reference run of ``scene`` from ``packing`` at multiples of
    ``every`` (step 0 included); rigid grains as ``fix rigid/small`` computes them (m_eff of
    the bodies, the orientation turned by Richardson iteration)."""
    from drumgen.engines.reference import build_integrator, build_system
    from reference_impl.simulation import Simulation

    rigid = _rigid(scene)
    system = build_system(scene, packing, track_energy=False,
                          rigid_meff="bodies" if rigid else "spheres",
                          rigid_rotation="richardson" if rigid else "exact")
    sim = Simulation(system, build_integrator(scene))
    out_s, out_x, out_y = [0], [sim.state.x[:, 0].copy()], [sim.state.x[:, 1].copy()]

    def grab(s: Any) -> None:
        out_s.append(s.step)
        out_x.append(s.state.x[:, 0].copy())
        out_y.append(s.state.x[:, 1].copy())

    sim.run(steps, every=every, callback=grab)
    return np.array(out_s), np.array(out_x), np.array(out_y)


def tier3(scene: Scene, packing: Packing, work: Path, *, steps: int = 1000,
          dump_every: int = 10, tolerance: float = TIER3_TOLERANCE_R) -> Tier3Result:
    """Tier 3 of a clump scene: LAMMPS and the reference from ``packing`` for ``steps`` steps,
    positions compared every ``dump_every`` steps (module docstring). ``work``: the LAMMPS run
    directory (created)."""
    from drumgen.crossval.runs import frames, run

    _require_clumps(scene)
    if scene.run.integrator != "verlet":
        raise DrumgenError(f"run.integrator: {scene.run.integrator!r} (tier 3 against LAMMPS "
                           "needs velocity Verlet)")
    short = short_scene(scene, steps, dump_every)
    with contextlib.redirect_stderr(io.StringIO()):
        manifest = run("lammps", short, Path(work), packing)
    fr = frames(Path(work), manifest, columns=("x", "y"))
    order = np.argsort(packing.id)
    if not np.array_equal(fr.id, packing.id[order]):
        raise DrumgenError("tier 3: LAMMPS's dump has other atom ids than the packing")
    r_steps, rx, ry = reference_positions(short, packing, steps, dump_every)
    common = np.intersect1d(fr.step, r_steps)
    ke = np.searchsorted(fr.step, common)
    kr = np.searchsorted(r_steps, common)
    g = packing.grain_mask[order]
    dx = np.hypot(fr["x"][ke] - rx[kr][:, order], fr["y"][ke] - ry[kr][:, order])[:, g]
    r_bar = scene.grains.mean_radius()
    per_step = dx.max(axis=1) / r_bar
    over = np.flatnonzero(per_step > tolerance)
    worst = float(per_step.max()) if per_step.size else 0.0
    return Tier3Result(
        steps=common, dx_over_R=per_step, worst=worst,
        horizon=int(common[over[0]]) if over.size else None, tolerance=tolerance,
        passed=bool(over.size == 0), variant="rigid" if _rigid(scene) else "springs",
        atoms=packing.n, grains=int(np.unique(packing.mol[packing.mol > 0]).size))


__all__ = [
    "EPS",
    "TIER3_TOLERANCE_R",
    "Tier1Result",
    "Tier3Result",
    "applicable_tiers",
    "inapplicable_tiers",
    "reference_positions",
    "rigid_random_state",
    "rigid_reference_forces",
    "short_scene",
    "tier1",
    "tier3",
]
