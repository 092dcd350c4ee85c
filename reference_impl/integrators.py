"""Time integrators as ``init`` / ``step`` over a :class:`~reference_impl.state.State`.

Both integrators see the force side only through the system interface (``compute_forces``,
``prescribe``, ``verlet_factors``, ``inverse_mass``, ``inverse_inertia``, ``constrained``); the
force side does not know which integrator calls it.

**Velocity Verlet in LAMMPS's order** (``fix nve/sphere`` + ``Verlet::run``), per step:

    v += dtf/m f;  x += dt v;  ω += dtf/(k m R^2) τ      (initial_integrate, dtf = dt/2)
    step += 1, t = step dt; prescribed particles placed at t   (fix move)
    f, τ = forces(x, v_{1/2}, ω_{1/2})                    (dashpots see the half-step velocities)
    v += dtf/m f;  ω += dtf/(k m R^2) τ                     (final_integrate)

Second order for position-only forces; first order once forces depend on velocity
(docs/physics.md).
``init`` evaluates the forces once with ``setup=True`` (LAMMPS's setup: region velocity 0).

**Gear predictor-corrector** with q stored values for translation (second-order ODE r'' = f/m,
scaled Nordsieck vector r_k = dt^k/k! d^k r/dt^k, k = 0..q-1) and, separately chosen, q_rot values
for rotation. Per step: predict all values with the Pascal triangle, evaluate the forces at the
predicted x and v = r_1/dt (and ω), then correct every value by c_k Δ with
Δ = (dt^2/2) a - r_2^pred. Coefficients (Gear 1971, "Numerical initial value problems in ODEs";
Allen & Tildesley 1987, appendix E), second-order ODE:

    q = 3: 0, 1, 1
    q = 4: 1/6, 5/6, 1, 1/3
    q = 5: 19/120, 3/4, 1, 1/2, 1/12
    q = 6: c0, 251/360, 1, 11/18, 1/6, 1/60   with c0 = 3/16 (Gear's value for forces that depend
           on positions only, the default) or c0 = 3/20 (recommended by Gear / Allen & Tildesley
           when the forces depend on velocities, as DEM dashpots do) - selectable with ``c0``.

Rotation: ``rotation_form="phi"`` (default) integrates the angle as a second-order ODE
φ'' = τ/I with the same table (values φ, dt ω, dt^2/2 α, ...); ``"omega"`` integrates ω as a
first-order ODE ω' = τ/I, scaled values ω_k = dt^k/k! d^kω/dt^k, Δ = dt α - ω_1^pred, with the
first-order table

    q = 3: 5/12, 1, 1/2
    q = 4: 3/8, 1, 3/4, 1/6
    q = 5: 251/720, 1, 11/12, 1/3, 1/24
    q = 6: 95/288, 1, 25/24, 35/72, 5/48, 1/120.

The paper (Pöschel & Buchholtz 1995) uses q = 6 for translation and "fourth order" (q = 4) for
rotation. One force evaluation per step (P E C).

Dense output: :func:`hermite` (cubic Hermite from x, v at both ends of a step, for any integrator)
and :meth:`Gear.nordsieck` (the Gear polynomial).
"""

from __future__ import annotations

from fractions import Fraction as Fr
from typing import Any, Protocol

import numpy as np

from .errors import require
from .state import State

SECOND_ORDER: dict[int, tuple[Fr, ...]] = {
    3: (Fr(0), Fr(1), Fr(1)),
    4: (Fr(1, 6), Fr(5, 6), Fr(1), Fr(1, 3)),
    5: (Fr(19, 120), Fr(3, 4), Fr(1), Fr(1, 2), Fr(1, 12)),
    6: (Fr(3, 16), Fr(251, 360), Fr(1), Fr(11, 18), Fr(1, 6), Fr(1, 60)),
}
FIRST_ORDER: dict[int, tuple[Fr, ...]] = {
    3: (Fr(5, 12), Fr(1), Fr(1, 2)),
    4: (Fr(3, 8), Fr(1), Fr(3, 4), Fr(1, 6)),
    5: (Fr(251, 720), Fr(1), Fr(11, 12), Fr(1, 3), Fr(1, 24)),
    6: (Fr(95, 288), Fr(1), Fr(25, 24), Fr(35, 72), Fr(5, 48), Fr(1, 120)),
}
C0_VELOCITY_DEPENDENT = 3.0 / 20.0


