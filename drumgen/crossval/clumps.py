"""Cross-validation of clump scenes, for the ``drumgen compare`` harness.

- :func:`applicable_tiers` / :func:`inapplicable_tiers`: which of the four tiers apply to a
  clump scene in an engine, and why.
- :func:`tier1`: forces and torques of one force evaluation on a packing with seeded random
  velocities, the reference against LAMMPS or LIGGGHTS (:func:`force_comparison`). Springs in
  LAMMPS: the harness's random state and :func:`drumgen.crossval.forces.lammps_reference_forces`;
  rigid grains in LAMMPS: per-sphere forces of ``fix rigid/small`` against
  :class:`reference_impl.rigid.RigidClumpSystem` with LAMMPS's own law (m_eff of the bodies and
  the deck's per-type-pair dashpots); LIGGGHTS's harmonic bonds: the harness's random state and
  :func:`drumgen.crossval.liggghts_forces.liggghts_reference_forces`; LIGGGHTS's rigid grains
  (``fix rigid molecule``): per-sphere forces of ``run 0`` against the reference's rigid bodies
  with the LIGGGHTS deck's very coefficients and body masses in m_eff
  (:func:`liggghts_rigid_reference_forces`). Bound: per grain |ΔF| ≤ 8 ε Σ|F_term|.
- :func:`tier3`: a short trajectory step by step, the reference (the scene's translation by
  :func:`drumgen.engines.reference.build_system`, with the bodies' m_eff and Richardson's
  rotation for rigid grains; LIGGGHTS's undamped harmonic bonds for its bonds variant,
  :func:`liggghts_bonds_system`) against the dumps of LAMMPS (springs or ``fix rigid/small``) or
  LIGGGHTS (harmonic bonds or ``fix rigid molecule``): the largest |Δx| over the spheres of grains
  per dumped step, in units of the mean corner radius, against 1e-12 R (rigid grains: 1e-11 R,
  :data:`TIER3_RIGID_TOLERANCE_R`); the horizon is the first step beyond it.

Each returns a result with ``to_check()`` giving a :class:`drumgen.crossval.checks.Check`.
"""

from __future__ import annotations

import contextlib
import io
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.crossval import liggghts_forces as LC
from drumgen.crossval.checks import bound_check
from drumgen.crossval.forces import (
    BOUND_FACTOR,
    EPS,
    SPEED_RANGE,
    ForceCheck,
    ReferenceForces,
    compare,
    lammps_forces,
    lammps_reference_forces,
    random_state,
    transition_speed,
)
from drumgen.crossval.liggghts_forces import _scales, reference_tables
from drumgen.crossval.runs import frames, run, with_updates
from drumgen.crossval.tier1 import ratios
from drumgen.engines.lammps.contact import coefficients, lammps_params
from drumgen.engines.lammps.deck import rigid_coefficients
from drumgen.engines.reference import (
    DECK_ORDER,
    build_integrator,
    build_system,
    reference_bonds,
    reference_system,
)
from drumgen.model.bonds import clump_bonds
from drumgen.model.clumps import clump_model
from drumgen.model.effects import active_effects
from drumgen.model.packing import Packing
from drumgen.scene import Scene
from reference_impl import laws as L
from reference_impl.neighbours import cell_list_pairs
from reference_impl.rigid import RigidClumpSystem
from reference_impl.simulation import Simulation

#: Tier 3: the largest allowed |Δx| between the reference and LAMMPS over the run, in mean
#: corner radii (1e-12 R, as for spheres; the spheres model reaches 4.5e-16 R after 1000 steps).
TIER3_TOLERANCE_R = 1e-12

