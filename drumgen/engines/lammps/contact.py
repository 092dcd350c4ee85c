"""The contact-law catalogue for LAMMPS: the coefficients that express a scene's law in
``pair_style granular`` / ``fix wall/gran/region granular`` and how faithful they are.

LAMMPS computes (docs/engines.md, checked to 1e-16; :func:`reference_impl.laws.lammps`)::

    pair_coeff i j hertz K eta damping mass_velocity tangential linear_nohistory x_t mu \
        [limit_damping]

    F_el = K sqrt(R_eff ξ) ξ,  F_damp = -eta m_eff v_n,
    F_n = F_el + F_damp (>= 0 with limit_damping)
    F_t  = -sign(v_t) min(mu |F_n|, x_t eta m_eff |v_t|),  v_t with arms R_i, R_j
    torque arm R_i - ξ/2 on a pair, R_i on a wall.

Mapping of the scene's parameters (Y, γ_N, γ_S, μ): K = Y / sqrt(R_eff), eta = γ_N,
x_t = γ_S / γ_N, mu = μ. One ``K`` per atom-type pair: without radius levels every grain pair
gets the K of two mean grains, R_eff = R̄/2 (exact only on average); with
``contact.radius_levels = N`` each level is an atom type and each type pair gets the K of its two
radii (exact). The smooth wall is a region cylinder, which LAMMPS gives the signed radius
-2 R_drum, so its R_eff = R·2R_c/(2R_c - R) and it needs its own K (one wall fix per grain type
with radius levels, so that is exact too). Rough-wall spheres are atoms of their own type with a
``pair_coeff`` per grain type; ``fix freeze`` on them makes LAMMPS use m_eff = m_grain
(infinitely heavy wall spheres, as in the reference).

The clumps' linear law Y ξ + γ_N m_eff v_n is ``hooke Y γ_N damping mass_velocity tangential
linear_nohistory 0 0`` (exact; LAMMPS requires a tangential model, x_t = μ = 0 make it zero).

Law ``lammps`` is LAMMPS's own law, so the deck is exact by definition; the reference runs it with
:func:`lammps_params` (the very K, eta, x_t, mu of the deck, per contact). Law ``paper`` differs
in two terms, reported by :func:`fidelity` on the actual packing: the Hertz prefactor without
radius levels (K sqrt(R_eff) / Y ≠ 1 off the mean) and the torque arm (R - ξ/2 instead of R).
Law ``liggghts`` (√(R*ξ) dashpots, contact radius R - ξ/2 in v_t) is not expressible here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.engines.contact import Fidelity
from drumgen.model.atom_types import atom_types
from drumgen.model.effects import Effects, _contact_pairs, active_effects
from drumgen.model.packing import radius_levels
from drumgen.scene import derived
from reference_impl.laws import LammpsParams, LinearParams

if TYPE_CHECKING:
    from drumgen.model.packing import Packing
    from drumgen.scene import ContactParams, Scene

#: Pairs whose surfaces are closer than these fractions of R̄ (the first that finds pairs) count as
#: "neighbouring" for the prefactor spread when the packing has no touching pairs yet (a
#: generated lattice).
NEAR_GAP_FRACTIONS = (0.1, 0.5, 1.0)
NEAR_GAP_FRACTION = NEAR_GAP_FRACTIONS[0]

EPS = float(np.finfo(float).eps)


class LawNotExpressible(DrumgenError):
    """The scene's law cannot be written as LAMMPS commands."""


@dataclass(frozen=True)
class PairCoeff:
    """One ``pair_coeff i j`` line (SI): ``model`` "hertz" or "hooke"; ``K`` (hertz: N/m², hooke:
    N/m), ``eta`` (1/s), ``x_t`` (dimensionless), ``mu``; ``limit_damping`` (normal force floored
    at 0); ``note``: what the pair is, for the deck's comment."""

    i: int
    j: int
    model: str
    K: float
    eta: float
    x_t: float
    mu: float
    limit_damping: bool
    note: str