class ForceSystem(Protocol):
    """What an integrator needs from the force side (see :class:`~reference_impl.system.System`)."""

    n: int
    rotation: bool
    inverse_mass: np.ndarray
    inverse_inertia: np.ndarray | None
    constrained: np.ndarray

    def compute_forces(self, st: State, dt: float, setup: bool = False) -> None: ...
    def prescribe(self, st: State) -> None: ...
    def verlet_factors(self, dt: float) -> tuple[np.ndarray, np.ndarray | None]: ...


def _check_dt(dt: float) -> float:
    require(np.isfinite(dt) and dt > 0.0, "dt", dt, "must be finite and > 0 (s)")
    return float(dt)


class VelocityVerlet:
    """Velocity Verlet in LAMMPS's order (see the module docstring). ``dt`` in s."""

    name = "verlet"

    def __init__(self, dt: float) -> None:
        self.dt = _check_dt(dt)
        self._factors: tuple[np.ndarray, np.ndarray | None] | None = None

    def describe(self) -> str:
        return "velocity Verlet (LAMMPS order)"

    def init(self, system: ForceSystem, st: State, *, setup: bool = True) -> None:
        """Evaluate the setup forces of ``st`` (LAMMPS's setup: the state as read, prescribed
        particles where the data put them; they are moved from the first step on)."""
        self._factors = system.verlet_factors(self.dt)
        st.t = st.step * self.dt
        system.compute_forces(st, self.dt, setup=setup)

    def step(self, system: ForceSystem, st: State) -> None:
        """Advance ``st`` by one step in place."""
        if self._factors is None:
            self._factors = system.verlet_factors(self.dt)
        dtfm, dtir = self._factors
        V, F = st.V, st.F
        # initial_integrate: half kick, drift, half kick of ω (fix nve/sphere's order)
        V += dtfm * F
        st.X += self.dt * V
        if dtir is not None and st.W is not None:
            st.W += dtir * st.T
        st.step += 1
        st.t = st.step * self.dt
        system.prescribe(st)
        system.compute_forces(st, self.dt)
        # final_integrate
        V += dtfm * st.F
        if dtir is not None and st.W is not None:
            st.W += dtir * st.T

    def state_arrays(self, st: State) -> dict[str, np.ndarray]:
        return {}

    def load_state_arrays(self, st: State, d: dict[str, np.ndarray]) -> None:
        self._factors = None


def _pascal_predict(R: np.ndarray) -> None:
    """Taylor-predict scaled Nordsieck values in place: r_j <- Σ_{l >= j} C(l, j) r_l."""
    q = R.shape[0]
    for k in range(q - 1):
        for m in range(q - 1, k, -1):
            R[m - 1] += R[m]


