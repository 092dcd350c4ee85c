"""Tier 1 of ``drumgen compare``: forces and torques of one force evaluation (``run 0``),
reference (the engine's own law, the deck's very coefficients) against each deck engine, on

1. the start state (the settled packing) with seeded random v and ω
   (:func:`drumgen.crossval.forces.random_state`: both Coulomb branches well populated), and
2. a hand-made set of isolated contacts (:func:`handmade_scene`): grain pairs and grains at the
   smooth wall, each placed in a chosen Coulomb branch (a factor 20 below or above the
   transition speed μ F_n / (γ_t m_eff)), with approaching and separating normal velocities and
   spins.

Bound: per grain |ΔF| ≤ 8 ε Σ|F_term| and |Δτ| ≤ 8 ε Σ|τ_term|
(:mod:`drumgen.crossval.forces`). LIGGGHTS runs with the primitive wall. The per-grain ratios
|ΔF| / (ε Σ|F_term|) are kept for the report's histograms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.crossval.checks import Check, bound_check, failed_check
from drumgen.crossval.forces import (
    BOUND_FACTOR,
    EPS,
    ForceCheck,
    ReferenceForces,
    compare,
    lammps_forces,
    lammps_reference_forces,
    random_state,
)
from drumgen.crossval.forces import transition_speed as lammps_transition_speed
from drumgen.crossval.liggghts_forces import liggghts_forces, liggghts_reference_forces
from drumgen.crossval.liggghts_forces import transition_speed as liggghts_transition_speed
from drumgen.crossval.runs import baseline_scene, engine_scene
from drumgen.model.effects import active_effects
from drumgen.model.packing import Packing, make_packing
from drumgen.scene import Scene, derived, scene_from_dict

TOL_SOURCE = ("round-off bound: per grain 8 eps sum|F_term| (a few roundings per term in both "
              "codes plus a different summation order)")

#: Factor between a hand-made contact's tangential speed and the transition speed.
BRANCH_FACTOR = 20.0
#: Smallest drum radius of the hand-made scene (in mean radii): room for the grid of pairs
#: (±11 R̄) clear of the wall contacts. The wall's coefficients are computed for that drum.
HANDMADE_DRUM_RADII = 25.0
#: Hand-made overlap (in mean radii) and normal speed (in units of the transition speed).
HANDMADE_OVERLAP = 0.01
HANDMADE_NORMAL = 0.2


@dataclass(frozen=True)
class ForceResult:
    """One comparison: the :class:`ForceCheck` and the per-grain ratios (grains only)."""

    engine: str
    state: str
    check: ForceCheck
    force_ratio: np.ndarray
    torque_ratio: np.ndarray
    expected: dict[str, int] | None = None


def ratios(ref: ReferenceForces, packing: Packing, engine: dict[str, np.ndarray],
           rotation: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per-grain |ΔF| / (ε Σ|F_term|) and |Δτ| / (ε Σ|τ_term|) (the quantities
    :func:`drumgen.crossval.forces.compare` bounds), by id order, grains only."""
    order = np.argsort(packing.id)
    g = packing.grain_mask[order]
    df = np.hypot(np.asarray(engine["fx"]) - ref.fx[order], np.asarray(engine["fy"])
                  - ref.fy[order])
    dt = np.abs(np.asarray(engine["tqz"]) - ref.tqz[order])
    with np.errstate(divide="ignore", invalid="ignore"):
        rf = np.where(df == 0.0, 0.0, df / (EPS * ref.sum_abs_f[order]))
        rt = np.where(dt == 0.0, 0.0, dt / (EPS * ref.sum_abs_tq[order]))
    return rf[g], (rt[g] if rotation else np.zeros(int(g.sum())))


def _evaluate(engine: str, scene: Scene, state: Packing, work: Path
              ) -> tuple[ReferenceForces, dict[str, np.ndarray]]:
    if engine == "lammps":
        return lammps_reference_forces(scene, state), lammps_forces(scene, state, work)

    return liggghts_reference_forces(scene, state), liggghts_forces(scene, state, work)


def force_comparison(engine: str, scene: Scene, state: Packing, work: Path, *,
                     label: str, wrong: Scene | None = None,
                     expected: dict[str, int] | None = None) -> ForceResult:
    """Reference and ``engine`` forces on ``state`` (velocities as given). ``scene``: the
    baseline scene (the engine's law). ``wrong``: a scene for the engine only (a deliberately
    wrong coefficient, for the harness's own tests); the reference keeps ``scene``."""
    rotation = "rotation" in active_effects(scene)
    if wrong is not None:
        ref = _reference(engine, scene, state)
        eng = _evaluate(engine, wrong, state, work)[1]
    else:
        ref, eng = _evaluate(engine, scene, state, work)
    chk = compare(ref, state, eng, rotation=rotation)
    rf, rt = ratios(ref, state, eng, rotation)
    return ForceResult(engine, label, chk, rf, rt, expected)


