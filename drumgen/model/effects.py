"""The physics core: from a scene, the list of active effects and the critical time step.

This is the one place where a scene becomes physics. The reference engine and both deck
generators read :func:`active_effects`, so "simulate only the effects a scene calls for" has a
single source of truth; :func:`critical_time_step` is the dt guard every run applies.

Critical time step (docs/physics.md, "Time step and stability"): for every active effect a rate — a
damping rate λ (1/s) for dashpots, an angular frequency ω (rad/s) for springs — and the integrator's
own stability interval c (λ·dt ≤ c_damping, ω·dt ≤ c_spring, computed by
:func:`reference_impl.integrators.stability_limit` from the integrator's coefficients): dt_crit =
min over effects of c / rate, with the binding effect named. Rates of a whole packing are the
largest eigenvalues of the assembled, mass-normalised damping and stiffness matrices
(power iteration); without a packing, the pair rate times the largest coordination number
(a Gershgorin bound).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drumgen.core.errors import DtGuardError
from drumgen.model.packing import CLUMP_BONDS, Packing, clump_layout
from drumgen.model.settled import cached_settled, wall_types_of
from drumgen.scene import Scene, derived
from reference_impl.neighbours import cell_list_pairs
from reference_impl.stability import stability_limit

if TYPE_CHECKING:
    from drumgen.model.packing import Packing

#: Above this fraction of dt_crit a run warns (a step that close to the limit is stable but
#: inaccurate: a dt scan on a settled bed shows percent-level errors above half the limit,
#: docs/physics.md).
WARN_FRACTION = 0.5


# --------------------------------------------------------------------------------------
# Effects
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Effect:
    """One active effect and its parameters (SI)."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        inner = ", ".join(f"{k}={_fmt(v)}" for k, v in self.params.items())
        return f"{self.name}({inner})" if inner else self.name


def _fmt(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


#: Every effect name drumgen knows, in the order they are listed.
EFFECT_NAMES = (
    "gravity",
    "drum_rotation",
    "smooth_wall",
    "rough_wall",
    "normal_elastic",
    "normal_damping",
    "normal_force_floor",
    "tangential_force",
    "rotation",
    "wall_tangential_force",
    "bonds",
    "bond_damping",
    "rigid_bodies",
)


@dataclass(frozen=True)
class Effects:
    """The active effects of a scene: ``effects.has("gravity")``, iteration, ``effects[name]``."""

    items: tuple[Effect, ...]

    def has(self, name: str) -> bool:
        return any(e.name == name for e in self.items)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self.has(name)

    def __getitem__(self, name: str) -> Effect:
        for e in self.items:
            if e.name == name:
                return e
        raise KeyError(f"effect {name!r} is not active")

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self.items)

    def names(self) -> list[str]:
        return [e.name for e in self.items]

    def as_dict(self) -> dict[str, dict[str, Any]]:
        return {e.name: dict(e.params) for e in self.items}


def active_effects(scene: Scene) -> Effects:
    """The effects the scene calls for. Defaults follow from the parameters: ``mu = 0`` or
    ``gamma_s = 0`` or the linear law means no tangential force and no rotational degrees of
    freedom; ``gamma_n = 0`` no normal damping; ``gravity = 0`` no gravity; a drum at rest or
    without a wall no rotation. ``[effects]`` switches can only turn effects off (or keep
    rotation off with friction on); asking for an effect whose parameters are zero is an error
    of the scene's validation."""
    sw = scene.effects
    c = scene.contact
    out: list[Effect] = []
    if scene.gravity > 0 and sw.gravity is not False:
        out.append(Effect("gravity", {"g": scene.gravity, "direction": (0.0, -1.0)}))
    wall = scene.drum.wall
    if wall != "none" and scene.drum.omega != 0.0:
        out.append(Effect("drum_rotation", {"omega": scene.drum.omega}))
    wc = scene.drum.wall_contact
    if wall == "smooth":
        assert wc is not None
        out.append(Effect("smooth_wall", {"radius": scene.drum.radius, **wc.model_dump()}))
    elif wall == "rough":
        assert wc is not None
        out.append(Effect("rough_wall", {
            "radius": scene.drum.radius, "sphere_radius": scene.drum.wall_sphere_radius,
            "spacing": scene.drum.ring_spacing, **wc.model_dump()}))
    law = c.law
    out.append(Effect("normal_elastic", {
        "law": law, "youngs": c.youngs, "power": 1.0 if law == "linear" else 1.5}))
    damping_on = sw.damping is not False
    if c.gamma_n > 0 and damping_on:
        out.append(Effect("normal_damping", {"gamma_n": c.gamma_n}))
    if c.normal_force_floor == "zero":
        out.append(Effect("normal_force_floor", {"floor": 0.0}))
    friction = law != "linear" and c.mu > 0 and c.gamma_s > 0 and sw.friction is not False
    if friction:
        out.append(Effect("tangential_force", {"gamma_s": c.gamma_s, "mu": c.mu}))
    wall_friction = (
        wall != "none" and wc is not None and law != "linear" and wc.mu > 0 and wc.gamma_s > 0
        and sw.friction is not False
    )
    if (friction or wall_friction) and sw.rotation is not False:
        out.append(Effect("rotation", {"inertia_factor": derived.inertia_factor(scene)}))
    if wall_friction:
        assert wc is not None
        out.append(Effect("wall_tangential_force", {"gamma_s": wc.gamma_s, "mu": wc.mu}))
    if scene.grains.model == "clumps" and scene.grains.clump_body == "rigid":
        out.append(Effect("rigid_bodies", {"spheres_per_body": 5}))
    elif scene.grains.model == "clumps":
        assert scene.bonds is not None
        out.append(Effect("bonds", {"alpha": scene.bonds.alpha}))
        if scene.bonds.gamma_sp > 0 and damping_on:
            out.append(Effect("bond_damping", {
                "gamma_sp": scene.bonds.gamma_sp,
                "spoke_mass": scene.grains.spoke_damping_mass}))
    return Effects(tuple(out))