class Gear:
    """Gear predictor-corrector (see the module docstring).

    ``q`` translation values (3..6), ``q_rot`` rotation values (3..6), ``c0`` overrides the first
    coefficient of the second-order table (e.g. 3/20 for q = 6 with velocity-dependent forces),
    ``rotation_form`` ``"phi"`` (second-order ODE in φ) or ``"omega"`` (first-order ODE in ω).
    """

    name = "gear"

    def __init__(
        self,
        dt: float,
        q: int = 6,
        q_rot: int = 4,
        *,
        c0: float | None = None,
        rotation_form: str = "phi",
    ) -> None:
        self.dt = _check_dt(dt)
        require(q in SECOND_ORDER, "Gear.q", q, f"allowed: {sorted(SECOND_ORDER)}")
        require(
            rotation_form in ("phi", "omega"),
            "Gear.rotation_form",
            rotation_form,
            "allowed: phi, omega",
        )
        table = FIRST_ORDER if rotation_form == "omega" else SECOND_ORDER
        require(q_rot in table, "Gear.q_rot", q_rot, f"allowed: {sorted(table)}")
        self.q, self.q_rot, self.rotation_form = q, q_rot, rotation_form
        c = [float(x) for x in SECOND_ORDER[q]]
        if c0 is not None:
            require(np.isfinite(c0) and c0 >= 0.0, "Gear.c0", c0, "must be finite and >= 0")
            c[0] = float(c0)
        self.c = np.array(c)
        cr = [float(x) for x in table[q_rot]]
        if rotation_form == "phi" and c0 is not None:
            cr[0] = float(c0) if q_rot == q else cr[0]
        self.c_rot = np.array(cr)
        self.c0 = c[0]

    def describe(self) -> str:
        return (
            f"Gear predictor-corrector, {self.q} values (c0 = {self.c0:.6g}) for translation, "
            f"{self.q_rot} values for rotation ({self.rotation_form})"
        )

    # state layout: extra["R"] (q, 2, N) scaled Nordsieck of x; st.X is a view of R[0];
    # extra["P"] (q_rot, N): φ-form (φ, dt ω, dt²/2 α, ...) or ω-form (ω, dt α, ...)

    def init(
        self,
        system: ForceSystem,
        st: State,
        *,
        setup: bool = True,
        derivatives: list[np.ndarray] | None = None,
        rot_derivatives: list[np.ndarray] | None = None,
    ) -> None:
        """Build the Nordsieck vectors from ``st`` and the setup force evaluation.

        Higher derivatives default to zero; ``derivatives`` may give exact ones
        [d^2x/dt^2, d^3x/dt^3, ...] as (2, N) arrays (for order tests with an exact start), and
        ``rot_derivatives`` [d^2φ/dt^2, ...] ((N,) arrays; φ-form) or [dω/dt, ...] (ω-form).
        """
        dt = self.dt
        st.t = st.step * dt
        n = st.n
        R = np.zeros((self.q, 2, n))
        R[0] = st.X
        R[1] = dt * st.V
        st.X = R[0]
        st.extra["R"] = R
        system.compute_forces(st, dt, setup=setup)
        a = st.F * system.inverse_mass
        R[2] = (0.5 * dt * dt) * a
        if derivatives:
            fact = 2.0
            for k, d in enumerate(derivatives[1:], start=3):
                if k >= self.q:
                    break
                fact *= k
                R[k] = (dt**k / fact) * np.asarray(d, dtype=float)
            R[2] = (0.5 * dt * dt) * np.asarray(derivatives[0], dtype=float)
        if st.W is not None:
            P = np.zeros((self.q_rot, n))
            alpha = st.T * system.inverse_inertia
            if self.rotation_form == "phi":
                P[1] = dt * st.W
                P[2] = (0.5 * dt * dt) * alpha
                first, base = 2, 2.0
            else:
                P[0] = st.W
                P[1] = dt * alpha
                first, base = 1, 1.0
            if rot_derivatives:
                fact = base
                P[first] = (dt**first / base) * np.asarray(rot_derivatives[0], dtype=float)
                for k, d in enumerate(rot_derivatives[1:], start=first + 1):
                    if k >= self.q_rot:
                        break
                    fact *= k
                    P[k] = (dt**k / fact) * np.asarray(d, dtype=float)
            st.extra["P"] = P
        self._sync_velocity(st)

    def _sync_velocity(self, st: State) -> None:
        R = st.extra["R"]
        np.multiply(R[1], 1.0 / self.dt, out=st.V)
        if st.W is not None:
            P = st.extra["P"]
            if self.rotation_form == "phi":
                np.multiply(P[1], 1.0 / self.dt, out=st.W)
            else:
                st.W[...] = P[0]

    def _constrain(self, system: ForceSystem, st: State) -> None:
        """Put prescribed/held particles where the system says, with no higher derivatives."""
        idx = system.constrained
        if idx.size == 0:
            return
        system.prescribe(st)
        R = st.extra["R"]
        R[1][:, idx] = self.dt * st.V[:, idx]
        R[2:, :, idx] = 0.0
        if st.W is not None:
            P = st.extra["P"]
            pre = idx[system.inverse_inertia[idx] == 0.0]
            if pre.size:
                if self.rotation_form == "phi":
                    P[1][pre] = self.dt * st.W[pre]
                    P[2:, pre] = 0.0
                else:
                    P[0][pre] = st.W[pre]
                    P[1:, pre] = 0.0

    def step(self, system: ForceSystem, st: State) -> None:
        """Advance ``st`` by one step in place (predict, evaluate, correct)."""
        dt = self.dt
        R = st.extra["R"]
        _pascal_predict(R)
        if st.W is not None:
            _pascal_predict(st.extra["P"])
        st.step += 1
        st.t = st.step * dt
        self._sync_velocity(st)
        self._constrain(system, st)
        system.compute_forces(st, dt)
        # correct translation: Δ = dt²/2 a - r2
        delta = st.F * system.inverse_mass
        delta *= 0.5 * dt * dt
        delta -= R[2]
        for k in range(self.q):
            R[k] += self.c[k] * delta
        if st.W is not None:
            P = st.extra["P"]
            alpha = st.T * system.inverse_inertia
            phi_form = self.rotation_form == "phi"
            d = (0.5 * dt * dt) * alpha - P[2] if phi_form else dt * alpha - P[1]
            for k in range(self.q_rot):
                P[k] += self.c_rot[k] * d
        self._sync_velocity(st)
        self._constrain(system, st)

    def nordsieck(self, st: State, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Dense output from the current Nordsieck vector: x, v at t + s dt ((2, N) arrays)."""
        R = st.extra["R"]
        x = np.zeros_like(R[0])
        v = np.zeros_like(R[0])
        for k in range(self.q - 1, -1, -1):
            x = x * s + R[k]
        for k in range(self.q - 1, 0, -1):
            v = v * s + k * R[k]
        return x, v / self.dt

    def state_arrays(self, st: State) -> dict[str, np.ndarray]:
        return {}

    def load_state_arrays(self, st: State, d: dict[str, np.ndarray]) -> None:
        st.X = st.extra["R"][0]


def hermite(x0: Any, v0: Any, x1: Any, v1: Any, dt: float, s: Any) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite dense output on one step: x and v at t0 + s dt, 0 <= s <= 1.

    From positions and velocities at both ends (error O(dt^4) in x for smooth motion).
    """
    s = np.asarray(s, dtype=float)
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    x = h00 * x0 + h10 * dt * v0 + h01 * x1 + h11 * dt * v1
    d00 = 6 * s**2 - 6 * s
    d10 = 3 * s**2 - 4 * s + 1
    d01 = -6 * s**2 + 6 * s
    d11 = 3 * s**2 - 2 * s
    v = (d00 * x0 + d01 * x1) / dt + d10 * v0 + d11 * v1
    return x, v


def hermite_coefficients(x0: float, v0: float, x1: float, v1: float, dt: float) -> np.ndarray:
    """Polynomial coefficients (highest power first) of the cubic Hermite x(s), s in [0, 1]."""
    a = 2 * x0 + dt * v0 - 2 * x1 + dt * v1
    b = -3 * x0 - 2 * dt * v0 + 3 * x1 - dt * v1
    return np.array([a, b, dt * v0, x0])


def make_integrator(method: str, dt: float, **kwargs: Any) -> VelocityVerlet | Gear:
    """``"verlet"``, or ``"gear"`` / ``"gear-4"`` / ``"gear-5"`` / ``"gear-6"`` (kwargs: q_rot, c0,
    rotation_form)."""
    m = method.lower()
    if m == "verlet":
        require(not kwargs, "integrator options", sorted(kwargs), "verlet takes none")
        return VelocityVerlet(dt)
    if m.startswith("gear"):
        q = kwargs.pop("q", None)
        if m != "gear":
            require(m[4:].lstrip("-").isdigit(), "method", method, "use gear-4, gear-5, gear-6")
            q = int(m[4:].lstrip("-"))
        return Gear(dt, q if q is not None else 6, **kwargs)
    require(False, "method", method, "allowed: verlet, gear-4, gear-5, gear-6")
    raise AssertionError  # pragma: no cover
