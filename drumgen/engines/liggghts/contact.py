"""The contact-law catalogue for LIGGGHTS-PUBLIC 3.8.0: per atom-type pair coefficients of
``pair_style gran model hertz/stiffness|hooke/stiffness tangential no_history`` and the
fidelity of that mapping for the scene's law, evaluated on the actual packing.

What LIGGGHTS computes (docs/engines.md, checked to 1e-15; ``reference_impl.laws.liggghts``), with
s = √(R* ξ), R* = R_i R_j/(R_i + R_j) for a pair and R* = R_i for a primitive or mesh wall,
m_eff = m_i m_j/(m_i + m_j) (m_i for a wall), contact radius c = R − ξ/2:

- ``hertz/stiffness``: F_n = kn s ξ − gamman s m_eff v_n,
  F_t = −min(μ |F_n|, gammat s m_eff |v_t|) v̂_t (``tangential no_history``, kt = 0);
- ``hooke/stiffness``: F_n = kn ξ − gamman m_eff v_n, F_t = −min(μ |F_n|, gammat m_eff |v_t|) v̂_t;
- ``limitForce on`` clamps an attractive total F_n to 0 (and with it the friction).

The mapping (per type pair, types = radius levels, see :mod:`drumgen.model.packing`):

- ``hertz``: kn = Y/√R*, gamman = γ_N/√(R* ξ_ref), gammat = γ_S/√(R* ξ_ref), μ = μ, kt = 0.
  The spring is the paper's Y ξ^{3/2} exactly (with radius levels; else for the mean radius);
  the dashpots are the paper's times √(ξ/ξ_ref): no LIGGGHTS model has a Hertz spring with a
  linear dashpot. ξ_ref (m) is ``engines.liggghts.damping_ref_overlap`` or the median overlap of
  the start state (:func:`reference_overlap`).
- ``hooke`` (``engines.liggghts.normal_model = "hooke"``, and always for the linear law of the
  clumps): kn = Y (linear law) or Y √ξ_ref (secant stiffness of a Hertz law at ξ_ref),
  gamman = γ_N, gammat = γ_S: dashpots and Coulomb cap exact, a Hertz spring made linear.
- Walls: the wall's own parameters (``drum.wall_contact``) on the (grain type, wall type) pairs;
  the wall type is the last atom type (T + 1). Primitive and mesh walls have R* = R_i; the rough
  wall's spheres are ordinary atoms (R* of the pair).
- Effects the scene does not call for get zero coefficients (γ = 0, μ = 0): ``tangential
  no_history`` with μ = 0 and γ_t = 0 is exactly zero tangential force and is the optimised,
  whitelisted model combination (``tangential_damping off`` is not whitelisted and runs ~20 %
  slower, with a warning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drumgen.engines.contact import Fidelity
from drumgen.engines.liggghts.mesh import mesh_spec
from drumgen.model import effects as physics
from drumgen.model.atom_types import atom_types
from drumgen.model.clumps import clump_model, mean_clump_masses, rigid_damping_factors
from drumgen.model.packing import radius_levels
from drumgen.scene import derived

if TYPE_CHECKING:
    from drumgen.model.packing import Packing
    from drumgen.scene import Scene

#: The five per-type-pair properties LIGGGHTS's models read, in deck order.
PROPERTIES = ("kn", "kt", "gamman", "gammat", "coefficientFriction")

#: Percentiles of the overlap distribution a fidelity range spans (10 % to 90 %).
RANGE_PERCENTILES = (10.0, 90.0)

#: Grain pairs closer than this factor times R_i + R_j count as neighbours when the elastic
#: prefactor's spread over pairs is measured (a settled bed has them in contact; the lattice of
#: an unsettled packing, of pitch 2 (R̄ + 2 sd)(1 + 5 %), has them about 1.26 R_i + R_j apart).
NEIGHBOUR_FACTOR = 1.35


# --------------------------------------------------------------------------------------
# Types and overlaps of the packing
# --------------------------------------------------------------------------------------


def normal_model(scene: Scene) -> str:
    """The LIGGGHTS normal model: ``hooke`` for the linear law (exact), else the scene's choice
    (``engines.liggghts.normal_model``)."""
    if scene.contact.law == "linear":
        return "hooke"
    return scene.engines.liggghts.normal_model




def type_radii(scene: Scene) -> np.ndarray:
    """Radius (m) each grain type stands for in the coefficients, index type − 1: the radius
    levels, or the mean radius (one type), or for clumps the mean corner and middle radii."""
    g = scene.grains
    levels = radius_levels(scene)
    if levels is not None:
        return np.asarray(levels, dtype=float)
    r = g.mean_radius()
    if g.model == "clumps":
        assert g.side_to_radius is not None
        side = r * g.side_to_radius
        return np.array([r, side / math.sqrt(2.0) - r])
    return np.array([r])


@dataclass(frozen=True)
class Overlaps:
    """Contacts of a packing (SI): grain-grain pairs (``pair_xi``, ``pair_rstar``, the R* of
    the type radii ``pair_rstar_type``, the smaller radius ``pair_rmin``), wall contacts
    (``wall_xi``, ``wall_rstar``, ``wall_rstar_type``, ``wall_r``: the grain's radius), and
    ``neighbour_ratio`` √(R*/R*_type) over neighbouring grain pairs."""

    pair_xi: np.ndarray
    pair_rstar: np.ndarray
    pair_rstar_type: np.ndarray
    pair_rmin: np.ndarray
    wall_xi: np.ndarray
    wall_rstar: np.ndarray
    wall_rstar_type: np.ndarray
    wall_r: np.ndarray
    neighbour_ratio: np.ndarray


def packing_overlaps(scene: Scene, packing: Packing) -> Overlaps:
    """Overlaps ξ = R_i + R_j − d > 0 of the packing's grain pairs (spheres of one clump
    excluded) and of grains with the wall (smooth: ξ = R_i − (R_drum − |x|); rough: the ring
    spheres as pairs), with the R* the engine uses and the R* of the types' radii; plus, over
    neighbouring grain pairs (closer than :data:`NEIGHBOUR_FACTOR` (R_i + R_j)), the ratio
    √(R*/R*_type) of the actual Hertz prefactor to the coefficients' (the elastic force's spread
    without radius levels)."""
    from scipy.spatial import cKDTree

    radii_t = type_radii(scene)
    g = packing.grain_mask
    x, y, r, typ, mol = packing.x, packing.y, packing.radius, packing.type, packing.mol
    gi = np.flatnonzero(g)
    r_max = float(r[gi].max()) if gi.size else scene.grains.mean_radius()
    tree = cKDTree(np.column_stack([x[gi], y[gi]]))
    cand = tree.query_pairs(2.0 * r_max * NEIGHBOUR_FACTOR, output_type="ndarray")
    a, b = gi[cand[:, 0]], gi[cand[:, 1]]
    keep = ~((mol[a] == mol[b]) & (mol[a] > 0))
    a, b = a[keep], b[keep]
    d = np.hypot(x[a] - x[b], y[a] - y[b])
    xi = r[a] + r[b] - d
    rstar = r[a] * r[b] / (r[a] + r[b])
    ra_t, rb_t = radii_t[typ[a] - 1], radii_t[typ[b] - 1]
    rstar_t = ra_t * rb_t / (ra_t + rb_t)
    near = d < NEIGHBOUR_FACTOR * (r[a] + r[b])
    neighbour_ratio = np.sqrt(rstar[near] / rstar_t[near])
    touch = xi > 0
    empty = np.zeros(0)
    wall_xi, wall_rstar, wall_rstar_t, wall_r = empty, empty, empty, empty
    if scene.drum.wall == "smooth":
        dist = np.hypot(x[gi], y[gi])
        wxi = r[gi] - (scene.drum.radius - dist)
        hit = wxi > 0
        wall_xi = wxi[hit]
        wall_r = r[gi][hit]
        wall_rstar = wall_r
        wall_rstar_t = radii_t[typ[gi][hit] - 1]
    elif scene.drum.wall == "rough":
        wi = np.flatnonzero(~g)
        if wi.size and gi.size:
            wtree = cKDTree(np.column_stack([x[wi], y[wi]]))
            rw = float(r[wi].max())
            lists = tree.query_ball_tree(wtree, r_max + rw)
            ga = np.array([gi[k] for k, hits in enumerate(lists) for _ in hits], dtype=np.int64)
            wb = np.array([wi[h] for hits in lists for h in hits], dtype=np.int64)
            if ga.size:
                wxi = r[ga] + r[wb] - np.hypot(x[ga] - x[wb], y[ga] - y[wb])
                hit = wxi > 0
                ga, wb = ga[hit], wb[hit]
                wall_xi = wxi[hit]
                wall_r = r[ga]
                wall_rstar = r[ga] * r[wb] / (r[ga] + r[wb])
                rt = radii_t[typ[ga] - 1]
                wall_rstar_t = rt * r[wb] / (rt + r[wb])
    return Overlaps(
        pair_xi=xi[touch], pair_rstar=rstar[touch], pair_rstar_type=rstar_t[touch],
        pair_rmin=np.minimum(r[a], r[b])[touch], wall_xi=wall_xi,
        wall_rstar=wall_rstar, wall_rstar_type=wall_rstar_t, wall_r=wall_r,
        neighbour_ratio=neighbour_ratio,
    )


#: ξ_ref as a fraction of R̄ when neither the packing nor the scene gives an overlap scale
#: (no contacts, no gravity and a drum at rest: grains then only meet by their initial speeds).
FALLBACK_OVERLAP_FRACTION = 1e-2


def median_overlap(scene: Scene, packing: Packing) -> float:
    """The median grain-grain overlap (m) of the packing, or (no contacts: an unsettled
    packing) the typical overlap :func:`drumgen.scene.derived.reference_overlap` of the scene, or
    (that is 0: no gravity, drum at rest) :data:`FALLBACK_OVERLAP_FRACTION` R̄."""
    ov = packing_overlaps(scene, packing)
    if ov.pair_xi.size:
        return float(np.median(ov.pair_xi))
    typical = float(derived.reference_overlap(scene))
    return typical if typical > 0 else FALLBACK_OVERLAP_FRACTION * scene.grains.mean_radius()


def reference_overlap(scene: Scene, packing: Packing) -> float:
    """ξ_ref (m) of the √(R* ξ) rescaling: ``engines.liggghts.damping_ref_overlap`` if set,
    else :func:`median_overlap`. The reference engine must use this same value to run the
    LIGGGHTS law on the same scene."""
    given = scene.engines.liggghts.damping_ref_overlap
    return float(given) if given is not None else median_overlap(scene, packing)


# --------------------------------------------------------------------------------------
# Coefficients
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PairLaw:
    """The law parameters of one type pair before the engine mapping: Y (N/m^1.5 or N/m),
    γ_N, γ_S (1/s), μ, and the R* (m) the engine's Hertz factor sees for that pair."""

    youngs: float
    gamma_n: float
    gamma_s: float
    mu: float
    rstar: float


