"""Tier 1 for LIGGGHTS: one force evaluation (``run 0``) of the LIGGGHTS deck against the
reference running LIGGGHTS's own law (``reference_impl.laws.liggghts``, or ``linear`` for
clumps) with the deck's very coefficients, through :class:`reference_impl.system.System`, compared
with the harness's function and bound (:func:`drumgen.crossval.forces.compare`: per grain
|ΔF| ≤ 8 ε Σ|F_term|).

The reference's wall is the primitive cylinder's convention (``SmoothDrum(convention=
"liggghts_primitive")``: wall velocity Ω × grain centre, R* = R_i, m_eff = m_i). The mesh wall
(a polygon) has no reference counterpart; ``hooke/stiffness`` with friction has none either
(the reference's linear law has no tangential force).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drumgen import dumps
from drumgen.core.errors import DrumgenError
from drumgen.crossval.forces import (
    ReferenceForces,
    compare,
    random_state,
    setup_evaluation,
)
from drumgen.engines.liggghts import force_evaluation
from drumgen.engines.liggghts.contact import normal_model, pair_coefficients
from drumgen.engines.reference import DECK_ORDER, reference_bonds, reference_system
from drumgen.model.atom_types import atom_types
from drumgen.model.bonds import clump_bonds
from drumgen.model.clumps import clump_model
from drumgen.model.effects import active_effects
from reference_impl import laws as L

if TYPE_CHECKING:
    from drumgen.crossval.forces import ForceCheck, ReferenceForces
    from drumgen.model.packing import Packing
    from drumgen.scene import Scene


def engine_law_scene(scene: Scene) -> Scene:
    """A ``paper`` scene as the ``liggghts`` law: the same deck (the coefficients do not depend
    on that choice), so the reference runs what LIGGGHTS computes."""
    if scene.contact.law != "paper":
        return scene
    return scene.model_copy(update={"contact": scene.contact.model_copy(
        update={"law": "liggghts"})})


def _check_supported(scene: Scene) -> None:
    if scene.drum.wall == "smooth" and scene.engines.liggghts.wall_style == "mesh":
        raise DrumgenError("tier 1 (liggghts): the mesh wall has no reference counterpart "
                           "(use engines.liggghts.wall_style = 'primitive')")
    if normal_model(scene) == "hooke" and scene.contact.law != "linear":
        raise DrumgenError("tier 1 (liggghts): hooke/stiffness with a Hertz law has no "
                           "reference counterpart (use engines.liggghts.normal_model = 'hertz')")


def _params(scene: Scene, co: dict[str, np.ndarray], a: int, b: int) -> Any:
    """Reference parameters of the deck's type pair (a, b) (0-based indices)."""
    floor = scene.contact.normal_force_floor
    if normal_model(scene) == "hooke":
        return L.LinearParams(Y=float(co["kn"][a, b]), gamma_n=float(co["gamman"][a, b]),
                              floor=floor)
    return L.LiggghtsParams(kn=float(co["kn"][a, b]), gamman=float(co["gamman"][a, b]),
                            gammat=float(co["gammat"][a, b]),
                            mu=float(co["coefficientFriction"][a, b]), floor=floor)


def reference_tables(scene: Scene, packing: Packing) -> tuple[dict, dict | None]:
    """``contact`` ``{(type_i, type_j): params}`` over every type pair of the deck and
    ``wall_contact`` ``{grain type: params}`` for the smooth wall (None otherwise)."""
    co = pair_coefficients(scene, packing)
    nt = atom_types(scene).material_types
    pairs = {(i + 1, j + 1): _params(scene, co, i, j) for i in range(nt) for j in range(i, nt)}
    walls = None
    if scene.drum.wall == "smooth":
        wt = atom_types(scene).wall_type
        assert wt is not None
        walls = {t: _params(scene, co, t - 1, wt - 1) for t in range(1, wt)}
    return pairs, walls


