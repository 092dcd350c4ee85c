"""Contacts between grains from the dumped state: coordination number, fraction of sliding
contacts and the distribution of normal forces.

Contacts are sphere pairs of *different* grains that overlap, ξ = R_i + R_j − |r_i − r_j| > −tol
(``tolerance`` m, default 0: strict overlap). Pairs inside one clump (same ``mol``) and the
wall (rough-wall spheres are dropped, a smooth wall is not in the dump) are not counted.

Per-atom dumped forces (fx, fy) are sums over contacts and cannot be split into contacts, so
the per-contact forces are evaluated from the dumped positions, velocities and spins with the
scene's contact law and parameters (``Context``), with n = (r_i − r_j)/|r_i − r_j|,
v_n = (v_i − v_j)·n, m_eff = m_i m_j/(m_i + m_j) (sphere masses):

* normal force: F_n = Y ξ^{3/2} − γ_N m_eff v_n (laws ``paper``, ``lammps``, ``liggghts``: the
  paper's eq. 3 with the dashpot read with its sign (docs/physics.md), which the engines'
  coefficients are mapped to reproduce; the per-pair differences of the engine laws are those the
  contact catalogue states) or F_n = Y ξ − γ_N m_eff v_n (``linear``, the clumps' eq. 12); clamped
  at 0 when the scene's ``normal_force_floor`` is ``zero``.
* tangential slip velocity: v_t = (v_i − v_j)·t − (a_i ω_i + a_j ω_j), t = ẑ × n, with arm
  a = R (``paper``) or a = R − ξ/2 (``lammps``, ``liggghts``).
* a contact *slides* when the viscous shear force would exceed the Coulomb cap:
  γ_S m_eff |v_t| > μ |F_n| (eq. 4 read as F_S = −sign(v_t) min(γ_S m_eff |v_t|, μ |F_n|)).
  The ``linear`` law, or μ = 0, has no tangential force: the sliding fraction is NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from drumgen.observables import plots
from drumgen.observables.base import Context, DrumgenError, FrameData, Observable


@dataclass(frozen=True)
class Contacts:
    """Sphere-pair contacts of one frame: atom indices ``i``, ``j``; ``overlap`` ξ (m);
    unit normal ``nx``, ``ny`` (from j to i)."""

    i: np.ndarray
    j: np.ndarray
    overlap: np.ndarray
    nx: np.ndarray
    ny: np.ndarray

    @property
    def n(self) -> int:
        return int(self.i.size)


def find_contacts(fd: FrameData, tolerance: float = 0.0) -> Contacts:
    """All overlapping sphere pairs of different grains (ξ > −``tolerance``), via a k-d tree
    (computed once per frame and tolerance)."""
    key = ("contacts", float(tolerance))
    if key not in fd.cache:
        fd.cache[key] = _find_contacts(fd, float(tolerance))
    return fd.cache[key]


def _find_contacts(fd: FrameData, tolerance: float) -> Contacts:
    empty = np.zeros(0, dtype=np.int64)
    if fd.natoms < 2:
        z = np.zeros(0)
        return Contacts(empty, empty, z, z, z)
    tree = cKDTree(np.column_stack([fd.x, fd.y]))
    pairs = tree.query_pairs(2.0 * float(fd.radius.max()) + tolerance, output_type="ndarray")
    if pairs.size == 0:
        z = np.zeros(0)
        return Contacts(empty, empty, z, z, z)
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    dx, dy = fd.x[i] - fd.x[j], fd.y[i] - fd.y[j]
    d = np.hypot(dx, dy)
    xi = fd.radius[i] + fd.radius[j] - d
    keep = (xi > -tolerance) & (fd.grain[i] != fd.grain[j]) & (d > 0)
    i, j, dx, dy, d, xi = i[keep], j[keep], dx[keep], dy[keep], d[keep], xi[keep]
    return Contacts(i, j, xi, dx / d, dy / d)


def coordination(fd: FrameData, contacts: Contacts) -> tuple[float, int, int]:
    """(Z, grain contacts, sphere contacts): Z = 2 N_gg / N_grains, N_gg the number of distinct
    touching grain pairs (a clump pair touching by several spheres counts once)."""
    if fd.ngrains == 0:
        return math.nan, 0, 0
    gi, gj = fd.grain[contacts.i], fd.grain[contacts.j]
    lo, hi = np.minimum(gi, gj), np.maximum(gi, gj)
    n_gg = int(np.unique(lo * fd.ngrains + hi).size) if lo.size else 0
    return 2.0 * n_gg / fd.ngrains, n_gg, contacts.n


def normal_forces(fd: FrameData, contacts: Contacts, ctx: Context) -> np.ndarray:
    """F_n (N) of every contact by the scene's law (module docstring). The dashpot needs
    ``vx``, ``vy`` (an error without them unless γ_N = 0)."""
    if ctx.youngs is None:
        raise DrumgenError("context: youngs missing (needed for contact forces)")
    xi = np.maximum(contacts.overlap, 0.0)
    power = 1.0 if ctx.contact_law == "linear" else 1.5
    f = ctx.youngs * xi**power
    if ctx.gamma_n_per_s:
        if fd.vx is None or fd.vy is None:
            raise DrumgenError(
                f"frame at step {fd.step}: no vx/vy columns for the normal dashpot")
        i, j = contacts.i, contacts.j
        m_eff = fd.mass[i] * fd.mass[j] / (fd.mass[i] + fd.mass[j])
        vn = (fd.vx[i] - fd.vx[j]) * contacts.nx + (fd.vy[i] - fd.vy[j]) * contacts.ny
        f = f - ctx.gamma_n_per_s * m_eff * vn
    if ctx.normal_force_floor == "zero":
        f = np.maximum(f, 0.0)
    return f


def tangential_slip(fd: FrameData, contacts: Contacts, ctx: Context) -> np.ndarray:
    """v_t (m/s) of every contact: (v_i − v_j)·t − (a_i ω_i + a_j ω_j), t = ẑ × n; arm a = R
    (paper) or R − ξ/2 (lammps, liggghts). Needs ``vx``, ``vy`` and ``omegaz``."""
    if fd.vx is None or fd.vy is None:
        raise DrumgenError(f"frame at step {fd.step}: no vx/vy columns for contact slip")
    i, j = contacts.i, contacts.j
    tx, ty = -contacts.ny, contacts.nx
    vt = (fd.vx[i] - fd.vx[j]) * tx + (fd.vy[i] - fd.vy[j]) * ty
    if fd.omegaz is None:
        raise DrumgenError(f"frame at step {fd.step}: no omegaz column for contact slip")
    half = 0.5 * contacts.overlap if ctx.contact_law in ("lammps", "liggghts") else 0.0
    a_i = fd.radius[i] - half
    a_j = fd.radius[j] - half
    return vt - (a_i * fd.omegaz[i] + a_j * fd.omegaz[j])


def sliding_mask(fd: FrameData, contacts: Contacts, ctx: Context) -> np.ndarray | None:
    """Per contact: γ_S m_eff |v_t| > μ |F_n|; ``None`` when the law has no tangential force
    (``linear``, μ = 0 or γ_S = 0)."""
    if ctx.contact_law == "linear" or ctx.mu == 0 or ctx.gamma_s_per_s == 0:
        return None
    i, j = contacts.i, contacts.j
    m_eff = fd.mass[i] * fd.mass[j] / (fd.mass[i] + fd.mass[j])
    viscous = ctx.gamma_s_per_s * m_eff * np.abs(tangential_slip(fd, contacts, ctx))
    return viscous > ctx.mu * np.abs(normal_forces(fd, contacts, ctx))


class Coordination(Observable):
    """Per frame: ``coordination_number`` (Z = 2 N_gg / N_grains), ``n_grain_contacts``,
    ``n_sphere_contacts``. Parameter ``tolerance`` (m, default 0)."""

    name = "coordination"
    required_columns = frozenset()
    series = True

    def _frame(self, fd: FrameData) -> dict[str, Any]:
        c = find_contacts(fd, float(self.params.get("tolerance", 0.0)))
        z, n_gg, n_ss = coordination(fd, c)
        return {"step": fd.step, "time_s": fd.time_s, "coordination_number": z,
                "n_grain_contacts": n_gg, "n_sphere_contacts": n_ss}


class SlidingFraction(Observable):
    """Per frame: ``sliding_fraction`` (sliding contacts / contacts; NaN without contacts or
    without a tangential force)."""

    name = "sliding_fraction"
    required_columns = frozenset({"vx", "vy", "omegaz"})
    series = True

    def _frame(self, fd: FrameData) -> dict[str, Any]:
        ctx = self._require_ctx()
        c = find_contacts(fd, float(self.params.get("tolerance", 0.0)))
        mask = sliding_mask(fd, c, ctx) if c.n else None
        frac = float(np.mean(mask)) if mask is not None and mask.size else math.nan
        return {"step": fd.step, "time_s": fd.time_s, "sliding_fraction": frac}


#: Bins of f = F_n / ⟨F_n⟩ for the accumulated distribution (width 0.1 from −1 to 8;
#: forces beyond either end are counted in ``below`` / ``above``).
FORCE_BINS = np.round(np.arange(-1.0, 8.0 + 1e-9, 0.1), 10)


class NormalForces(Observable):
    """Per frame: ``normal_force_mean_N``, ``normal_force_max_N``, ``tensile_fraction``
    (F_n < 0). Over all frames: the distribution of f = F_n/⟨F_n⟩_frame in
    :data:`FORCE_BINS` (:meth:`distribution`, a probability density)."""

    name = "normal_forces"
    required_columns = frozenset({"vx", "vy"})
    series = True
    carry = "last"  # the distribution is a histogram of the last segment's frames

    def prepare(self, ctx: Context) -> None:
        super().prepare(ctx)
        self._counts = np.zeros(FORCE_BINS.size - 1)
        self._outside = [0, 0]
        self._total = 0

    def _frame(self, fd: FrameData) -> dict[str, Any]:
        ctx = self._require_ctx()
        c = find_contacts(fd, float(self.params.get("tolerance", 0.0)))
        row: dict[str, Any] = {"step": fd.step, "time_s": fd.time_s}
        if c.n == 0:
            row.update(normal_force_mean_N=math.nan, normal_force_max_N=math.nan,
                       tensile_fraction=math.nan)
            return row
        f = normal_forces(fd, c, ctx)
        mean = float(np.mean(f))
        row.update(normal_force_mean_N=mean, normal_force_max_N=float(np.max(f)),
                   tensile_fraction=float(np.mean(f < 0)))
        if mean > 0:
            r = f / mean
            self._counts += np.histogram(r, bins=FORCE_BINS)[0]
            self._outside[0] += int(np.sum(r < FORCE_BINS[0]))
            self._outside[1] += int(np.sum(r >= FORCE_BINS[-1]))
            self._total += int(r.size)
        return row

    def distribution(self) -> pd.DataFrame:
        """``f_low``, ``f_high``, ``pdf`` (density of f = F_n/⟨F_n⟩ over all contacts and
        frames; integrates to the fraction inside the bins)."""
        width = np.diff(FORCE_BINS)
        pdf = self._counts / (max(self._total, 1) * width)
        return pd.DataFrame({"f_low": FORCE_BINS[:-1], "f_high": FORCE_BINS[1:], "pdf": pdf})

    def summary(self) -> dict[str, Any]:
        return {"contacts_counted": self._total, "below_bins": self._outside[0],
                "above_bins": self._outside[1]}

    def plot(self, out_dir: str, *, stem: str | None = None) -> list[str]:
        if self._total == 0:
            return []
        path = plots.out_path(out_dir, stem or "normal_forces")
        plots.plot_force_distribution(self.distribution(), path)
        return [path]