def _pair_laws(scene: Scene, eff: physics.Effects) -> list[list[PairLaw]]:
    c = scene.contact
    wc = scene.drum.wall_contact
    radii = type_radii(scene)
    t = radii.size
    nt = atom_types(scene).material_types
    damping_on = scene.effects.damping is not False
    g_n = c.gamma_n if eff.has("normal_damping") else 0.0
    fric = eff.has("tangential_force")
    g_s, mu = (c.gamma_s, c.mu) if fric else (0.0, 0.0)
    table: list[list[PairLaw]] = []
    for i in range(nt):
        row = []
        for j in range(nt):
            wall_i, wall_j = i >= t, j >= t
            if not (wall_i or wall_j):
                ri, rj = radii[i], radii[j]
                row.append(PairLaw(c.youngs, g_n, g_s, mu, ri * rj / (ri + rj)))
                continue
            assert wc is not None
            wg_n = wc.gamma_n if damping_on else 0.0
            wfric = eff.has("wall_tangential_force")
            wg_s, wmu = (wc.gamma_s, wc.mu) if wfric else (0.0, 0.0)
            rg = radii[j] if wall_i and not wall_j else radii[i] if not wall_i else radii.mean()
            if scene.drum.wall == "rough":
                rw = scene.drum.wall_sphere_radius
                assert rw is not None
                rstar = rg * rw / (rg + rw) if not (wall_i and wall_j) else 0.5 * rw
            else:
                rstar = rg
            row.append(PairLaw(wc.youngs, wg_n, wg_s, wmu, rstar))
        table.append(row)
    return table