#: Tier 3 of rigid grains: LAMMPS's fix rigid/small and LIGGGHTS's fix rigid keep each body's
#: sphere offsets in its principal-axis frame, the reference in the start frame, so the spheres'
#: positions round differently (a few ulp per step); the contacts amplify that to 1.6e-12 R
#: (LAMMPS, tests/drumgen/clumps/test_crossval.py) and 1.8e-12 R (LIGGGHTS,
#: tests/drumgen/clumps/test_liggghts_rigid.py) over 1000 steps of 30 fallen clumps. Ten times
#: that, far below the 3e-10 R an exact rotation instead of Richardson's gives (O((omega dt)^3)
#: per step).
TIER3_RIGID_TOLERANCE_R = 1e-11

TIER1_SOURCE = ("round-off bound: per grain 8 eps sum|F_term| (a few roundings per term in both "
                "codes plus a different summation order)")
TIER3_SOURCE = ("round-off bound: |dx| <= 1e-12 R over the run (both codes compute the same "
                "operations; what differs is the summation order of contacts and bonds)")
TIER3_RIGID_SOURCE = ("rigid grains: 10x the measured 1.6e-12 R (LAMMPS) and 1.8e-12 R "
                      "(LIGGGHTS) over 1000 steps (the engines keep body offsets in the "
                      "principal-axis frame: a few ulp per step, amplified by the contacts); an "
                      "exact rotation instead of Richardson's gives 3e-10 R")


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
        variant = clump_model(scene)
        if variant == "rigid":
            if scene.drum.wall == "smooth":
                t1 = (False, "fix rigid molecule at a smooth wall: fix wall/gran's body-mass "
                      "m_eff has no reference counterpart in this harness (the clumps' wall is "
                      "rough)")
            else:
                t1 = (True, "fix rigid molecule's per-sphere forces of run 0 (3D slab, every "
                      "z = 0: no force leaves the plane) against the reference's rigid bodies "
                      "with the LIGGGHTS deck's coefficients (body masses in m_eff, the "
                      "dashpots corrected per type pair); bound 8 eps sum|F_term|")
            if scene.run.integrator != "verlet":
                t3 = (False, f"run.integrator = {scene.run.integrator!r}: LIGGGHTS runs "
                      "velocity Verlet only, the reference would run another integrator")
            elif scene.grains.shape_2d == "disc":
                t3 = (False, "shape_2d = 'disc': fix rigid molecule's 3D bodies give each "
                      "sphere 2/5 m r^2 of own inertia, the scene 1/2 m r^2; the bodies turn "
                      "differently")
            else:
                t3 = (True, "fix rigid molecule's 3D slab bodies turn about z only; the "
                      "reference turns its rigid bodies by Richardson's iteration (as LAMMPS's "
                      "fix rigid, which LIGGGHTS's is) with the bodies' masses in m_eff")
        else:
            t1 = (True, "LIGGGHTS's own law (harmonic bonds K = alpha/2, no bond damping, "
                  "hooke/stiffness contacts): drumgen.crossval.liggghts_forces")
            if scene.run.integrator != "verlet":
                t3 = (False, f"run.integrator = {scene.run.integrator!r}: LIGGGHTS runs "
                      "velocity Verlet only, the reference would run another integrator")
            else:
                t3 = (True, "LIGGGHTS's own law step by step (harmonic bonds K = alpha/2 with "
                      "the start state's lengths at rest, no bond damping, hooke/stiffness "
                      "contacts) against the reference running that law "
                      "(liggghts_bonds_system); the scene's damped springs are not expressible "
                      "in LIGGGHTS (fidelity.json), which this tier does not measure")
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
        coeffs = rigid_coefficients(scene, coefficients(scene, packing, active_effects(scene)))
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