# --------------------------------------------------------------------------------------
# Integrator stability intervals
# --------------------------------------------------------------------------------------

INTEGRATORS = ("verlet", "gear4", "gear5", "gear6")


@functools.cache
def stability_interval(method: str, kind: str, rotation_values: int = 4,
                       inertia_ratio: float = 2.5) -> float:
    """c of ``method`` (``verlet``, ``gear4``, ``gear5``, ``gear6``) for ``kind``: "damping"
    (λ dt ≤ c on x'' = −λ x'), "spring" (ω dt ≤ c on x'' = −ω² x) or "tangential" (a disc
    sliding on a wall, translation and rotation coupled, λ_t dt ≤ c with the rotation integrated
    by a Gear of ``rotation_values`` stored values; ``inertia_ratio`` = m R²/I), from the
    integrator's own step
    (:func:`reference_impl.stability.stability_limit`)."""
    name = "verlet" if method == "verlet" else f"gear-{method[-1]}"
    opts: dict[str, Any] = {}
    if kind == "tangential":
        opts["inertia_ratio"] = inertia_ratio
        if method != "verlet":
            opts["q_rot"] = rotation_values
    return float(stability_limit(name, kind, **opts))


def integrator_key(scene: Scene) -> str:
    """The translation integrator of a scene as a key of :data:`INTEGRATORS`."""
    return "verlet" if scene.run.integrator == "verlet" else f"gear{scene.run.gear_values}"


# --------------------------------------------------------------------------------------
# Rates
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rate:
    """A rate of one effect: ``kind`` "damping" (λ, 1/s) or "spring" (ω, rad/s)."""

    effect: str
    kind: str
    value: float
    how: str


def max_coordination(r_large: float, r_small: float) -> int:
    """Most discs of radius ``r_small`` that can touch a disc of radius ``r_large`` in 2D:
    ⌊π / asin(r_small / (r_large + r_small))⌋ (6 for equal discs)."""
    return math.floor(math.pi / math.asin(r_small / (r_large + r_small)) + 1e-9)


def _radius_range(scene: Scene) -> tuple[float, float]:
    g = scene.grains
    if g.explicit is not None:
        if g.model == "spheres":
            radii = [e.radius or 0.0 for e in g.explicit]
            return min(radii), max(radii)
        assert g.side_to_radius is not None
        sides = [e.side or 0.0 for e in g.explicit]
        lo, hi = min(sides), max(sides)
    elif g.model == "spheres":
        assert g.radius_mean is not None
        t = g.radius_truncate_sd * g.radius_sd
        return g.radius_mean - t, g.radius_mean + t
    else:
        assert g.side_mean is not None
        assert g.side_to_radius is not None
        t = g.side_truncate_sd * g.side_sd
        lo, hi = g.side_mean - t, g.side_mean + t
    r_lo, r_hi = lo / g.side_to_radius, hi / g.side_to_radius
    return r_lo, hi / math.sqrt(2.0) - r_hi