def pair_coefficients(scene: Scene, packing: Packing, effects: physics.Effects | None = None
                      ) -> dict[str, np.ndarray]:
    """The five LIGGGHTS properties as (ntypes, ntypes) arrays (SI; kn in N/m² for hertz,
    N/m for hooke; gamman, gammat in 1/(s m) for hertz, 1/s for hooke)."""
    model = normal_model(scene)
    xi_ref = reference_overlap(scene, packing)
    linear = scene.contact.law == "linear"
    laws = _pair_laws(scene, physics.active_effects(scene) if effects is None else effects)
    nt = len(laws)
    out = {name: np.zeros((nt, nt)) for name in PROPERTIES}
    for i in range(nt):
        for j in range(nt):
            p = laws[i][j]
            if model == "hertz":
                out["kn"][i, j] = p.youngs / math.sqrt(p.rstar)
                scale = math.sqrt(p.rstar * xi_ref)
                out["gamman"][i, j] = p.gamma_n / scale
                out["gammat"][i, j] = p.gamma_s / scale
            else:
                out["kn"][i, j] = p.youngs if linear else p.youngs * math.sqrt(xi_ref)
                out["gamman"][i, j] = p.gamma_n
                out["gammat"][i, j] = p.gamma_s
            out["coefficientFriction"][i, j] = p.mu
    if scene.grains.model == "clumps" and clump_model(scene) == "rigid":
        factors = rigid_damping_factors(scene, nt)
        out["gamman"] = out["gamman"] * factors
        out["gammat"] = out["gammat"] * factors
    return out


