"""Rigid five-sphere grains: the comparison variant of the clumps.

Each molecule (``Particles.mol`` > 0) of FREE particles is one rigid body. Body mass and moment
of inertia (about z through the centre of mass) follow from its spheres:

    M = Σ m_i,   x_cm = Σ m_i x_i / M,   I = Σ m_i |x_i − x_cm|² + Σ k_i m_i R_i²

(k_i the spheres' own inertia factor: 0.4 sphere, 0.5 disc; LAMMPS's ``fix rigid/small`` always
uses 0.4). Spheres of one body never interact (the contact list excludes same-molecule pairs,
LAMMPS ``neigh_modify exclude molecule/intra``); spheres of different bodies, wall spheres and
free single spheres meet through the ordinary contact law of :class:`~reference_impl.system.System`.

Per step, velocity Verlet in the order of LAMMPS's ``fix rigid/small`` (2D: the orientation is
one angle θ, rotated exactly):

    initial:  V += dtf/M F;  X += dt V;  L += dtf τ;  ω = L/I;  q ← rotated by ω dt;
              x_i = X + R(q) d_i,  v_i = V + ω ẑ × (x_i − X)            (set_xv)
    forces:   f_i on every sphere; F = Σ f_i,  τ = Σ (x_i − X) × f_i + Σ τ_i
    final:    V += dtf/M F;  L += dtf τ;  ω = L/I;  v_i = V + ω ẑ × (x_i − X)   (set_v)

with dtf = dt/2 and d_i the body-frame offsets (the spheres' offsets from the centre of mass at
the start). The orientation is the unit quaternion q = (cos θ/2, sin θ/2) of a rotation about z
(R(q): cos θ = q0² − q3², sin θ = 2 q0 q3, LAMMPS's ``q_to_exyz``), turned each step either
exactly (``rotation = "exact"``: q times (cos ω dt/2, sin ω dt/2)) or by LAMMPS's Richardson
iteration (``"richardson"``, ``MathExtra::richardson`` in 2D: a full step and two half steps of
dq/dt = ½ ω q, each normalised, combined as 2 q_half − q_full; its error is O((ω dt)³) per
step), for step-by-step agreement with ``fix rigid/small``.

The setup evaluation computes the forces with the atoms' velocities as given, then sets them
to the rigid motion (LAMMPS's ``setup``: the setup forces see the raw velocities).
The initial V and L come from the atoms: V = Σ m_i v_i / M, L = Σ m_i (x_i − X) × v_i + Σ I_i ω_i.

:class:`RigidClumpSystem` wraps an atom-level :class:`~reference_impl.system.System` and presents
the same force-system interface to :class:`~reference_impl.integrators.VelocityVerlet`: the
atoms of bodies get zero Verlet kicks (``verlet_factors``), the body's initial half step runs in
:meth:`RigidClumpSystem.prescribe` (called by the integrator after the drift, where LAMMPS runs
``initial_integrate`` of its fixes), the final half step at the end of
:meth:`RigidClumpSystem.compute_forces`. Free single spheres are integrated as usual. The body
state lives in ``State.extra`` (checkpointed with the state). Gear is not supported.

``meff``: the masses in the contact law's m_eff: ``"spheres"`` (the scene's law: the touching
spheres' own masses) or ``"bodies"`` (what LAMMPS's and LIGGGHTS's granular styles do with rigid
bodies: the bodies' total masses).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ReferenceImplError, require
from .state import State
from .system import FREE, PRESCRIBED, Particles, System

MEFF_MODES = ("spheres", "bodies")
ROTATIONS = ("exact", "richardson")


class RigidBodies:
    """The bodies of a particle set: every molecule of FREE particles.

    Attributes (SI): ``atoms`` (K,) indices of body atoms; ``body`` (K,) their body index
    0..B−1; ``mass`` (B,) kg; ``inertia`` (B,) kg m² about z through the centre of mass;
    ``offsets`` (2, K) body-frame offsets d_i (m, the spheres' offsets at θ = 0); ``mol`` (B,)
    the molecule ids.
    """

    def __init__(self, particles: Particles) -> None:
        p = particles
        mol = np.asarray(p.mol)
        member = (mol > 0) & (p.motion == FREE)
        mixed = np.unique(mol[(mol > 0) & (p.motion != FREE)])
        require(
            not np.isin(mixed, mol[member]).any(),
            "Particles.motion",
            f"molecules {mixed[np.isin(mixed, mol[member])].tolist()}",
            "a rigid body's particles must all be FREE",
        )
        self.atoms = np.flatnonzero(member)
        self.mol, self.body = np.unique(mol[self.atoms], return_inverse=True)
        self.body = self.body.astype(np.int64)
        b = self.mol.size
        require(b > 0, "Particles.mol", "no molecule of free particles",
                "rigid bodies need mol > 0")
        m = p.mass[self.atoms]
        self.mass = np.bincount(self.body, m, b)
        x = p.x[self.atoms]
        self.x0 = np.vstack([np.bincount(self.body, m * x[:, 0], b) / self.mass,
                             np.bincount(self.body, m * x[:, 1], b) / self.mass])
        self.offsets = np.vstack([x[:, 0] - self.x0[0, self.body],
                                  x[:, 1] - self.x0[1, self.body]])
        own = p.moment_of_inertia()[self.atoms]
        d2 = self.offsets[0] ** 2 + self.offsets[1] ** 2
        self.inertia = np.bincount(self.body, m * d2 + own, b)
        self.atom_inertia = own

    @property
    def n(self) -> int:
        return int(self.mol.size)

    def initial_motion(self, p: Particles) -> tuple[np.ndarray, np.ndarray]:
        """(V (2, B) m/s, L (B,) kg m²/s) of the bodies from the atoms' v and ω."""
        b, k, m = self.n, self.atoms, p.mass[self.atoms]
        v = np.zeros((k.size, 2)) if p.v is None else p.v[k]
        vcm = np.vstack([np.bincount(self.body, m * v[:, 0], b),
                         np.bincount(self.body, m * v[:, 1], b)]) / self.mass
        dx, dy = self.offsets
        spin = np.zeros(k.size) if p.omega is None else p.omega[k]
        ang = m * (dx * v[:, 1] - dy * v[:, 0]) + self.atom_inertia * spin
        return vcm, np.bincount(self.body, ang, b)


class RigidClumpSystem:
    """An atom-level :class:`System` whose molecules move as rigid bodies (module docstring).

    ``system``: the atom-level system; build it with ``exclude_same_mol=True`` and no bonds.
    ``meff``: ``"spheres"`` or ``"bodies"``; ``rotation``: ``"exact"`` or ``"richardson"``
    (module docstring).
    """

    def __init__(self, system: System, *, meff: str = "spheres",
                 rotation: str = "exact") -> None:
        require(meff in MEFF_MODES, "meff", meff, f"allowed: {', '.join(MEFF_MODES)}")
        require(rotation in ROTATIONS, "rotation", rotation,
                f"allowed: {', '.join(ROTATIONS)}")
        self.rotation_scheme = rotation
        nb = system.neighbours
        require(
            nb is None or nb.mol is not None,
            "System.exclude_same_mol",
            False,
            "rigid bodies need exclude_same_mol=True (no contacts inside a body)",
        )
        require("bonds" not in system._effects, "System.bonds", "given", "rigid bodies have none")
        self.inner = system
        self.bodies = RigidBodies(system.particles)
        self.meff = meff
        if meff == "bodies":
            # The pair and wall effects read System.mass for m_eff when the neighbour list is
            # (re)built; gravity and the Verlet factors were fixed at construction with the
            # spheres' own masses, so only m_eff changes.
            mass = system.mass.copy()
            mass[self.bodies.atoms] = self.bodies.mass[self.bodies.body]
            system.mass = mass
        self.n = system.n
        self.rotation = system.rotation
        self.inverse_mass = system.inverse_mass.copy()
        self.inverse_mass[self.bodies.atoms] = 0.0
        self.inverse_inertia = None
        if system.inverse_inertia is not None:
            self.inverse_inertia = system.inverse_inertia.copy()
            self.inverse_inertia[self.bodies.atoms] = 0.0
        self.constrained = system.constrained
        self._dt: float | None = None

    # ------------------------------------------------------------------ pass-through

    def __getattr__(self, name: str) -> Any:
        # neighbours, track_energy, powers, particles, radius, types, motion, rebuild, ...
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    @property
    def effects(self) -> list[str]:
        return [*self.inner.effects,
                f"rigid_bodies({self.bodies.n}, m_eff {self.meff}, {self.rotation_scheme})"]

    # ------------------------------------------------------------------ state

    def initial_state(self) -> State:
        """The atoms as given, plus the body state in ``State.extra``: ``body_x`` (2, B),
        ``body_v`` (2, B), ``body_q`` (2, B: q0, q3), ``body_L`` (B,), ``body_f`` (2, B),
        ``body_t`` (B,)."""
        st = self.inner.initial_state()
        b = self.bodies
        vcm, ang = b.initial_motion(self.inner.particles)
        q = np.zeros((2, b.n))
        q[0] = 1.0
        st.extra.update(body_x=b.x0.copy(), body_v=vcm, body_q=q, body_L=ang,
                        body_f=np.zeros((2, b.n)), body_t=np.zeros(b.n))
        return st

    def verlet_factors(self, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        """The atom-level factors with zeros for body atoms (they move with their body)."""
        self._dt = float(dt)
        dtfm, dtir = self.inner.verlet_factors(dt)
        dtfm = dtfm.copy()
        dtfm[self.bodies.atoms] = 0.0
        if dtir is not None:
            dtir = dtir.copy()
            dtir[self.bodies.atoms] = 0.0
        return dtfm, dtir

    # ------------------------------------------------------------------ body motion

    def omega(self, st: State) -> np.ndarray:
        """Body angular velocities ω = L/I (rad/s)."""
        return st.extra["body_L"] / self.bodies.inertia

    def set_xv(self, st: State) -> None:
        """Atom positions, velocities (and spins) from the bodies."""
        b = self.bodies
        e = st.extra
        q0, q3 = e["body_q"][0][b.body], e["body_q"][1][b.body]
        c = q0 * q0 - q3 * q3
        s = 2.0 * q0 * q3
        dx = c * b.offsets[0] - s * b.offsets[1]
        dy = s * b.offsets[0] + c * b.offsets[1]
        st.X[0, b.atoms] = e["body_x"][0, b.body] + dx
        st.X[1, b.atoms] = e["body_x"][1, b.body] + dy
        self._set_v(st, dx, dy)

    def set_v(self, st: State) -> None:
        """Atom velocities (and spins) from the bodies at the atoms' current positions."""
        b = self.bodies
        dx = st.X[0, b.atoms] - st.extra["body_x"][0, b.body]
        dy = st.X[1, b.atoms] - st.extra["body_x"][1, b.body]
        self._set_v(st, dx, dy)

    def _set_v(self, st: State, dx: np.ndarray, dy: np.ndarray) -> None:
        b = self.bodies
        w = self.omega(st)[b.body]
        st.V[0, b.atoms] = st.extra["body_v"][0, b.body] - w * dy
        st.V[1, b.atoms] = st.extra["body_v"][1, b.body] + w * dx
        if st.W is not None:
            st.W[b.atoms] = w

    def _reduce(self, st: State) -> None:
        """Body force and torque from the atoms' forces (and torques)."""
        b = self.bodies
        e = st.extra
        fx, fy = st.F[0, b.atoms], st.F[1, b.atoms]
        dx = st.X[0, b.atoms] - e["body_x"][0, b.body]
        dy = st.X[1, b.atoms] - e["body_x"][1, b.body]
        e["body_f"][0] = np.bincount(b.body, fx, b.n)
        e["body_f"][1] = np.bincount(b.body, fy, b.n)
        tq = dx * fy - dy * fx
        if st.T is not None:
            tq = tq + st.T[b.atoms]
        e["body_t"][:] = np.bincount(b.body, tq, b.n)

    def _need_verlet(self) -> float:
        if self._dt is None:
            raise ReferenceImplError(
                "rigid bodies: integrator = not velocity Verlet: allowed: VelocityVerlet "
                "(the body step follows LAMMPS's fix rigid/small)")
        return self._dt

    def _kick(self, st: State) -> None:
        dtf = 0.5 * self._need_verlet()
        e = st.extra
        e["body_v"] += (dtf / self.bodies.mass) * e["body_f"]
        e["body_L"] += dtf * e["body_t"]

    def prescribe(self, st: State) -> None:
        """Prescribed particles (the inner system), then the bodies' initial half step."""
        dt = self._need_verlet()
        self.inner.prescribe(st)
        e = st.extra
        self._kick(st)
        e["body_x"] += dt * e["body_v"]
        self._rotate(e["body_q"], self.omega(st), dt)
        self.set_xv(st)

    def _rotate(self, q: np.ndarray, w: np.ndarray, dt: float) -> None:
        """Turn the orientations q (2, B) by ω dt in place (exact, or Richardson)."""
        if self.rotation_scheme == "exact":
            c, s = np.cos(0.5 * w * dt), np.sin(0.5 * w * dt)
            q0, q3 = q[0].copy(), q[1].copy()
            q[0] = c * q0 - s * q3
            q[1] = s * q0 + c * q3
            _normalise(q)
            return
        # MathExtra::richardson with dtq = dt/2; wq = (0, ω ẑ) ⊗ q = (−ω q3, 0, 0, ω q0)
        dtq = 0.5 * dt
        full = np.vstack([q[0] + dtq * (-w * q[1]), q[1] + dtq * (w * q[0])])
        _normalise(full)
        half = np.vstack([q[0] + 0.5 * dtq * (-w * q[1]), q[1] + 0.5 * dtq * (w * q[0])])
        _normalise(half)
        # ω at the half step from L and the half-step orientation: L/I in 2D
        h0, h3 = half[0].copy(), half[1].copy()
        half[0] = h0 + 0.5 * dtq * (-w * h3)
        half[1] = h3 + 0.5 * dtq * (w * h0)
        _normalise(half)
        q[0] = 2.0 * half[0] - full[0]
        q[1] = 2.0 * half[1] - full[1]
        _normalise(q)

    def compute_forces(self, st: State, dt: float, setup: bool = False) -> None:
        """Atom forces (the inner system), body force and torque; outside a setup evaluation
        the bodies' final half step, in a setup evaluation the atoms' velocities are set to
        the rigid motion (LAMMPS's ``fix rigid/small`` setup)."""
        self.inner.compute_forces(st, dt, setup)
        self._reduce(st)
        if setup:
            self.set_v(st)
            return
        self._kick(st)
        self.set_v(st)

    # ------------------------------------------------------------------ energy

    def kinetic_energy(self, st: State) -> tuple[float, float]:
        """(translational, rotational) kinetic energy (J): the bodies' ½ M V² and ½ I ω², plus
        the free non-body particles' (as :meth:`System.kinetic_energy`)."""
        b = self.bodies
        e = st.extra
        v = e["body_v"]
        ke = 0.5 * float(np.sum(b.mass * (v[0] ** 2 + v[1] ** 2)))
        kr = 0.5 * float(np.sum(e["body_L"] ** 2 / b.inertia))
        other = np.ones(self.n, bool)
        other[b.atoms] = False
        other &= self.inner.motion != PRESCRIBED
        if other.any():
            m = self.inner.particles.mass[other]
            ke += 0.5 * float(np.sum(m * (st.V[0, other] ** 2 + st.V[1, other] ** 2)))
            if st.W is not None:
                i = self.inner.particles.moment_of_inertia()[other]
                kr += 0.5 * float(np.sum(i * st.W[other] ** 2))
        return ke, kr

    def potential_energy(self, st: State) -> dict[str, float]:
        return self.inner.potential_energy(st)


def _normalise(q: np.ndarray) -> None:
    """q /= |q| in place (LAMMPS's ``qnormalize``: norm = 1/sqrt(q0² + q3²), q *= norm)."""
    norm = 1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1])
    q *= norm