def largest_expected_overlap(scene: Scene, m_eff: float, youngs: float) -> float:
    """Largest expected overlap (m) of a contact with effective mass ``m_eff``: the undamped
    impact overlap at :func:`derived.max_impact_speed` (Hertz: (5 m v²/(4Y))^{2/5}; linear:
    v √(m/Y)), or twice the hydrostatic overlap at the bottom, whichever is larger."""
    v = derived.max_impact_speed(scene)
    law = scene.contact.law
    xi_imp = v * math.sqrt(m_eff / youngs) if law == "linear" else derived.hertz_delta_max(
        m_eff, youngs, v)
    xi_bed = 2.0 * derived.hydrostatic_overlap_ratio(scene) * scene.grains.mean_radius()
    return max(xi_imp, xi_bed)


def _tangent_stiffness(law: str, youngs: float, xi: float) -> float:
    """dF/dξ (N/m): 3/2 Y ξ^{1/2} (Hertz) or Y (linear)."""
    return youngs if law == "linear" else 1.5 * youngs * math.sqrt(xi)


def pair_rates(scene: Scene, *, effects: Effects | None = None) -> list[Rate]:
    """Rates of each active effect (``effects``, default the scene's) for the worst single pair
    (smallest grain against itself), times the largest coordination number (Gershgorin bound on
    the assembled matrices)."""
    eff = active_effects(scene) if effects is None else effects
    r_min, r_max = _radius_range(scene)
    m_min = derived.mass(scene, r_min)
    z = max_coordination(r_max, r_min)
    # The smallest grain surrounded by the largest: its row sum bounds the spectrum.
    k_i = derived.inertia_factor(scene)
    law = scene.contact.law
    rates: list[Rate] = []
    m_eff = 0.5 * m_min
    xi = largest_expected_overlap(scene, m_eff, scene.contact.youngs)
    k = _tangent_stiffness(law, scene.contact.youngs, xi)
    rates.append(Rate("normal_elastic", "spring", math.sqrt(z * k / m_eff),
                      f"sqrt(z k/m_eff), z={z}, k={k:.4g} N/m at xi={xi:.3g} m"))
    if eff.has("normal_damping"):
        rates.append(Rate("normal_damping", "damping", z * scene.contact.gamma_n,
                          f"z gamma_n, z={z}"))
    if eff.has("tangential_force"):
        rot = 1.0 / k_i if eff.has("rotation") else 0.0
        lam = scene.contact.gamma_s * (1.0 + rot)
        rates.append(Rate("tangential_force", "damping", z * lam,
                          f"z gamma_s (1 + m R^2/I), z={z}"))
    wc = scene.drum.wall_contact
    wall_on = eff.has("smooth_wall") or eff.has("rough_wall")
    if wall_on and wc is not None:
        # wall contact: m_eff = m_i; the grain also touches up to z-1... use z/2 neighbours
        xi_w = largest_expected_overlap(scene, m_min, wc.youngs)
        k_w = _tangent_stiffness(law, wc.youngs, xi_w)
        rates.append(Rate("wall", "spring", math.sqrt(k_w / m_min + z * k / m_eff),
                          "sqrt(k_wall/m + z k/m_eff)"))
        if eff.has("normal_damping") and wc.gamma_n > 0:
            rates.append(Rate("wall_damping", "damping", wc.gamma_n + z * scene.contact.gamma_n,
                              "gamma_n,wall + z gamma_n"))
        if eff.has("wall_tangential_force"):
            rot = 1.0 / k_i if eff.has("rotation") else 0.0
            rates.append(Rate("wall_tangential_force", "damping",
                              wc.gamma_s * (1.0 + rot) + z * scene.contact.gamma_s * (1.0 + rot),
                              "gamma_s,wall (1 + m R^2/I) + z gamma_s (1 + m R^2/I)"))
    if eff.has("bonds"):
        rates.extend(_clump_rates(scene, eff))
    return rates


#: An undamped clump's corner-middle contacts (touching exactly at rest) switch on and off at
#: every oscillation, and velocity Verlet then pumps energy in well below its linear limit:
#: measured on one undamped grain over 1e5 steps, bounded (×1.4) at 0.1 and 0.2 of 2/ω_max,
#: growing ×5-500 at 0.4-0.5 (tests/drumgen/clumps/test_dt_guard.py). Damping removes it.
UNDAMPED_CLUMP_FRACTION = 0.2


