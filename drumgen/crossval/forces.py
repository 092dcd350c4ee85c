"""Tier 1 of the cross-validation: per-grain forces and torques of one force evaluation, the
reference against an engine, on the same packing with seeded random velocities.

The reference runs the engine's own law with the deck's very coefficients (for LAMMPS:
:func:`drumgen.engines.lammps.contact.coefficients`, K per atom-type pair, the wall's own K, m_eff
= m_grain
for frozen wall spheres, the region's zero wall velocity at setup), through
:class:`reference_impl.system.System`; the engine runs its deck with ``run 0``.

The bound: per grain

    |ΔF| ≤ 8 ε Σ|F_term|,   |Δτ| ≤ 8 ε Σ|τ_term|,

ε = float64 epsilon, Σ over the terms summed into that grain's force (each contact's force
vector, each bond's, the wall's, gravity), because the net force of a bed grain nearly cancels:
a bound relative to the net force means nothing. Each term is computed with a few roundings in
both codes (≈ 2-4 ε relative) and summed in a different order (≤ (k-1) ε Σ|terms| for k terms in
the worst case, far less in practice); 8 ε is what is left for a correct implementation. A force
law with one coefficient wrong by even 1e-12 relative fails it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from drumgen import dumps
from drumgen.core.errors import DrumgenError, EngineError
from drumgen.engines.lammps import execute, failure_message
from drumgen.engines.lammps.contact import coefficients, lammps_params, reference_tables
from drumgen.engines.lammps.deck import FORCES_ENTRY, FORCES_FILE, render_deck
from drumgen.engines.reference import DECK_ORDER, reference_bonds, reference_system
from drumgen.model.bonds import clump_bonds
from drumgen.model.effects import active_effects
from drumgen.model.packing import Packing
from drumgen.scene import Scene
from reference_impl import laws as L
from reference_impl.laws import effective_mass, effective_radius
from reference_impl.neighbours import cell_list_pairs

EPS = float(np.finfo(float).eps)

#: The per-grain bound factor: |ΔF| ≤ BOUND_FACTOR ε Σ|F_term|.
BOUND_FACTOR = 8.0

#: Speeds of the random state (m/s): log-uniform between these.
SPEED_RANGE = (1e-3, 1e-1)

#: Least fraction of contacts in each Coulomb branch (sliding, viscous) for a meaningful check.
MIN_BRANCH_FRACTION = 0.2


@dataclass(frozen=True)
class ForceCheck:
    """Result of one tier-1 comparison.

    ``grains``: grains compared; ``contacts``: grain-grain contacts; ``wall_contacts``;
    ``sliding`` / ``viscous``: contacts (pairs and wall) in each Coulomb branch (0 without a
    tangential force); ``bonds``; ``worst_force`` / ``worst_torque``: max over grains of
    |ΔF| / (ε Σ|F_term|) (the check passes when ≤ ``factor``); ``worst_force_id`` /
    ``worst_torque_id``: where; ``max_abs_dforce_N`` / ``max_abs_dtorque_Nm``: the largest
    differences; ``factor``; ``passed``; ``branches_ok``: both Coulomb branches hold ≥ 20 %
    of the tangential contacts."""

    grains: int
    contacts: int
    wall_contacts: int
    sliding: int
    viscous: int
    bonds: int
    worst_force: float
    worst_force_id: int
    worst_torque: float
    worst_torque_id: int
    max_abs_dforce_N: float
    max_abs_dtorque_Nm: float
    factor: float
    passed: bool
    branches_ok: bool

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def summary(self) -> str:
        return (f"tier 1: {self.grains} grains, {self.contacts} contacts + {self.wall_contacts} "
                f"wall contacts ({self.sliding} sliding, {self.viscous} viscous), {self.bonds} "
                f"bonds; worst |dF| = {self.worst_force:.3g} eps sum|F| (id {self.worst_force_id}),"
                f" worst |dtau| = {self.worst_torque:.3g} eps sum|tau| (id "
                f"{self.worst_torque_id}); bound {self.factor:g}: "
                f"{'passed' if self.passed else 'FAILED'}")


# --------------------------------------------------------------------------------------
# The state
# --------------------------------------------------------------------------------------


#: Per-grain speeds of the random state are log-uniform over NOISE_DECADES decades either side of
#: NOISE_CENTRE times the bed's Coulomb transition speed (:func:`transition_speed`). The centre is
#: a decade below the transition because a contact's v_t adds two translational and two spin
#: terms, and the normal dashpot lowers |F_n| (so the cap) on separating contacts: measured on the
#: settled `small` bed, centre factors 1, 0.3, 0.1, 0.03 put 18 %, 24 %, 39 %, 60 % of the
#: contacts on the viscous branch.
NOISE_DECADES = 2.0
NOISE_CENTRE = 0.1


def transition_speed(scene: Scene, packing: Packing) -> float | None:
    """The median over the packing's touching grain pairs of μ F_el / (γ_S m_eff) (m/s): the
    tangential speed at which a contact of the resting bed leaves the viscous branch for the
    Coulomb cap. None without friction or without contacts."""
    eff = active_effects(scene)
    if "tangential_force" not in eff:
        return None
    g = np.flatnonzero(packing.grain_mask)
    x = np.column_stack([packing.x[g], packing.y[g]])
    r = packing.radius[g]
    i, j = cell_list_pairs(x, r, 0.0)
    xi = r[i] + r[j] - np.hypot(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
    keep = xi > 0
    if not keep.any():
        return None
    i, j, xi = i[keep], j[keep], xi[keep]
    params = lammps_params(coefficients(scene, packing, eff), packing.type[g][i],
                           packing.type[g][j])
    f_el = params.K * np.sqrt(xi * effective_radius(r[i], r[j])) * xi
    m_eff = effective_mass(packing.mass[g][i], packing.mass[g][j])
    return float(np.median(params.mu * f_el / (params.x_t * params.eta * m_eff)))


def random_state(packing: Packing, seed: int, *, speeds: tuple[float, float] = SPEED_RANGE,
                 contact_speed: float | None = None, rotation: bool = True) -> Packing:
    """``packing`` with seeded random grain velocities and spins:
    v_i = V + δv_i, ω_i = ±u_i / R_i.

    V: one random translation of the whole bed, |V| log-uniform in ``speeds`` (m/s), so grain
    speeds lie in that range (1e-3 to 1e-1 m/s by default); δv_i (random directions) and u_i are
    log-uniform over :data:`NOISE_CENTRE` × ``contact_speed`` (m/s; see :func:`transition_speed`)
    times 10^±2, so the
    relative tangential speeds at contacts straddle the Coulomb transition and both branches are
    well populated. (Independent velocities of 1e-3 m/s or more would put nearly every contact of
    a resting bed on the Coulomb cap; a common rotation of the bed would make v_t the small
    difference of large terms.) Without ``contact_speed`` the per-grain parts are log-uniform in
    ``speeds`` too. ω = 0 without ``rotation``. Clump spheres move independently (the bonds
    stretch). Wall spheres keep their prescribed motion."""
    rng = np.random.default_rng(seed)
    g = packing.grain_mask
    n = int(g.sum())
    lo, hi = math.log(speeds[0]), math.log(speeds[1])
    if contact_speed is None:
        nlo, nhi = lo, hi
    else:
        c = math.log(NOISE_CENTRE * contact_speed)
        nlo, nhi = c - NOISE_DECADES * math.log(10.0), c + NOISE_DECADES * math.log(10.0)
    big_v = math.exp(rng.uniform(lo, hi))
    phi0 = rng.uniform(0.0, 2.0 * math.pi)
    speed = np.exp(rng.uniform(nlo, nhi, n))
    phi = rng.uniform(0.0, 2.0 * math.pi, n)
    spin = np.exp(rng.uniform(nlo, nhi, n)) * rng.choice([-1.0, 1.0], n) / packing.radius[g]
    vx, vy, w = packing.vx.copy(), packing.vy.copy(), packing.omegaz.copy()
    vx[g] = big_v * math.cos(phi0) + speed * np.cos(phi)
    vy[g] = big_v * math.sin(phi0) + speed * np.sin(phi)
    w[g] = spin if rotation else 0.0
    return replace(packing, vx=vx, vy=vy, omegaz=w)


# --------------------------------------------------------------------------------------
# The reference with the LAMMPS deck's coefficients
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceForces:
    """Reference forces on every atom (arrays by packing order): ``fx``, ``fy`` (N), ``tqz``
    (N m; zeros without rotation), the scales ``sum_abs_f`` (N) and ``sum_abs_tq`` (N m) (Σ of
    the magnitudes of the terms summed into each atom), and contact counts."""

    fx: np.ndarray
    fy: np.ndarray
    tqz: np.ndarray
    sum_abs_f: np.ndarray
    sum_abs_tq: np.ndarray
    contacts: int
    wall_contacts: int
    sliding: int
    viscous: int
    bonds: int


def bond_indices(packing: Packing, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The packing indices of the two atoms of each bond (``rows[:, 0]``, ``rows[:, 1]``:
    atom ids)."""
    pos = {int(a): k for k, a in enumerate(packing.id)}
    return (np.array([pos[int(a)] for a in rows[:, 0]]),
            np.array([pos[int(b)] for b in rows[:, 1]]))


