"""``drumgen scene explain``: the resolved effects, derived quantities and time-step limits of a
scene, as text a researcher can read to see what regime the scene is in."""

from __future__ import annotations

import math
from pathlib import Path

from drumgen.model import effects as physics
from drumgen.model.atom_types import atom_types
from drumgen.model.packing import Packing
from drumgen.model.rate_groups import RateGroups, rate_groups
from drumgen.model.settled import cached_settled
from drumgen.scene import Scene, derived


def _row(label: str, value: str, note: str = "") -> str:
    return f"  {label:<38} {value:<16} {note}".rstrip()


def explain_text(scene: Scene, packing_path: str | Path | None = None) -> str:
    """The explanation of ``scene``; with ``packing_path`` (a packing or settled dump) the
    time-step limits come from the packing's assembled matrices."""
    reg = derived.regime(scene)
    lines = [f"scene {scene.name!r} (seed {scene.seed}): {scene.grains.n_grains()} "
             f"{scene.grains.model}, drum R = {scene.drum.radius:g} m, wall {scene.drum.wall}"]
    lines.append("")
    lines.append("active effects (only these are simulated, in every engine):")
    for eff in physics.active_effects(scene):
        lines.append(f"  - {eff}")
    wc = scene.drum.wall_contact
    if wc is not None:
        lines.append("wall contact parameters used (declared in drum.wall_contact):")
        lines.append(f"  youngs={wc.youngs:g} gamma_n={wc.gamma_n:g} gamma_s={wc.gamma_s:g} "
                     f"mu={wc.mu:g}")
    lines.append("")
    lines.append("derived quantities (SI):")
    lines.append(_row("mean sphere radius R", f"{reg.mean_radius_m:.6g} m"))
    lines.append(_row("sphere mass (mean)", f"{reg.sphere_mass_kg:.6g} kg",
                      f"rule {scene.grains.shape_2d}, I = {reg.inertia_factor} m r^2"))
    if scene.grains.model == "clumps":
        lines.append(_row("clump mass (mean)", f"{reg.grain_mass_kg:.6g} kg"))
    lines.append(_row("effective stiffness", _stiffness(scene)))
    lines.append(_row("Froude number Omega^2 R/g", f"{reg.froude:.4g}", _regime_name(reg.froude)))
    lines.append(_row("rotation period", f"{reg.rotation_period_s:.6g} s"))
    lines.append(_row("typical impact speed", f"{reg.typical_speed_m_per_s:.4g} m/s"))
    lines.append(_row("contact time at that speed", f"{reg.contact_time_s:.4g} s"))
    lines.append(_row("contact time / rotation period", f"{reg.contact_time_over_period:.3g}"))
    lines.append(_row("damping ratio zeta", f"{reg.damping_ratio:.3g}",
                      f"at overlap {reg.reference_overlap_m:.3g} m"
                      + (" (overdamped)" if reg.damping_ratio >= 1 else "")))
    lines.append(_row("restitution at typical speed", f"{reg.restitution_typical:.3g}",
                      "normal force floor " + scene.contact.normal_force_floor))
    lines.append(_row("bed depth", f"{reg.bed_depth_m:.4g} m"))
    lines.append(_row("hydrostatic bottom overlap / R", f"{reg.hydrostatic_overlap_over_r:.3g}",
                      "(scenes above 0.1 are rejected)"))
    packing, source = _packing(scene, packing_path)
    lines.append("")
    lines.append(_rate_block(scene, rate_groups(scene, packing)))
    lines.append("")
    lines.append(_dt_block(scene, packing, source))
    return "\n".join(lines)


def _packing(scene: Scene, packing_path: str | Path | None) -> tuple[Packing | None, str]:
    """The packing the limits are taken on: ``packing_path``, else the cached settled state,
    else None (a model bed), with a phrase naming it."""
    if packing_path is None:
        packing_path = cached_settled(scene)
    if packing_path is None:
        return None, ""
    wt = atom_types(scene).sphere_wall_type
    return Packing.read(packing_path, [wt] if wt else []), str(packing_path)


def _speed(v: float) -> str:
    return f"{v * 1e3:.3g} mm/s"