def _clump_rates(scene: Scene, eff: Effects) -> list[Rate]:
    """Rates of one grain's own modes, for the smallest grain (the lightest spheres on the same
    springs: the fastest modes). Its 10×10 stiffness K and damping C hold the 8 springs (α;
    γ_b = γ_Sp m/2 with the scene's mass per bond) and, because a corner and the middle sphere
    touch exactly at rest, the 4 corner-middle contacts in their compressed state: whenever a
    spoke shortens, its contact adds the contact law's tangent stiffness (Y for the linear law)
    and its dashpot γ_N m_eff along the spoke (with the preset's α = Y they raise the largest
    frequency by 15 % and the damping rate by 29 %).

    Velocity Verlet (LAMMPS's order): the springs and dashpots of one grain are stiff and
    damped at once, and the step is stable only while (ω dt)² + 2 λ dt ≲ 4 per mode, below both
    separate limits. The "bonds" rate is then 2/dt_max, dt_max the largest dt at which one step
    of the grain's linear system (the map on x, v, f) has spectral radius ≤ 1 (bisection; the
    preset's grain: 0.74 of 2/ω_max). Measured on one grain: stable at 0.97 dt_max and up to
    1.1 dt_max, blowing up at 1.2 dt_max. An undamped grain gets ω_max /
    :data:`UNDAMPED_CLUMP_FRACTION` (switching contacts). Gear: the largest eigenfrequency of
    M^-1/2 K M^-1/2 and the largest eigenvalue of M^-1/2 C M^-1/2 as separate rates (their
    combination is not covered). Rigid grains (``clump_body = "rigid"``) have no own modes."""
    g = scene.grains
    if g.clump_body == "rigid":
        return []
    assert g.side_to_radius is not None
    assert scene.bonds is not None
    r_lo, _ = _radius_range(scene)
    side = r_lo * g.side_to_radius
    offs, radii = clump_layout(side, g.side_to_radius, 0.0)
    masses = np.array([derived.mass(scene, r) for r in radii])
    k_mat = np.zeros((10, 10))
    c_mat = np.zeros((10, 10))
    spoke_mass = masses[0] if g.spoke_damping_mass == "corner" else masses[4]
    damped = eff.has("bond_damping")
    m_cm = masses[0] * masses[4] / (masses[0] + masses[4])
    xi = largest_expected_overlap(scene, m_cm, scene.contact.youngs)
    k_contact = _tangent_stiffness(scene.contact.law, scene.contact.youngs, xi)
    c_contact = scene.contact.gamma_n * m_cm if eff.has("normal_damping") else 0.0
    for a, b, frac in CLUMP_BONDS:
        d = offs[a] - offs[b]
        n = d / np.linalg.norm(d)
        nn = np.outer(n, n)
        spoke = frac != 1.0
        gamma_b = scene.bonds.gamma_sp * (spoke_mass if spoke else masses[0]) / 2.0
        k = scene.bonds.alpha + (k_contact if spoke else 0.0)
        c = (gamma_b if damped else 0.0) + (c_contact if spoke else 0.0)
        for mat, coef in ((k_mat, k), (c_mat, c)):
            for p, q, sgn in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
                mat[2 * p:2 * p + 2, 2 * q:2 * q + 2] += sgn * coef * nn
    m_dof = np.repeat(masses, 2)
    minv = 1.0 / np.sqrt(m_dof)
    k_n = minv[:, None] * k_mat * minv[None, :]
    c_n = minv[:, None] * c_mat * minv[None, :]
    w_max = math.sqrt(max(np.linalg.eigvalsh(k_n).max(), 0.0))
    lam = float(np.linalg.eigvalsh(c_n).max())
    what = "one grain: springs + compressed corner-middle contacts"
    if scene.run.integrator != "verlet":
        out = [Rate("bonds", "spring", w_max, f"largest eigenfrequency of {what}")]
    elif lam > 0:
        dt_max = _verlet_limit(m_dof, k_mat, c_mat, 2.0 / w_max)
        out = [Rate("bonds", "spring", 2.0 / dt_max,
                    f"2/dt_max of velocity Verlet on {what} + dashpots (stiff and damped at "
                    f"once; omega_max = {w_max:.4g} rad/s, lambda_max = {lam:.4g}/s)")]
    else:
        out = [Rate("bonds", "spring", w_max / UNDAMPED_CLUMP_FRACTION,
                    f"omega_max / {UNDAMPED_CLUMP_FRACTION:g} of {what}, undamped: contacts "
                    "switching at every oscillation pump energy into velocity Verlet")]
    if lam > 0:
        out.append(Rate("bond_damping", "damping", lam,
                        "largest eigenvalue of one grain's damping: bond dashpots + "
                        "corner-middle contact dashpots"))
    return out


