"""The hard cases of the stability suite: which scene, which engines and integrators, what each
row expects, and how its named figure is computed and judged.

Every case is a scene file in ``validation/hard_cases/`` (see its README.md). A *job* is one
row of the table: case × engine × integrator. Integrators: the reference runs ``verlet`` and
``gear`` (the scene's Gear, 6 stored values as in the paper); LAMMPS and LIGGGHTS are velocity
Verlet only, so their ``gear`` rows are ``not_applicable``.

Gear's time step: ``min(run.dt, GEAR_DT_FRACTION · dt_crit)`` with dt_crit the dt guard's limit
for Gear on the start state, and the run made longer to keep its simulated duration (case 6
keeps its number of steps; case 4 sets dt from the tangential limit itself).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.bench import stability_figures as fig
from drumgen.model import effects as physics
from drumgen.observables.theta import theta_rad
from drumgen.scene import derived

INTEGRATORS = ("verlet", "gear")

#: Gear rows run at this fraction of Gear's dt_crit (below the guard's warning at 0.5).
GEAR_DT_FRACTION = 0.45

OUTCOMES = ("stable", "refused", "rejected", "not_applicable", "unstable")


@dataclass(frozen=True)
class Case:
    """One case (a scene file and how to judge it). ``variant``: what the suite changes for the
    row (``dt_factor`` × the tangential limit, ``allow_unstable``); ``keep_steps``: Gear keeps
    the number of steps rather than the duration; ``rotating``: keep the reference's energy
    ledger (the exact wall work for the watch); ``settle_frictionless``: the start state is the
    scene settled with μ = 0 (grains and wall), see 06_bed_at_rest.toml."""

    key: str
    title: str
    scene: str
    expected: str
    figure: str
    figure_expected: str
    evaluate: Callable[..., tuple[str, bool, dict[str, Any]]] | None = None
    variant: dict[str, Any] = field(default_factory=dict)
    keep_steps: bool = False
    rotating: bool = False
    full_scene: str | None = None
    settle_frictionless: bool = False


# --------------------------------------------------------------------------------------
# Evaluators: (scene, series, run info) -> (figure text, figure ok, numbers)
# numbers["ratio"]: the figure over its limit, the worst of the case's criteria (<= 1: within
# the limit; inf where a criterion fails outright), for the table's figure_ratio column.
# --------------------------------------------------------------------------------------


def _g(x: float) -> str:
    return f"{x:.3g}"


def eval_head_on(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """δ_max against the undamped Hertz closed form and the kinetic energy after the contact.
    Tolerance (both): (π dt / t_c)², the leading term of the integrators' error over one
    contact (Verlet's O((ω dt)²) at ω = π / t_c), plus the sampling error of the maximum from a
    dump every step, ½ ξ'' (dt/2)² / δ_max."""
    dt = info["dt"]
    m = s["mass"][0]
    m_eff = m[0] * m[1] / (m[0] + m[1])
    v_rel = abs(s["vx"][0, 0] - s["vx"][0, 1])
    y = scene.contact.youngs
    closed = derived.hertz_delta_max(m_eff, y, v_rel)
    t_c = derived.hertz_contact_time(m_eff, y, v_rel)
    xi = fig.pair_overlap(s, 0, 1)
    dmax = float(xi.max())
    sampling = 0.5 * (y * closed**1.5 / m_eff) * (dt / 2) ** 2 / closed
    tol = (math.pi * dt / t_c) ** 2 + sampling
    k = fig.kinetic(s, info["inertia_factor"])
    gain = float(k[-1] / k[0] - 1.0)
    separated = bool(xi[-1] < 0)
    err = dmax / closed - 1.0
    ok = abs(err) <= tol and gain <= tol and separated
    text = (f"delta_max/closed - 1 = {_g(err)} (delta_max = {_g(dmax / s['radius'][0, 0])} R); "
            f"KE_end/KE_0 - 1 = {_g(gain)}")
    ratio = max(abs(err) / tol, gain / tol) if separated else math.inf
    return text, ok, {"ratio": ratio, "delta_max_m": dmax, "closed_m": closed, "rel_err": err,
                      "gain": gain,
                      "tol": tol, "separated": separated}


def eval_size_ratio(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """The small grain's largest speed against the energy bound sqrt(2 max_t E(t) / m_small),
    E(t) = KE(0) + PE(0) − PE(t) (no wall work: the drum is at rest), and the dt guard's pair
    rate: it must be sqrt(z k / m_eff) with m_eff = ½ m(r_min), z = max_coordination(r_max,
    r_min), i.e. the small grain's mass (1e-12: the same float operations)."""
    r = s["radius"][0]
    small = int(np.argmin(r))
    m = s["mass"][0]
    speed = np.hypot(s["vx"][:, small], s["vy"][:, small])
    ke0 = float(fig.kinetic(s, info["inertia_factor"])[0])
    pe = scene.gravity * (s["mass"] * s["y"]).sum(axis=1)
    budget = float(np.max(ke0 + pe[0] - pe))
    bound = math.sqrt(2.0 * max(budget, 0.0) / m[small])
    vmax = float(speed.max())
    rep = physics.critical_time_step(scene)
    rate = next(lim.rate for lim in rep.limits if lim.effect == "normal_elastic")
    r_lo, r_hi = physics._radius_range(scene)
    z = physics.max_coordination(r_hi, r_lo)
    m_small = derived.mass(scene, r_lo)
    xi = physics.largest_expected_overlap(scene, 0.5 * m_small, scene.contact.youngs)
    k = 1.5 * scene.contact.youngs * math.sqrt(xi)
    expected_rate = math.sqrt(z * k / (0.5 * m_small))
    m_large = derived.mass(scene, r_hi)
    ratio = rate / expected_rate
    ok = vmax <= bound and abs(ratio - 1.0) <= 1e-12 and r_lo == float(r.min())
    text = (f"v_small_max = {_g(vmax)} m/s (bound {_g(bound)}); guard pair rate / "
            f"sqrt(z k / (m_small/2)) = {ratio:.12g} (z = {z}; with m_large it would be "
            f"{_g(math.sqrt(m_large / m_small))} x lower)")
    use = max(vmax / bound if bound > 0 else math.inf, abs(ratio - 1.0) / 1e-12) if (
        r_lo == float(r.min())) else math.inf
    return text, ok, {"ratio": use, "v_small_max": vmax, "v_bound": bound,
                      "guard_rate": rate, "guard_rate_ratio": ratio, "z": z}


def _ke_floor(scene: Any, s: fig.Series, info: dict[str, Any]) -> float:
    return fig.roundoff_ke(s["mass"][0][info["grains"]], scene.drum.radius, info["omega_max"])


def eval_decay(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """Case 3: kinetic energy of the grains over 20 blocks of frames: no block maximum above the
    previous one (blocks at round-off excepted, :func:`fig.roundoff_ke`)."""
    g = info["grains"]
    k = fig.kinetic(s, info["inertia_factor"], g)
    floor = _ke_floor(scene, s, info)
    maxima = fig.block_maxima(k[1:], 20)
    n_up = fig.rises(maxima, floor)
    decades = math.log10(maxima[0] / max(maxima[-1], 1e-300))
    ok = n_up == 0
    text = (f"block-maximum rises = {n_up} of {maxima.size - 1}; block maxima {_g(maxima[0])} -> "
            f"{_g(maxima[-1])} J ({decades:.1f} decades; round-off {_g(floor)} J)")
    return text, ok, {"ratio": fig.largest_rise(maxima, floor), "rises": n_up,
                      "ke0_J": float(k[0]), "ke_end_J": float(k[-1]),
                      "floor_J": floor, "block_maxima_J": maxima.tolist()}


def eval_slip(expect_zero: bool) -> Callable[..., tuple[str, bool, dict]]:
    """Case 4: the mean |slip| of the one grain over the last 200 steps, in the engine's own
    convention (:func:`fig.wall_slip`). Below the limit the slip relaxes to 0 (≤ 1e-9 of the
    wall speed |Ω| R_drum: what is left is the grain's residual rolling swing, ~1e-12 of it
    after LAMMPS's setup kick, ~1e-15 otherwise); above it the false steady slip stays
    (≥ 1e-6 of the wall speed; measured 7e-6 m/s = 1.5e-4 of it at 1.1 x, docs/physics.md)."""

    def ev(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
        conv = "liggghts_primitive" if info["engine"] == "liggghts" else "surface"
        slip_t = fig.wall_slip(s, 0, scene.drum.omega, scene.drum.radius, conv)
        slip = float(np.mean(np.abs(slip_t[-200:])))
        v_wall = abs(scene.drum.omega) * scene.drum.radius
        rel = slip / v_wall
        ok = rel <= 1e-9 if expect_zero else rel >= 1e-6
        text = (f"mean |slip| (last 200 steps) = {_g(slip)} m/s = {_g(rel)} of the wall speed "
                f"(dt = {info['dt_factor']:g} x tangential limit {_g(info['dt_limit'])} s)")
        ratio = rel / 1e-9 if expect_zero else (1e-6 / rel if rel > 0 else math.inf)
        return text, ok, {"ratio": ratio, "slip_m_per_s": slip, "relative": rel,
                          "initial_slip": float(
            slip_t[0]), "dt_limit_s": info["dt_limit"], "binding": info["binding"]}

    return ev


def tangential_start(scene: Any, packing: Any, engine: str) -> Any:
    """Case 4's start state for ``engine``: the scene file's grain (reference, LAMMPS: contact
    radius R, wall speed Ω R_drum), or for LIGGGHTS the same construction from its own steady
    spin ω_ss = Ω (R_drum − R + ξ) / (R − ξ/2): ω0 = ω_ss (1 − 1e-3), vx0 = I (ω0 − ω_ss) /
    (m a) with a = R − ξ/2 (angular momentum about the contact point as in the steady state)."""
    if engine != "liggghts":
        return packing
    r = float(packing.radius[0])
    d = math.hypot(float(packing.x[0]), float(packing.y[0]))
    xi = d + r - scene.drum.radius
    a = r - xi / 2
    w_ss = scene.drum.omega * (scene.drum.radius - r + xi) / a
    w0 = w_ss - 1e-3 * w_ss
    vx0 = derived.inertia_factor(scene) * r * r * (w0 - w_ss) / a
    return packing.with_state(packing.x.copy(), packing.y.copy(), np.array([vx0]),
                              packing.vy.copy(), np.array([w0]))


def eval_oblique(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """Case 5: per pair, max over frames of (kinetic + rotational + elastic) energy over its
    initial value, minus 1. Tolerance (π dt / t_c)² with t_c the Hertz contact time at 1 m/s
    (the integrators' energy error over a contact; slower normal approach means longer
    contacts and a smaller error)."""
    k_i = info["inertia_factor"]
    m = s["mass"]
    e = 0.5 * m * (s["vx"] ** 2 + s["vy"] ** 2) + 0.5 * k_i * m * s["radius"] ** 2 * s[
        "omegaz"] ** 2
    n_pairs = s["x"].shape[1] // 2
    m0 = m[0, 0]
    t_c = derived.hertz_contact_time(m0 / 2, scene.contact.youngs, 1.0)
    tol = (math.pi * info["dt"] / t_c) ** 2
    gains, left = [], []
    for p in range(n_pairs):
        i, j = 2 * p, 2 * p + 1
        ep = e[:, i] + e[:, j] + fig.hertz_energy(scene.contact.youngs, fig.pair_overlap(s, i, j))
        gains.append(float(ep.max() / ep[0] - 1.0))
        left.append(float(ep[-1] / ep[0]))
    worst = int(np.argmax(gains))
    # impact angle of pair p from the start: sin(theta) = b / (2R), b the offset across the
    # projectile's velocity (+x)
    b = np.abs(s["y"][0, 0::2] - s["y"][0, 1::2])
    angles = [round(math.degrees(math.asin(min(1.0, v))), 3)
              for v in b / (s["radius"][0, 0::2] + s["radius"][0, 1::2])]
    ok = max(gains) <= tol
    text = (f"max energy gain = {_g(max(gains))} (pair at {angles[worst]} deg; tolerance "
            f"{_g(tol)}); energy left at the end {_g(min(left))}-{_g(max(left))} of E0")
    return text, ok, {"ratio": max(gains) / tol, "gains": gains, "tol": tol, "angles": angles,
                      "left": left}


def eval_bed_at_rest(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """Case 6: kinetic energy (grains) falls ≥ 10 decades from E0 (the first block's maximum)
    or to round-off (:func:`fig.roundoff_ke`); no block-maximum rise above round-off (20
    blocks); no grain beyond R_drum − R_i + ξ_max (ξ_max = 2 × the hydrostatic overlap; with a
    rough wall R_drum − R_i becomes the depth of a pocket between two wall spheres,
    :func:`fig.pocket_reach`); centre-of-mass drift < 1e-9 m over the second half."""
    g = info["grains"]
    k = fig.kinetic(s, info["inertia_factor"], g)
    floor = _ke_floor(scene, s, info)
    maxima = fig.block_maxima(k[1:], 20)
    e0, e_end = float(maxima[0]), float(maxima[-1])
    decades = math.log10(e0 / max(e_end, 1e-300))
    reached = ("round-off" if e_end <= floor else "10 decades") if (
        decades >= 10 or e_end <= floor) else "neither"
    n_up = fig.rises(maxima, floor)
    xi_max = 2.0 * derived.hydrostatic_overlap_ratio(scene) * scene.grains.mean_radius()
    d = np.hypot(s["x"][:, g], s["y"][:, g])
    reach = scene.drum.radius - s["radius"][:, g]
    if scene.drum.wall == "rough":
        reach = fig.pocket_reach(s["radius"][:, g], scene.drum.radius,
                                 float(scene.drum.wall_sphere_radius), int(np.sum(~g)))
    beyond = float(np.max(d - (reach + xi_max)))
    cx, cy = fig.com(s, g)
    half = s.n_frames // 2
    drift = float(np.max(np.hypot(cx[half:] - cx[half], cy[half:] - cy[half])))
    ok = reached != "neither" and n_up == 0 and beyond <= 0 and drift < 1e-9
    text = (f"KE (block maxima) {_g(e0)} -> {_g(e_end)} J: {decades:.1f} decades, reached "
            f"{reached} (round-off {_g(floor)} J); rises = {n_up}; max(d - (R_drum - R_i + "
            f"xi_max)) = {_g(beyond)} m; COM drift (2nd half) = {_g(drift)} m")
    # each criterion as a ratio (<= 1 passes): decay (10 decades, or the round-off floor),
    # block-maximum rises, the reach beyond R_drum - R_i in units of xi_max, the drift
    decay = min(10.0 / decades if decades > 0 else math.inf, e_end / floor if floor > 0 else
                math.inf)
    ratio = max(decay, fig.largest_rise(maxima, floor), (beyond + xi_max) / xi_max,
                drift / 1e-9)
    return text, ok, {"ratio": ratio, "e0_J": e0, "e_end_J": e_end, "decades": decades,
                      "reached": reached, "rises": n_up, "floor_J": floor, "xi_max_m": xi_max,
                      "beyond_m": beyond, "com_drift_m": drift,
                      "block_maxima_J": maxima.tolist()}


def eval_rejected(field_name: str) -> Callable[..., tuple[str, bool, dict]]:
    """Case 7a/b: the validation error is one line and names ``field_name``."""

    def ev(message: str) -> tuple[str, bool, dict]:
        one_line = "\n" not in message.strip()
        ok = one_line and field_name in message
        short = message if len(message) <= 160 else message[:157] + "..."
        return f"error: {short}", ok, {"message": message}

    return ev


def eval_resolved(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """Case 7c: largest grain speed against the energy bound sqrt(2 (E_el(0) + Σ m g (y_i +
    R_drum − R_i)) / m_min) (drum at rest: no wall work; all stored and potential energy in the
    lightest grain), and the deepest overlap at the end below a tenth of the deepest initial one
    (resolved)."""
    m = s["mass"][0]
    r = s["radius"][0]
    y = scene.contact.youngs
    xi_pairs = []
    n = r.size
    for i in range(n):
        for j in range(i + 1, n):
            xi_pairs.append(float(fig.pair_overlap(s, i, j)[0]))
    wall0 = np.hypot(s["x"][0], s["y"][0]) + r - scene.drum.radius
    e_el = float(fig.hertz_energy(y, np.array(xi_pairs)).sum()
                 + fig.hertz_energy(scene.drum.wall_contact.youngs, wall0).sum())
    pe_max = float(np.sum(m * scene.gravity * (s["y"][0] + scene.drum.radius - r)))
    ke0 = float(fig.kinetic(s, info["inertia_factor"])[0])
    bound = math.sqrt(2.0 * (e_el + pe_max + ke0) / m.min())
    vmax = float(np.max(np.hypot(s["vx"], s["vy"])))
    start = fig.max_overlap_fraction(s, 0, scene.drum.radius)
    end = fig.max_overlap_fraction(s, -1, scene.drum.radius)
    limit = 0.1 * start
    ok = vmax <= bound and end <= limit
    text = (f"v_max = {_g(vmax)} m/s (bound {_g(bound)}); deepest overlap {_g(start)} R -> "
            f"{_g(end)} R (limit {_g(limit)} R)")
    ratio = max(vmax / bound, end / limit if limit > 0 else math.inf)
    return text, ok, {"ratio": ratio, "v_max": vmax, "v_bound": bound, "elastic0_J": e_el,
                      "overlap_start": start, "overlap_end": end, "overlap_limit": limit}


def eval_centrifuge(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """Case 8: fraction of grains co-rotating within 5 % in each of the last 5 frames (the
    smallest counts); Fr = Ω² R / g."""
    fr = derived.froude(scene)
    fracs = [fig.corotating_fraction(s, scene.drum.omega, k, mask=info["grains"])
             for k in range(-5, 0)]
    worst = min(fracs)
    ok = fr > 1 and worst >= 0.9
    text = f"co-rotating within 5 %: {worst * 100:.0f} % of the grains (Fr = {fr:.2f})"
    ratio = 0.9 / worst if (fr > 1 and worst > 0) else math.inf
    return text, ok, {"ratio": ratio, "fractions": fracs, "froude": fr}


def eval_momentum(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """Case 9a: total momentum drift relative to Σ m |v(0)| against n_steps × ε (one rounding
    of the momentum scale per step, accumulated linearly: a worst case)."""
    drift = fig.momentum_drift(s)
    tol = info["steps"] * fig.EPS
    ok = drift <= tol
    text = f"|P - P0| / sum m|v0| = {_g(drift)} (round-off bound n_steps eps = {_g(tol)})"
    return text, ok, {"ratio": drift / tol, "drift": drift, "tol": tol}


def eval_settle_level(scene: Any, s: fig.Series, info: dict[str, Any]
                      ) -> tuple[str, bool, dict]:
    """Case 9b: kinetic energy per grain at the end < 1e-9 J and |Θ| ≤ atan(2 R̄ / L), L the
    chord of the free surface of the settled bed (:func:`drumgen.scene.derived.bed_depth`)."""
    k = fig.kinetic(s, info["inertia_factor"], info["grains"])
    n = int(np.sum(info["grains"]))
    ke_end = float(k[-1] / n)
    th = theta_rad(s["x"][-1], s["y"][-1], s["mass"][-1], scene.drum.omega, scene.drum.radius)
    h = derived.bed_depth(scene)
    rd = scene.drum.radius
    chord = 2.0 * math.sqrt(max(rd**2 - (rd - h) ** 2, 0.0))
    tol = math.atan(2.0 * scene.grains.mean_radius() / chord)
    ok = ke_end < 1e-9 and abs(th) <= tol
    text = (f"Theta = {math.degrees(th):.3g} deg (|Theta| <= {math.degrees(tol):.3g}); KE per "
            f"grain at the end {_g(ke_end)} J (peak {_g(float(k.max() / n))})")
    ratio = max(ke_end / 1e-9, abs(th) / tol)
    return text, ok, {"ratio": ratio, "theta_deg": math.degrees(th),
                      "tol_deg": math.degrees(tol),
                      "ke_per_grain_end_J": ke_end}


def eval_single_file(scene: Any, s: fig.Series, info: dict[str, Any]) -> tuple[str, bool, dict]:
    """Case 10: overlaps of the single file in the last frame against (k m g / K_eff)^{2/3},
    K_eff from the engine's own coefficients (``info['k_eff']``: pair, wall), to 1e-9."""
    ov = fig.single_file_overlaps(s, -1, scene.drum.radius)
    n = ov.size
    m = float(s["mass"][0, 0])
    g = scene.gravity
    k_pair, k_wall = info["k_eff"]
    expect = np.array([(k * m * g / k_pair) ** (2.0 / 3.0) for k in range(1, n)]
                      + [(n * m * g / k_wall) ** (2.0 / 3.0)])
    err = float(np.max(np.abs(ov / expect - 1.0)))
    ok = err <= 1e-9
    text = f"max |xi_k / (k m g / K_eff)^(2/3) - 1| = {_g(err)} over {n} contacts"
    return text, ok, {"ratio": err / 1e-9, "overlaps_m": ov.tolist(),
                      "expected_m": expect.tolist(), "max_rel": err}


# --------------------------------------------------------------------------------------
# The cases
# --------------------------------------------------------------------------------------


def cases(full: bool = False) -> list[Case]:
    """The suite's cases, in table order."""
    out = [
        Case("01", "1 head-on impact to 10 % overlap", "01_head_on.toml", "stable",
             "delta_max vs closed form; KE gain", "|delta_max/closed - 1| and KE gain <= "
             "(pi dt/t_c)^2 + sampling", eval_head_on),
        Case("02", "2 size ratio 10", "02_size_ratio.toml", "stable",
             "v_small_max; guard mass", "v_small_max <= energy bound; guard rate uses m_small",
             eval_size_ratio),
        Case("03", "3 overdamped normal contacts, resting bed", "03_overdamped_bed.toml",
             "stable", "block-maximum rises of KE", "0 rises above round-off", eval_decay,
             settle_frictionless=True),
        Case("04a", "4 tangential limit, dt = 0.9 limit", "04_tangential_limit.toml", "stable",
             "mean slip", "<= 1e-9 of the wall speed", eval_slip(True),
             variant={"dt_factor": 0.9}, keep_steps=True, rotating=True),
        Case("04b", "4 tangential limit, dt = 1.1 limit (guard)", "04_tangential_limit.toml",
             "refused", "dt guard", "refused", None, variant={"dt_factor": 1.1},
             keep_steps=True, rotating=True),
        Case("04c", "4 tangential limit, dt = 1.1 limit, --allow-unstable-dt",
             "04_tangential_limit.toml", "stable", "mean slip",
             ">= 1e-6 of the wall speed (bounded by the Coulomb cap)", eval_slip(False),
             variant={"dt_factor": 1.1, "allow_unstable": True}, keep_steps=True,
             rotating=True),
        Case("05", "5 oblique impacts 0-89 deg with friction", "05_oblique.toml", "stable",
             "max energy gain over angles", "<= (pi dt/t_c)^2", eval_oblique,
             full_scene="05_oblique_full.toml"),
        Case("06", "6 bed at rest, long run", "06_bed_at_rest.toml", "stable",
             "KE decay, rises, wall, COM drift",
             ">= 10 decades or round-off; 0 rises; inside R - R_i + xi_max; drift < 1e-9 m",
             eval_bed_at_rest, keep_steps=True, full_scene="06_bed_at_rest_full.toml",
             settle_frictionless=True),
        Case("07a", "7a grain overlapping the wall", "07a_overlap_wall.toml", "rejected",
             "validation error", "one line naming grains.explicit[0]",
             eval_rejected("grains.explicit[0]")),
        Case("07b", "7b grains overlapping each other", "07b_overlap_pair.toml", "rejected",
             "validation error", "one line naming grains.explicit[1]",
             eval_rejected("grains.explicit[1]")),
        Case("07c", "7c overlaps allowed and resolved", "07c_overlap_allowed.toml", "stable",
             "v_max; final overlap", "v_max <= energy bound; final overlap <= initial / 10",
             eval_resolved),
        Case("08", "8 centrifuging drum (Fr = 3)", "08_centrifuge.toml", "stable",
             "co-rotating fraction", ">= 90 % within 5 %", eval_centrifuge, rotating=True),
        Case("09a", "9a zero gravity, no wall", "09a_free_momentum.toml", "stable",
             "momentum drift", "<= n_steps eps", eval_momentum),
        Case("09b", "9b gravity, drum at rest", "09b_settle_level.toml", "stable",
             "Theta; settled", "|Theta| <= atan(2R/L); KE/grain < 1e-9 J", eval_settle_level),
        Case("10", "10 single file on the drum bottom", "10_single_file.toml", "stable",
             "overlaps vs (k m g/K_eff)^(2/3)", "<= 1e-9 relative", eval_single_file),
    ]
    if full:
        out = [Case(**{**c.__dict__, "scene": c.full_scene}) if c.full_scene else c
               for c in out]
    return out


def hard_cases_dir() -> Path:
    """``validation/hard_cases`` of the source tree (or ``$DRUMGEN_HARD_CASES``)."""
    import os

    env = os.environ.get("DRUMGEN_HARD_CASES")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "validation" / "hard_cases"
