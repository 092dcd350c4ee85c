"""The physics core: from a scene, the list of active effects and the critical time step.

This is the one place where a scene becomes physics. The reference engine and both deck
generators read :func:`active_effects`, so "simulate only the effects a scene calls for" has a
single source of truth; :func:`critical_time_step` is the dt guard every run applies.

Critical time step (ENGINES.md, "Time step"): for every active effect a rate — a damping rate
λ (1/s) for dashpots, an angular frequency ω (rad/s) for springs — and the integrator's own
stability interval c (λ·dt ≤ c_damping, ω·dt ≤ c_spring, computed by
:func:`reference_impl.integrators.stability_limit` from the integrator's coefficients):
dt_crit = min over effects of c / rate, with the binding effect named. Rates of a whole packing
are the largest eigenvalues of the assembled, mass-normalised damping and stiffness matrices
(power iteration); without a packing, the pair rate times the largest coordination number
(a Gershgorin bound).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drumgen import derived
from drumgen.errors import DtGuardError
from drumgen.scene import Scene

if TYPE_CHECKING:
    from drumgen.packing import Packing

#: Above this fraction of dt_crit a run warns (a step that close to the limit is stable but
#: inaccurate: the dt scans of ENGINES.md show percent-level errors above half the limit).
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
)


@dataclass(frozen=True)
class Effects:
    """The active effects of a scene; ``effects.has("gravity")``, iteration, ``effects["bonds"]``."""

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
    if scene.grains.model == "clumps":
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
def stability_interval(method: str, kind: str) -> float:
    """c of ``method`` for ``kind`` = "damping" (λ dt ≤ c on x'' = −λ x') or "spring"
    (ω dt ≤ c on x'' = −ω² x), from the integrator's own step (reference_impl)."""
    from reference_impl.integrators import stability_limit

    return float(stability_limit(method, kind))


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
    return int(math.floor(math.pi / math.asin(r_small / (r_large + r_small)) + 1e-9))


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
        assert g.side_mean is not None and g.side_to_radius is not None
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


def pair_rates(scene: Scene) -> list[Rate]:
    """Rates of each active effect for the worst single pair (smallest grain against itself),
    times the largest coordination number (Gershgorin bound on the assembled matrices)."""
    eff = active_effects(scene)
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


def _clump_rates(scene: Scene, eff: Effects) -> list[Rate]:
    """Bond rates from the eigenvalues of one grain's 10×10 mass-normalised stiffness and
    damping matrices (the smallest grain), plus contacts on it."""
    from drumgen.packing import CLUMP_BONDS, clump_layout

    g = scene.grains
    assert g.side_to_radius is not None and scene.bonds is not None
    r_lo, _ = _radius_range(scene)
    side = r_lo * g.side_to_radius
    offs, radii = clump_layout(side, g.side_to_radius, 0.0)
    masses = np.array([derived.mass(scene, r) for r in radii])
    k_mat = np.zeros((10, 10))
    c_mat = np.zeros((10, 10))
    spoke_mass = masses[0] if g.spoke_damping_mass == "corner" else masses[4]
    for a, b, frac in CLUMP_BONDS:
        d = offs[a] - offs[b]
        n = d / np.linalg.norm(d)
        nn = np.outer(n, n)
        gamma_b = scene.bonds.gamma_sp * (masses[0] if frac == 1.0 else spoke_mass) / 2.0
        for mat, coef in ((k_mat, scene.bonds.alpha), (c_mat, gamma_b)):
            for p, q, s in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
                mat[2 * p:2 * p + 2, 2 * q:2 * q + 2] += s * coef * nn
    minv = np.repeat(1.0 / np.sqrt(masses), 2)
    k_n = minv[:, None] * k_mat * minv[None, :]
    c_n = minv[:, None] * c_mat * minv[None, :]
    w_max = math.sqrt(max(np.linalg.eigvalsh(k_n).max(), 0.0))
    out = [Rate("bonds", "spring", w_max, "largest eigenfrequency of one grain's springs")]
    if eff.has("bond_damping"):
        out.append(Rate("bond_damping", "damping", float(np.linalg.eigvalsh(c_n).max()),
                        "largest eigenvalue of one grain's bond damping"))
    return out


# --------------------------------------------------------------------------------------
# Packing-based rates (assembled matrices, power iteration)
# --------------------------------------------------------------------------------------


def packing_rates(scene: Scene, packing: Packing, *, contact_gap: float = 0.0) -> list[Rate]:
    """Rates from the assembled, mass-normalised matrices of an actual packing: contacts are
    pairs with overlap > −``contact_gap``; stiffness linearised at the larger of the contact's
    overlap and the largest expected overlap; damping and tangential matrices include the
    rotational degrees of freedom. Largest eigenvalues by power iteration."""
    from scipy.sparse import coo_matrix

    eff = active_effects(scene)
    g = packing.grain_mask
    x, y, r, m = packing.x, packing.y, packing.radius, packing.mass
    n = packing.n
    k_i = derived.inertia_factor(scene)
    inertia = k_i * m * r**2
    pairs = _contact_pairs(x, y, r, contact_gap)
    # drop pairs inside a clump (bonds handled separately) and wall-wall pairs
    keep = ~((packing.mol[pairs[:, 0]] == packing.mol[pairs[:, 1]]) & (packing.mol[pairs[:, 0]] > 0))
    keep &= g[pairs[:, 0]] | g[pairs[:, 1]]
    pairs = pairs[keep]
    rates: list[Rate] = []
    if pairs.size == 0:
        return pair_rates(scene)
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.column_stack([x[i] - x[j], y[i] - y[j]])
    dist = np.hypot(d[:, 0], d[:, 1])
    nvec = d / dist[:, None]
    tvec = np.column_stack([-nvec[:, 1], nvec[:, 0]])
    xi_geo = np.maximum(r[i] + r[j] - dist, 0.0)
    m_eff = m[i] * m[j] / (m[i] + m[j])
    # Wall spheres are infinitely heavy for the grains: m_eff -> m_grain, inverse mass 0.
    inv_m = np.where(g, 1.0 / m, 0.0)
    inv_i = np.where(g, 1.0 / inertia, 0.0)
    wall_pair = ~(g[i] & g[j])
    m_eff = np.where(wall_pair, np.where(g[i], m[i], m[j]), m_eff)
    law = scene.contact.law
    xi_exp = largest_expected_overlap(scene, float(np.median(m_eff)), scene.contact.youngs)
    xi_use = np.maximum(xi_geo, xi_exp)
    k = 1.5 * scene.contact.youngs * np.sqrt(xi_use) if law != "linear" else np.full(
        xi_use.size, scene.contact.youngs)

    def assemble(coef: np.ndarray, vec_i: np.ndarray, vec_j: np.ndarray, ndof: int):  # type: ignore[no-untyped-def]
        """coef * (u·vec) (u·vec)^T with u the generalised velocity of the pair's dofs."""
        rows, cols, vals = [], [], []
        for dofs_a, va in ((vec_i[0], vec_i[1]), (vec_j[0], vec_j[1])):
            for dofs_b, vb in ((vec_i[0], vec_i[1]), (vec_j[0], vec_j[1])):
                for ca in range(va.shape[1]):
                    for cb in range(vb.shape[1]):
                        rows.append(dofs_a[:, ca])
                        cols.append(dofs_b[:, cb])
                        vals.append(coef * va[:, ca] * vb[:, cb])
        mat = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(ndof, ndof)).tocsr()
        return mat

    sq_m = np.sqrt(inv_m)
    sq_i = np.sqrt(inv_i)
    # normal direction, translational dofs 0..2n-1 (mass-normalised: multiply by 1/sqrt(m))
    ndof_t = 2 * n
    dof_i = np.column_stack([2 * i, 2 * i + 1])
    dof_j = np.column_stack([2 * j, 2 * j + 1])
    vn_i = nvec * sq_m[i][:, None]
    vn_j = -nvec * sq_m[j][:, None]
    kmat = assemble(k, (dof_i, vn_i), (dof_j, vn_j), ndof_t)
    w2 = _power_iteration(kmat)
    rates.append(Rate("normal_elastic", "spring", math.sqrt(max(w2, 0.0)),
                      f"assembled stiffness of {pairs.shape[0]} contacts (power iteration)"))
    if eff.has("normal_damping"):
        cmat = assemble(scene.contact.gamma_n * m_eff, (dof_i, vn_i), (dof_j, vn_j), ndof_t)
        rates.append(Rate("normal_damping", "damping", _power_iteration(cmat),
                          "assembled normal damping (power iteration)"))
    if eff.has("tangential_force"):
        rot = eff.has("rotation")
        ndof = 3 * n if rot else 2 * n
        if rot:
            # v_t = (v_i - v_j).t + R_i w_i + R_j w_j ; arm R (the paper's) bounds R - xi/2
            dof_i3 = np.column_stack([2 * i, 2 * i + 1, 2 * n + i])
            dof_j3 = np.column_stack([2 * j, 2 * j + 1, 2 * n + j])
            vt_i = np.column_stack([tvec * sq_m[i][:, None], r[i] * sq_i[i]])
            vt_j = np.column_stack([-tvec * sq_m[j][:, None], r[j] * sq_i[j]])
            cmat = assemble(scene.contact.gamma_s * m_eff, (dof_i3, vt_i), (dof_j3, vt_j), ndof)
        else:
            cmat = assemble(scene.contact.gamma_s * m_eff, (dof_i, tvec * sq_m[i][:, None]),
                            (dof_j, -tvec * sq_m[j][:, None]), ndof)
        rates.append(Rate("tangential_force", "damping", _power_iteration(cmat),
                          "assembled tangential damping incl. rotation (power iteration)"))
    # The wall: a grain at the wall gets the wall's own rate on top (Gershgorin-style).
    for rate in pair_rates(scene):
        if rate.effect.startswith("wall") or rate.effect.startswith("bond"):
            rates.append(rate)
    return rates