def _reference(engine: str, scene: Scene, state: Packing) -> ReferenceForces:
    if engine == "lammps":
        return lammps_reference_forces(scene, state)

    return liggghts_reference_forces(scene, state)


def random_state_for(engine: str, scene: Scene, packing: Packing, seed: int) -> Packing:
    """The harness's seeded random state with the transition speed of ``engine``'s law."""
    transition_speed = (lammps_transition_speed if engine == "lammps"
                        else liggghts_transition_speed)
    return random_state(packing, seed, contact_speed=transition_speed(scene, packing),
                        rotation="rotation" in active_effects(scene))


# --------------------------------------------------------------------------------------
# Hand-made contacts
# --------------------------------------------------------------------------------------


def handmade_scene(scene: Scene, engine: str) -> tuple[Scene, dict[str, int]]:
    """A scene of isolated hand-made contacts with ``scene``'s contact and wall parameters (in a
    drum of at least 25 R̄): grain pairs on a grid in the middle and grains pressed into the
    smooth wall, each
    contact with overlap 0.01 R̄, a normal speed ±0.2 v* and a tangential surface speed
    v*/20 (viscous branch) or 20 v* (Coulomb branch), v* = μ F_el / (γ_S m_eff) the transition
    speed of the paper's law (the decks' tangential dashpots equal γ_S m_eff at the reference
    overlap, so a factor 20 keeps each contact in its branch in every engine's law). Half of the
    tangential speed comes from spin where spin is active. The wall contacts are measured
    against the wall's velocity at setup in ``engine`` (0 in LAMMPS's region at setup; Ω × the
    grain centre in LIGGGHTS's primitive wall). Returns (scene, expected counts:
    ``pairs``, ``wall``, ``sliding``, ``viscous``)."""
    eff = active_effects(scene)
    r_bar = scene.grains.mean_radius()
    c = scene.contact
    rng = np.random.default_rng(scene.seed + 9)
    xi = HANDMADE_OVERLAP * r_bar
    spin = eff.has("rotation")
    friction = eff.has("tangential_force")

    def mass(r: float) -> float:
        return derived.mass(scene, r)

    grains: list[dict[str, Any]] = []
    sliding = viscous = 0
    # pairs on a grid: 4 per branch (8 pairs), random orientations, radii within ±10 %
    spacing = 6.0 * r_bar
    n_side = 4
    k = 0
    for a in range(n_side):
        for b in range(2):
            branch = "sliding" if (a + b) % 2 == 0 else "viscous"
            cx = (a - (n_side - 1) / 2.0) * spacing
            cy = (b - 0.5) * spacing
            ri, rj = (r_bar * (1.0 + 0.1 * rng.uniform(-1, 1)) for _ in range(2))
            phi = rng.uniform(0, 2 * math.pi)
            n = np.array([math.cos(phi), math.sin(phi)])
            t = np.array([-n[1], n[0]])
            d = ri + rj - xi
            xi_pos = np.array([cx, cy]) + 0.5 * d * n
            xj_pos = np.array([cx, cy]) - 0.5 * d * n
            m_eff = mass(ri) * mass(rj) / (mass(ri) + mass(rj))
            f_el = c.youngs * xi**1.5
            vstar = c.mu * f_el / (c.gamma_s * m_eff) if c.gamma_s > 0 else 1e-3
            vt = vstar * (BRANCH_FACTOR if branch == "sliding" else 1.0 / BRANCH_FACTOR)
            vt *= 1.0 if k % 2 == 0 else -1.0
            vn = HANDMADE_NORMAL * vstar * (1.0 if k % 3 else -1.0)
            # v_t = v_ij . t - (R_i w_i + R_j w_j): half from translation, half from spin
            trans = vt if not spin else 0.5 * vt
            w = 0.0 if not spin else -0.5 * vt / (ri + rj)
            vrel = trans * t + vn * n
            grains.append({"x": float(xi_pos[0]), "y": float(xi_pos[1]),
                           "vx": float(0.5 * vrel[0]), "vy": float(0.5 * vrel[1]),
                           "omega": w, "radius": ri})
            grains.append({"x": float(xj_pos[0]), "y": float(xj_pos[1]),
                           "vx": float(-0.5 * vrel[0]), "vy": float(-0.5 * vrel[1]),
                           "omega": w, "radius": rj})
            if friction:
                sliding += branch == "sliding"
                viscous += branch == "viscous"
            k += 1
    n_wall = 0
    rd = max(scene.drum.radius, HANDMADE_DRUM_RADII * r_bar)
    if scene.drum.wall == "smooth" and scene.drum.wall_contact is not None:
        wc = scene.drum.wall_contact
        omega = scene.drum.omega if eff.has("drum_rotation") else 0.0
        for k in range(8):
            branch = "sliding" if k % 2 == 0 else "viscous"
            phi = -math.pi / 2 + (k - 3.5) * 0.25  # spread over the lower part of the wall
            ri = r_bar * (1.0 + 0.1 * rng.uniform(-1, 1))
            u = np.array([math.cos(phi), math.sin(phi)])  # outward
            n = -u  # from the wall into the grain
            t = np.array([-n[1], n[0]])
            pos = (rd - ri + xi) * u
            f_el = wc.youngs * xi**1.5
            m = mass(ri)
            vstar = wc.mu * f_el / (wc.gamma_s * m) if wc.gamma_s > 0 else 1e-3
            vt = vstar * (BRANCH_FACTOR if branch == "sliding" else 1.0 / BRANCH_FACTOR)
            vt *= 1.0 if k % 4 < 2 else -1.0
            vn = HANDMADE_NORMAL * vstar * (1.0 if k % 3 else -1.0)
            v_wall = np.zeros(2)
            if engine == "liggghts" and omega != 0.0:
                v_wall = omega * np.array([-pos[1], pos[0]])
            trans = vt if not spin else 0.5 * vt
            w = 0.0 if not spin else -0.5 * vt / ri
            v = v_wall + trans * t + vn * n
            grains.append({"x": float(pos[0]), "y": float(pos[1]), "vx": float(v[0]),
                           "vy": float(v[1]), "omega": w, "radius": ri})
            if friction and wc.mu > 0:
                sliding += branch == "sliding"
                viscous += branch == "viscous"
            n_wall += 1
    data = scene.model_dump(mode="json")
    data["name"] = f"{scene.name}-handmade"
    data["drum"]["radius"] = rd
    g = data["grains"]
    for key in ("count", "radius_sd"):
        g.pop(key, None)
    g["explicit"] = grains
    g["allow_initial_overlap"] = True
    data["settle"] = None

    out = scene_from_dict(data)
    return out, {"pairs": (len(grains) - n_wall) // 2, "wall": n_wall, "sliding": sliding,
                 "viscous": viscous}


