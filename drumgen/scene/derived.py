"""Derived quantities of a scene: masses, stiffness, contact time, damping ratio, restitution,
Froude number, hydrostatic overlap. Pure functions of a :class:`~drumgen.scene.Scene`; SI units.

These are what ``drumgen scene explain`` prints so a user sees which regime a scene is in
(the paper's units are ambiguous, docs/physics.md, so the regime must be visible).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from drumgen.scene.schema import Scene

#: Hertz contact time constant c in t_c = c δ_max / v for an undamped head-on impact:
#: c = 2 √π Γ(7/5) / Γ(9/10) ≈ 2.943275 (exact expression; a rounded constant would put a
#: floor under convergence fits).
HERTZ_TC_CONSTANT = 2.0 * math.sqrt(math.pi) * math.gamma(7.0 / 5.0) / math.gamma(9.0 / 10.0)

#: Packing fraction of a settled 2D bed used to estimate the bed depth (a hexagonal packing
#: has 0.907, a random dense one about 0.82).
BED_PACKING_FRACTION = 0.82


def mass(scene: Scene, radius: float) -> float:
    """Mass of one sphere of ``radius`` (kg) under the scene's 2D rule:
    ``sphere``: m = 4/3 π r³ ρ; ``disc``: m = π r² t ρ."""
    g = scene.grains
    if g.shape_2d == "sphere":
        return 4.0 / 3.0 * math.pi * radius**3 * g.density
    assert g.thickness is not None
    return math.pi * radius**2 * g.thickness * g.density


def inertia_factor(scene: Scene) -> float:
    """k in I = k m r²: 0.4 for the sphere rule, 0.5 for the disc rule."""
    return 0.4 if scene.grains.shape_2d == "sphere" else 0.5


def grain_mass(scene: Scene) -> float:
    """Mass of a mean grain (kg): a sphere of R̄, or a clump of four corners and a middle."""
    g = scene.grains
    if g.model == "spheres":
        return mass(scene, g.mean_radius())
    r = g.mean_radius()
    assert g.side_to_radius is not None
    side = r * g.side_to_radius
    r_mid = side / math.sqrt(2.0) - r
    return 4.0 * mass(scene, r) + mass(scene, r_mid)


def normal_force_at(youngs: float, overlap: float, law: str) -> float:
    """Elastic normal force (N) at ``overlap`` ξ (m): Y ξ^{3/2} (Hertz laws) or Y ξ (linear)."""
    return youngs * overlap if law == "linear" else youngs * overlap**1.5


def overlap_at(youngs: float, force: float, law: str) -> float:
    """Elastic overlap (m) that carries ``force`` (N): (F/Y)^{2/3} (Hertz) or F/Y (linear)."""
    return force / youngs if law == "linear" else (force / youngs) ** (2.0 / 3.0)


def bed_depth(scene: Scene) -> float:
    """Depth H (m) of the settled bed at the drum's lowest point: the height of the circular
    segment whose area is the grains' area over :data:`BED_PACKING_FRACTION`."""
    g = scene.grains
    n = g.n_grains()
    r_bar = g.mean_radius()
    if g.model == "spheres":
        sd = g.radius_sd if g.explicit is None else 0.0
        area = n * math.pi * (r_bar**2 + sd**2)
    else:
        assert g.side_to_radius is not None
        side = r_bar * g.side_to_radius
        area = n * (side + 2 * r_bar) ** 2  # bounding square of a clump
    target = min(area / BED_PACKING_FRACTION, math.pi * scene.drum.radius**2)
    big_r = scene.drum.radius
    lo, hi = 0.0, 2.0 * big_r
    for _ in range(80):
        h = 0.5 * (lo + hi)
        # segment area of height h in a circle of radius R
        seg = big_r**2 * math.acos(1 - h / big_r) - (big_r - h) * math.sqrt(
            max(0.0, 2 * big_r * h - h * h)
        )
        lo, hi = (h, hi) if seg < target else (lo, h)
    return 0.5 * (lo + hi)