def liggghts_rigid_reference_forces(scene: Scene, packing: Packing) -> ReferenceForces:
    """One setup force evaluation of the reference's rigid grains with the LIGGGHTS deck's law
    and very coefficients (:func:`drumgen.crossval.liggghts_forces.reference_tables`:
    ``hooke/stiffness`` kn = Y and gamman per type pair, the dashpots already corrected by
    :func:`drumgen.model.clumps.rigid_damping_factors`), body masses in m_eff (what
    ``fix rigid molecule`` hands the pair style), no contacts inside a body (``neigh_modify
    exclude molecule all``), the rough wall's spheres prescribed; per sphere, with the scales of
    the bound: the elastic and damping parts of every contact
    (:func:`drumgen.crossval.liggghts_forces._scales`) plus m g."""
    _require_clumps(scene)
    if clump_model(scene) != "rigid":
        raise DrumgenError("tier 1 (liggghts, rigid): grains.clump_body = 'springs' (the bonds "
                           "variant is drumgen.crossval.liggghts_forces.liggghts_tier1)")
    if scene.drum.wall == "smooth":
        raise DrumgenError("tier 1 (liggghts, rigid): drum.wall = 'smooth' (allowed: rough, "
                           "none; fix wall/gran's body-mass m_eff has no reference counterpart)")
    pair_table, _ = reference_tables(scene, packing)
    system = reference_system(scene, packing, contact=pair_table, wall_contact=None,
                              convention="exact", rotation=False, exclude_same_mol=True,
                              order=DECK_ORDER, carry_omega=True)
    mass = system.particles.mass
    rigid = RigidClumpSystem(system, meff="bodies")
    st = rigid.initial_state()
    rigid.compute_forces(st, scene.run.dt, setup=True)
    fx, fy = st.F[0].copy(), st.F[1].copy()
    b = rigid.bodies
    body_mass = mass.copy()
    body_mass[b.atoms] = b.mass[b.body]
    sf, _stq, pairs, n_wall, _sl, _vi, _nb = _scales(scene, packing, pair_table, None, None,
                                                    body_mass, None, None, st, L)
    n = packing.n
    return ReferenceForces(fx, fy, np.zeros(n), sf, np.zeros(n), pairs, n_wall, 0, 0, 0)


@dataclass(frozen=True)
class ForceData:
    """One tier-1 force evaluation of a clump scene: the ``variant`` (``springs``, ``rigid`` or
    LIGGGHTS's ``bonds``), the ``state`` (the packing with the random velocities), the
    reference's forces ``ref``, the ``engine``'s force dump columns (``forces``, by id) and
    whether torques are compared (``rotation``)."""

    engine: str
    variant: str
    state: Packing
    ref: ReferenceForces
    forces: dict[str, np.ndarray]
    rotation: bool


def variant_of(scene: Scene, engine: str) -> str:
    """The clump variant ``engine`` runs: ``springs`` or ``rigid`` (LAMMPS: the scene's own),
    ``bonds`` or ``rigid`` (LIGGGHTS: :func:`drumgen.model.clumps.clump_model`)."""
    if engine == "liggghts":
        return clump_model(scene)
    return "rigid" if _rigid(scene) else "springs"


def force_comparison(scene: Scene, packing: Packing, work: Path, *, engine: str = "lammps",
                     seed: int = 0, templates: Path | None = None,
                     engine_scene: Scene | None = None) -> ForceData:
    """The reference's and ``engine``'s forces on ``packing`` with seeded random velocities
    (module docstring). ``engine_scene``: a scene for the engine only (a deliberately wrong
    coefficient, for the harness's own tests); the reference keeps ``scene``."""
    _require_clumps(scene)
    eng_scene = scene if engine_scene is None else engine_scene
    variant = variant_of(scene, engine)
    work = Path(work)
    if engine == "lammps":
        if variant == "rigid":
            state = rigid_random_state(packing, seed)
            forces = lammps_forces(eng_scene, state, work, templates=templates)
            return ForceData(engine, variant, state, rigid_reference_forces(scene, state),
                             forces, False)

        rotation = "rotation" in active_effects(scene)
        state = random_state(packing, seed, speeds=SPEED_RANGE,
                             contact_speed=transition_speed(scene, packing), rotation=rotation)
        forces = lammps_forces(eng_scene, state, work, templates=templates)
        return ForceData(engine, variant, state, lammps_reference_forces(scene, state), forces,
                         rotation)
    if engine == "liggghts":
        if variant == "rigid":
            state = rigid_random_state(packing, seed)
            forces = LC.liggghts_forces(eng_scene, state, work, templates=templates)
            return ForceData(engine, variant, state,
                             liggghts_rigid_reference_forces(scene, state), forces, False)
        rotation = "rotation" in active_effects(scene)
        state = random_state(packing, seed, contact_speed=LC.transition_speed(scene, packing),
                             rotation=rotation)
        forces = LC.liggghts_forces(eng_scene, state, work, templates=templates)
        return ForceData(engine, variant, state, LC.liggghts_reference_forces(scene, state),
                         forces, rotation)
    raise DrumgenError(f"engine: {engine!r} (allowed: lammps, liggghts)")