# --------------------------------------------------------------------------------------
# The tier
# --------------------------------------------------------------------------------------


def checks_of(res: ForceResult) -> list[Check]:
    """Two checks (forces, torques) per comparison, plus the hand-made coverage check."""
    c = res.check
    details = {k: v for k, v in c.as_dict().items() if k not in ("passed", "factor")}
    out = [
        bound_check(1, f"forces, {res.state}", ("reference", res.engine),
                    "max over grains |dF| / (eps sum|F_term|)", c.worst_force, BOUND_FACTOR,
                    TOL_SOURCE, **details),
        bound_check(1, f"torques, {res.state}", ("reference", res.engine),
                    "max over grains |dtau| / (eps sum|tau_term|)", c.worst_torque, BOUND_FACTOR,
                    TOL_SOURCE, **details),
    ]
    if res.expected is not None:
        e = res.expected
        got = {"pairs": c.contacts, "wall": c.wall_contacts, "sliding": c.sliding,
               "viscous": c.viscous}
        missing = sum(abs(got[k] - e[k]) for k in e)
        out.append(bound_check(
            1, f"coverage, {res.state}", ("reference", res.engine),
            "contacts off their designed category (pairs, wall, sliding, viscous)",
            float(missing), 0.0, "by construction: every hand-made contact is in its category",
            expected=e, got=got))
    elif c.sliding + c.viscous > 0:
        frac = min(c.sliding, c.viscous) / (c.sliding + c.viscous)
        out.append(bound_check(
            1, f"coverage, {res.state}", ("reference", res.engine),
            "shortfall of the smaller Coulomb branch below 20 % of the contacts",
            max(0.0, 0.2 - frac), 0.0,
            "coverage: each Coulomb branch holds >= 20 % of the tangential contacts",
            sliding=c.sliding, viscous=c.viscous))
    return out


def run_tier1(scene: Scene, packing: Packing, engines: list[str], work: Path, *,
              seed: int = 0) -> tuple[list[Check], list[ForceResult]]:
    """Tier 1 for every deck engine in ``engines``: random state on ``packing`` and the
    hand-made contacts. Returns the checks and the comparisons (for the histograms)."""
    checks: list[Check] = []
    results: list[ForceResult] = []
    for engine in engines:
        if engine == "reference":
            continue
        base = baseline_scene(engine_scene(scene, engine), engine)
        for label in ("random state", "hand-made contacts"):
            try:
                if label == "random state":
                    state = random_state_for(engine, base, packing, seed)
                    res = force_comparison(engine, base, state, work / f"{engine}-random",
                                           label=label)
                else:
                    hm, expected = handmade_scene(base, engine)
                    res = force_comparison(engine, hm, make_packing(hm),
                                           work / f"{engine}-handmade", label=label,
                                           expected=expected)
            except DrumgenError as exc:
                checks.append(failed_check(1, f"forces, {label}", ("reference", engine),
                                           "max over grains |dF| / (eps sum|F_term|)",
                                           str(exc), BOUND_FACTOR, TOL_SOURCE))
                continue
            results.append(res)
            checks.extend(checks_of(res))
    return checks, results