def bottom_contact_force(scene: Scene) -> float:
    """Estimated normal force (N) on the lowest grain-grain contact of the resting bed: the
    weight of the column of n = H/(√3 R̄) hexagonal rows above, carried by two contacts at 30°
    from the vertical: F = n m g / √3."""
    r_bar = scene.grains.mean_radius()
    rows = max(1.0, bed_depth(scene) / (math.sqrt(3.0) * r_bar))
    return rows * grain_mass(scene) * scene.gravity / math.sqrt(3.0)


def hydrostatic_overlap_ratio(scene: Scene) -> float:
    """Largest hydrostatic overlap at the bottom of the bed over R̄ (grain-grain or wall),
    ξ/R̄ with ξ = (F/Y)^{2/3} (Hertz) or F/Y (linear) and F from :func:`bottom_contact_force`;
    0 without gravity."""
    if scene.gravity == 0.0:
        return 0.0
    force = bottom_contact_force(scene)
    law = scene.contact.law
    xi = overlap_at(scene.contact.youngs, force, law)
    wc = scene.drum.wall_contact
    if wc is not None:
        # The wall carries the column over one contact (no 30° split).
        xi = max(xi, overlap_at(wc.youngs, force * math.sqrt(3.0) / 2.0, law))
    return xi / scene.grains.mean_radius()


def froude(scene: Scene) -> float:
    """Froude number Fr = Ω² R_drum / g (inf without gravity)."""
    if scene.gravity == 0.0:
        return math.inf
    return scene.drum.omega**2 * scene.drum.radius / scene.gravity


def typical_impact_speed(scene: Scene) -> float:
    """Typical collision speed (m/s): the larger of the wall speed |Ω| R_drum and the speed of a
    fall through one mean diameter, √(2 g · 2R̄)."""
    r_bar = scene.grains.mean_radius()
    return max(abs(scene.drum.omega) * scene.drum.radius, math.sqrt(2 * scene.gravity * 2 * r_bar))


def max_impact_speed(scene: Scene) -> float:
    """Largest expected impact speed (m/s): the wall speed plus a free fall across the drum,
    |Ω| R_drum + √(2 g · 2 R_drum), or the fastest explicit grain."""
    g = scene.grains
    big_r = scene.drum.radius
    v = abs(scene.drum.omega) * big_r + math.sqrt(2 * scene.gravity * 2 * big_r)
    if g.explicit:
        v = max(v, 2.0 * max(math.hypot(e.vx, e.vy) for e in g.explicit))
    return v


def m_eff_mean(scene: Scene) -> float:
    """Effective mass m_eff = m/2 (kg) of two mean spheres."""
    return 0.5 * mass(scene, scene.grains.mean_radius())


def hertz_delta_max(m_eff: float, youngs: float, speed: float) -> float:
    """Undamped Hertz impact: δ_max = (5 m_eff v² / (4 Y))^{2/5} (m), for F = Y ξ^{3/2}."""
    return (5.0 * m_eff * speed**2 / (4.0 * youngs)) ** 0.4


def hertz_contact_time(m_eff: float, youngs: float, speed: float) -> float:
    """Undamped Hertz impact duration t_c = c δ_max / v (s), c = :data:`HERTZ_TC_CONSTANT`."""
    return HERTZ_TC_CONSTANT * hertz_delta_max(m_eff, youngs, speed) / speed


def linear_contact_time(m_eff: float, stiffness: float, gamma_n: float) -> float:
    """Damped linear contact duration π / √(k/m_eff − (γ_N/2)²) (s); inf if overdamped."""
    w2 = stiffness / m_eff - 0.25 * gamma_n**2
    return math.pi / math.sqrt(w2) if w2 > 0 else math.inf


def reference_overlap(scene: Scene) -> float:
    """A typical overlap (m) of the resting bed: the hydrostatic one at half the bed depth,
    or the impact overlap at the typical speed if that is larger."""
    r_bar = scene.grains.mean_radius()
    xi_bed = 0.5 * hydrostatic_overlap_ratio(scene) * r_bar
    v = typical_impact_speed(scene)
    law = scene.contact.law
    m = m_eff_mean(scene)
    if law == "linear":
        xi_imp = v * math.sqrt(m / scene.contact.youngs)
    else:
        xi_imp = hertz_delta_max(m, scene.contact.youngs, v)
    return max(xi_bed, xi_imp)