def _verlet_limit(m_dof: np.ndarray, k_mat: np.ndarray, c_mat: np.ndarray,
                  upper: float) -> float:
    """The largest dt ≤ ``upper`` (s) at which one velocity-Verlet step (LAMMPS's order: the
    dashpots see the half-step velocity) of M ẍ = −K x − C ẋ has spectral radius ≤ 1 + 1e-6
    (the rigid-body modes' exact 1 carries ~1e-8 of numerical noise), by bisection (40 halvings:
    1e-12 relative)."""
    n = m_dof.size

    def radius(dt: float) -> float:
        # the map on the scaled state (x, dt v, dt² f/M): well conditioned
        a = np.zeros((3 * n, 3 * n))
        for col, e in enumerate(np.eye(3 * n)):
            x, v, f = e[:n], e[n:2 * n] / dt, e[2 * n:] * m_dof / dt**2
            vh = v + 0.5 * dt * f / m_dof
            x1 = x + dt * vh
            f1 = -k_mat @ x1 - c_mat @ vh
            a[:, col] = np.concatenate([x1, dt * (vh + 0.5 * dt * f1 / m_dof),
                                        dt**2 * f1 / m_dof])
        return float(np.abs(np.linalg.eigvals(a)).max())

    if radius(upper) <= 1.0 + 1e-6:
        return upper
    lo, hi = 0.0, upper
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if radius(mid) <= 1.0 + 1e-6:
            lo = mid
        else:
            hi = mid
    return lo


# --------------------------------------------------------------------------------------
# Packing-based rates (assembled matrices, power iteration)
# --------------------------------------------------------------------------------------