def coefficients(scene: Scene, packing: Packing, effects: physics.Effects | None = None
                 ) -> dict[str, Any]:
    """What the LIGGGHTS templates need for the contact law: ``normal_model`` ("hertz" or
    "hooke"), ``limit_force`` (bool), ``n_types``, ``wall_type``, ``properties`` (name ->
    row-major list of lists), ``xi_ref`` (m), ``type_radii`` (m, grain types), and
    ``wall_velocity_at`` ("centre" for the primitive wall, "contact" for the mesh, None)."""
    props = pair_coefficients(scene, packing, effects)
    wall = scene.drum.wall
    style = scene.engines.liggghts.wall_style
    at = None
    if wall == "smooth":
        at = "centre" if style == "primitive" else "contact"
    elif wall == "rough":
        at = "contact"
    return {
        "normal_model": normal_model(scene),
        "limit_force": scene.contact.normal_force_floor == "zero",
        "n_types": atom_types(scene).material_types,
        "wall_type": atom_types(scene).wall_type,
        "properties": {k: v.tolist() for k, v in props.items()},
        "xi_ref": reference_overlap(scene, packing),
        "type_radii": type_radii(scene).tolist(),
        "wall_velocity_at": at,
    }


# --------------------------------------------------------------------------------------
# Fidelity
# --------------------------------------------------------------------------------------


def _range(values: np.ndarray) -> tuple[float, float]:
    lo, hi = np.percentile(values, RANGE_PERCENTILES)
    return float(lo), float(hi)


def _bound(lo: float, hi: float) -> float:
    return max(abs(lo - 1.0), abs(hi - 1.0))


def _ratio_verdict(term: str, ratio: np.ndarray, what: str, source: str) -> Fidelity:
    if ratio.size == 0:
        return Fidelity(term, "approximate", None, f"{what}; not measured: the packing has no "
                        f"{source} (settle it first)")
    lo, hi = _range(ratio)
    if _bound(lo, hi) <= 1e-12 and _bound(float(ratio.min()), float(ratio.max())) <= 1e-12:
        return Fidelity(term, "exact", None, f"{what}: ratio 1 on all {ratio.size} {source}")
    return Fidelity(term, "approximate", _bound(lo, hi),
                    f"{what}: x{lo:.3g}...x{hi:.3g} of the scene's law over the "
                    f"{RANGE_PERCENTILES[0]:g}-{RANGE_PERCENTILES[1]:g}% range of "
                    f"{ratio.size} {source}")


def _overlap_sample(ov: Overlaps) -> tuple[np.ndarray, np.ndarray, str]:
    """Overlaps and R*/R*_type of the grain contacts (empty for an unsettled packing)."""
    return ov.pair_xi, ov.pair_rstar / ov.pair_rstar_type, "contact overlaps"


