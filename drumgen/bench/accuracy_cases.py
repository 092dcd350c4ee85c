"""Two-body cases of the work-precision study: head-on impacts of two equal spheres.

Parameter set (declared, the test set of ``tests/reference_impl/test_collisions.py``): R = 1 mm,
ρ = 2500 kg/m³, sphere mass m = 4/3 π R³ ρ, m_eff = m/2, the paper's law with Y = 1e4 N/m^{3/2}
(the literal SI reading), impact speed v = 0.1 m/s (relative). Without damping
(``impact``): δ_max = (5 m_eff v²/(4Y))^{2/5} = 3.36e-5 m and t_c = c δ_max / v = 0.989 ms with
c = 2√π Γ(7/5)/Γ(9/10) (:data:`drumgen.scene.derived.HERTZ_TC_CONSTANT`). With damping
(``restitution``): γ_N = 1.5e3 1/s and the normal force floored at zero, which gives
e = 0.494 at 0.1 m/s (0.2 < e < 0.9), against ``solve_ivp`` (DOP853, rtol 1e-12) of
m_eff ξ'' = −max(Y ξ^{3/2} + γ_N m_eff ξ', 0).

The contact onset ξ^{3/2} makes the error of a single run depend on where inside a step the
contact starts; every run therefore holds ``phases`` independent pairs (far apart in y) whose
contacts start at fractions k/phases of a step after ``free_steps`` steps of free flight, and the
errors are RMS over the pairs (min and max are kept too).

Rates for dt_crit (:func:`drumgen.model.effects.stability_interval` over the case's own rates): the
contact's largest angular frequency ω = √(k(δ_max)/m_eff) with the tangent stiffness
k = 3/2 Y δ_max^{1/2}, and the damping rate λ = γ_N.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drumgen import dumps
from drumgen.engines import lammps
from drumgen.model.effects import stability_interval
from drumgen.model.packing import make_packing
from drumgen.scene import derived, scene_from_dict
from reference_impl.integrators import hermite_coefficients, make_integrator
from reference_impl.laws import PaperParams
from reference_impl.simulation import Simulation
from reference_impl.system import Particles, System

#: Methods of the study: the reference's integrators and LAMMPS's velocity Verlet.
METHODS = ("verlet", "gear4", "gear5", "gear6", "lammps-verlet")
REFERENCE_METHODS = METHODS[:4]


def integrator_of(method: str) -> str:
    """The :data:`drumgen.model.effects.INTEGRATORS` key whose stability interval ``method`` has."""
    return "verlet" if method == "lammps-verlet" else method


@dataclass(frozen=True)
class ImpactCase:
    """A head-on impact of two equal spheres (SI), ``phases`` pairs per run."""

    name: str
    radius: float = 1e-3
    density: float = 2500.0
    youngs: float = 1e4
    gamma_n: float = 0.0
    floor: str = "none"
    speed: float = 0.1
    phases: int = 6
    free_steps: int = 3

    @property
    def mass(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius**3 * self.density

    @property
    def m_eff(self) -> float:
        return 0.5 * self.mass

    @property
    def delta_max(self) -> float:
        """Undamped Hertz δ_max (m)."""
        return derived.hertz_delta_max(self.m_eff, self.youngs, self.speed)

    @property
    def t_hertz(self) -> float:
        """Undamped Hertz contact time t_c (s)."""
        return derived.hertz_contact_time(self.m_eff, self.youngs, self.speed)

    @property
    def omega(self) -> float:
        """Largest angular frequency of the contact, √(3/2 Y δ_max^{1/2} / m_eff) (rad/s)."""
        return math.sqrt(1.5 * self.youngs * math.sqrt(self.delta_max) / self.m_eff)

    def dt_crit(self, method: str) -> float:
        """min(c_spring/ω, c_damping/γ_N) of ``method`` (s)."""
        m = integrator_of(method)
        dt = stability_interval(m, "spring") / self.omega
        if self.gamma_n > 0:
            dt = min(dt, stability_interval(m, "damping") / self.gamma_n)
        return dt

    def binding(self, method: str) -> str:
        m = integrator_of(method)
        if self.gamma_n > 0 and (stability_interval(m, "damping") / self.gamma_n
                                 < stability_interval(m, "spring") / self.omega):
            return "normal_damping"
        return "normal_elastic"

    @property
    def t_end(self) -> float:
        """End of every run (s): the latest contact start (free_steps + 1 steps of the coarsest
        step of the study, Verlet's dt_crit) + 3.5 t_c, so that t_end ≥ 2 t_c after the
        contact."""
        return (self.free_steps + 1) * self.dt_crit("verlet") + 3.5 * self.t_hertz

    def gaps(self, dt: float) -> np.ndarray:
        """Surface gaps (m) of the pairs: contact starts at (free_steps + k/phases) dt."""
        k = np.arange(self.phases)
        return self.speed * (self.free_steps + k / self.phases) * dt

    def initial(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x (2K, 2), v (2K, 2), contact start times (K,)) for K pairs; pair k is particles
        2k (left, moving +x) and 2k+1 (right, moving −x) at height y_k = 4R (k − (K−1)/2)."""
        g = self.gaps(dt)
        r = self.radius
        y = 4.0 * r * (np.arange(self.phases) - 0.5 * (self.phases - 1))
        x = np.zeros((2 * self.phases, 2))
        v = np.zeros((2 * self.phases, 2))
        x[0::2, 0] = -(r + 0.5 * g)
        x[1::2, 0] = r + 0.5 * g
        x[0::2, 1] = y
        x[1::2, 1] = y
        v[0::2, 0] = 0.5 * self.speed
        v[1::2, 0] = -0.5 * self.speed
        return x, v, g / self.speed

    def box_half(self) -> float:
        """Half width (m) of a square that holds every pair for the whole run."""
        return 4.0 * self.radius * (0.5 * self.phases + 2) + self.speed * self.t_end


IMPACT = ImpactCase("impact")
RESTITUTION = ImpactCase("restitution", gamma_n=1.5e3, floor="zero")


# --------------------------------------------------------------------------------------
# Reference solutions
# --------------------------------------------------------------------------------------


def restitution_ode(case: ImpactCase) -> tuple[float, float]:
    """(e, contact duration (s)) from solve_ivp (DOP853, rtol 1e-12, atol 1e-22) of
    m_eff ξ'' = −F, F = max(Y ξ^{3/2} + γ_N m_eff ξ', 0) (floor "zero") or unfloored, ξ(0) = 0,
    ξ'(0) = v; the contact ends when F reaches 0 (floor) or ξ returns to 0."""
    from scipy.integrate import solve_ivp

    y_mod, gam, m = case.youngs, case.gamma_n, case.m_eff
    floor = case.floor == "zero"

    def force(xi: float, v: float) -> float:
        f = y_mod * max(xi, 0.0) ** 1.5 + gam * m * v
        return max(f, 0.0) if floor else f

    def rhs(_t: float, s: np.ndarray) -> list[float]:
        return [s[1], -force(s[0], s[1]) / m]

    def end(_t: float, s: np.ndarray) -> float:
        return (y_mod * max(s[0], 0.0) ** 1.5 + gam * m * s[1]) if floor else s[0]

    end.terminal = True  # type: ignore[attr-defined]
    end.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 20.0 * case.t_hertz), [0.0, case.speed], events=end,
                    rtol=1e-12, atol=1e-22, method="DOP853")
    if sol.t_events[0].size == 0:
        raise RuntimeError(f"{case.name}: the ODE contact did not end within 20 t_c")
    return float(-sol.y_events[0][0][1] / case.speed), float(sol.t_events[0][0])


