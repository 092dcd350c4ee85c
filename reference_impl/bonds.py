"""Damped springs between spheres of one clump (the paper's nonspherical grains).

Per bond b = (i, j) with rest length C (m), spring constant alpha (N/m) and dashpot gamma_b (kg/s):

    F_i = [alpha (C - r) - gamma_b (r̂ · (v_i - v_j))] r̂,   F_j = -F_i,   r̂ = (r_i - r_j)/r

(a dissipative dashpot; the paper's ``+ gamma_Sp m_i/2 |v_rel|`` read with sign, docs/physics.md;
gamma_b = gamma_Sp m/2 with the mass the scene chose). This is LAMMPS's
``bond_style bpm/spring smooth no break no`` with ``bond_coeff t alpha 1.0 gamma_b``, computed in
its order: fbond = alpha (r0 - r) - gamma_b (del·dv) / r, then f_i = del fbond / r.
No torques. Energy: 1/2 alpha (r - C)^2 stored, gamma_b (r̂·v_ij)^2 dissipated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import require


@dataclass(frozen=True)
class Bonds:
    """Bond arrays: ``i``, ``j`` (int, i < j is enforced), ``rest`` C (m), ``alpha`` (N/m),
    ``gamma`` (kg/s); scalars broadcast."""

    i: np.ndarray
    j: np.ndarray
    rest: np.ndarray
    alpha: np.ndarray
    gamma: np.ndarray

    @classmethod
    def create(cls, i, j, rest, alpha, gamma=0.0) -> Bonds:
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        require(
            i.shape == j.shape and i.ndim == 1,
            "Bonds.i/j shape",
            (i.shape, j.shape),
            "must be equal 1-d shapes",
        )
        require(bool(np.all(i != j)), "Bonds.i == Bonds.j", "some bond", "a bond joins two atoms")
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        k = i.size

        def arr(name: str, val) -> np.ndarray:
            a = np.broadcast_to(np.asarray(val, dtype=float), (k,)).copy()
            require(
                bool(np.all(np.isfinite(a)) and np.all(a >= 0)),
                f"Bonds.{name}",
                val,
                "must be finite and >= 0",
            )
            return a

        return cls(lo, hi, arr("rest", rest), arr("alpha", alpha), arr("gamma", gamma))

    def forces(self, X: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-bond (fbond/r, del_x, del_y) such that F_i = (del_x, del_y) * (fbond/r)."""
        dx = X[0, self.i] - X[0, self.j]
        dy = X[1, self.i] - X[1, self.j]
        r = np.sqrt(dx * dx + dy * dy)
        rinv = 1.0 / r
        fb = self.alpha * (self.rest - r)
        dot = dx * (V[0, self.i] - V[0, self.j]) + dy * (V[1, self.i] - V[1, self.j])
        fb -= self.gamma * dot * rinv
        fb *= rinv
        return fb, dx, dy

    def energy(self, X: np.ndarray) -> float:
        """Elastic energy Σ 1/2 alpha (r - C)^2 (J)."""
        dx = X[0, self.i] - X[0, self.j]
        dy = X[1, self.i] - X[1, self.j]
        r = np.sqrt(dx * dx + dy * dy)
        return float(np.sum(0.5 * self.alpha * (r - self.rest) ** 2))

    def dissipation_power(self, X: np.ndarray, V: np.ndarray) -> float:
        """Σ gamma_b (r̂ · v_ij)^2 (W)."""
        dx = X[0, self.i] - X[0, self.j]
        dy = X[1, self.i] - X[1, self.j]
        r = np.sqrt(dx * dx + dy * dy)
        vn = (dx * (V[0, self.i] - V[0, self.j]) + dy * (V[1, self.i] - V[1, self.j])) / r
        return float(np.sum(self.gamma * vn * vn))