def fidelity(scene: Scene, packing: Packing, effects: physics.Effects | None = None
             ) -> list[Fidelity]:
    """The fidelity verdicts of the LIGGGHTS deck for the scene, on ``packing`` (one row per
    term of the scene's active effects; bounds are relative deviations over the 10-90 %
    range of the packing's overlaps). ``effects``: the scene's active effects, as the deck
    resolved them (default: derived from the scene)."""
    eff = physics.active_effects(scene) if effects is None else effects
    law = scene.contact.law
    model = normal_model(scene)
    levels = scene.contact.radius_levels > 0
    ov = packing_overlaps(scene, packing)
    xi_ref = reference_overlap(scene, packing)
    xi, rs_ratio, source = _overlap_sample(ov)
    rows: list[Fidelity] = []

    # normal elastic
    if law == "linear":
        rows.append(Fidelity("normal_elastic", "exact", None,
                             "linear law Y xi: hooke/stiffness kn = Y"))
    elif model == "hooke":
        rows.append(_ratio_verdict(
            "normal_elastic", np.sqrt(xi_ref / xi),
            f"hooke/stiffness kn = Y sqrt(xi_ref), xi_ref = {xi_ref:.3g} m (linear spring)",
            source))
    else:
        ratio = ov.neighbour_ratio
        what = "hertz/stiffness kn = Y/sqrt(R*) per type pair"
        fid = _ratio_verdict("normal_elastic", ratio, what, "neighbouring grain pairs")
        if fid.verdict == "exact" and levels:
            fid = Fidelity("normal_elastic", "exact_with_radius_levels", None,
                           f"{what}, {scene.contact.radius_levels} radius levels")
        rows.append(fid)

    # normal damping and tangential (viscous branch)
    scale = np.sqrt(xi / xi_ref * rs_ratio)
    law_is_liggghts = law == "liggghts"
    for term, active, name in (("normal_damping", eff.has("normal_damping"), "gamman"),
                               ("tangential", eff.has("tangential_force"), "gammat")):
        if not active:
            continue
        if model == "hooke":
            rows.append(Fidelity(term, "exact", None, f"hooke/stiffness {name} m_eff (linear "
                                 "dashpot, Coulomb cap on the total normal force)"))
        elif law_is_liggghts:
            rows.append(Fidelity(term, "exact", None,
                                 f"the liggghts law itself: {name} sqrt(R* xi) m_eff with "
                                 f"these coefficients (xi_ref = {xi_ref:.3g} m)"))
        else:
            rows.append(_ratio_verdict(
                term, scale, f"{name} sqrt(R* xi) m_eff with xi_ref = {xi_ref:.3g} m", source))

    # torque arm and the velocity arm of v_t
    if eff.has("rotation"):
        if law in ("liggghts",):
            rows.append(Fidelity("torque_arm", "exact", None, "contact radius R - xi/2"))
        else:
            all_xi = np.concatenate([ov.pair_xi, ov.wall_xi])
            all_r = np.concatenate([ov.pair_rmin, ov.wall_r])
            bound = float(np.max(all_xi / (2.0 * all_r))) if all_xi.size else None
            rows.append(Fidelity("torque_arm", "approximate", bound,
                                 f"LIGGGHTS uses R - xi/2 in v_t and the torque, the {law} law "
                                 "R; bound = max xi/(2R) over the packing's contacts"))

    if eff.has("normal_force_floor"):
        rows.append(Fidelity("normal_force_floor", "exact", None,
                             "limitForce on clamps the total normal force at 0"))

    rows.extend(_wall_rows(scene, packing, eff, ov, xi_ref, model))

    rows.append(Fidelity("mass_inertia", "exact", None, _mass_detail(scene)))
    if scene.grains.model == "clumps":
        rows.extend(_clump_rows(scene, packing))
    return rows


def _mass_detail(scene: Scene) -> str:
    if scene.grains.model == "clumps" and clump_model(scene) == "rigid":
        return ("sphere masses from the data file; fix rigid sums them into body masses and "
                "inertia (3D slab: each sphere's own 0.4 m r^2 included, also for the disc "
                "rule)")
    if scene.grains.shape_2d == "sphere":
        return ("3D slab (all z = 0): m = 4/3 pi r^3 rho from the data file, I = 0.4 m r^2 "
                "(nve/sphere)")
    return "2D: m = pi r^2 (rho t) from the data file, I = 0.5 m r^2 (2D nve/sphere)"