@dataclass(frozen=True)
class WallCoeff:
    """One ``fix wall/gran/region`` of the smooth wall, acting on ``group`` (a grain type's group
    with radius levels, else all grains): same fields as :class:`PairCoeff`; ``radius`` (m) is the
    grain radius its K is made for."""

    group: str
    grain_type: int | None
    model: str
    K: float
    eta: float
    x_t: float
    mu: float
    limit_damping: bool
    radius: float


def effective_radius(r_i: float, r_j: float) -> float:
    """R_eff = R_i R_j / (R_i + R_j) (m), in LAMMPS's order of operations."""
    return r_i * r_j / (r_i + r_j)


def wall_effective_radius(r: float, drum_radius: float) -> float:
    """R_eff of a grain of radius ``r`` (m) on the inside of LAMMPS's region cylinder of radius
    R_c: LAMMPS uses the signed wall radius -2 R_c, R_eff = r (-2R_c) / (r - 2R_c) (m)."""
    rw = -2.0 * drum_radius
    return r * rw / (r + rw)


def hertz_k(youngs: float, r_eff: float) -> float:
    """K = Y / sqrt(R_eff) (N/m²) so that K sqrt(R_eff) ξ^{3/2} = Y ξ^{3/2}."""
    return youngs / math.sqrt(r_eff)


def _check_expressible(scene: Scene, eff: Effects) -> None:
    law = scene.contact.law
    if law == "liggghts":
        raise LawNotExpressible(
            "contact.law: 'liggghts' (dashpots scaled by sqrt(R* xi), contact radius R - xi/2 in "
            "v_t) is not expressible in LAMMPS (allowed with --engine lammps: paper, lammps, "
            "linear)")
    if "tangential_force" in eff and "normal_damping" not in eff:
        raise LawNotExpressible(
            f"contact.gamma_n: {scene.contact.gamma_n} (or effects.damping = false) with "
            "friction on: LAMMPS's tangential damping is x_t * eta, so it needs a normal dashpot "
            "(allowed: gamma_n > 0 when gamma_s > 0 and mu > 0)")
    if "wall_tangential_force" in eff:
        wc = scene.drum.wall_contact
        assert wc is not None
        if wc.gamma_n <= 0 or "normal_damping" not in eff:
            raise LawNotExpressible(
                f"drum.wall_contact.gamma_n: {wc.gamma_n} with wall friction on: LAMMPS's "
                "tangential damping is x_t * eta (allowed: gamma_n > 0 when gamma_s > 0 and "
                "mu > 0)")


def _terms(eff: Effects, params: ContactParams, *, wall: bool) -> dict[str, Any]:
    """eta, x_t, mu of one contact kind from the active effects ``eff``."""
    damping = "normal_damping" in eff
    friction = ("wall_tangential_force" if wall else "tangential_force") in eff
    eta = params.gamma_n if damping else 0.0
    x_t = params.gamma_s / params.gamma_n if friction else 0.0
    mu = params.mu if friction else 0.0
    return {"eta": eta, "x_t": x_t, "mu": mu, "friction": friction}


def type_radii(scene: Scene, packing: Packing) -> dict[int, float]:
    """The radius (m) that each grain atom type's K is made for: the level radius with radius
    levels, the mean radius R̄ otherwise; clumps: the mean corner and middle radii of the packing
    (unused by the linear law)."""
    nt = atom_types(scene).grain_types
    levels = radius_levels(scene)
    if levels is not None:
        return {t + 1: float(levels[t]) for t in range(nt)}
    if scene.grains.model == "clumps":
        out = {}
        for t in (1, 2):
            sel = packing.type == t
            out[t] = float(packing.radius[sel].mean()) if sel.any() else scene.grains.mean_radius()
        return out
    return {1: scene.grains.mean_radius()}


