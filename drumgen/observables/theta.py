"""The inclination Θ(t) by the paper's centre-of-mass method.

The paper (eq. 13): Θ = arctan((x_cc − x_cmp)/(y_cc − y_cmp)), cc the drum centre, cmp the
centre of mass of the grains. With drumgen's sense convention (Ω > 0 counter-clockwise,
docs/physics.md) we use

    Θ = −sign(Ω) · atan2(x_cc − x_cm, y_cc − y_cm)

so that Θ > 0 in both senses of rotation (the bed rises on the side the wall moves up;
for Ω = 0 the counter-clockwise convention sign = +1 is used). The centre of mass is over
grain atoms only (wall spheres excluded), each sphere weighted by its mass (so a clump
counts by its spheres' masses). Θ is NaN when the centre of mass lies within
``min_com_fraction`` · R_drum of the drum centre (a centrifuging or empty drum, where the
angle is meaningless).

Θ equals the angle of the free surface only when that surface is flat (a circular segment
then has its centre of mass on the surface's normal through the drum centre); for an S-shaped
surface it is a mean inclination. The surface's own angle is ``surface_angle_deg`` of
:mod:`drumgen.observables.surface`.
"""

from __future__ import annotations

import math

import numpy as np

from drumgen.observables.base import FrameData, Observable

#: Default NaN threshold: |r_cm| < 0.02 R_drum ("within a few percent", docs/physics.md).
MIN_COM_FRACTION = 0.02


def theta_rad(
    x: np.ndarray,
    y: np.ndarray,
    mass: np.ndarray,
    omega: float,
    drum_radius: float,
    *,
    min_com_fraction: float = MIN_COM_FRACTION,
) -> float:
    """Θ (rad) of the masses ``mass`` (kg) at ``x``, ``y`` (m) about the drum centre (the
    origin), for drum angular velocity ``omega`` (rad/s): −sign(Ω) atan2(−x_cm, −y_cm).
    NaN if the total mass is zero or |r_cm| < ``min_com_fraction`` · ``drum_radius``."""
    total = float(np.sum(mass))
    if not total > 0:
        return math.nan
    x_cm = float(np.dot(mass, x)) / total
    y_cm = float(np.dot(mass, y)) / total
    if math.hypot(x_cm, y_cm) < min_com_fraction * drum_radius:
        return math.nan
    sense = -1.0 if omega < 0 else 1.0
    return -sense * math.atan2(0.0 - x_cm, 0.0 - y_cm)


def frame_theta_rad(fd: FrameData, omega: float, drum_radius: float, **kw: float) -> float:
    """Θ (rad) of the grain atoms of one frame (see :func:`theta_rad`)."""
    return theta_rad(fd.x, fd.y, fd.mass, omega, drum_radius, **kw)


class Theta(Observable):
    """Θ(t) per frame: column ``theta_deg``. Parameter ``min_com_fraction`` (default 0.02)."""

    name = "theta"
    required_columns = frozenset()
    series = True

    def _frame(self, fd: FrameData) -> dict[str, float]:
        ctx = self._require_ctx()
        th = frame_theta_rad(
            fd,
            ctx.omega_rad_per_s,
            ctx.drum_radius_m,
            min_com_fraction=float(self.params.get("min_com_fraction", MIN_COM_FRACTION)),
        )
        return {"step": fd.step, "time_s": fd.time_s, "theta_deg": math.degrees(th)}