def _rate_block(scene: Scene, rg: RateGroups) -> str:
    """The rate groups (docs/rate_groups.md): Fr, Pi_N and Pi_S (or why Pi_S does not apply),
    the Coulomb crossover speed and the smooth wall's grip bound."""
    out = [f"rate groups at |Omega| = {abs(scene.drum.omega):.4g} rad/s "
           "(docs/rate_groups.md):"]
    out.append(_row("Froude number Omega^2 R/g", f"{rg.froude:.4g}", "inertia vs gravity"))
    out.append(_row("Pi_N = gamma_N |Omega| R/g", f"{rg.pi_n:.4g}",
                    "normal dashpot at the wall speed vs weight"))
    if rg.pi_s is not None:
        out.append(_row("Pi_S = gamma_S |Omega| R/g", f"{rg.pi_s:.4g}",
                        "viscous shear at the wall speed vs weight"))
    else:
        why = ("the linear law has no shear force" if scene.contact.law == "linear"
               else "no shear force (mu = 0 or gamma_S = 0)")
        out.append(_row("Pi_S", "does not apply", why))
    if rg.pi_spring is not None:
        out.append(_row("Pi_Sp = gamma_Sp |Omega| R/g", f"{rg.pi_spring:.4g}",
                        "springs' dashpot at the wall speed vs weight"))
    out.append(_row("wall speed |Omega| R", _speed(rg.wall_speed_m_per_s)))
    if rg.crossover is not None:
        c = rg.crossover
        out.append(_row("Coulomb crossover v* (top 3 rows)", _speed(c.surface_m_per_s),
                        f"v* = mu F_N/(gamma_S m_eff); whole bed {_speed(c.bed_m_per_s)}; "
                        f"on {c.source}"))
    if rg.grip is not None:
        g = rg.grip
        bound = ("no bound (sin Theta bound >= 1)" if g.sin_theta >= 1.0
                 else f"Theta <= {g.theta_deg:.3g} deg")
        out.append(_row("smooth wall's grip bound", f"{g.sin_theta:.3g}",
                        f"sin Theta <= gamma_S |Omega| R^2 m_wall/(M g r_cm): {bound}; "
                        f"{g.wall_grains} grains on the wall, on {g.source}"))
    elif rg.crossover is not None and scene.drum.wall == "rough":
        out.append(_row("wall grip", "by geometry", "a rough wall: no viscous grip bound"))
    return "\n".join(out)


def _stiffness(scene: Scene) -> str:
    c = scene.contact
    if c.law == "linear":
        return f"Y = {c.youngs:.6g} N/m (F = Y xi)"
    r = scene.grains.mean_radius()
    k_lammps = c.youngs / math.sqrt(r / 2)
    return f"Y = {c.youngs:.6g} N/m^1.5 (F = Y xi^1.5; LAMMPS K = Y/sqrt(R_eff) = {k_lammps:.4g})"


def _regime_name(fr: float) -> str:
    """Flow regime by Froude number (Mellmann 2001, bounds approximate; docs/physics.md)."""
    if not math.isfinite(fr):
        return "(no gravity)"
    for bound, name in ((1e-4, "slumping"), (1e-2, "rolling"), (0.1, "cascading"),
                        (1.0, "cataracting")):
        if fr < bound:
            return f"({name})"
    return "(centrifuging)"


def _dt_block(scene: Scene, packing: Packing | None, packing_source: str) -> str:
    if packing is None:
        packing = physics.reference_bed(scene)
        source = "a dense hexagonal model bed of the smallest grains (no settled packing yet)"
    else:
        source = f"assembled matrices of {packing_source}"
    out = [f"time-step limits ({source}); run.dt = {scene.run.dt:g} s:"]
    bound = physics.critical_time_step(scene, None)
    out.append(f"  (upper bound without any packing, pair rate x largest coordination: "
               f"dt_crit {bound.dt_crit:.4g} s for {bound.integrator}, {bound.binding.effect})")
    header = f"  {'integrator':<10} {'dt_crit (s)':<12} {'binding effect':<24} per effect"
    out.append(header)
    for method in physics.INTEGRATORS:
        rep = physics.critical_time_step(scene, packing, integrator=method)
        per = ", ".join(f"{lim.effect} {lim.dt_crit:.3g}" for lim in rep.limits)
        mark = " <- scene" if method == physics.integrator_key(scene) else ""
        out.append(f"  {method:<10} {rep.dt_crit:<12.4g} {rep.binding.effect:<24} {per}{mark}")
    v = physics.time_step_verdict(scene, packing)  # the dt guard's own judgement
    out.append(f"  run.dt / dt_crit = {v.ratio:.3g}: {v.verdict}")
    return "\n".join(out)