def coefficients(scene: Scene, packing: Packing, effects: Effects | None = None
                 ) -> dict[str, Any]:
    """What the LAMMPS templates need for the contact law (all numbers SI).

    Keys: ``model`` ("hertz" | "hooke"), ``law`` (the scene's), ``friction`` (grain pairs have a
    tangential force), ``wall_friction``, ``limit_damping``, ``pairs`` (list of
    :class:`PairCoeff`, every type pair i <= j including the wall type), ``walls`` (list of
    :class:`WallCoeff`, smooth wall only), ``n_types``, ``wall_type``, ``type_radii``.
    ``effects``: the scene's active effects, as the deck resolved them (default: derived from
    the scene)."""
    if effects is None:
        effects = active_effects(scene)
    _check_expressible(scene, effects)
    c = scene.contact
    law = c.law
    model = "hooke" if law == "linear" else "hertz"
    floor = c.normal_force_floor == "zero"
    grain = _terms(effects, c.params(), wall=False)
    radii = type_radii(scene, packing)
    nt = atom_types(scene).grain_types
    wt = atom_types(scene).sphere_wall_type
    wc = scene.drum.wall_contact
    wall_terms = _terms(effects, wc, wall=True) if wc is not None else None
    levels = radius_levels(scene) is not None

    def stiffness(youngs: float, r_i: float, r_j: float) -> float:
        return youngs if model == "hooke" else hertz_k(youngs, effective_radius(r_i, r_j))

    pairs: list[PairCoeff] = []
    for i in range(1, nt + 1):
        for j in range(i, nt + 1):
            if model == "hooke":
                note = "grain spheres (linear law: K = Y)"
            elif levels:
                note = (f"radius levels {radii[i]:.6g} m and {radii[j]:.6g} m: "
                        "K = Y / sqrt(R_eff of the pair)")
            else:
                note = f"all grains: K = Y / sqrt(R_eff of two mean grains, R = {radii[i]:.6g} m)"
            pairs.append(PairCoeff(i, j, model, stiffness(c.youngs, radii[i], radii[j]),
                                   grain["eta"], grain["x_t"], grain["mu"], floor, note))
    walls: list[WallCoeff] = []
    if wt is not None:
        assert wc is not None
        assert wall_terms is not None
        r_w = float(scene.drum.wall_sphere_radius)  # type: ignore[arg-type]
        for i in range(1, nt + 1):
            pairs.append(PairCoeff(
                i, wt, model, stiffness(wc.youngs, radii[i], r_w), wall_terms["eta"],
                wall_terms["x_t"], wall_terms["mu"], floor,
                f"grain type {i} with rough-wall spheres (r = {r_w:.6g} m): wall parameters"))
        pairs.append(PairCoeff(
            wt, wt, model, stiffness(wc.youngs, r_w, r_w), wall_terms["eta"], wall_terms["x_t"],
            wall_terms["mu"], floor, "wall spheres with each other (excluded from the neighbour "
            "list; LAMMPS needs every pair set)"))
    elif scene.drum.wall == "smooth":
        assert wc is not None
        assert wall_terms is not None
        groups = range(1, nt + 1) if levels else [None]
        for t in groups:
            r = radii[t] if t is not None else radii[1]
            k = wc.youngs if model == "hooke" else hertz_k(
                wc.youngs, wall_effective_radius(r, scene.drum.radius))
            walls.append(WallCoeff(
                group=f"grains_t{t}" if t is not None else "grains", grain_type=t, model=model, K=k,
                eta=wall_terms["eta"], x_t=wall_terms["x_t"], mu=wall_terms["mu"],
                limit_damping=floor, radius=r))
    return {
        "law": law, "model": model, "friction": grain["friction"],
        "wall_friction": bool(wall_terms and wall_terms["friction"]), "limit_damping": floor,
        "pairs": pairs, "walls": walls, "n_types": nt + (1 if wt else 0), "wall_type": wt,
        "type_radii": radii, "radius_levels": levels,
    }


# --------------------------------------------------------------------------------------
# Per-contact parameters for the reference (tier-1 comparison, the reference's lammps law)
# --------------------------------------------------------------------------------------


def pair_table(coeffs: dict[str, Any]) -> dict[tuple[int, int], PairCoeff]:
    """``pair_coeff`` lines by (type_i, type_j), both orders."""
    out: dict[tuple[int, int], PairCoeff] = {}
    for p in coeffs["pairs"]:
        out[(p.i, p.j)] = p
        out[(p.j, p.i)] = p
    return out