def _wall_rows(scene: Scene, packing: Packing, eff: Any, ov: Overlaps, xi_ref: float,
               model: str) -> list[Fidelity]:
    rows: list[Fidelity] = []
    wall = scene.drum.wall
    if wall == "none":
        return rows
    style = scene.engines.liggghts.wall_style
    if wall == "smooth" and model == "hertz" and scene.contact.law != "linear":
        ratio = np.sqrt(ov.wall_rstar / ov.wall_rstar_type) if ov.wall_xi.size else np.ones(0)
        fid = _ratio_verdict("wall_elastic", ratio, "kn = Y_wall/sqrt(R_i) per grain type (R* = "
                             "R_i at a LIGGGHTS wall)", "wall contacts")
        if ratio.size == 0 and scene.contact.radius_levels > 0:
            fid = Fidelity("wall_elastic", "exact_with_radius_levels", None,
                           "kn = Y_wall/sqrt(R_i) per radius level")
        rows.append(fid)
    if wall == "smooth" and eff.has("drum_rotation"):
        g = packing.grain_mask
        if style == "primitive":
            r_max = float(packing.radius[g].max())
            rows.append(Fidelity(
                "wall_velocity", "approximate", r_max / scene.drum.radius,
                "primitive zcylinder shear: wall velocity Omega x (grain centre), not at the "
                "contact: low by r/R_drum (bound for the largest grain)"))
        else:
            rows.append(Fidelity("wall_velocity", "exact", None,
                                 "mesh surface_ang_vel: Omega x (contact point)"))
    if wall == "smooth" and style == "mesh":
        spec = mesh_spec(scene, median_overlap(scene, packing), packing)
        rows.append(Fidelity(
            "wall_geometry", "approximate", spec.max_deviation / spec.reference_overlap,
            f"{spec.segments}-gon (chord sag {spec.sag:.3g} m, vertices on "
            f"{spec.vertex_radius:.9g} m): deviation from the circle <= "
            f"{spec.max_deviation:.3g} m; bound relative to the median overlap"))
    if wall == "rough":
        rows.append(Fidelity("wall_geometry", "exact", None,
                             "ring of wall spheres moved by fix move rotate; wall-wall pairs "
                             "excluded; heavy wall spheres give m_eff = m_i to round-off"))
    if eff.has("smooth_wall") and model == "hertz" and scene.contact.law not in (
            "liggghts", "linear"):
        damped = eff.has("normal_damping") or (
            scene.drum.wall_contact is not None and scene.drum.wall_contact.gamma_n > 0)
        if damped and ov.wall_xi.size:
            ratio = np.sqrt(ov.wall_xi / xi_ref * ov.wall_rstar / ov.wall_rstar_type)
            rows.append(_ratio_verdict("wall_damping", ratio,
                                       f"wall dashpots scaled by sqrt(R_i xi)/sqrt(R_i xi_ref), "
                                       f"xi_ref = {xi_ref:.3g} m", "wall contacts"))
    return rows


def _clump_rows(scene: Scene, packing: Packing) -> list[Fidelity]:
    if clump_model(scene) == "rigid":
        g = packing.grain_mask & (packing.mol > 0)
        mols, inverse = np.unique(packing.mol[g], return_inverse=True)
        body = np.bincount(inverse, weights=packing.mass[g], minlength=mols.size)
        lo, hi = _range(body / mean_clump_masses(scene)[2])
        return [
            Fidelity("bonds", "approximate", None,
                     "rigid grains (fix rigid molecule) instead of the paper's damped springs "
                     "(the deformation and its damping are absent)"),
            Fidelity("contact_mass", "approximate", _bound(lo, hi),
                     f"LIGGGHTS puts body masses in m_eff; dashpots corrected per type pair "
                     f"for the mean clump; body mass x{lo:.3g}...x{hi:.3g} of the mean over "
                     f"the 10-90% range of {mols.size} clumps"),
        ]
    rows = [Fidelity("bonds", "exact", None,
                     "bond_style harmonic, K = alpha/2 (E = K (r - r0)^2), r0 per grain")]
    if scene.bonds is not None and scene.bonds.gamma_sp > 0 and scene.effects.damping is not False:
        rows.append(Fidelity("bond_damping", "not_expressible", None,
                             "no damped bond style in LIGGGHTS 3.8.0: gamma_Sp is dropped "
                             "(only contacts between a grain's spheres damp it)"))
    return rows