def _contact_pairs(x: np.ndarray, y: np.ndarray, r: np.ndarray, gap: float) -> np.ndarray:
    """Pairs (i<j) with r_i + r_j − d > −gap, by a cell list (O(N))."""
    cell = 2.0 * r.max() + gap
    cx = np.floor((x - x.min()) / cell).astype(np.int64)
    cy = np.floor((y - y.min()) / cell).astype(np.int64)
    ncx = int(cx.max()) + 1
    key = cy * ncx + cx
    order = np.argsort(key, kind="stable")
    out = []
    for dx, dy in ((0, 0), (1, 0), (-1, 1), (0, 1), (1, 1)):
        nkey = (cy + dy) * ncx + (cx + dx)
        skey = key[order]
        lo = np.searchsorted(skey, nkey, "left")
        hi = np.searchsorted(skey, nkey, "right")
        counts = hi - lo
        src = np.repeat(np.arange(x.size), counts)
        starts = np.repeat(lo, counts)
        offs = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        dst = order[starts + offs]
        valid = (cx[src] + dx >= 0) & (cx[src] + dx < ncx)
        src, dst = src[valid], dst[valid]
        if dx == 0 and dy == 0:
            m = src < dst
            src, dst = src[m], dst[m]
        d = np.hypot(x[src] - x[dst], y[src] - y[dst])
        hit = r[src] + r[dst] - d > -gap
        out.append(np.column_stack([np.minimum(src, dst)[hit], np.maximum(src, dst)[hit]]))
    pairs = np.unique(np.vstack(out), axis=0) if out else np.zeros((0, 2), np.int64)
    return pairs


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
                       integrator: str | None = None) -> TimeStepReport:
    """dt_crit of the scene for ``integrator`` (default: the scene's own), from the packing's
    assembled matrices if given, else from pair rates × coordination."""
    method = integrator or integrator_key(scene)
    rates = packing_rates(scene, packing) if packing is not None else pair_rates(scene)
    limits = []
    for rate in rates:
        c = stability_interval(method, rate.kind)
        if scene.run.integrator == "gear" and integrator is None and rate.effect in (
                "tangential_force", "wall_tangential_force"):
            # rotation uses its own Gear order
            c = min(c, stability_interval(f"gear{scene.run.gear_rotation_values}", rate.kind))
        dt = c / rate.value if rate.value > 0 else math.inf
        limits.append(Limit(rate.effect, rate.kind, rate.value, c, dt, rate.how))
    return TimeStepReport(method, tuple(limits))


def check_time_step(scene: Scene, packing: Packing | None = None, *,
                    allow_unstable: bool = False) -> tuple[TimeStepReport, str | None]:
    """Apply the dt guard: raise :class:`DtGuardError` when run.dt > dt_crit (unless
    ``allow_unstable``); return the report and a warning text when dt > WARN_FRACTION·dt_crit."""
    report = critical_time_step(scene, packing)
    dt = scene.run.dt
    b = report.binding
    if dt > b.dt_crit and not allow_unstable:
        raise DtGuardError(
            f"run.dt: {dt:g} s exceeds the critical time step of {report.integrator} set by "
            f"{b.effect} ({b.kind} rate {b.rate:.4g}); largest allowed dt = {b.dt_crit:.4g} s "
            "(or pass --allow-unstable-dt)"
        )
    warning = None
    if dt > WARN_FRACTION * b.dt_crit:
        warning = (
            f"run.dt = {dt:g} s is {dt / b.dt_crit:.2f} of the critical time step "
            f"{b.dt_crit:.4g} s ({b.effect}); results may be inaccurate above "
            f"{WARN_FRACTION} dt_crit"
        )
    return report, warning