def packing_rates(scene: Scene, packing: Packing, *, contact_gap: float = 0.0,
                  effects: Effects | None = None) -> list[Rate]:
    """Rates from the assembled, mass-normalised matrices of an actual packing.

    Contacts are pairs with overlap > −``contact_gap`` (grains of one clump excluded: their
    springs are the bond rates) and, for a smooth wall, grains within ``contact_gap`` of the
    drum circle (a wall contact has m_eff = m_i and the wall's own coefficients). Stiffness is
    linearised at the larger of the contact's overlap and the largest expected overlap; the
    tangential matrix couples translation and rotation (v_t = (v_i − v_j)·t − R_i ω_i − R_j ω_j).
    Wall spheres of a rough wall are infinitely heavy (inverse mass 0). Largest eigenvalues by
    power iteration (:func:`_power_iteration`)."""
    from scipy.sparse import coo_matrix

    eff = active_effects(scene) if effects is None else effects
    g = packing.grain_mask
    x, y, r, m = packing.x, packing.y, packing.radius, packing.mass
    n = packing.n
    inertia = derived.inertia_factor(scene) * m * r**2
    pairs = _contact_pairs(x, y, r, contact_gap)
    mol_a, mol_b = packing.mol[pairs[:, 0]], packing.mol[pairs[:, 1]]
    same_clump = (mol_a == mol_b) & (mol_a > 0)
    pairs = pairs[~same_clump & (g[pairs[:, 0]] | g[pairs[:, 1]])]
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.column_stack([x[i] - x[j], y[i] - y[j]])
    dist = np.hypot(d[:, 0], d[:, 1])
    nvec = d / dist[:, None]
    xi_geo = np.maximum(r[i] + r[j] - dist, 0.0)
    # Wall spheres have inverse mass 0; a grain against one has m_eff = m_grain.
    inv_m = np.where(g, 1.0 / m, 0.0)
    inv_i = np.where(g, 1.0 / inertia, 0.0)
    m_eff = np.where(g[i] & g[j], m[i] * m[j] / (m[i] + m[j]), np.where(g[i], m[i], m[j]))
    c = scene.contact
    # Smooth-wall contacts: grain k against the circle, normal pointing inwards (−x̂_k).
    wall_rows = np.zeros(0, np.int64)
    wc = scene.drum.wall_contact
    if eff.has("smooth_wall") and wc is not None:
        rad = np.hypot(x, y)
        wall_rows = np.nonzero(g & (rad + r > scene.drum.radius - contact_gap))[0]
    w_n = -np.column_stack([x[wall_rows], y[wall_rows]]) / np.maximum(
        np.hypot(x[wall_rows], y[wall_rows]), 1e-300)[:, None]
    if pairs.size == 0 and wall_rows.size == 0:
        # a packing whose grains do not touch yet (a fresh lattice): rate it as the dense bed
        # it will settle into
        return packing_rates(scene, reference_bed(scene), effects=eff)
    law = c.law

    def stiffness(youngs: float, xi: np.ndarray, me: np.ndarray) -> np.ndarray:
        xi_exp = largest_expected_overlap(scene, float(np.median(me)) if me.size else 1.0, youngs)
        if law == "linear":
            return np.full(xi.size, youngs)
        return 1.5 * youngs * np.sqrt(np.maximum(xi, xi_exp))

    sq_m, sq_i = np.sqrt(inv_m), np.sqrt(inv_i)
    rot = eff.has("rotation")
    ndof = 3 * n if rot else 2 * n

    def assemble(blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]]):  # type: ignore[no-untyped-def]
        """Σ coef (u·a)(u·a)ᵀ over rank-one terms; each term: coef (k,), dofs (k, p), vec (k, p)."""
        rows, cols, vals = [], [], []
        for coef, dofs, vec in blocks:
            for ca in range(dofs.shape[1]):
                for cb in range(dofs.shape[1]):
                    rows.append(dofs[:, ca])
                    cols.append(dofs[:, cb])
                    vals.append(coef * vec[:, ca] * vec[:, cb])
        if not rows:
            return None
        return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(ndof, ndof)).tocsr()

    # normal direction: u·a = (v_i − v_j)·n in mass-normalised coordinates
    pair_dofs = np.column_stack([2 * i, 2 * i + 1, 2 * j, 2 * j + 1])
    pair_vec = np.column_stack([nvec * sq_m[i][:, None], -nvec * sq_m[j][:, None]])
    wk = wall_rows
    wall_dofs = np.column_stack([2 * wk, 2 * wk + 1])
    wall_vec = w_n * sq_m[wk][:, None]
    m_w = m[wk]

    def normal_blocks(coef_pair: np.ndarray, coef_wall: np.ndarray | None):  # type: ignore[no-untyped-def]
        out = [(coef_pair, pair_dofs, pair_vec)]
        if coef_wall is not None and wk.size:
            out.append((coef_wall, wall_dofs, wall_vec))
        return out

    rates: list[Rate] = []
    k_pair = stiffness(c.youngs, xi_geo, m_eff)
    k_wall = None
    if wk.size and wc is not None:
        xi_w = np.maximum(np.hypot(x[wk], y[wk]) + r[wk] - scene.drum.radius, 0.0)
        k_wall = stiffness(wc.youngs, xi_w, m_w)
    count = f"{pairs.shape[0]} contacts + {wk.size} wall contacts"
    w2 = _power_iteration(assemble(normal_blocks(k_pair, k_wall)))
    rates.append(Rate("normal_elastic", "spring", math.sqrt(max(w2, 0.0)),
                      f"assembled stiffness, {count} (power iteration)"))
    if eff.has("normal_damping"):
        cw = None if wc is None else np.full(wk.size, wc.gamma_n) * m_w
        lam = _power_iteration(assemble(normal_blocks(c.gamma_n * m_eff, cw)))
        rates.append(Rate("normal_damping", "damping", lam,
                          f"assembled normal damping, {count} (power iteration)"))
    if eff.has("tangential_force") or eff.has("wall_tangential_force"):
        tvec = np.column_stack([-nvec[:, 1], nvec[:, 0]])
        t_w = np.column_stack([-w_n[:, 1], w_n[:, 0]])
        if rot:
            t_dofs = np.column_stack([pair_dofs, 2 * n + i, 2 * n + j])
            t_vec = np.column_stack([tvec * sq_m[i][:, None],
                                     -tvec * sq_m[j][:, None], -r[i] * sq_i[i], -r[j] * sq_i[j]])
            tw_dofs = np.column_stack([wall_dofs, 2 * n + wk])
            tw_vec = np.column_stack([t_w * sq_m[wk][:, None], -r[wk] * sq_i[wk]])
        else:
            t_dofs, t_vec = pair_dofs, np.column_stack([tvec * sq_m[i][:, None],
                                                        -tvec * sq_m[j][:, None]])
            tw_dofs, tw_vec = wall_dofs, t_w * sq_m[wk][:, None]
        blocks = []
        if eff.has("tangential_force"):
            blocks.append((c.gamma_s * m_eff, t_dofs, t_vec))
        if eff.has("wall_tangential_force") and wc is not None and wk.size:
            blocks.append((np.full(wk.size, wc.gamma_s) * m_w, tw_dofs, tw_vec))
        mat = assemble(blocks)
        if mat is not None:
            rates.append(Rate("tangential_force", "damping", _power_iteration(mat),
                              f"assembled tangential damping incl. rotation, {count}"))
    if eff.has("bonds"):
        rates.extend(_clump_rates(scene, eff))
    return rates


#: Most grains in :func:`reference_bed` (a patch of the bed: the rates are local).
REFERENCE_BED_MAX = 1500


