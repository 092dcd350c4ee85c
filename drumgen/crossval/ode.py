"""High-accuracy solutions of few-body scenes: the equations of motion of the reference's own
force function (one law, its coefficients, the wall's geometry), integrated by an adaptive
8th-order Runge-Kutta method (scipy's DOP853) instead of a fixed-step DEM integrator.

m_i ẍ_i = F_i(x, v, ω),   I_i ω̇_i = τ_i(x, v, ω)

with F and τ from :class:`reference_impl.system.System` built from the scene (the reference
engine's law translation, :func:`drumgen.engines.reference.scene_contact_law`). The smooth wall's
velocity is the exact Ω ẑ × (contact point) for LAMMPS's law (the region's finite-difference
velocity equals Ω except at setup) and Ω ẑ × (grain centre) for LIGGGHTS's primitive wall; both
are what a DEM step of vanishing length sees.

Tolerances: rtol 1e-12 with absolute floors far below the quantities compared (positions 1e-18 m,
velocities 1e-16 m/s, spins 1e-13 rad/s); an optional event stops the integration when every
contact has ended (the force is discontinuous there with a linear dashpot, so stepping across
it would cost accuracy for nothing: after the last contact the motion is free).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.engines.reference import reference_system, scene_contact_law
from drumgen.model.packing import Packing
from drumgen.scene import Scene

RTOL = 1e-12
ATOL_X = 1e-18
ATOL_V = 1e-16
ATOL_W = 1e-13


def sub_packing(packing: Packing, index: np.ndarray) -> Packing:
    """The atoms ``index`` of ``packing`` (a group of grains solved on its own)."""
    idx = np.asarray(index)
    fields = {}
    for name in ("id", "type", "mol", "radius", "mass", "x", "y", "vx", "vy", "omegaz",
                 "fixed"):
        fields[name] = np.asarray(getattr(packing, name))[idx]
    return replace(packing, **fields)


def ode_system(scene: Scene, packing: Packing) -> Any:
    """The reference's :class:`~reference_impl.system.System` of ``scene`` on ``packing`` with
    the wall velocity of a vanishing step (module docstring)."""
    if not packing.grain_mask.all() or packing.fixed.any():
        raise DrumgenError("the ODE tier solves free grains only (no wall spheres, no fixed "
                           "grains)")
    grain, wall_params, convention = scene_contact_law(scene, packing)
    return reference_system(scene, packing, contact=grain, wall_contact=wall_params,
                            convention="exact" if convention == "lammps" else convention)


@dataclass(frozen=True)
class OdeSolution:
    """``t`` (K,) s; ``x``, ``v`` (K, N, 2); ``omega`` (K, N) (zeros without rotation);
    ``t_end``: where the integration stopped (the event, or the requested end)."""

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    t_end: float
    nfev: int


def solve(scene: Scene, packing: Packing, t_end: float, *, max_step: float,
          t_eval: np.ndarray | None = None, rtol: float = RTOL,
          stop: Callable[[np.ndarray, np.ndarray], float] | None = None) -> OdeSolution:
    """Integrate ``packing``'s grains from t = 0 to ``t_end`` (s). ``max_step`` (s): the
    largest step, a fraction of the contact time (a grain pair that starts just touching has
    zero force, and the solver's first-step guess would otherwise jump deep into the overlap).
    ``t_eval``: output times (default: the start and the end); ``rtol``: relative tolerance
    (default :data:`RTOL`). ``stop(x, v) -> float``: a
    terminal event, crossing zero from above (e.g. the overlap of a pair, which ends its
    contact)."""
    from scipy.integrate import solve_ivp

    system = ode_system(scene, packing)
    st = system.initial_state()
    n = packing.n
    rot = st.W is not None
    inv_m = 1.0 / packing.mass
    inv_i = 1.0 / system.particles.moment_of_inertia() if rot else None

    def unpack(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        x = y[: 2 * n].reshape(2, n)
        v = y[2 * n: 4 * n].reshape(2, n)
        w = y[4 * n:] if rot else None
        return x, v, w

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        x, v, w = unpack(y)
        st.X[...] = x
        st.V[...] = v
        if rot:
            st.W[...] = w
        system.compute_forces(st, 0.0, setup=False)
        out = [v.ravel(), (st.F * inv_m).ravel()]
        if rot:
            out.append(st.T * inv_i)
        return np.concatenate(out)

    y0 = [np.array([packing.x, packing.y]).ravel(), np.array([packing.vx, packing.vy]).ravel()]
    if rot:
        y0.append(np.asarray(packing.omegaz, dtype=float))
    y0a = np.concatenate(y0)
    atol = np.concatenate([np.full(2 * n, ATOL_X), np.full(2 * n, ATOL_V)]
                          + ([np.full(n, ATOL_W)] if rot else []))
    events = None
    if stop is not None:
        def ev(_t: float, y: np.ndarray) -> float:
            x, v, _ = unpack(y)
            return stop(x, v)

        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = -1  # type: ignore[attr-defined]
        events = [ev]
    sol = solve_ivp(rhs, (0.0, t_end), y0a, method="DOP853", rtol=rtol, atol=atol,
                    events=events, dense_output=True, max_step=max_step,
                    first_step=max_step / 100.0)
    if sol.status < 0:
        raise DrumgenError(f"ODE solution failed: {sol.message}")
    t_stop = float(sol.t[-1])
    if t_eval is None:
        ts = np.array([0.0, t_stop])
        ys = np.column_stack([sol.y[:, 0], sol.y[:, -1]])
    else:
        ts = np.asarray(t_eval, dtype=float)
        ts = ts[ts <= t_stop]
        ys = sol.sol(ts)
    k = ts.size
    x = ys[: 2 * n].reshape(2, n, k).transpose(2, 1, 0)
    v = ys[2 * n: 4 * n].reshape(2, n, k).transpose(2, 1, 0)
    w = ys[4 * n:].T if rot else np.zeros((k, n))
    return OdeSolution(ts, x, v, w, t_stop, int(sol.nfev))


def pair_overlap(x: np.ndarray, r: np.ndarray) -> float:
    """Overlap R_0 + R_1 - |x_0 - x_1| of a two-grain group (x: (2, 2) as (component, atom))."""
    return float(r[0] + r[1] - np.hypot(x[0, 0] - x[0, 1], x[1, 0] - x[1, 1]))


def wall_overlap(x: np.ndarray, r: np.ndarray, drum_radius: float) -> float:
    """Overlap R_0 - (R_drum - |x_0|) of a one-grain group with the smooth wall."""
    return float(r[0] - (drum_radius - np.hypot(x[0, 0], x[1, 0])))
