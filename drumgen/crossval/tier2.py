"""Tier 2 of ``drumgen compare``: analytic few-body cases in every engine (Chung & Ooi-style
tests, Granular Matter 13, 2011, adapted to this law), as explicit-grain scenes run through the
engines' own ``run``:

``head-on``      two equal grains, no damping, no friction: δ_max and the contact time t_c
                 against the closed forms δ_max = (5 m_eff v² / (4 Y))^{2/5},
                 t_c = 2.9432664 δ_max / v (:mod:`drumgen.scene.derived`);
``restitution``  head-on pairs at 5 speeds over two decades (v_typ × 10^{-1.5 ... 0.5}) with a
                 normal dashpot chosen so that 0.2 < e < 0.9: e(v) against the high-accuracy
                 ODE solution of the same law (:mod:`drumgen.crossval.ode`);
``oblique``      one grain per angle 0-89° from the normal hitting the smooth wall at rest, with
                 friction and the same dashpot: the outgoing normal and tangential velocities
                 and the spin against the ODE solution (the viscous/Coulomb solution of this
                 no-history law), and no energy gain at any angle (the energy-injection bug of
                 LAMMPS's classic hooke/history wall, fixed in LAMMPS PR #5007, gave +34 %);
``drag``         one grain resting on the bottom of the turning drum with gravity (the
                 scene's own wall contact): spun up and dragged by the wall (Coulomb branch
                 first, then rolling); its path and spin against the ODE solution.

Each engine runs its own law: the reference the scene's (``paper``), LAMMPS and LIGGGHTS
theirs (the ODE and the tolerance runs use that law). Tolerances are discretisation errors,
estimated for each engine's law by the reference (the same velocity-Verlet steps as the
engines) at dt and dt/2: tol = 4 max|q(dt) − q(dt/2)| + a floor (1e-8 of the quantity's scale:
the ODE's own accuracy). For a method of order p ≥ 1 the error at dt is
|q(dt) − q(dt/2)| / (1 − 2^{−p}) ≤ 2 |q(dt) − q(dt/2)|, so a correct engine stays within half
the tolerance; a wrong coefficient or term shows as an error much larger than the step's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.crossval import ode
from drumgen.crossval.checks import Check, bound_check, failed_check
from drumgen.crossval.runs import baseline_scene, engine_scene, frames, run, with_updates
from drumgen.model.packing import Packing, make_packing
from drumgen.scene import Scene, derived, scene_from_dict
from drumgen.scene.derived import hertz_contact_time

#: Restitution at the middle speed that sets the tier's normal dashpot (0.2 < e < 0.9).
TARGET_E = 0.6
#: Speeds of the restitution case: v_typ × 10^k.
SPEED_DECADES = (-1.5, -1.0, -0.5, 0.0, 0.5)
#: Angles of the oblique impacts (degrees from the wall normal).
ANGLES_DEG = (0.0, 10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0)
#: Floor of every tier-2 tolerance, relative to the quantity's scale (the ODE's accuracy).
FLOOR = 1e-8
#: The tolerance factor on |q(dt) − q(dt/2)| (module docstring).
RICHARDSON_FACTOR = 4.0
#: Largest ODE step as a fraction of the contact time (the adaptive solver takes smaller ones).
ODE_STEPS = 20
#: Relative tolerance of the drag case's ODE (a lasting contact; the compared errors are
#: >= 1e-7 of their scale).
DRAG_RTOL = 1e-10
#: Duration of the drag case (s) and its frames.
DRAG_DURATION = 0.02
DRAG_FRAMES = 100

TOL_SOURCE = ("discretisation error of velocity Verlet for this law: 4 max|q(dt) - q(dt/2)| "
              "of the reference (order p >= 1 gives an error <= 2 |q(dt) - q(dt/2)|), "
              "plus 1e-8 of the scale (ODE accuracy)")

#: Engine -> the law it runs in tier 2.
ENGINE_LAW = {"reference": "paper", "lammps": "lammps", "liggghts": "liggghts"}


# --------------------------------------------------------------------------------------
# Parameters and scenes
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Params:
    """The tier's parameter set, from the scene: ``youngs`` (N/m^1.5), ``gamma_e`` (1/s, the
    dashpot giving e = :data:`TARGET_E` at the middle speed), ``ratio_s`` = γ_S/γ_N of the
    scene, ``mu``, ``radius`` (m), ``v_typ`` (m/s), ``speeds`` (m/s), ``xi_ref`` (m: LIGGGHTS's
    damping reference overlap for these scenes, δ_max at the middle speed)."""

    youngs: float
    gamma_e: float
    ratio_s: float
    mu: float
    radius: float
    v_typ: float
    speeds: tuple[float, ...]
    xi_ref: float
    m_eff: float


def _e_paper(youngs: float, gamma: float, m_eff: float, v: float) -> float:
    """Restitution of the paper's law (Hertz + linear dashpot), head-on, from the ODE in ξ."""
    from scipy.integrate import solve_ivp

    def f(_t: float, s: list[float]) -> list[float]:
        xi, u = s
        return [u, -(youngs * max(xi, 0.0) ** 1.5 + gamma * m_eff * u) / m_eff]

    def leave(_t: float, s: list[float]) -> float:
        return s[0]

    leave.terminal = True  # type: ignore[attr-defined]
    leave.direction = -1  # type: ignore[attr-defined]

    tc = hertz_contact_time(m_eff, youngs, v)
    sol = solve_ivp(f, (0.0, 20 * tc), [0.0, v], events=leave, rtol=1e-10, atol=1e-22,
                    max_step=tc / 50)
    return float(-sol.y_events[0][0][1] / v) if sol.t_events[0].size else 0.0