def t_contact(case: ImpactCase) -> float:
    """The contact duration the dt axis is scaled by: undamped Hertz t_c, or the ODE's duration
    with damping."""
    return case.t_hertz if case.gamma_n == 0 else restitution_ode(case)[1]


# --------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ImpactTask:
    """One run: ``method`` on ``case`` with ``n_steps`` steps of dt = t_end / n_steps;
    ``dense``: record the separations and their rates at every step (for the extrema)."""

    case: ImpactCase
    method: str
    n_steps: int
    dense: bool

    @property
    def dt(self) -> float:
        return self.case.t_end / self.n_steps

    @property
    def particles(self) -> int:
        return 2 * self.case.phases


def run_reference(task: ImpactTask) -> dict[str, Any]:
    """Run ``task`` with the reference DEM; returns separations ``s`` (steps+1, K) or (1, K) and
    their rates ``vs`` (m, m/s), ``wall_s`` of the time loop (recording included)."""
    case, dt = task.case, task.dt
    x, v, _ = case.initial(dt)
    n = 2 * case.phases
    parts = Particles(x=x, radius=np.full(n, case.radius), mass=np.full(n, case.mass), v=v,
                      inertia_factor=0.4)
    law = PaperParams(Y=case.youngs, gamma_n=case.gamma_n, gamma_s=0.0, mu=0.0,
                      floor=case.floor)
    system = System(parts, contact=law, skin=0.2 * case.radius)
    method = "verlet" if task.method == "verlet" else f"gear-{task.method[-1]}"
    sim = Simulation(system, make_integrator(method, dt))
    left, right = np.arange(0, n, 2), np.arange(1, n, 2)
    rows = task.n_steps + 1 if task.dense else 1
    s = np.empty((rows, case.phases))
    vs = np.empty((rows, case.phases))

    def record(sm: Any) -> None:
        k = sm.state.step if task.dense else 0
        s[k] = sm.state.X[0, right] - sm.state.X[0, left]
        vs[k] = sm.state.V[0, right] - sm.state.V[0, left]

    if task.dense:
        record(sim)
    t0 = time.perf_counter()
    sim.run(task.n_steps, every=1 if task.dense else 0, callback=record if task.dense else None)
    wall = time.perf_counter() - t0
    if not task.dense:
        record(sim)
    return {"s": s, "vs": vs, "wall_s": wall, "steps": task.n_steps}