@dataclass(frozen=True)
class Tier1Result:
    """A tier-1 comparison of a clump scene: the :class:`ForceCheck`, the variant, the engine
    and the per-grain ratios |ΔF| / (ε Σ|F_term|) and |Δτ| / (ε Σ|τ_term|) (grains only, for
    the report's histograms; ``state`` labels them)."""

    engine: str
    variant: str
    check: ForceCheck
    force_ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def state(self) -> str:
        return f"clumps ({self.variant}), random state"

    def to_check(self) -> Any:
        c = self.check
        return bound_check(
            1, f"clump forces ({self.variant})", ("reference", self.engine),
            "max over grains of |dF| / (eps sum|F_term|)",
            max(c.worst_force, c.worst_torque), c.factor, TIER1_SOURCE, **c.as_dict())


def tier1(scene: Scene, packing: Packing, work: Path, *, seed: int = 0,
          templates: Path | None = None, engine: str = "lammps",
          engine_scene: Scene | None = None) -> Tier1Result:
    """Tier 1 of a clump scene in ``engine`` (module docstring). ``work``: a folder for the
    deck; ``engine_scene``: see :func:`force_comparison`."""
    d = force_comparison(scene, packing, work, engine=engine, seed=seed, templates=templates,
                         engine_scene=engine_scene)
    chk = compare(d.ref, d.state, d.forces, factor=BOUND_FACTOR, rotation=d.rotation)
    rf, rt = ratios(d.ref, d.state, d.forces, d.rotation)
    return Tier1Result(engine, d.variant, chk, rf, rt)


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
    engine: str = "lammps"

    def summary(self) -> str:
        last = int(self.steps[-1]) if self.steps.size else 0
        hz = "none" if self.horizon is None else f"step {self.horizon}"
        return (f"tier 3 ({self.engine}, {self.variant}, {self.grains} grains, {self.atoms} "
                f"atoms, {last} steps): worst |dx| = {self.worst:.3g} R; horizon "
                f"({self.tolerance:g} R): {hz}")

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["steps"] = self.steps.tolist()
        d["dx_over_R"] = self.dx_over_R.tolist()
        return d

    def to_check(self) -> Any:
        source = TIER3_RIGID_SOURCE if self.variant == "rigid" else TIER3_SOURCE
        return bound_check(3, f"clump trajectory ({self.variant})", ("reference", self.engine),
                           "max |dx| / R over the run", self.worst, self.tolerance,
                           source, horizon=self.horizon, steps=int(self.steps[-1]),
                           grains=self.grains, atoms=self.atoms)


def short_scene(scene: Scene, steps: int, dump_every: int) -> Scene:
    """``scene`` shortened to ``steps`` steps, dumping x, y, vx, vy every ``dump_every`` steps
    (no observables: the comparison reads positions only)."""
    return with_updates(scene, run={"steps": steps, "duration": None},
                        outputs={"dump_every": dump_every, "observables": [],
                                 "columns": ["vx", "vy"]})