def params(scene: Scene) -> Params:
    """The tier's parameter set (:class:`Params`) for ``scene``."""
    from scipy.optimize import brentq


    c = scene.contact
    r = scene.grains.mean_radius()
    m_eff = 0.5 * derived.mass(scene, r)
    v_typ = max(derived.typical_impact_speed(scene), 1e-3)
    speeds = tuple(v_typ * 10.0**k for k in SPEED_DECADES)
    v_mid = v_typ * 10.0 ** SPEED_DECADES[len(SPEED_DECADES) // 2]
    # e decreases with gamma: bracket from nearly elastic to strongly damped
    g_scale = 1.0 / derived.hertz_contact_time(m_eff, c.youngs, v_mid)
    gamma = brentq(lambda g: _e_paper(c.youngs, g, m_eff, v_mid) - TARGET_E,
                   1e-3 * g_scale, 10.0 * g_scale, xtol=1e-6 * g_scale)
    ratio = c.gamma_s / c.gamma_n if c.gamma_n > 0 else 2.0
    return Params(youngs=c.youngs, gamma_e=float(gamma), ratio_s=ratio, mu=c.mu, radius=r,
                  v_typ=v_typ, speeds=speeds, xi_ref=derived.hertz_delta_max(m_eff, c.youngs,
                                                                             v_mid),
                  m_eff=m_eff)


def _base(scene: Scene, p: Params, name: str, *, gamma_n: float, mu: float, wall: str,
          gravity: float, omega: float, explicit: list[dict[str, float]], steps: int,
          dump_every: int, wall_contact: dict[str, float] | None = None) -> Scene:
    data = scene.model_dump(mode="json")
    data["name"] = f"{scene.name}-t2-{name}"
    data["gravity"] = gravity
    d = data["drum"]
    d["wall"] = wall
    d["omega"] = omega
    if wall == "smooth":
        d["wall_contact"] = wall_contact or {"youngs": p.youngs, "gamma_n": gamma_n,
                                             "gamma_s": p.ratio_s * gamma_n, "mu": mu}
    else:
        d["wall_contact"] = None
        d.pop("wall_sphere_radius", None)
    g = data["grains"]
    for key in ("count", "radius_sd"):
        g.pop(key, None)
    g["explicit"] = explicit
    g["allow_initial_overlap"] = True
    ct = data["contact"]
    ct.update(gamma_n=gamma_n, gamma_s=p.ratio_s * gamma_n, mu=mu, radius_levels=0)
    data["settle"] = None
    data["run"].pop("duration", None)
    data["run"]["steps"] = steps
    data["outputs"] = {"dump_every": dump_every, "observables": [],
                       "columns": ["vx", "vy", "omegaz"]}
    data["engines"]["liggghts"]["damping_ref_overlap"] = p.xi_ref
    data["engines"]["liggghts"]["wall_style"] = "primitive"
    return scene_from_dict(data)


def _pair(x: float, y: float, r: float, v: float) -> list[dict[str, float]]:
    """Two grains touching at (x, y), closing at speed v along x."""
    return [{"x": x - r, "y": y, "vx": 0.5 * v, "radius": r},
            {"x": x + r, "y": y, "vx": -0.5 * v, "radius": r}]


def headon_scene(scene: Scene, p: Params) -> Scene:
    """One undamped, frictionless pair at v_typ; dumped every step for 1.3 t_c."""
    dt = scene.run.dt
    tc = hertz_contact_time(p.m_eff, p.youngs, p.v_typ)
    steps = math.ceil(1.3 * tc / dt)
    return _base(scene, p, "headon", gamma_n=0.0, mu=0.0, wall="none", gravity=0.0, omega=0.0,
                 explicit=_pair(0.0, 0.0, p.radius, p.v_typ), steps=steps, dump_every=1)


def restitution_scene(scene: Scene, p: Params) -> Scene:
    """Head-on pairs at :attr:`Params.speeds`, 6 R̄ apart, dashpot γ_e."""
    dt = scene.run.dt
    tc = hertz_contact_time(p.m_eff, p.youngs, min(p.speeds))
    steps = math.ceil(3.0 * tc / dt)
    grains: list[dict[str, float]] = []
    for k, v in enumerate(p.speeds):
        grains += _pair(0.0, (k - (len(p.speeds) - 1) / 2.0) * 6.0 * p.radius, p.radius, v)
    return _base(scene, p, "restitution", gamma_n=p.gamma_e, mu=0.0, wall="none", gravity=0.0,
                 omega=0.0, explicit=grains, steps=steps, dump_every=steps)


def oblique_geometry() -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(angle, outward normal u, tangent t) of each oblique impact: grains spread 36° apart
    around the wall."""
    out = []
    for k, a in enumerate(ANGLES_DEG):
        phi = 2.0 * math.pi * k / len(ANGLES_DEG)
        u = np.array([math.cos(phi), math.sin(phi)])
        out.append((a, u, np.array([-u[1], u[0]])))
    return out


def oblique_scene(scene: Scene, p: Params) -> Scene:
    """One grain per angle touching the wall (drum at rest, no gravity) and moving into it at
    v_typ, dashpot γ_e, the scene's μ (grains and wall)."""
    dt = scene.run.dt
    rd = scene.drum.radius
    v = p.v_typ
    vn_min = v * math.cos(math.radians(max(ANGLES_DEG)))
    tc = hertz_contact_time(p.m_eff * 2.0, p.youngs, vn_min)  # m_eff = m at the wall
    steps = math.ceil(2.0 * tc / dt)
    grains = []
    for a, u, t in oblique_geometry():
        pos = (rd - p.radius) * u
        vel = v * (math.cos(math.radians(a)) * u + math.sin(math.radians(a)) * t)
        grains.append({"x": float(pos[0]), "y": float(pos[1]), "vx": float(vel[0]),
                       "vy": float(vel[1]), "radius": p.radius})
    wc = scene.drum.wall_contact
    mu_w = wc.mu if wc is not None else p.mu
    y_w = wc.youngs if wc is not None else p.youngs
    return _base(scene, p, "oblique", gamma_n=p.gamma_e, mu=p.mu, wall="smooth", gravity=0.0,
                 omega=0.0, explicit=grains, steps=steps, dump_every=steps,
                 wall_contact={"youngs": y_w, "gamma_n": p.gamma_e,
                               "gamma_s": p.ratio_s * p.gamma_e, "mu": mu_w})


def drag_scene(scene: Scene, p: Params) -> Scene:
    """One grain at rest on the bottom of the drum turning at the scene's Ω, gravity on, the
    scene's own wall contact; overlap at the elastic equilibrium m g = Y_w ξ^{3/2}."""
    wc = scene.drum.wall_contact
    assert wc is not None
    m = derived.mass(scene, p.radius)
    g = scene.gravity if scene.gravity > 0 else 9.81
    xi = (m * g / wc.youngs) ** (2.0 / 3.0)
    y = -(scene.drum.radius - p.radius + xi)
    dt = scene.run.dt
    steps = math.ceil(DRAG_DURATION / dt / DRAG_FRAMES) * DRAG_FRAMES
    return _base(scene, p, "drag", gamma_n=scene.contact.gamma_n, mu=p.mu, wall="smooth",
                 gravity=g, omega=scene.drum.omega if scene.drum.omega else 1.0,
                 explicit=[{"x": 0.0, "y": y, "radius": p.radius}], steps=steps,
                 dump_every=steps // DRAG_FRAMES,
                 wall_contact=wc.model_dump(mode="json"))


CASES: dict[str, Callable[[Scene, Params], Scene]] = {
    "head-on": headon_scene, "restitution": restitution_scene, "oblique": oblique_scene,
    "drag": drag_scene,
}


def half_step(scene: Scene) -> Scene:
    """The same case at dt/2 (twice the steps; the same dump times)."""
    o = scene.outputs
    every = o.dump_every if o.dump_every == 1 else 2 * o.dump_every
    return with_updates(scene, run={"dt": scene.run.dt / 2.0, "steps": 2 * scene.run.n_steps,
                                    "duration": None},
                        outputs={"dump_every": every})


# --------------------------------------------------------------------------------------
# Measurements (from dumps, or from the ODE solution)
# --------------------------------------------------------------------------------------


def _ke(scene: Scene, m: np.ndarray, r: np.ndarray, vx: np.ndarray, vy: np.ndarray,
        w: np.ndarray) -> np.ndarray:
    k = derived.inertia_factor(scene)
    return 0.5 * m * (vx * vx + vy * vy) + 0.5 * k * m * r * r * w * w


def measure(case: str, scene: Scene, packing: Packing, fr: Any) -> dict[str, np.ndarray]:
    """The case's quantities from a run's frames (:class:`drumgen.crossval.runs.Frames`)."""
    order = np.argsort(packing.id)
    pk = {k: np.asarray(getattr(packing, k))[order] for k in ("radius", "mass", "vx", "vy",
                                                              "omegaz")}
    dt = scene.run.dt
    x, y = fr["x"], fr["y"]
    vx, vy = fr["vx"], fr["vy"]
    w = fr.columns.get("omegaz", np.zeros_like(vx))
    if case == "head-on":
        r = pk["radius"]
        xi = (r[0] + r[1]) - np.hypot(x[:, 0] - x[:, 1], y[:, 0] - y[:, 1])
        t = fr.step * dt
        return {"delta_max": np.array([_peak(t, xi)[1]]), "t_c": np.array([_end(t, xi)])}
    if case == "restitution":
        n = x.shape[1] // 2
        v0 = pk["vx"][0::2] - pk["vx"][1::2]
        v1 = vx[-1, 1::2] - vx[-1, 0::2]
        return {"e": v1[:n] / v0[:n]}
    if case == "oblique":
        geo = oblique_geometry()
        out = {"vn": [], "vt": [], "spin": [], "energy_ratio": []}
        v = float(np.hypot(pk["vx"][0], pk["vy"][0]))
        ke0 = _ke(scene, pk["mass"], pk["radius"], pk["vx"], pk["vy"], pk["omegaz"])
        ke1 = _ke(scene, pk["mass"], pk["radius"], vx[-1], vy[-1], w[-1])
        for k, (_a, u, tt) in enumerate(geo):
            vel = np.array([vx[-1, k], vy[-1, k]])
            out["vn"].append(-(vel @ u) / v)
            out["vt"].append((vel @ tt) / v)
            out["spin"].append(w[-1, k] * pk["radius"][k] / v)
            out["energy_ratio"].append(ke1[k] / ke0[k])
        return {k: np.array(v_) for k, v_ in out.items()}
    if case == "drag":
        r = pk["radius"][0]
        vw = abs(scene.drum.omega) * scene.drum.radius
        return {"x": x[:, 0] / r, "y": y[:, 0] / r, "spin": w[:, 0] * r / vw,
                "t": fr.step * dt}
    raise ValueError(case)


def _peak(t: np.ndarray, q: np.ndarray) -> tuple[float, float]:
    """Time and value of the maximum of samples q(t), refined by the parabola through the
    largest sample and its neighbours."""
    k = int(np.argmax(q))
    if 0 < k < q.size - 1:
        a, b, c = q[k - 1], q[k], q[k + 1]
        den = a - 2.0 * b + c
        if den < 0:
            s = 0.5 * (a - c) / den
            h = t[k + 1] - t[k]
            return float(t[k] + s * h), float(b - 0.25 * (a - c) * s)
    return float(t[k]), float(q[k])


def _end(t: np.ndarray, q: np.ndarray) -> float:
    """The time where q (positive during the contact) returns to 0, linearly interpolated."""
    pos = np.flatnonzero(q > 0)
    if pos.size == 0:
        return math.nan
    k = int(pos[-1])
    if k + 1 >= q.size:
        return math.nan
    return float(t[k] + (t[k + 1] - t[k]) * q[k] / (q[k] - q[k + 1]))


def measure_ode(case: str, scene: Scene, packing: Packing) -> dict[str, np.ndarray]:
    """The case's quantities from the high-accuracy ODE solution (:mod:`drumgen.crossval.ode`),
    each group of grains solved on its own."""
    r = packing.radius
    if case == "head-on":
        m_eff = 0.5 * packing.mass[0]
        v = float(packing.vx[0] - packing.vx[1])
        return {"delta_max": np.array([derived.hertz_delta_max(m_eff, scene.contact.youngs, v)]),
                "t_c": np.array([derived.hertz_contact_time(m_eff, scene.contact.youngs, v)])}
    if case == "restitution":
        es = []
        for k in range(packing.n // 2):
            sub = ode.sub_packing(packing, np.array([2 * k, 2 * k + 1]))
            v0 = sub.vx[0] - sub.vx[1]
            tc = derived.hertz_contact_time(0.5 * sub.mass[0], scene.contact.youngs, v0)
            rr = sub.radius
            sol = ode.solve(scene, sub, 50 * tc, max_step=tc / ODE_STEPS,
                            stop=lambda x, _v, rr=rr: ode.pair_overlap(x, rr))
            es.append((sol.v[-1, 1, 0] - sol.v[-1, 0, 0]) / v0)
        return {"e": np.array(es)}
    if case == "oblique":
        geo = oblique_geometry()
        out = {"vn": [], "vt": [], "spin": [], "energy_ratio": []}
        for k, (_a, u, tt) in enumerate(geo):
            sub = ode.sub_packing(packing, np.array([k]))
            v = float(np.hypot(sub.vx[0], sub.vy[0]))
            vn = max(float(u @ np.array([sub.vx[0], sub.vy[0]])), 1e-3 * v)
            tc = derived.hertz_contact_time(sub.mass[0], scene.contact.youngs, vn)
            rr = sub.radius
            rd = scene.drum.radius
            sol = ode.solve(scene, sub, 50 * tc, max_step=tc / ODE_STEPS,
                            stop=lambda x, _v, rr=rr, rd=rd: ode.wall_overlap(x, rr, rd))
            vel = sol.v[-1, 0]
            w1 = sol.omega[-1, 0]
            out["vn"].append(-(vel @ u) / v)
            out["vt"].append((vel @ tt) / v)
            out["spin"].append(w1 * r[k] / v)
            ke0 = _ke(scene, sub.mass, sub.radius, sub.vx, sub.vy, sub.omegaz)[0]
            ke1 = _ke(scene, sub.mass, sub.radius, vel[:1], vel[1:], np.array([w1]))[0]
            out["energy_ratio"].append(ke1 / ke0)
        return {k: np.array(v_) for k, v_ in out.items()}
    if case == "drag":
        dt = scene.run.dt
        every = scene.outputs.dump_every
        t = np.arange(0, scene.run.n_steps + 1, every) * dt
        tc = derived.hertz_contact_time(packing.mass[0], scene.drum.wall_contact.youngs,
                                        abs(scene.drum.omega) * scene.drum.radius)
        # a lasting contact: rtol 1e-10 is 1e-3 of the tightest tolerance compared here
        sol = ode.solve(scene, packing, float(t[-1]), t_eval=t, max_step=tc / ODE_STEPS,
                        rtol=DRAG_RTOL)
        rr = r[0]
        vw = abs(scene.drum.omega) * scene.drum.radius
        return {"x": sol.x[:, 0, 0] / rr, "y": sol.x[:, 0, 1] / rr,
                "spin": sol.omega[:, 0] * rr / vw, "t": sol.t}
    raise ValueError(case)


# --------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------


#: (case, quantity, metric, relative?) -> one check each; quantities compared against the
#: closed form or the ODE. ``relative``: errors relative to the true value.
QUANTITIES = (
    ("head-on", "delta_max", "|delta_max / closed form - 1|", True),
    ("head-on", "t_c", "|t_c / closed form - 1|", True),
    ("restitution", "e", "max over speeds |e - e_ODE|", False),
    ("oblique", ("vn", "vt", "spin"), "max over angles of |v_n|, |v_t|, |omega R| - ODE, "
     "in units of the impact speed", False),
    ("drag", ("x", "y"), "max over frames |x - x_ODE| / R", False),
    ("drag", ("spin",), "max over frames |omega - omega_ODE| R / (Omega R_drum)", False),
)


def _err(a: dict[str, np.ndarray], b: dict[str, np.ndarray], keys: tuple[str, ...],
         relative: bool) -> float:
    errs = []
    for k in keys:
        d = np.abs(np.asarray(a[k], float) - np.asarray(b[k], float))
        if relative:
            d = d / np.abs(np.asarray(b[k], float))
        errs.append(float(np.max(d)) if d.size else math.nan)
    return max(errs) if errs else math.nan


def case_checks(case: str, engine: str, got: dict[str, np.ndarray],
                truth: dict[str, np.ndarray], ref1: dict[str, np.ndarray],
                ref2: dict[str, np.ndarray]) -> list[Check]:
    """The checks of one case for one engine: quantity errors against ``truth`` with the
    Richardson tolerance from the reference at dt (``ref1``) and dt/2 (``ref2``)."""
    out = []
    for c, keys, metric, rel in QUANTITIES:
        if c != case:
            continue
        keys = (keys,) if isinstance(keys, str) else keys
        value = _err(got, truth, keys, rel)
        if rel:
            richardson = _err(ref1, ref2, keys, False) / max(
                float(np.min(np.abs(np.concatenate([np.ravel(truth[k]) for k in keys])))), 1e-300)
        else:
            richardson = _err(ref1, ref2, keys, False)
        scale = 1.0
        tol = RICHARDSON_FACTOR * richardson + FLOOR * scale
        name = f"{case}: {'/'.join(keys)}"
        out.append(bound_check(2, name, (engine,), metric, value, tol, TOL_SOURCE,
                               got={k: got[k] for k in keys}, truth={k: truth[k] for k in keys},
                               ref_dt={k: ref1[k] for k in keys},
                               ref_half_dt={k: ref2[k] for k in keys}))
    if case == "oblique":
        gain = float(np.max(got["energy_ratio"] - 1.0))
        richardson = float(np.max(np.abs(ref1["energy_ratio"] - ref2["energy_ratio"])))
        out.append(bound_check(
            2, "oblique: no energy gain", (engine,),
            "max over angles (KE_out / KE_in - 1)", gain,
            RICHARDSON_FACTOR * richardson + FLOOR,
            "no energy gain beyond the discretisation error (" + TOL_SOURCE + ")",
            energy_ratio=got["energy_ratio"], ode=truth["energy_ratio"],
            angles_deg=list(ANGLES_DEG)))
    if case == "restitution":
        e = np.asarray(truth["e"])
        lo, hi = float(e.min()), float(e.max())
        out.append(bound_check(
            2, "restitution: parameter set", (engine,),
            "distance of e_ODE outside (0.2, 0.9)", max(0.0, 0.2 - lo, hi - 0.9), 0.0,
            "tier 2's parameter set must give 0.2 < e < 0.9", e_min=lo, e_max=hi))
    return out


@dataclass
class Tier2Data:
    """For the report: per engine, the restitution curve and the oblique outcomes."""

    speeds: tuple[float, ...] = ()
    e_engine: dict[str, list[float]] | None = None
    e_ode: dict[str, list[float]] | None = None
    oblique: dict[str, dict[str, list[float]]] | None = None


def run_tier2(scene: Scene, engines: list[str], work: Path,
              log: Callable[[str], None] = lambda _s: None) -> tuple[list[Check], Tier2Data]:
    """Every case in every engine of ``engines`` (module docstring)."""
    p = params(scene)
    data = Tier2Data(speeds=p.speeds, e_engine={}, e_ode={}, oblique={})
    checks: list[Check] = []
    wall_cases = scene.drum.wall == "smooth" and scene.drum.wall_contact is not None
    if not wall_cases:
        log("tier 2: oblique and drag need the smooth wall; left out for this scene")
    for engine in engines:
        law = ENGINE_LAW[engine]
        for case, make in CASES.items():
            if case in ("oblique", "drag") and not wall_cases:
                continue
            base = make(scene, p)
            lawed = baseline_scene(base, engine)
            pk = make_packing(lawed)
            tag = f"{engine}-{case}"
            try:
                truth = measure_ode(case, lawed, pk)
                r1_dir = work / f"ref-{law}-{case}-dt"
                r2_dir = work / f"ref-{law}-{case}-halfdt"
                half = half_step(lawed)
                if not (r1_dir / "manifest.json").exists():
                    run("reference", lawed, r1_dir, pk)
                if not (r2_dir / "manifest.json").exists():
                    run("reference", half, r2_dir, pk)
                ref1 = measure(case, lawed, pk, frames(r1_dir))
                ref2 = measure(case, half, pk, frames(r2_dir))
                if engine == "reference":
                    got = ref1
                else:
                    eng_scene = engine_scene(base, engine)
                    run(engine, eng_scene, work / tag, pk)
                    got = measure(case, eng_scene, pk, frames(work / tag))
            except DrumgenError as exc:
                checks.append(failed_check(2, f"{case}", (engine,), "run", str(exc)))
                log(f"tier 2 {tag}: failed ({exc})")
                continue
            new = case_checks(case, engine, got, truth, ref1, ref2)
            checks += new
            log(f"tier 2 {tag}: " + ", ".join(f"{c.name} {c.status}" for c in new))
            if case == "restitution":
                data.e_engine[engine] = [float(v) for v in got["e"]]
                data.e_ode[engine] = [float(v) for v in truth["e"]]
            if case == "oblique":
                data.oblique[engine] = {k: [float(v) for v in got[k]] for k in got}
                data.oblique[engine + " (ODE)"] = {k: [float(v) for v in truth[k]]
                                                   for k in truth}
    return checks, data