def lammps_scene(task: ImpactTask) -> Any:
    """The explicit-grain scene of ``task`` for the LAMMPS engine (the paper's law: one K for
    two equal grains is exact; no wall, no gravity, no friction)."""
    case, dt = task.case, task.dt
    x, v, _ = case.initial(dt)
    grains = [{"x": float(x[i, 0]), "y": float(x[i, 1]), "vx": float(v[i, 0]),
               "vy": float(v[i, 1]), "radius": case.radius} for i in range(x.shape[0])]
    data = {
        "name": f"accuracy-{case.name}", "seed": 0, "gravity": 0.0,
        "drum": {"radius": case.box_half(), "wall": "none"},
        "grains": {"model": "spheres", "density": case.density, "shape_2d": "sphere",
                   "explicit": grains},
        "contact": {"law": "paper", "youngs": case.youngs, "gamma_n": case.gamma_n,
                    "normal_force_floor": case.floor},
        "run": {"dt": dt, "steps": task.n_steps, "checkpoint_every": task.n_steps + 1},
        "outputs": {"dump_every": 1 if task.dense else task.n_steps, "columns": ["vx", "vy"],
                    "thermo_every": task.n_steps},
        "engines": {"lammps": {"balance": False}},
    }
    return scene_from_dict(data, label=f"<accuracy {case.name}>")


def run_lammps(task: ImpactTask, work: Path) -> dict[str, Any]:
    """Run ``task`` through the LAMMPS engine's generated deck in folder ``work``; ``wall_s`` is
    LAMMPS's own loop time (``Loop time of ...``)."""
    scene = lammps_scene(task)
    packing = make_packing(scene)
    with contextlib.redirect_stderr(io.StringIO()):  # the dt guard's warnings: expected here
        manifest = lammps.run(scene, work, packing=packing, progress=False,
                              allow_unstable_dt=True)
    if not manifest.get("completed"):
        raise RuntimeError(f"LAMMPS run incomplete: {manifest.get('failure')}")
    traj = dumps.read(work / "dump.drum")
    frames = range(len(traj)) if task.dense else [len(traj) - 1]
    n = 2 * task.case.phases
    left, right = np.arange(0, n, 2), np.arange(1, n, 2)
    s, vs = [], []
    for k in frames:
        f = traj[k]
        order = np.argsort(f["id"])
        xs, vx = f["x"][order], f["vx"][order]
        s.append(xs[right] - xs[left])
        vs.append(vx[right] - vx[left])
    traj.close()
    if task.dense and len(s) != task.n_steps + 1:
        raise RuntimeError(f"LAMMPS dump has {len(s)} frames, expected {task.n_steps + 1}")
    return {"s": np.array(s), "vs": np.array(vs), "wall_s": float(manifest["loop_s"]),
            "steps": task.n_steps}


