"""The dynamic state of a simulation: positions, velocities, spins, forces, step and time.

Vectors are stored component-major, ``X`` of shape ``(2, N)`` (``X[0]`` = x, ``X[1]`` = y), so that
every vectorised operation runs over contiguous memory; ``x``, ``v``, ``f`` are ``(N, 2)`` views of
the same memory for users. ``W`` (ω, rad/s) and ``T`` (torque, N m) are ``None`` when the scene has
no rotational degrees of freedom (a frictionless scene never allocates them).

The time is always ``t = step * dt`` (LAMMPS's ``time`` for a single run with a fixed step), so
that time-dependent walls see the same argument as in LAMMPS.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import require


@dataclass
class State:
    """Mutable simulation state. ``F``/``T`` hold the forces and torques of the last evaluation."""

    X: np.ndarray
    V: np.ndarray
    F: np.ndarray
    W: np.ndarray | None = None
    T: np.ndarray | None = None
    step: int = 0
    t: float = 0.0
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.X.shape[1]

    @property
    def x(self) -> np.ndarray:
        """Positions (N, 2) (m), a view."""
        return self.X.T

    @property
    def v(self) -> np.ndarray:
        """Velocities (N, 2) (m/s), a view."""
        return self.V.T

    @property
    def f(self) -> np.ndarray:
        """Forces of the last evaluation (N, 2) (N), a view."""
        return self.F.T

    @property
    def omega(self) -> np.ndarray | None:
        """Angular velocities about z (N,) (rad/s), or None without rotation."""
        return self.W

    @property
    def torque(self) -> np.ndarray | None:
        """Torques about z of the last evaluation (N,) (N m), or None without rotation."""
        return self.T

    @classmethod
    def create(
        cls,
        x: np.ndarray,
        v: np.ndarray | None = None,
        omega: np.ndarray | None = None,
        *,
        rotation: bool = False,
    ) -> State:
        """A state from (N, 2) positions and velocities (copied); ω only if ``rotation``."""
        x = np.asarray(x, dtype=float)
        require(x.ndim == 2 and x.shape[1] == 2, "x.shape", x.shape, "must be (N, 2)")
        n = x.shape[0]
        X = np.ascontiguousarray(x.T).copy()
        if v is None:
            V = np.zeros((2, n))
        else:
            v = np.asarray(v, dtype=float)
            require(v.shape == x.shape, "v.shape", v.shape, f"must be {x.shape}")
            V = np.ascontiguousarray(v.T).copy()
        W = T = None
        if rotation:
            W = np.zeros(n) if omega is None else np.array(omega, dtype=float)
            require(W.shape == (n,), "omega.shape", W.shape, f"must be ({n},)")
            T = np.zeros(n)
        return cls(X, V, np.zeros((2, n)), W, T)

    def arrays(self) -> dict[str, np.ndarray]:
        """Copies of all arrays (for checkpoints)."""
        out = {
            "X": self.X.copy(),
            "V": self.V.copy(),
            "F": self.F.copy(),
            "step": np.array(self.step, dtype=np.int64),
            "t": np.array(self.t),
        }
        if self.W is not None and self.T is not None:
            out["W"] = self.W.copy()
            out["T"] = self.T.copy()
        for k, a in self.extra.items():
            out["extra." + k] = a.copy()
        return out

    def load(self, d: dict[str, np.ndarray]) -> None:
        """Copy arrays from :meth:`arrays` output into this state's buffers (in place)."""
        self.X[...] = d["X"]
        self.V[...] = d["V"]
        self.F[...] = d["F"]
        if self.W is not None and self.T is not None:
            self.W[...] = d["W"]
            self.T[...] = d["T"]
        for k in self.extra:
            self.extra[k][...] = d["extra." + k]
        self.step = int(d["step"])
        self.t = float(d["t"])