def liggghts_reference_forces(scene: Scene, packing: Packing) -> ReferenceForces:
    """The reference's forces and torques of one setup evaluation with the LIGGGHTS deck's law
    and coefficients, and the per-atom scales Σ|term| of the bound."""
    _check_supported(scene)
    eff = active_effects(scene)
    pair_table, wall_table = reference_tables(scene, packing)
    rotation = "rotation" in eff
    omega = packing.omegaz if rotation else None
    bonds = None
    if scene.grains.model == "clumps":
        if clump_model(scene) == "rigid":
            raise DrumgenError("tier 1 (liggghts): rigid clumps have no reference counterpart "
                               "in a single force evaluation")
        # harmonic: F = 2K (r0 - r) = alpha (r0 - r), r0 the start lengths; no bond damping
        bonds = reference_bonds(clump_bonds(scene, packing, eff), rest="start", damped=False)
    # the wall's spheres turned as fix move rotate turns them; fix wall/gran's primitive wall
    system = reference_system(scene, packing, contact=pair_table, wall_contact=wall_table,
                              convention="liggghts_primitive", bonds=bonds, rotation=rotation,
                              order=DECK_ORDER)
    st, fx, fy, tq = setup_evaluation(scene, system)
    mass, drum = system.particles.mass, system.wall
    scales = _scales(scene, packing, pair_table, wall_table, drum, mass, omega, bonds, st, L)
    return ReferenceForces(fx, fy, tq, *scales)


def _scales(scene: Scene, packing: Packing, pair_table: dict, wall_table: dict | None,
            drum: Any, mass: np.ndarray, omega: np.ndarray | None, bonds: Any, st: Any,
            L: Any) -> tuple:
    """Σ|F_term|, Σ|τ_term| per atom and the contact counts (pairs, wall, sliding, viscous,
    bonds), with LIGGGHTS's geometry (r = sqrt(dx dx + dy dy), n = d (1/r)); a contact's terms
    are its elastic, damping and tangential forces (:func:`_term_size`)."""
    from scipy.spatial import cKDTree

    n = packing.n
    g = packing.grain_mask
    x = np.column_stack([packing.x, packing.y])
    v = np.column_stack([packing.vx, packing.vy])
    r = packing.radius
    sf = np.zeros(n)
    stq = np.zeros(n)
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    keep = ~(~g[i] & ~g[j])
    if scene.grains.model == "clumps" and clump_model(scene) == "rigid":
        keep &= ~((packing.mol[i] == packing.mol[j]) & (packing.mol[i] > 0))
    i, j = i[keep], j[keep]
    dx, dy = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1]
    d = np.sqrt(dx * dx + dy * dy)
    xi = (r[i] + r[j]) - d
    touch = xi > 0
    i, j, d, xi = i[touch], j[touch], d[touch], xi[touch]
    sliding = viscous = 0
    n_wall = int((~g[i] | ~g[j]).sum())
    for (ti, tj), params in pair_table.items():
        sel = ((packing.type[i] == ti) & (packing.type[j] == tj)) | (
            (packing.type[i] == tj) & (packing.type[j] == ti))
        if not sel.any():
            continue
        a, b = i[sel], j[sel]
        nvec = (x[a] - x[b]) * (1.0 / d[sel])[:, None]
        law = L.LAWS[L.law_name(params)]
        res = law(xi[sel], nvec, v[a] - v[b], omega[a] if omega is not None else None,
                  omega[b] if omega is not None else None, r[a], r[b],
                  L.effective_mass(mass[a], mass[b]), L.effective_radius(r[a], r[b]), params)
        mag = _term_size(res)
        sf += np.bincount(a, mag, n) + np.bincount(b, mag, n)
        if res.torque_i is not None:
            stq += np.bincount(a, np.abs(res.torque_i), n) + np.bincount(b, np.abs(res.torque_j), n)
            sliding += int(res.sliding.sum())
            viscous += int((~res.sliding).sum())
    if drum is not None and wall_table is not None:
        gi = np.flatnonzero(g)
        wc = drum.contacts(packing.x[gi], packing.y[gi], r[gi], setup=True)
        k = gi[wc.index]
        for t, params in wall_table.items():
            sel = packing.type[k] == t
            if not sel.any():
                continue
            kk = k[sel]
            law = L.LAWS[L.law_name(params)]
            res = law(wc.xi[sel], wc.n[sel], v[kk] - wc.v_wall[sel],
                      omega[kk] if omega is not None else None, None, r[kk], drum.R_wall,
                      mass[kk], r[kk], params, wall=True)
            mag = _term_size(res)
            np.add.at(sf, kk, mag)
            if res.torque_i is not None:
                np.add.at(stq, kk, np.abs(res.torque_i))
                sliding += int(res.sliding.sum())
                viscous += int((~res.sliding).sum())
        n_wall += int(k.size)
    n_bonds = 0
    if bonds is not None:
        fb, bdx, bdy = bonds.forces(st.X, st.V)
        mag = np.abs(fb) * np.hypot(bdx, bdy)
        sf += np.bincount(bonds.i, mag, n) + np.bincount(bonds.j, mag, n)
        n_bonds = int(bonds.i.size)
    if "gravity" in _effects(scene):
        sf += np.where(g, packing.mass * scene.gravity, 0.0)
    return sf, stq, int(i.size) - int((~g[i] | ~g[j]).sum()), n_wall, sliding, viscous, n_bonds