def reference_bed(scene: Scene) -> Packing:
    """A dense model bed for the dt guard without a settled packing: monodisperse grains of
    the smallest radius on a touching hexagonal lattice (coordination 6) in the lower half of
    the drum, the lowest row against the wall. Its assembled rates are what a settled bed of
    the scene reaches, up to polydispersity."""
    r_lo, _ = _radius_range(scene)
    pitch = 2.0 * r_lo * (1.0 - 1e-6)
    big = scene.drum.radius - r_lo * (1.0 - 1e-6)
    nx = int(2 * big / pitch) + 1
    rows = int(big / (pitch * math.sqrt(3) / 2)) + 1
    jj, ii = np.meshgrid(np.arange(rows), np.arange(nx), indexing="ij")
    ys = -big + jj * pitch * math.sqrt(3) / 2
    xs = -big + ii * pitch + 0.5 * pitch * (jj % 2)
    xs, ys = xs.ravel(), ys.ravel()
    keep = (np.hypot(xs, ys) <= big) & (ys <= 0)
    xs, ys = xs[keep], ys[keep]
    if xs.size > REFERENCE_BED_MAX:
        # the largest rates are local: a patch around the bottom (with its wall contacts)
        # has the spectrum's top of the whole bed
        near = np.argsort(np.hypot(xs, ys + scene.drum.radius), kind="stable")[:REFERENCE_BED_MAX]
        xs, ys = xs[near], ys[near]
    k = xs.size
    rad = np.full(k, r_lo)
    mass = np.array([derived.mass(scene, r_lo)] * k)
    zero = np.zeros(k)
    return Packing(id=np.arange(1, k + 1), type=np.ones(k, np.int64), mol=np.zeros(k, np.int64),
                   radius=rad, mass=mass, x=xs, y=ys, vx=zero, vy=zero, omegaz=zero,
                   fixed=np.zeros(k, bool), wall_types=[], box=np.zeros((3, 2)))


def _contact_pairs(x: np.ndarray, y: np.ndarray, r: np.ndarray, gap: float) -> np.ndarray:
    """Pairs (i<j) with r_i + r_j − d > −gap, as an (n, 2) array sorted by (i, j): the
    reference's cell list (:func:`reference_impl.neighbours.cell_list_pairs`, O(N))."""
    i, j = cell_list_pairs(np.column_stack([x, y]), r, gap)
    return np.column_stack([i, j])


def _power_iteration(mat: Any, iters: int = 300, seed: int = 0) -> float:
    """Largest eigenvalue of a symmetric positive semi-definite matrix by power iteration
    (converged to 1e-6 relative or ``iters`` steps; the Rayleigh quotient never overshoots)."""
    rng = np.random.default_rng(seed)
    v = rng.standard_normal(mat.shape[0])
    v /= np.linalg.norm(v)
    lam = 0.0
    for _ in range(iters):
        w = mat @ v
        new = float(v @ w)
        norm = np.linalg.norm(w)
        if norm == 0:
            return 0.0
        v = w / norm
        if abs(new - lam) <= 1e-6 * abs(new):
            lam = new
            break
        lam = new
    return float(v @ (mat @ v))


# --------------------------------------------------------------------------------------
# The guard
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Limit:
    """dt limit of one effect for one integrator."""

    effect: str
    kind: str
    rate: float
    interval: float
    dt_crit: float
    how: str


@dataclass(frozen=True)
class TimeStepReport:
    """All limits for one integrator; ``binding`` is the smallest."""

    integrator: str
    limits: tuple[Limit, ...]

    @property
    def binding(self) -> Limit:
        return min(self.limits, key=lambda lim: lim.dt_crit)

    @property
    def dt_crit(self) -> float:
        return self.binding.dt_crit


def critical_time_step(scene: Scene, packing: Packing | None = None,
                       integrator: str | None = None, *,
                       effects: Effects | None = None) -> TimeStepReport:
    """dt_crit of the scene for ``integrator`` (default: the scene's own), from the packing's
    assembled matrices if given, else from pair rates × coordination; ``effects``: the scene's
    active effects (computed if not given)."""
    method = integrator or integrator_key(scene)
    eff = active_effects(scene) if effects is None else effects
    rates = (packing_rates(scene, packing, effects=eff) if packing is not None
             else pair_rates(scene, effects=eff))
    limits = []
    rotation = eff.has("rotation")
    for rate in rates:
        kind = rate.kind
        if rotation and rate.effect in ("tangential_force", "wall_tangential_force"):
            kind = "tangential"  # translation and rotation coupled through the contact
        c = stability_interval(method, kind, scene.run.gear_rotation_values,
                               1.0 / derived.inertia_factor(scene))
        if not (math.isfinite(rate.value) and rate.value > 0):
            # an overflow (inf), an underflow (0) or a failed eigenvalue (nan): never a pass
            field = _RATE_FIELDS.get(rate.effect, "run.dt")
            raise DtGuardError(
                f"{field}: the {rate.kind} rate of {rate.effect} is {rate.value:.4g} (not a "
                "finite positive number: the parameters overflow or underflow the dt guard)")
        dt = c / rate.value
        limits.append(Limit(rate.effect, rate.kind, rate.value, c, dt, rate.how))
    report = TimeStepReport(method, tuple(limits))
    if not (math.isfinite(report.dt_crit) and report.dt_crit > 0):
        raise DtGuardError(f"run.dt: the critical time step is {report.dt_crit:.4g} s (not a "
                           "finite positive number)")
    return report


