"""The dimensionless groups of a scene's drum speed, and what they bound (docs/rate_groups.md).

The drum's speed |Ω| enters the paper's laws three times:

* inertia against gravity, the Froude number Fr = Ω² R_drum / g;
* the normal dashpot against a grain's weight, Π_N = γ_N |Ω| R_drum / g;
* the viscous branch of the shear force F_S = min(γ_S m_eff |v_t|, μ |F_N|) at the wall's
  speed, Π_S = γ_S |Ω| R_drum / g (laws with a shear force only: not the ``linear`` law, not
  μ = 0); for clumps the springs' dashpot gives Π_Sp = γ_Sp |Ω| R_drum / g.

Below the Coulomb crossover speed v* = μ F_N / (γ_S m_eff) a contact's shear force is
viscous; above it the Coulomb cap holds. On a smooth wall each contact slipping at the wall
speed carries at most γ_S m |Ω| R_drum, so torque balance about the axis bounds the bed's tilt:

    M g r_cm sin Θ ≤ Σ_wall γ_S m |Ω| R_drum²   ⇒   sin Θ ≤ γ_S |Ω| R_drum² Σ_wall m / (M g r_cm)

(M the bed's mass, r_cm its centre of mass's distance from the axis, Σ_wall m the mass of the
grains touching the wall). All functions are pure; lengths in m, speeds in m/s, rates in 1/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drumgen.model.effects import _contact_pairs
from drumgen.model.packing import Packing
from drumgen.scene import Scene, derived

#: Rows counted as the bed's surface layers for the crossover speed (hexagonal rows).
SURFACE_ROWS = 3
#: A grain touches the smooth wall when its gap to the wall is below this fraction of its
#: radius (a settled grain rests on the wall with a hydrostatic overlap ≤ 0.1 R, so any
#: positive-overlap contact is inside; the margin only absorbs the dump's printed precision).
WALL_GAP_FRACTION = 0.05


def pi_group(gamma: float, omega: float, drum_radius: float, gravity: float) -> float:
    """Π = γ |Ω| R_drum / g (dimensionless): a dashpot's force at the wall's speed over a
    grain's weight, γ m |Ω| R_drum / (m g). inf without gravity."""
    if gravity == 0.0:
        return math.inf
    return gamma * abs(omega) * drum_radius / gravity


def has_shear_force(scene: Scene) -> bool:
    """Whether the grain–grain law has a tangential force (not the ``linear`` law, μ > 0,
    γ_S > 0)."""
    c = scene.contact
    return c.law != "linear" and c.mu > 0.0 and c.gamma_s > 0.0


def column_crossover_speed(mu: float, gamma_s: float, gravity: float, row: int) -> float:
    """v* (m/s) under ``row`` hexagonal rows of equal grains (row 0 = the top row): a grain
    carries its own weight and that of the rows above, (row + 1) m g, over two contacts 30°
    from the vertical, F_N = (row + 1) m g / √3, with m_eff = m/2:
    v* = μ F_N / (γ_S m_eff) = 2 μ g (row + 1) / (√3 γ_S)."""
    return 2.0 * mu * gravity * (row + 1) / (math.sqrt(3.0) * gamma_s)


def segment_half_angle(drum_radius: float, depth: float) -> float:
    """Half-angle φ (rad) of the circular segment of height ``depth``: cos φ = 1 − H/R."""
    return math.acos(max(-1.0, min(1.0, 1.0 - depth / drum_radius)))


def segment_centroid_distance(drum_radius: float, half_angle: float) -> float:
    """Distance (m) of a circular segment's centroid from the circle's centre:
    4 R sin³φ / (3 (2φ − sin 2φ))."""
    phi = half_angle
    return 4.0 * drum_radius * math.sin(phi) ** 3 / (3.0 * (2.0 * phi - math.sin(2.0 * phi)))


def grip_bound(gamma_s_wall: float, omega: float, drum_radius: float, wall_mass: float,
               bed_mass: float, gravity: float, r_cm: float) -> float:
    """The smooth wall's bound on sin Θ, γ_S |Ω| R² Σ_wall m / (M g r_cm) (may exceed 1: no
    bound then)."""
    if gravity == 0.0 or bed_mass <= 0.0 or r_cm <= 0.0:
        return math.inf
    return gamma_s_wall * abs(omega) * drum_radius**2 * wall_mass / (bed_mass * gravity * r_cm)


@dataclass(frozen=True)
class CrossoverSpeed:
    """v* = μ F_N / (γ_S m_eff) (m/s): median over the surface layers' contacts and over the
    whole bed, and where the normal forces came from."""

    surface_m_per_s: float
    bed_m_per_s: float
    source: str


@dataclass(frozen=True)
class GripBound:
    """The smooth wall's tilt bound: ``sin_theta`` (may exceed 1), the grains on the wall and
    the bed's centre-of-mass distance from the axis (m), and where they came from."""

    sin_theta: float
    wall_grains: int
    r_cm_m: float
    source: str

    @property
    def theta_deg(self) -> float:
        """The bound as an angle (deg); 90 when the bound does not bind."""
        return 90.0 if self.sin_theta >= 1.0 else math.degrees(math.asin(self.sin_theta))


@dataclass(frozen=True)
class RateGroups:
    """A scene's rate groups. ``pi_s`` is None for a law without a shear force, ``pi_spring``
    None without springs; ``crossover`` None without a shear force; ``grip`` None unless the
    wall is smooth and has a shear force."""

    froude: float
    pi_n: float
    pi_s: float | None
    pi_spring: float | None
    wall_speed_m_per_s: float
    crossover: CrossoverSpeed | None
    grip: GripBound | None


