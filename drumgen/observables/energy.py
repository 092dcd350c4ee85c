"""Kinetic energy of the grains per frame (J; wall spheres excluded).

* ``ke_trans_J`` = Σ_atoms ½ m (vx² + vy² [+ vz²]): translational energy of every sphere
  (vz enters only when dumped; it is 0 in 2D).
* ``ke_rot_J`` = Σ_atoms ½ k m r² ω_z²: the spheres' spin, k = 0.4 (sphere rule) or 0.5 (disc
  rule) from the scene (``Context.inertia_factor``); NaN when k is unknown or ``omegaz`` is
  not dumped.
* Clumps only: ``ke_grain_cm_J`` = Σ_grains ½ M V² (centre-of-mass motion of the grains) and
  ``ke_grain_internal_J`` = ``ke_trans_J`` − ``ke_grain_cm_J`` (König: the spheres' motion about
  their grain's centre of mass, i.e. the clump's rotation plus its spring vibrations).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from drumgen.observables.base import FrameData, Observable


def kinetic_energy(fd: FrameData, inertia_factor: float | None) -> dict[str, float]:
    """The energies of the module docstring for one frame (J)."""
    if fd.vx is None or fd.vy is None:
        return {"ke_trans_J": math.nan, "ke_rot_J": math.nan}
    v2 = fd.vx**2 + fd.vy**2
    if fd.vz is not None:
        v2 = v2 + fd.vz**2
    ke_t = 0.5 * float(np.dot(fd.mass, v2))
    if fd.omegaz is not None and inertia_factor is not None:
        ke_r = 0.5 * inertia_factor * float(np.dot(fd.mass * fd.radius**2, fd.omegaz**2))
    else:
        ke_r = math.nan
    return {"ke_trans_J": ke_t, "ke_rot_J": ke_r}


class KineticEnergy(Observable):
    """Per frame: ``ke_trans_J``, ``ke_rot_J`` (+ ``ke_grain_cm_J``, ``ke_grain_internal_J``
    for clumps); see the module docstring."""

    name = "kinetic_energy"
    required_columns = frozenset({"vx", "vy", "omegaz"})
    series = True

    def _frame(self, fd: FrameData) -> dict[str, Any]:
        ctx = self._require_ctx()
        row: dict[str, Any] = {"step": fd.step, "time_s": fd.time_s}
        row.update(kinetic_energy(fd, ctx.inertia_factor))
        if ctx.model == "clumps":
            if fd.gvx is None or fd.gvy is None:
                cm = math.nan
            else:
                cm = 0.5 * float(np.dot(fd.gmass, fd.gvx**2 + fd.gvy**2))
            row["ke_grain_cm_J"] = cm
            row["ke_grain_internal_J"] = row["ke_trans_J"] - cm
        return row