def _term_size(res: Any) -> np.ndarray:
    """|F_el| + |F_n - F_el| + |F_t| of each contact (N): the elastic and damping parts of the
    normal force are separate terms (each rounded on its own); with strong damping they nearly
    cancel in F_n, so the net |F| would understate the rounding scale (measured: 15 eps of the
    net on the settled `small` bed with random velocities, 5 eps with the parts)."""
    f_el = np.abs(res.F_n_elastic)
    f_damp = np.abs(res.F_n - res.F_n_elastic)
    f_t = np.abs(res.F_t) if res.F_t is not None else 0.0
    return f_el + f_damp + f_t


def _effects(scene: Scene) -> Any:
    return active_effects(scene)


def liggghts_forces(scene: Scene, packing: Packing, work: Path, *,
                    templates: Path | None = None) -> dict[str, np.ndarray]:
    """The LIGGGHTS deck's forces at setup (``run 0``), columns of the force dump by id."""
    path = force_evaluation(scene, packing, Path(work), templates=templates)
    with dumps.read(path) as traj:
        frame = traj[0]
        return {c: np.array(frame[c]) for c in frame.columns}


def transition_speed(scene: Scene, packing: Packing) -> float | None:
    """Median over the packing's touching grain pairs of μ F_el / (γ_t s m_eff) (m/s), the
    tangential speed where a resting contact leaves the viscous branch (LIGGGHTS's law)."""
    if "tangential_force" not in active_effects(scene):
        return None
    from scipy.spatial import cKDTree

    g = np.flatnonzero(packing.grain_mask)
    x = np.column_stack([packing.x[g], packing.y[g]])
    r = packing.radius[g]
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if pairs.size == 0:
        return None
    i, j = pairs[:, 0], pairs[:, 1]
    xi = r[i] + r[j] - np.hypot(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
    keep = xi > 0
    if not keep.any():
        return None
    i, j, xi = i[keep], j[keep], xi[keep]
    co = pair_coefficients(scene, packing)
    ti, tj = packing.type[g][i] - 1, packing.type[g][j] - 1
    rstar = r[i] * r[j] / (r[i] + r[j])
    s = np.sqrt(rstar * xi)
    m_i, m_j = packing.mass[g][i], packing.mass[g][j]
    m_eff = m_i * m_j / (m_i + m_j)
    f_el = co["kn"][ti, tj] * s * xi
    return float(np.median(co["coefficientFriction"][ti, tj] * f_el
                           / (co["gammat"][ti, tj] * s * m_eff)))


def liggghts_tier1(scene: Scene, packing: Packing, work: Path, *, seed: int = 0,
                   templates: Path | None = None) -> ForceCheck:
    """Tier 1 for LIGGGHTS: the packing with the harness's seeded random v and ω, LIGGGHTS
    ``run 0`` of the scene's deck against the reference with the deck's law and coefficients,
    compared with :func:`drumgen.crossval.forces.compare`."""
    scene = engine_law_scene(scene)
    _check_supported(scene)
    rotation = "rotation" in active_effects(scene)
    state = random_state(packing, seed, contact_speed=transition_speed(scene, packing),
                         rotation=rotation)
    engine = liggghts_forces(scene, state, work, templates=templates)
    ref = liggghts_reference_forces(scene, state)
    return compare(ref, state, engine, rotation=rotation)