# --------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------


def _stats(values: np.ndarray) -> dict[str, float]:
    a = np.abs(np.asarray(values, dtype=float))
    if not np.all(np.isfinite(a)):
        return {"error": math.nan, "error_min": math.nan, "error_max": math.nan}
    return {"error": float(np.sqrt(np.mean(a**2))), "error_min": float(a.min()),
            "error_max": float(a.max())}


def position_error(task: ImpactTask, out: dict[str, Any]) -> dict[str, float]:
    """impact_position: |x₂(t_end) − x₂,exact| (m) per pair, x₂ = s/2 about the fixed centre
    of mass; exact: s = 2R + v (t_end − t_in − t_c) once the spheres have separated."""
    case = task.case
    _, _, t_in = case.initial(task.dt)
    t_n = task.n_steps * task.dt
    s_exact = 2.0 * case.radius + case.speed * (t_n - t_in - case.t_hertz)
    return _stats(0.5 * (out["s"][-1] - s_exact))


def _crossings(s: np.ndarray, vs: np.ndarray, dt: float, level: float) -> list[float]:
    """Times where s(t) = level, from the cubic Hermite interpolant of each step."""
    out = []
    d = s - level
    outside = d > 0  # a sample exactly at the level counts as inside (no double crossing)
    for k in np.flatnonzero(outside[:-1] != outside[1:]):
        c = hermite_coefficients(d[k], vs[k], d[k + 1], vs[k + 1], dt)
        roots = [r.real for r in np.roots(c)
                 if abs(r.imag) < 1e-9 and -1e-12 <= r.real <= 1 + 1e-12]
        if roots:
            out.append((k + min(roots, key=lambda r: abs(r - 0.5))) * dt)
    return out


def _min_separation(s: np.ndarray, vs: np.ndarray, dt: float) -> float | None:
    """Smallest s along the Hermite interpolant (zero of ds/dt inside the step where the
    rate changes sign)."""
    turn = np.flatnonzero((vs[:-1] < 0) & (vs[1:] >= 0))
    if turn.size == 0:
        return None
    k = int(turn[0])
    c = hermite_coefficients(s[k], vs[k], s[k + 1], vs[k + 1], dt)
    roots = [r.real for r in np.roots(np.polyder(c)) if abs(r.imag) < 1e-9
             and -1e-12 <= r.real <= 1 + 1e-12]
    if not roots:
        return None
    th = min(roots, key=lambda r: abs(r - 0.5))
    return float(np.polyval(c, th))


def extrema_error(task: ImpactTask, out: dict[str, Any]) -> dict[str, float]:
    """impact_extrema: relative errors of δ_max and t_c from the dense output (cubic Hermite
    on every step) against the closed forms; ``error`` = the larger of the two RMS values."""
    case = task.case
    e_delta, e_tc = [], []
    for k in range(case.phases):
        s, vs = out["s"][:, k], out["vs"][:, k]
        cross = _crossings(s, vs, task.dt, 2.0 * case.radius)
        smin = _min_separation(s, vs, task.dt)
        if len(cross) < 2 or smin is None:
            e_delta.append(math.nan)
            e_tc.append(math.nan)
            continue
        e_delta.append((2.0 * case.radius - smin) / case.delta_max - 1.0)
        e_tc.append((cross[1] - cross[0]) / case.t_hertz - 1.0)
    d, t = _stats(np.array(e_delta)), _stats(np.array(e_tc))
    return {"error": max(d["error"], t["error"]) if math.isfinite(d["error"] + t["error"])
            else math.nan, "error_min": math.nan, "error_max": math.nan,
            "error_delta_max": d["error"], "error_t_contact": t["error"]}


def restitution_error(task: ImpactTask, out: dict[str, Any], e_ref: float) -> dict[str, float]:
    """restitution: |e − e_ref| per pair, e = ds/dt (t_end) / v; NaN for a pair still in
    contact at t_end."""
    s, vs = out["s"][-1], out["vs"][-1]
    e = np.where(s > 2.0 * task.case.radius, vs / task.case.speed, math.nan)
    return _stats(e - e_ref)