def lammps_params(coeffs: dict[str, Any], type_i: np.ndarray, type_j: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    """:class:`reference_impl.laws.LammpsParams` (or ``LinearParams`` for hooke) with per-contact
    arrays: the deck's coefficients for contacts between atom types ``type_i`` and ``type_j``, or,
    with ``type_j=None``, for smooth-wall contacts of grains of ``type_i``."""
    type_i = np.asarray(type_i, dtype=np.int64)
    if type_j is None:
        walls = coeffs["walls"]
        by_type = {w.grain_type: w for w in walls}
        rows = [by_type.get(int(t), by_type.get(None)) for t in type_i]
    else:
        table = pair_table(coeffs)
        rows = [table[(int(a), int(b))] for a, b in zip(type_i, np.asarray(type_j), strict=True)]
    floor = "zero" if coeffs["limit_damping"] else "none"

    def get(name: str) -> np.ndarray:
        return np.array([getattr(r, name) for r in rows], dtype=float)

    if coeffs["model"] == "hooke":
        return LinearParams(Y=get("K"), gamma_n=get("eta"), floor=floor)
    return LammpsParams(K=get("K"), eta=get("eta"), x_t=get("x_t"), mu=get("mu"), floor=floor)


def _single(params: Any) -> Any:
    """A params object with scalar fields from one with length-1 arrays."""
    from dataclasses import fields

    kw = {f.name: (float(getattr(params, f.name)[0]) if f.name != "floor"
                   else getattr(params, f.name)) for f in fields(params)}
    return type(params)(**kw)


def reference_tables(coeffs: dict[str, Any]) -> tuple[dict[tuple[int, int], Any], Any]:
    """The deck's law for :class:`reference_impl.system.System`: ``contact`` as
    ``{(type_i, type_j): LammpsParams | LinearParams}`` (every type pair of the deck, wall spheres
    included) and ``wall_contact`` for the smooth wall (one params object, ``{grain type: params}``
    with radius levels, or None without a smooth wall). With these the reference computes what
    the LAMMPS deck computes (law ``lammps``, or ``linear`` for clumps)."""
    pair_table = {(p.i, p.j): _single(lammps_params(coeffs, np.array([p.i]), np.array([p.j])))
                  for p in coeffs["pairs"]}
    wall_table = None
    walls = coeffs["walls"]
    if len(walls) == 1 and walls[0].grain_type is None:
        wall_table = _single(lammps_params(coeffs, np.array([1])))
    elif walls:
        wall_table = {w.grain_type: _single(lammps_params(coeffs, np.array([w.grain_type])))
                      for w in walls}
    return pair_table, wall_table


# --------------------------------------------------------------------------------------
# Fidelity
# --------------------------------------------------------------------------------------


def _near_pairs(packing: Packing, gap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grain-grain pairs (i, j, overlap) of different clumps with surface gap < ``gap`` (m);
    overlap ξ = R_i + R_j - d (negative for a gap). Cell list, O(N)."""
    g = np.flatnonzero(packing.grain_mask)
    if g.size < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    x, y, r = packing.x[g], packing.y[g], packing.radius[g]
    pairs = _contact_pairs(x, y, r, gap)
    if pairs.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    i, j = g[pairs[:, 0]], g[pairs[:, 1]]
    mol = packing.mol
    keep = ~((mol[i] == mol[j]) & (mol[i] > 0))
    i, j = i[keep], j[keep]
    xi = packing.radius[i] + packing.radius[j] - np.hypot(packing.x[i] - packing.x[j],
                                                          packing.y[i] - packing.y[j])
    return i, j, xi


def _spread(ratio: np.ndarray) -> tuple[float, str]:
    dev = np.abs(ratio - 1.0)
    return float(dev.max()), (f"mean {ratio.mean():.6g}, sd {ratio.std():.3g}, range "
                              f"[{ratio.min():.6g}, {ratio.max():.6g}]")


def fidelity(scene: Scene, packing: Packing, effects: Effects | None = None
             ) -> list[Fidelity]:
    """The verdicts of the LAMMPS deck for the scene's law, evaluated on ``packing``.

    Terms: normal_elastic, wall_elastic, normal_damping, normal_force_floor, tangential,
    torque_arm, wall_velocity, bonds (clumps), rotation. ``bound``: the largest relative deviation
    measured on the packing's touching pairs (or, with no contact yet, its neighbouring pairs
    within 0.1 R̄), None when exact."""
    law = scene.contact.law
    if law == "liggghts":
        return [Fidelity("law", "not_expressible", None,
                         "LIGGGHTS's law (sqrt(R* xi) dashpots, contact radius R - xi/2 in v_t) "
                         "has no LAMMPS granular equivalent")]

    eff = active_effects(scene) if effects is None else effects
    coeffs = coefficients(scene, packing, eff)
    rows: list[Fidelity] = []
    r_bar = scene.grains.mean_radius()
    i, j, xi = _near_pairs(packing, 0.0)
    which = f"{xi.size} touching pairs"
    for frac in NEAR_GAP_FRACTIONS:
        if xi.size:
            break
        i, j, xi = _near_pairs(packing, frac * r_bar)
        which = f"{xi.size} neighbouring pairs (gap < {frac:g} R; no contacts yet)"
    exact_own = law == "lammps"
    # --- normal elastic --------------------------------------------------------------
    if coeffs["model"] == "hooke":
        rows.append(Fidelity("normal_elastic", "exact", None, "hooke K = Y: F = Y xi"))
    elif exact_own:
        rows.append(Fidelity("normal_elastic", "exact", None,
                             "the scene's law is LAMMPS's: K sqrt(R_eff) xi^1.5 with the deck's K"))
    elif coeffs["radius_levels"]:
        k_by = pair_table(coeffs)
        if xi.size:
            ratio = np.array([k_by[(int(a), int(b))].K for a, b in
                              zip(packing.type[i], packing.type[j], strict=True)])
            r_eff = packing.radius[i] * packing.radius[j] / (packing.radius[i] + packing.radius[j])
            ratio = ratio * np.sqrt(r_eff) / scene.contact.youngs
            bound, detail = _spread(ratio)
        else:
            bound, detail = 0.0, "no pairs"
        rows.append(Fidelity("normal_elastic", "exact_with_radius_levels", None,
                             f"one atom type per radius level, K per type pair; K sqrt(R_eff)/Y "
                             f"over {which}: max |ratio - 1| = {bound:.3g} (round-off)"))
    else:
        k = coeffs["pairs"][0].K
        if xi.size:
            r_eff = packing.radius[i] * packing.radius[j] / (packing.radius[i] + packing.radius[j])
            bound, detail = _spread(k * np.sqrt(r_eff) / scene.contact.youngs)
        else:
            bound, detail = 0.0, "no pairs"
        rows.append(Fidelity("normal_elastic", "approximate", bound,
                             f"one K for R_eff of two mean grains; K sqrt(R_eff)/Y over {which}: "
                             f"{detail} (contact.radius_levels makes it exact)"))
    # --- wall elastic ------------------------------------------------------------------
    if scene.drum.wall == "smooth":
        g = packing.grain_mask
        dist = scene.drum.radius - np.hypot(packing.x[g], packing.y[g])
        rad = packing.radius[g]
        at_wall = dist < rad * (1.0 + NEAR_GAP_FRACTION)
        walls = coeffs["walls"]
        if coeffs["model"] == "hooke" or exact_own:
            rows.append(Fidelity("wall_elastic", "exact", None,
                                 "wall K for LAMMPS's concave R_eff = R 2R_c/(2R_c - R)"))
        elif coeffs["radius_levels"]:
            rows.append(Fidelity("wall_elastic", "exact_with_radius_levels", None,
                                 "one wall fix per radius level, K = Y_w / sqrt(R_eff,wall) with "
                                 "LAMMPS's concave R_eff = R 2R_c/(2R_c - R)"))
        else:
            r_sel = rad[at_wall] if at_wall.any() else rad
            where = (f"{r_sel.size} grains at the wall" if at_wall.any()
                     else f"all {r_sel.size} grains (none at the wall yet)")
            w = walls[0]
            reff = np.array([wall_effective_radius(float(r), scene.drum.radius) for r in r_sel])
            bound, detail = _spread(w.K * np.sqrt(reff) / scene.drum.wall_contact.youngs)  # type: ignore[union-attr]
            rows.append(Fidelity("wall_elastic", "approximate", bound,
                                 f"one wall K for a mean grain; K sqrt(R_eff,wall)/Y_w over "
                                 f"{where}: {detail}"))
    elif scene.drum.wall == "rough":
        verdict = "exact" if (coeffs["model"] == "hooke" or exact_own or coeffs["radius_levels"]
                              or scene.grains.radius_sd == 0) else "approximate"
        if verdict == "exact":
            rows.append(Fidelity("wall_elastic", "exact", None,
                                 "wall spheres are atoms; K per grain type with the wall type; "
                                 "fix freeze gives m_eff = m_grain"))
        else:
            rr = packing.radius[packing.grain_mask]
            r_w = float(scene.drum.wall_sphere_radius)  # type: ignore[arg-type]
            k = pair_table(coeffs)[(1, coeffs["wall_type"])].K
            reff = rr * r_w / (rr + r_w)
            bound, detail = _spread(k * np.sqrt(reff) / scene.drum.wall_contact.youngs)  # type: ignore[union-attr]
            rows.append(Fidelity("wall_elastic", "approximate", bound,
                                 "one K for a mean grain on a wall sphere; over all grains: "
                                 f"{detail}"))
    # --- damping, floor, tangential ----------------------------------------------------
    if "normal_damping" in eff:
        rows.append(Fidelity("normal_damping", "exact", None,
                             "damping mass_velocity: -gamma_n m_eff v_n (wall: m_eff = m_i)"))
    if "normal_force_floor" in eff:
        rows.append(Fidelity("normal_force_floor", "exact", None,
                             "limit_damping clamps the total normal force at 0"))
    if "tangential_force" in eff:
        rows.append(Fidelity("tangential", "exact", None,
                             "linear_nohistory: -min(mu |F_n|, x_t eta m_eff |v_t|) with x_t eta = "
                             "gamma_s (to round-off), cap on the total normal force, velocity "
                             "arm R"))
        if exact_own:
            rows.append(Fidelity("torque_arm", "exact", None, "R - xi/2 (LAMMPS's own law)"))
        else:
            ratio = xi[xi > 0] / (2.0 * np.minimum(packing.radius[i], packing.radius[j])[xi > 0])
            if ratio.size:
                bound = float(ratio.max())
                how = f"largest xi/(2R) over {ratio.size} touching pairs = {bound:.3g}"
            else:
                bound = 0.5 * derived.hydrostatic_overlap_ratio(scene)
                how = (f"no contacts in this packing; expected at the bottom of the settled bed "
                       f"xi/(2R) = {bound:.3g}")
            rows.append(Fidelity("torque_arm", "approximate", bound,
                                 f"LAMMPS's torque arm is R - xi/2, the paper's R: {how} "
                                 "(walls: R in both, exact)"))
    if "rotation" in eff:
        rule = "disc (I = m R^2/2)" if scene.grains.shape_2d == "disc" else "sphere (I = 2/5 m R^2)"
        rows.append(Fidelity("rotation", "exact", None, f"fix nve/sphere, {rule}"))
    # --- the wall's motion -------------------------------------------------------------
    if "drum_rotation" in eff and scene.drum.wall == "smooth":
        n = scene.run.n_steps
        if exact_own:
            rows.append(Fidelity("wall_velocity", "exact", None,
                                 "LAMMPS's rotating region (velocity by finite difference)"))
        else:
            rows.append(Fidelity("wall_velocity", "approximate", n * EPS,
                                 "rotating region: the wall velocity is a finite difference of "
                                 "the angle, 0 at the setup of each run (the first force "
                                 "evaluation), then exact to eps * step"))
    elif "drum_rotation" in eff:
        rows.append(Fidelity("wall_velocity", "exact", None,
                             "fix move rotate sets x, v and omega of the wall spheres"))
    if "bonds" in eff:
        rows.append(Fidelity("bonds", "exact", None,
                             "bond_style bpm/spring smooth no break no: alpha (r0 - r) - gamma_b "
                             "v_rel along the bond, gamma_b = gamma_sp m/2 per bond type, "
                             "r0 = rest shape"))
    return rows