def damping_ratio(scene: Scene, overlap: float | None = None) -> float:
    """Normal damping ratio ζ = γ_N / (2 ω₀) with ω₀ = √(k_t/m_eff) and k_t the tangent
    stiffness at ``overlap`` (default :func:`reference_overlap`): 3/2 Y ξ^{1/2} (Hertz) or Y."""
    xi = reference_overlap(scene) if overlap is None else overlap
    law = scene.contact.law
    k = scene.contact.youngs if law == "linear" else 1.5 * scene.contact.youngs * math.sqrt(xi)
    omega0 = math.sqrt(k / m_eff_mean(scene))
    return scene.contact.gamma_n / (2.0 * omega0)


def restitution(scene: Scene, speed: float | None = None) -> float:
    """Normal coefficient of restitution of two mean spheres colliding head-on at ``speed``
    (default :func:`typical_impact_speed`), from the contact ODE
    m_eff ξ'' = −Y ξ^{3/2} − γ_N m_eff ξ' (or Y ξ), normal force floored at zero so that the
    grains can separate (with the paper's floor "none" and strong damping they may not: then
    this returns 0). Solved with scipy's solve_ivp (rtol 1e-10)."""
    from scipy.integrate import solve_ivp

    v0 = typical_impact_speed(scene) if speed is None else speed
    m = m_eff_mean(scene)
    y_mod, gam = scene.contact.youngs, scene.contact.gamma_n
    linear = scene.contact.law == "linear"
    floor = scene.contact.normal_force_floor == "zero"

    def rhs(_t: float, s: list[float]) -> list[float]:
        xi, v = s
        el = y_mod * xi if linear else y_mod * max(xi, 0.0) ** 1.5
        f = el + gam * m * v
        if floor:
            f = max(f, 0.0)
        return [v, -f / m]

    def leave(_t: float, s: list[float]) -> float:
        return s[0]

    leave.terminal = True  # type: ignore[attr-defined]
    leave.direction = -1  # type: ignore[attr-defined]
    t_scale = (
        linear_contact_time(m, y_mod, 0.0) if linear else hertz_contact_time(m, y_mod, v0)
    )
    sol = solve_ivp(
        rhs, (0.0, 50 * t_scale), [1e-300, v0], events=leave, rtol=1e-10, atol=1e-30,
        max_step=t_scale / 20,
    )
    if sol.t_events[0].size == 0:
        return 0.0
    return float(-sol.y_events[0][0][1] / v0)


@dataclass(frozen=True)
class Regime:
    """What ``scene explain`` prints about the scene's regime (SI)."""

    mean_radius_m: float
    grain_mass_kg: float
    sphere_mass_kg: float
    inertia_factor: float
    froude: float
    rotation_period_s: float
    typical_speed_m_per_s: float
    reference_overlap_m: float
    contact_time_s: float
    contact_time_over_period: float
    damping_ratio: float
    restitution_typical: float
    hydrostatic_overlap_over_r: float
    bed_depth_m: float


def regime(scene: Scene) -> Regime:
    """Collect the derived quantities of a scene."""
    r_bar = scene.grains.mean_radius()
    m = m_eff_mean(scene)
    v = typical_impact_speed(scene)
    if scene.contact.law == "linear":
        tc = linear_contact_time(m, scene.contact.youngs, scene.contact.gamma_n)
    else:
        tc = hertz_contact_time(m, scene.contact.youngs, v)
    omega = abs(scene.drum.omega)
    period = 2 * math.pi / omega if omega > 0 else math.inf
    return Regime(
        mean_radius_m=r_bar,
        grain_mass_kg=grain_mass(scene),
        sphere_mass_kg=mass(scene, r_bar),
        inertia_factor=inertia_factor(scene),
        froude=froude(scene),
        rotation_period_s=period,
        typical_speed_m_per_s=v,
        reference_overlap_m=reference_overlap(scene),
        contact_time_s=tc,
        contact_time_over_period=tc / period if math.isfinite(period) else 0.0,
        damping_ratio=damping_ratio(scene),
        restitution_typical=restitution(scene, v),
        hydrostatic_overlap_over_r=hydrostatic_overlap_ratio(scene),
        bed_depth_m=bed_depth(scene),
    )