def _grains(packing: Packing) -> np.ndarray:
    """Mask of the packing's grain spheres (not wall spheres, not fixed grains)."""
    return ~packing.fixed & ~np.isin(packing.type, packing.wall_types)


def crossover_on_packing(scene: Scene, packing: Packing) -> CrossoverSpeed:
    """v* from a packing's grain–grain contacts, F_N the elastic force Y ξ^{3/2} of each
    overlap (a bed at rest carries its weight elastically); surface = the contacts whose
    midpoint lies within 2 √3 R̄ · :data:`SURFACE_ROWS` / 2 below the highest grain."""
    c = scene.contact
    g = _grains(packing)
    x, y, r, m = packing.x[g], packing.y[g], packing.radius[g], packing.mass[g]
    pairs = _contact_pairs(x, y, r, 0.0)
    if pairs.size == 0:
        raise ValueError("the packing has no grain-grain contacts")
    i, j = pairs[:, 0], pairs[:, 1]
    xi = r[i] + r[j] - np.hypot(x[i] - x[j], y[i] - y[j])
    keep = xi > 0
    i, j, xi = i[keep], j[keep], xi[keep]
    force = derived.normal_force_at(c.youngs, xi, c.law)
    m_eff = m[i] * m[j] / (m[i] + m[j])
    v_star = c.mu * force / (c.gamma_s * m_eff)
    r_bar = scene.grains.mean_radius()
    depth = y.max() - 0.5 * (y[i] + y[j])
    top = depth <= SURFACE_ROWS * math.sqrt(3.0) * r_bar
    surface = float(np.median(v_star[top])) if top.any() else math.nan
    return CrossoverSpeed(surface, float(np.median(v_star)), "the settled packing")


def crossover_on_model_bed(scene: Scene) -> CrossoverSpeed:
    """v* on a model bed of equal grains in hexagonal rows (:func:`column_crossover_speed`),
    as deep as :func:`drumgen.derived.bed_depth`: the median row of the top
    :data:`SURFACE_ROWS`, and the median row of the bed."""
    c = scene.contact
    rows = max(1, int(derived.bed_depth(scene) / (math.sqrt(3.0) * scene.grains.mean_radius())))
    surface = column_crossover_speed(c.mu, c.gamma_s, scene.gravity, (SURFACE_ROWS - 1) // 2)
    bed = column_crossover_speed(c.mu, c.gamma_s, scene.gravity, (rows - 1) // 2)
    return CrossoverSpeed(surface, bed, f"a model bed of {rows} hexagonal rows")


def grip_on_packing(scene: Scene, packing: Packing) -> GripBound:
    """:func:`grip_bound` with the packing's grains on the wall, mass and centre of mass."""
    g = _grains(packing)
    x, y, r, m = packing.x[g], packing.y[g], packing.radius[g], packing.mass[g]
    gap = scene.drum.radius - (np.hypot(x, y) + r)
    on_wall = gap < WALL_GAP_FRACTION * r
    r_cm = float(math.hypot(np.sum(m * x), np.sum(m * y)) / np.sum(m))
    assert scene.drum.wall_contact is not None
    bound = grip_bound(scene.drum.wall_contact.gamma_s, scene.drum.omega, scene.drum.radius,
                       float(m[on_wall].sum()), float(m.sum()), scene.gravity, r_cm)
    return GripBound(bound, int(on_wall.sum()), r_cm, "the settled packing")


def grip_on_model_bed(scene: Scene) -> GripBound:
    """:func:`grip_bound` on the model bed: a circular segment of depth
    :func:`drumgen.derived.bed_depth`, its wetted arc 2 φ R_drum covered by grains of diameter
    2 R̄ (arc / 2R̄ of them, each of the mean grain mass)."""
    big_r = scene.drum.radius
    phi = segment_half_angle(big_r, derived.bed_depth(scene))
    n_wall = 2.0 * phi * big_r / (2.0 * scene.grains.mean_radius())
    n = scene.grains.n_grains()
    r_cm = segment_centroid_distance(big_r, phi)
    m = derived.grain_mass(scene)
    assert scene.drum.wall_contact is not None
    bound = grip_bound(scene.drum.wall_contact.gamma_s, scene.drum.omega, big_r, n_wall * m,
                       n * m, scene.gravity, r_cm)
    return GripBound(bound, round(n_wall), r_cm, "a model bed (circular segment)")


def rate_groups(scene: Scene, packing: Packing | None = None) -> RateGroups:
    """The scene's groups; v* and the grip bound from ``packing`` (a settled state) when given,
    else from the model bed."""
    big_r, omega, grav = scene.drum.radius, scene.drum.omega, scene.gravity
    c = scene.contact
    shear = has_shear_force(scene)
    spring = scene.bonds.gamma_sp if scene.grains.model == "clumps" and scene.bonds else None
    crossover = grip = None
    if shear and grav > 0.0:
        crossover = (crossover_on_packing(scene, packing) if packing is not None
                     else crossover_on_model_bed(scene))
        wc = scene.drum.wall_contact
        if scene.drum.wall == "smooth" and wc is not None and wc.gamma_s > 0.0:
            grip = (grip_on_packing(scene, packing) if packing is not None
                    else grip_on_model_bed(scene))
    return RateGroups(
        froude=derived.froude(scene),
        pi_n=pi_group(c.gamma_n, omega, big_r, grav),
        pi_s=pi_group(c.gamma_s, omega, big_r, grav) if shear else None,
        pi_spring=pi_group(spring, omega, big_r, grav) if spring is not None else None,
        wall_speed_m_per_s=abs(omega) * big_r,
        crossover=crossover,
        grip=grip,
    )