def setup_evaluation(scene: Scene, system: Any
                     ) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray]:
    """One force evaluation of ``system`` at set-up (step 0, as an engine's ``run 0``): the
    state, F_x, F_y (N) and the torque τ_z (N m; zeros without rotation)."""
    st = system.initial_state()
    system.compute_forces(st, scene.run.dt, setup=True)
    tq = st.T.copy() if st.T is not None else np.zeros(system.n)
    return st, st.F[0].copy(), st.F[1].copy(), tq


def lammps_reference_forces(scene: Scene, packing: Packing) -> ReferenceForces:
    """One setup force evaluation of the reference with exactly the LAMMPS deck's law and
    coefficients (step 0, region wall velocity 0 as LAMMPS has it at setup), plus the per-atom
    scales of the bound."""
    eff = active_effects(scene)
    coeffs = coefficients(scene, packing, eff)
    pair_table, wall_table = reference_tables(coeffs)
    g = packing.grain_mask
    wall = ~g
    rotation = "rotation" in eff
    bonds = None
    if scene.grains.model == "clumps":
        # r0 as bpm/spring computes it at the first setup from the deck's rest-shape state
        bonds = reference_bonds(clump_bonds(scene, packing, eff))
    # fix freeze / fix move rotate: infinitely heavy wall spheres turned at 2π/period with the
    # deck's period 2π/|Ω|; the region wall in LAMMPS's convention; the deck's order of terms
    system = reference_system(scene, packing, contact=pair_table, wall_contact=wall_table,
                              convention="lammps", bonds=bonds, rotation=rotation,
                              order=DECK_ORDER)
    st, fx, fy, tq = setup_evaluation(scene, system)
    parts, drum = system.particles, system.wall
    x, v, mass = parts.x, parts.v, parts.mass
    omega = packing.omegaz if rotation else None

    # --- the scales: Σ|term| per atom, and the contact counts ---------------------------
    n = packing.n
    sf = np.zeros(n)
    st_ = np.zeros(n)
    i, j = cell_list_pairs(x, packing.radius, 0.0, exclude_group=wall)
    d = np.hypot(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
    touch = d < packing.radius[i] + packing.radius[j]
    i, j, d = i[touch], j[touch], d[touch]
    sliding = viscous = 0
    law = L.LAWS["linear" if coeffs["model"] == "hooke" else "lammps"]
    if i.size:
        nvec = (x[i] - x[j]) / d[:, None]
        res = law(packing.radius[i] + packing.radius[j] - d, nvec, v[i] - v[j],
                  omega[i] if omega is not None else None,
                  omega[j] if omega is not None else None, packing.radius[i], packing.radius[j],
                  L.effective_mass(mass[i], mass[j]),
                  L.effective_radius(packing.radius[i], packing.radius[j]),
                  lammps_params(coeffs, packing.type[i], packing.type[j]))
        mag = np.hypot(res.F_n, res.F_t if res.F_t is not None else 0.0)
        sf += np.bincount(i, mag, n) + np.bincount(j, mag, n)
        if res.torque_i is not None:
            st_ += np.bincount(i, np.abs(res.torque_i), n) + np.bincount(j, np.abs(res.torque_j), n)
            sliding += int(res.sliding.sum())
            viscous += int((~res.sliding).sum())
    n_wall = int((wall[i] | wall[j]).sum()) if i.size else 0
    n_pairs = int(i.size) - n_wall
    if drum is not None:
        gi = np.flatnonzero(g)
        wc = drum.contacts(packing.x[gi], packing.y[gi], packing.radius[gi], step=0,
                           dt=scene.run.dt, setup=True)
        k = gi[wc.index]
        if k.size:
            r = packing.radius[k]
            res = law(wc.xi, wc.n, v[k] - wc.v_wall, omega[k] if omega is not None else None,
                      None, r, drum.R_wall, mass[k],
                      L.wall_effective_radius("lammps", r, drum.R_wall),
                      lammps_params(coeffs, packing.type[k]), wall=True)
            mag = np.hypot(res.F_n, res.F_t if res.F_t is not None else 0.0)
            np.add.at(sf, k, mag)
            if res.torque_i is not None:
                np.add.at(st_, k, np.abs(res.torque_i))
                sliding += int(res.sliding.sum())
                viscous += int((~res.sliding).sum())
        n_wall += int(k.size)
    if bonds is not None:
        fb, dx, dy = bonds.forces(st.X, st.V)
        mag = np.abs(fb) * np.hypot(dx, dy)
        sf += np.bincount(bonds.i, mag, n) + np.bincount(bonds.j, mag, n)
    if "gravity" in eff:
        sf += np.where(g, packing.mass * scene.gravity, 0.0)
    return ReferenceForces(fx, fy, tq, sf, st_, n_pairs, n_wall, sliding, viscous,
                           0 if bonds is None else int(bonds.i.size))


# --------------------------------------------------------------------------------------
# LAMMPS run 0
# --------------------------------------------------------------------------------------


def lammps_forces(scene: Scene, packing: Packing, work: Path, *,
                  templates: Path | None = None) -> dict[str, np.ndarray]:
    """Forces and torques of the LAMMPS deck at its setup (``run 0``), by atom id order:
    columns ``id type x y vx vy omegaz fx fy fz tqz`` of the force dump."""

    deck = render_deck(scene, Path(work), packing, phase="forces", templates=templates)
    out, rc, _ = execute(deck, entry=FORCES_ENTRY, progress=False)
    failure = failure_message(out, deck, rc)
    if failure or not out.completed:
        raise EngineError(failure or f"LAMMPS force evaluation incomplete (deck {work})")
    with dumps.read(Path(work) / FORCES_FILE) as traj:
        frame = traj[0]
        return {c: np.array(frame[c]) for c in frame.columns}


# --------------------------------------------------------------------------------------
# The comparison
# --------------------------------------------------------------------------------------


def compare(ref: ReferenceForces, packing: Packing, engine: dict[str, np.ndarray], *,
            factor: float = BOUND_FACTOR, rotation: bool = True) -> ForceCheck:
    """Compare the reference with the engine's forces per grain (wall spheres are not compared:
    their motion is prescribed). Torques are compared only with ``rotation`` (without rotational
    degrees of freedom an engine may still compute torques that act on nothing)."""
    ids = np.asarray(engine["id"], dtype=np.int64)
    order = np.argsort(packing.id)
    if not np.array_equal(ids, packing.id[order]):
        raise DrumgenError("tier 1: the engine's force dump has other atom ids than the packing")
    g = packing.grain_mask[order]
    dfx = np.asarray(engine["fx"]) - ref.fx[order]
    dfy = np.asarray(engine["fy"]) - ref.fy[order]
    dtq = np.asarray(engine["tqz"]) - ref.tqz[order]
    sf = ref.sum_abs_f[order]
    stq = ref.sum_abs_tq[order]
    df = np.hypot(dfx, dfy)
    with np.errstate(divide="ignore", invalid="ignore"):
        rf = np.where(df == 0.0, 0.0, df / (EPS * sf))
        rt = np.where(dtq == 0.0, 0.0, np.abs(dtq) / (EPS * stq))
    rf = np.where(g, rf, 0.0)
    rt = np.where(g, rt, 0.0) if rotation else np.zeros_like(rt)
    if not rotation:
        dtq = np.zeros_like(dtq)
    kf, kt = int(np.argmax(rf)), int(np.argmax(rt))
    tangential = ref.sliding + ref.viscous
    branches_ok = tangential == 0 or (
        min(ref.sliding, ref.viscous) >= MIN_BRANCH_FRACTION * tangential)
    return ForceCheck(
        grains=int(g.sum()), contacts=ref.contacts, wall_contacts=ref.wall_contacts,
        sliding=ref.sliding, viscous=ref.viscous, bonds=ref.bonds,
        worst_force=float(rf[kf]), worst_force_id=int(ids[kf]),
        worst_torque=float(rt[kt]), worst_torque_id=int(ids[kt]),
        max_abs_dforce_N=float(df[g].max()) if g.any() else 0.0,
        max_abs_dtorque_Nm=float(np.abs(dtq[g]).max()) if g.any() else 0.0,
        factor=factor, passed=bool(rf.max() <= factor and rt.max() <= factor),
        branches_ok=bool(branches_ok),
    )


def engine_law_scene(scene: Scene) -> Scene:
    """The scene with LAMMPS's own law: a ``paper`` scene renders the very same LAMMPS deck
    (same K, eta, x_t, mu per type pair) but the reference then runs what LAMMPS computes."""
    if scene.contact.law != "paper":
        return scene
    return scene.model_copy(update={"contact": scene.contact.model_copy(update={"law": "lammps"})})


def lammps_tier1(scene: Scene, packing: Packing, work: Path, *, seed: int = 0,
                 speeds: tuple[float, float] = SPEED_RANGE,
                 templates: Path | None = None) -> ForceCheck:
    """Tier 1 for LAMMPS: the packing with seeded random v and ω (:func:`random_state`), LAMMPS
    ``run 0`` of the scene's deck against the reference running LAMMPS's own law with the deck's
    coefficients (a ``paper`` scene is compared as ``lammps``: :func:`engine_law_scene`)."""
    scene = engine_law_scene(scene)

    state = random_state(packing, seed, speeds=speeds,
                         contact_speed=transition_speed(scene, packing),
                         rotation="rotation" in active_effects(scene))
    engine = lammps_forces(scene, state, work, templates=templates)
    ref = lammps_reference_forces(scene, state)
    return compare(ref, state, engine, rotation="rotation" in active_effects(scene))
