"""Stability intervals of the integrators, computed from their own step code.

The amplification matrix G(z) is obtained by applying the integrator's real ``step`` to the basis
vectors of its state on a one-particle linear test problem (m = 1, dt = 1):

``"damping"``     x'' = -λ x'         z = λ dt    (a dashpot; forces depend on velocity)
``"spring"``      x'' = -ω^2 x        z = ω dt    (a linear spring)
``"tangential"``  a disc sliding on a fixed wall with a viscous tangential force,
                  F_t = -γ m v_t, v_t = v - R ω, τ = -R F_t (translation and rotation coupled,
                  both integrated by the method's own translation and rotation parts);
                  z = λ_t dt with λ_t = γ (1 + m R^2 / I) (``inertia_ratio`` = m R^2 / I, 2 for a
                  disc, 2.5 for a sphere).

The state is whatever the integrator carries between steps: (x, v, f) for velocity Verlet (its
force is that of the half-step velocity, so it is part of the state; plus ω and τ for
``"tangential"``), the Nordsieck vector(s) for Gear. :func:`stability_limit` returns the largest
z such that the spectral radius stays <= 1 + ``tol`` on (0, z], found by a scan and a bisection.
A test checks the table of docs/physics.md (Verlet 2.0 / 2.0; Gear-4 0.545 / 1.41; Gear-5 0.300
on damping; Gear-6 0.164 on damping and, with c0 = 3/16, 0.313 on the spring; with c0 = 3/20
the spring grows slowly at every ω dt).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import require
from .integrators import Gear, VelocityVerlet, make_integrator
from .state import State

KINDS = ("damping", "spring", "tangential")


class _LinearTest:
    """One particle, m = 1, moving along x; the force of one linear test equation."""

    def __init__(self, kind: str, z: float, inertia_ratio: float) -> None:
        require(kind in KINDS, "kind", kind, f"allowed: {', '.join(KINDS)}")
        self.kind = kind
        self.n = 1
        self.rotation = kind == "tangential"
        self.inverse_mass = np.ones(1)
        self.constrained = np.zeros(0, dtype=np.int64)
        self.inertia = 1.0 / inertia_ratio  # R = 1, m = 1
        self.inverse_inertia = np.full(1, inertia_ratio) if self.rotation else None
        if kind == "tangential":
            self.gamma = z / (1.0 + inertia_ratio)
        else:
            self.rate = z

    def compute_forces(self, st: State, dt: float, setup: bool = False) -> None:
        st.F.fill(0.0)
        if self.kind == "damping":
            st.F[0, 0] = -self.rate * st.V[0, 0]
        elif self.kind == "spring":
            st.F[0, 0] = -(self.rate**2) * st.X[0, 0]
        else:
            v_t = st.V[0, 0] - st.W[0]
            Ft = -self.gamma * v_t
            st.F[0, 0] = Ft
            st.T[0] = -Ft

    def prescribe(self, st: State) -> None:
        pass

    def verlet_factors(self, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        dtf = 0.5 * dt
        return np.full(1, dtf), (np.full(1, dtf / self.inertia) if self.rotation else None)


def _fresh(method: str, kind: str, z: float, inertia_ratio: float, opts: dict[str, Any]):
    system = _LinearTest(kind, z, inertia_ratio)
    integ = make_integrator(method, 1.0, **dict(opts))
    st = State.create(np.zeros((1, 2)), rotation=system.rotation)
    integ.init(system, st)
    return system, integ, st


def _get(integ: Any, st: State, kind: str) -> np.ndarray:
    if isinstance(integ, VelocityVerlet):
        vals = [st.X[0, 0], st.V[0, 0], st.F[0, 0]]
        if kind == "tangential":
            vals += [st.W[0], st.T[0]]
        return np.array(vals)
    vals = list(st.extra["R"][:, 0, 0])
    if kind == "tangential":
        vals += list(st.extra["P"][:, 0])
    return np.array(vals)


def _set(integ: Any, st: State, kind: str, vec: np.ndarray) -> None:
    if isinstance(integ, VelocityVerlet):
        st.X[0, 0], st.V[0, 0], st.F[0, 0] = vec[0], vec[1], vec[2]
        if kind == "tangential":
            st.W[0], st.T[0] = vec[3], vec[4]
        return
    R = st.extra["R"]
    q = R.shape[0]
    R[:, 0, 0] = vec[:q]
    if kind == "tangential":
        st.extra["P"][:, 0] = vec[q:]
    integ._sync_velocity(st)


def amplification_matrix(
    method: str, kind: str, z: float, *, inertia_ratio: float = 2.0, **opts: Any
) -> np.ndarray:
    """G(z): the linear map of one step of ``method`` on the test problem ``kind`` (see module).

    ``method``: ``"verlet"``, ``"gear-4"``, ``"gear-5"``, ``"gear-6"`` (options ``c0``, ``q_rot``,
    ``rotation_form`` as for :class:`~reference_impl.integrators.Gear`).
    """
    require(np.isfinite(z) and z >= 0.0, "z", z, "must be finite and >= 0")
    system, integ, st = _fresh(method, kind, z, inertia_ratio, opts)
    size = _get(integ, st, kind).size
    G = np.empty((size, size))
    for col in range(size):
        e = np.zeros(size)
        e[col] = 1.0
        _set(integ, st, kind, e)
        integ.step(system, st)
        G[:, col] = _get(integ, st, kind)
    return G


def spectral_radius(method: str, kind: str, z: float, **opts: Any) -> float:
    """max |eigenvalue| of :func:`amplification_matrix`."""
    return float(np.max(np.abs(np.linalg.eigvals(amplification_matrix(method, kind, z, **opts)))))


def stability_limit(
    method: str,
    kind: str,
    *,
    tol: float = 1e-9,
    z_max: float = 10.0,
    inertia_ratio: float = 2.0,
    **opts: Any,
) -> float:
    """Largest z with spectral radius <= 1 + tol on all of (0, z] (λ·dt or ω·dt limit).

    Scan on a geometric grid from 1e-4 to ``z_max``, then bisection to 1e-12 at the first failure.
    Returns ``z_max`` if nothing fails. ``dt_crit = stability_limit(...) / rate``.
    """

    def ok(z: float) -> bool:
        return spectral_radius(method, kind, z, inertia_ratio=inertia_ratio, **opts) <= 1.0 + tol

    grid = np.geomspace(1e-4, z_max, 600)
    prev = 0.0
    for z in grid:
        if not ok(float(z)):
            lo, hi = prev, float(z)
            while hi - lo > 1e-12 * max(1.0, hi):
                mid = 0.5 * (lo + hi)
                if ok(mid):
                    lo = mid
                else:
                    hi = mid
            return lo
        prev = float(z)
    return float(z_max)


def describe(method: str, **opts: Any) -> str:
    """A one-line description of an integrator spec."""
    integ = make_integrator(method, 1.0, **dict(opts))
    return integ.describe() if isinstance(integ, (Gear, VelocityVerlet)) else str(integ)
