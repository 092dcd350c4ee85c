"""The driver: run steps, call back every k steps, checkpoint and restore bitwise, stop cleanly.

    sim = Simulation(system, VelocityVerlet(dt))          # setup force evaluation (LAMMPS "run")
    sim.run(100_000, every=1000, callback=write_frame)    # callback(sim) at complete steps
    ck = sim.checkpoint()                                 # plain dict of numpy arrays
    sim2 = Simulation.from_checkpoint(system2, integrator2, ck)   # continues bit for bit

Ctrl-C (SIGINT), SIGTERM or SIGHUP during :meth:`Simulation.run` finishes the current step, then
raises ``KeyboardInterrupt`` (the signal in :attr:`Simulation.stopped_by`): the state is always at
a complete step (``sim.state.step`` counts them), so the caller can write a last frame and a
checkpoint.

Energy bookkeeping (``System(track_energy=True)``): :attr:`Simulation.ledger` accumulates, per
step, power × dt of the wall (work done on the grains), of the normal dissipation (dashpots and the
floor), of the tangential dashpots (viscous branch), of sliding (Coulomb branch) and of the bond
dashpots, in J. :meth:`energy` adds the kinetic, elastic and gravitational energies and the
balance residual ΔE_mech - W_wall + D. The work done by gravity over an interval is minus the change
of the gravitational energy (exact, from positions).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import require
from .integrators import Gear, VelocityVerlet
from .state import State
from .system import POWER_KEYS, System

CHECKPOINT_VERSION = 1

#: Signals that stop :meth:`Simulation.run` after a complete step.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Simulation:
    """A system, an integrator and a state, advanced in complete steps."""

    def __init__(
        self,
        system: System,
        integrator: VelocityVerlet | Gear,
        state: State | None = None,
        *,
        initialise: bool = True,
    ) -> None:
        self.system = system
        self.integrator = integrator
        self.state = state if state is not None else system.initial_state()
        self.ledger: dict[str, float] = dict.fromkeys(POWER_KEYS, 0.0)
        self._e0: float | None = None
        #: the signal that stopped the last :meth:`run` (None: not stopped by a signal)
        self.stopped_by: int | None = None
        if initialise:
            integrator.init(system, self.state, setup=True)
            self._e0 = self._mechanical_energy() if system.track_energy else None

    @property
    def dt(self) -> float:
        return self.integrator.dt

    @property
    def step(self) -> int:
        return self.state.step

    @property
    def time(self) -> float:
        return self.state.t

    # ------------------------------------------------------------------ running

    def run(
        self,
        n_steps: int,
        *,
        every: int = 0,
        callback: Callable[[Simulation], Any] | None = None,
    ) -> int:
        """Advance ``n_steps`` steps; call ``callback(self)`` after every ``every``-th step
        (counted on the global step number, so frames fall on multiples of ``every``).

        Returns the number of steps done. On SIGINT, SIGTERM or SIGHUP the current step (and
        its callback) completes, then ``KeyboardInterrupt`` is raised.
        """
        require(int(n_steps) == n_steps and n_steps >= 0, "n_steps", n_steps, "must be an int >= 0")
        require(int(every) == every and every >= 0, "every", every, "must be an int >= 0")
        flag: dict[str, int | None] = {"stop": None}
        old: dict[int, Any] = {}
        main = threading.current_thread() is threading.main_thread()
        if main:

            def _handler(signum: int, frame: Any) -> None:
                if flag["stop"] is None:
                    flag["stop"] = signum

            for sig in STOP_SIGNALS:
                old[sig] = signal.signal(sig, _handler)
        system, integ, st = self.system, self.integrator, self.state
        track = system.track_energy
        dt = integ.dt
        done = 0
        try:
            for _ in range(int(n_steps)):
                integ.step(system, st)
                done += 1
                if track:
                    p = system.powers
                    for k in self.ledger:
                        self.ledger[k] += p[k] * dt
                if callback is not None and every and st.step % every == 0:
                    callback(self)
                if flag["stop"] is not None:
                    self.stopped_by = flag["stop"]
                    raise KeyboardInterrupt
        finally:
            for sig, handler in old.items():
                if handler is not None:
                    signal.signal(sig, handler)
        return done

    def setup(self) -> None:
        """Re-evaluate the forces with ``setup=True`` at the current state.

        What LAMMPS does at the start of each ``run`` command (the rotating region's velocity is
        zero in that evaluation); call it where the deck has a new ``run`` to follow LAMMPS step
        by step. Only meaningful for velocity Verlet (Gear's Nordsieck vector is not rebuilt).
        """
        self.system.compute_forces(self.state, self.dt, setup=True)

    # ------------------------------------------------------------------ energy

    def _mechanical_energy(self) -> float:
        ke, kr = self.system.kinetic_energy(self.state)
        pe = self.system.potential_energy(self.state)
        return ke + kr + pe["elastic"] + pe["gravity"]

    def energy(self) -> dict[str, float]:
        """Energies now and the cumulative ledger (J).

        Keys: ``kinetic_J``, ``rotational_J``, ``elastic_J``, ``gravity_J`` (-Σ m g·x),
        ``wall_work_J``, ``dissipated_normal_J``, ``dissipated_tangential_J``,
        ``dissipated_sliding_J``, ``dissipated_bond_J``, ``balance_residual_J``
        (= E_mech - E_mech(0) - W_wall + D; needs ``track_energy``).
        """
        ke, kr = self.system.kinetic_energy(self.state)
        pe = self.system.potential_energy(self.state)
        out = {
            "kinetic_J": ke,
            "rotational_J": kr,
            "elastic_J": pe["elastic"],
            "gravity_J": pe["gravity"],
            "wall_work_J": self.ledger["wall"],
            "dissipated_normal_J": self.ledger["normal"],
            "dissipated_tangential_J": self.ledger["tangential"],
            "dissipated_sliding_J": self.ledger["sliding"],
            "dissipated_bond_J": self.ledger["bond"],
        }
        if self._e0 is not None:
            d = sum(self.ledger[k] for k in ("normal", "tangential", "sliding", "bond"))
            e = ke + kr + pe["elastic"] + pe["gravity"]
            out["balance_residual_J"] = e - self._e0 - self.ledger["wall"] + d
        return out

    # ------------------------------------------------------------------ checkpoints

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Everything needed to continue bit for bit, as a dict of numpy arrays."""
        out: dict[str, np.ndarray] = {
            "version": np.array(CHECKPOINT_VERSION),
            "n": np.array(self.system.n),
            "dt": np.array(self.dt),
        }
        for k, a in self.state.arrays().items():
            out["state." + k] = a
        nb = self.system.neighbours
        if nb is not None:
            for k, a in nb.state().items():
                out["neighbours." + k] = a
        for k, val in self.ledger.items():
            out["ledger." + k] = np.array(val)
        out["e0"] = np.array(np.nan if self._e0 is None else self._e0)
        return out

    def restore(self, ck: dict[str, np.ndarray]) -> None:
        """Load a :meth:`checkpoint` into this simulation (same system and integrator set-up)."""
        require(
            int(ck["version"]) == CHECKPOINT_VERSION,
            "checkpoint.version",
            int(ck["version"]),
            f"this code reads version {CHECKPOINT_VERSION}",
        )
        require(
            int(ck["n"]) == self.system.n,
            "checkpoint.n",
            int(ck["n"]),
            f"the system has {self.system.n} particles",
        )
        require(
            float(ck["dt"]) == self.dt,
            "checkpoint.dt",
            float(ck["dt"]),
            f"the integrator has dt = {self.dt!r}",
        )
        st = {k[6:]: v for k, v in ck.items() if k.startswith("state.")}
        self.state.load(st)
        self.integrator.load_state_arrays(self.state, st)
        nb = self.system.neighbours
        if nb is not None:
            nb.load({k[11:]: v for k, v in ck.items() if k.startswith("neighbours.")})
            self.system.after_restore()
        for k in self.ledger:
            self.ledger[k] = float(ck["ledger." + k])
        e0 = float(ck["e0"])
        self._e0 = None if np.isnan(e0) else e0

    @classmethod
    def from_checkpoint(
        cls, system: System, integrator: VelocityVerlet | Gear, ck: dict[str, np.ndarray]
    ) -> Simulation:
        """A simulation continuing from ``ck`` (no setup evaluation: forces come from ``ck``)."""
        sim = cls(system, integrator, initialise=False)
        if isinstance(integrator, Gear):
            # allocate the Nordsieck arrays in the right shapes, then overwrite them
            integrator.init(system, sim.state, setup=True)
        sim.restore(ck)
        return sim