def liggghts_bonds_system(scene: Scene, packing: Packing) -> Any:
    """The reference's :class:`reference_impl.system.System` of a clump scene with LIGGGHTS's
    bonds variant and LIGGGHTS's own law: the deck's contact coefficients per type pair
    (:func:`drumgen.crossval.liggghts_forces.reference_tables`), ``bond_style harmonic``
    F = 2K (r0 − r) = α (r0 − r) with the deck's rest lengths
    (:func:`drumgen.model.bonds.clump_bonds`: the start state's distances) and no bond
    damping, the rough ring prescribed (``fix move rotate``), gravity; summed in the deck's order
    (pair, bonds, wall, gravity). The same system as the LIGGGHTS tier 1
    (:func:`drumgen.crossval.liggghts_forces.liggghts_reference_forces`)."""
    _require_clumps(scene)
    if clump_model(scene) != "bonds":
        raise DrumgenError(f"LIGGGHTS clump variant {clump_model(scene)!r} (allowed: bonds)")
    eff = active_effects(scene)
    pair_table, wall_table = reference_tables(scene, packing)
    rotation = "rotation" in eff
    bonds = reference_bonds(clump_bonds(scene, packing, eff), rest="start", damped=False)
    return reference_system(scene, packing, contact=pair_table, wall_contact=wall_table,
                            convention="liggghts_primitive", bonds=bonds, rotation=rotation,
                            order=DECK_ORDER)


def reference_positions(scene: Scene, packing: Packing, steps: int, every: int, *,
                        engine: str = "lammps") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, x, y) of the reference run of ``scene`` from ``packing`` at multiples of
    ``every`` (step 0 included), as ``engine`` computes it: rigid grains as ``fix rigid/small``
    and LIGGGHTS's ``fix rigid`` do (m_eff of the bodies, the orientation turned by Richardson
    iteration); LIGGGHTS's bonds variant by :func:`liggghts_bonds_system`."""
    rigid = _rigid(scene)
    if engine == "liggghts" and not rigid:
        system = liggghts_bonds_system(scene, packing)
    else:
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
          dump_every: int = 10, tolerance: float | None = None,
          engine: str = "lammps") -> Tier3Result:
    """Tier 3 of a clump scene: ``engine`` (``lammps`` or ``liggghts``) and the reference
    running that engine's law from ``packing`` for ``steps`` steps, positions compared every
    ``dump_every`` steps (module docstring). ``work``: the engine's run directory (created).
    ``tolerance`` (in R): default :data:`TIER3_TOLERANCE_R`, for rigid grains
    :data:`TIER3_RIGID_TOLERANCE_R`."""
    _require_clumps(scene)
    if engine not in ("lammps", "liggghts"):
        raise DrumgenError(f"engine: {engine!r} (allowed: lammps, liggghts)")
    if tolerance is None:
        tolerance = TIER3_RIGID_TOLERANCE_R if _rigid(scene) else TIER3_TOLERANCE_R
    if scene.run.integrator != "verlet":
        raise DrumgenError(f"run.integrator: {scene.run.integrator!r} (tier 3 against {engine} "
                           "needs velocity Verlet)")
    short = short_scene(scene, steps, dump_every)
    with contextlib.redirect_stderr(io.StringIO()):
        manifest = run(engine, short, Path(work), packing)
    fr = frames(Path(work), manifest, columns=("x", "y"))
    order = np.argsort(packing.id)
    if not np.array_equal(fr.id, packing.id[order]):
        raise DrumgenError(f"tier 3: {engine}'s dump has other atom ids than the packing")
    r_steps, rx, ry = reference_positions(short, packing, steps, dump_every, engine=engine)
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
        passed=bool(over.size == 0), variant=variant_of(scene, engine),
        atoms=packing.n, grains=int(np.unique(packing.mol[packing.mol > 0]).size),
        engine=engine)


__all__ = [
    "EPS",
    "TIER3_RIGID_TOLERANCE_R",
    "TIER3_TOLERANCE_R",
    "ForceData",
    "Tier1Result",
    "Tier3Result",
    "applicable_tiers",
    "force_comparison",
    "inapplicable_tiers",
    "liggghts_bonds_system",
    "liggghts_rigid_reference_forces",
    "reference_positions",
    "rigid_random_state",
    "rigid_reference_forces",
    "short_scene",
    "tier1",
    "tier3",
    "variant_of",
]