#: The scene field behind each effect's rate (for the dt guard's messages).
_RATE_FIELDS = {
    "normal_elastic": "contact.youngs", "normal_damping": "contact.gamma_n",
    "tangential_force": "contact.gamma_s", "wall": "drum.wall_contact.youngs",
    "wall_damping": "drum.wall_contact.gamma_n",
    "wall_tangential_force": "drum.wall_contact.gamma_s", "bonds": "bonds.alpha",
    "bond_damping": "bonds.gamma_sp",
}


def guard_packing(scene: Scene, packing: Packing | None = None) -> Packing:
    """The packing the dt guard and ``scene explain`` judge a scene on: ``packing`` when given
    (the start state of a run), else the scene's settled state if it was computed before
    (:func:`drumgen.model.settled.cached_settled`), else the dense model bed :func:`reference_bed`
    (what a settled bed of the scene reaches). One packing for both, so they give one
    verdict."""
    if packing is not None:
        return packing

    cached = cached_settled(scene)
    if cached is not None:
        return Packing.read(cached, wall_types_of(scene))
    return reference_bed(scene)


@dataclass(frozen=True)
class TimeStepVerdict:
    """run.dt against dt_crit on :func:`guard_packing`: the report, ``ratio`` = dt / dt_crit and
    ``verdict`` ("accepted", "warning (above 0.5 dt_crit)" or "refused (above dt_crit)")."""

    report: TimeStepReport
    ratio: float
    verdict: str

    @property
    def refused(self) -> bool:
        return self.ratio > 1.0

    @property
    def warned(self) -> bool:
        return self.ratio > WARN_FRACTION


def time_step_verdict(scene: Scene, packing: Packing | None = None, *,
                      report: TimeStepReport | None = None) -> TimeStepVerdict:
    """The one judgement of run.dt (:func:`check_time_step` and ``drumgen scene explain``), on
    :func:`guard_packing` or on a ``report`` already computed on it."""
    if report is None:
        report = critical_time_step(scene, guard_packing(scene, packing))
    ratio = scene.run.dt / report.binding.dt_crit
    verdict = ("refused (above dt_crit)" if ratio > 1.0 else
               f"warning (above {WARN_FRACTION} dt_crit)" if ratio > WARN_FRACTION
               else "accepted")
    return TimeStepVerdict(report, ratio, verdict)


def check_time_step(scene: Scene, packing: Packing | None = None, *,
                    allow_unstable: bool = False) -> tuple[TimeStepReport, str | None]:
    """Apply the dt guard on :func:`guard_packing` (``packing``, else the model bed): raise
    :class:`DtGuardError` when run.dt > dt_crit (unless ``allow_unstable``); return the report
    and a warning text when dt > WARN_FRACTION·dt_crit."""
    return apply_time_step_guard(scene, time_step_verdict(scene, packing),
                                 allow_unstable=allow_unstable)


def apply_time_step_guard(scene: Scene, v: TimeStepVerdict, *, allow_unstable: bool = False
                          ) -> tuple[TimeStepReport, str | None]:
    """The guard on a verdict: raise :class:`DtGuardError` when run.dt > dt_crit (unless
    ``allow_unstable``); the report and a warning text when dt > WARN_FRACTION·dt_crit."""
    report = v.report
    dt = scene.run.dt
    b = report.binding
    if v.refused and not allow_unstable:
        raise DtGuardError(
            f"run.dt: {dt:g} s exceeds the critical time step of {report.integrator} set by "
            f"{b.effect} ({b.kind} rate {b.rate:.4g}); largest allowed dt = {b.dt_crit:.4g} s "
            "(or pass --allow-unstable-dt)"
        )
    warning = None
    if v.warned:
        warning = (
            f"run.dt = {dt:g} s is {v.ratio:.2f} of the critical time step "
            f"{b.dt_crit:.4g} s ({b.effect}); results may be inaccurate above "
            f"{WARN_FRACTION} dt_crit"
        )
    return report, warning
