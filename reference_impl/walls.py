"""Wall geometry: overlap, normal and wall velocity at the contact (one law serves pairs and walls).

Three walls:

* :class:`SmoothDrum` - the inside of a cylinder of radius ``R`` (m) about ``centre``, turning at
  ``omega`` (rad/s about +z, positive = counter-clockwise). Three conventions for the wall velocity:

  ``"exact"``        v_w = Ω ẑ × (x_c - centre) at the contact point x_c (Ω × contact point);
  ``"lammps"``       what ``region cylinder ... side in rotate v_theta`` + ``fix wall/gran/region``
                     compute: the grain is rotated into the region frame by -θ(t), the contact is
                     found there and rotated back (``Region::surface``), and the region's angular
                     velocity is the finite difference (θ_n - θ_{n-1}) / dt of θ_n = Ω (n dt)
                     (``Region::set_velocity``) - zero at every setup force evaluation (``run 0``
                     and the start of each ``run``), since then θ_{n-1} is θ_n;
  ``"liggghts_primitive"``  ``fix wall/gran ... primitive zcylinder ... shear``:
                     v_w = Ω ẑ × (x - centre) at the grain CENTRE (1.25 % slow at r/R_drum = 1/80).

  The contact: ξ = R_i - (R - |x - centre|), n = (centre - x)/|x - centre| (into the grain,
  towards the axis). ``R_wall`` is the signed radius LAMMPS gives the concave wall, -2 R, which
  enters its R_eff (``laws.wall_effective_radius``).

* rough wall - a ring of wall spheres that move rigidly with the drum: they are ordinary particles
  with prescribed motion; :func:`ring_positions` builds the ring and :class:`RigidRotation`
  gives their x, v and ω at time t exactly as LAMMPS's ``fix move rotate`` computes them.

* no wall - pass ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import require

CONVENTIONS = ("exact", "lammps", "liggghts_primitive")


@dataclass(frozen=True)
class WallContacts:
    """Contacts of the candidates with the wall (arrays of shape ``(k,)`` / ``(k, 2)``).

    ``index``: positions of the touching grains in the candidate array passed in; ``xi``: overlap
    (m); ``n``: unit normal into the grain ``(k, 2)``; ``v_wall``: wall velocity at the contact
    ``(k, 2)`` (m/s); ``gap``: distance from the grain centre to the wall surface (m).
    """

    index: np.ndarray
    xi: np.ndarray
    n: np.ndarray
    v_wall: np.ndarray
    gap: np.ndarray


def _rotate(px: float, py: float, x: np.ndarray, y: np.ndarray, sine: float, cosine: float):
    """``Region::rotate`` / ``FixMove`` rotation about (px, py) about +z, in LAMMPS's order.

    a = d = x - p (the axial part is 0 in 2D), b = z × a = (-a_y, a_x),
    x' = p + (a cos + b sin).
    """
    ax = x - px
    ay = y - py
    return px + (ax * cosine + (-ay) * sine), py + (ay * cosine + ax * sine)


@dataclass(frozen=True)
class SmoothDrum:
    """The smooth rotating cylinder (see the module docstring).

    ``R`` (m) drum radius; ``omega`` (rad/s, +z, counter-clockwise positive); ``centre`` (m);
    ``convention`` one of ``"exact"``, ``"lammps"``, ``"liggghts_primitive"``.
    """

    R: float
    omega: float = 0.0
    centre: tuple[float, float] = (0.0, 0.0)
    convention: str = "exact"

    def __post_init__(self) -> None:
        require(np.isfinite(self.R) and self.R > 0.0, "SmoothDrum.R", self.R, "must be > 0 (m)")
        require(np.isfinite(self.omega), "SmoothDrum.omega", self.omega, "must be finite (rad/s)")
        require(
            self.convention in CONVENTIONS,
            "SmoothDrum.convention",
            self.convention,
            f"allowed: {', '.join(CONVENTIONS)}",
        )

    @property
    def R_wall(self) -> float:
        """The signed wall radius LAMMPS uses for the concave drum (``-2 R``)."""
        return -2.0 * self.R

    def gap(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance from centres (x, y) to the wall surface, R - |x - centre| (m)."""
        return self.R - np.sqrt((x - self.centre[0]) ** 2 + (y - self.centre[1]) ** 2)

    def angle(self, step: int, dt: float) -> float:
        """θ_n = Ω (n dt) (rad), LAMMPS's ``variable theta equal ${Ω}*time`` at step n."""
        return self.omega * (step * dt)

    def angular_velocity(self, step: int, dt: float, setup: bool) -> float:
        """The wall's angular velocity used at step n (rad/s).

        ``lammps``: (θ_n - θ_{n-1}) / dt, and 0 during setup; otherwise Ω.
        """
        if self.convention != "lammps":
            return self.omega
        if setup or step <= 0:
            return 0.0
        return (self.angle(step, dt) - self.angle(step - 1, dt)) / dt

    def contacts(
        self,
        x: np.ndarray,
        y: np.ndarray,
        radius: np.ndarray,
        *,
        step: int = 0,
        dt: float = 0.0,
        setup: bool = False,
    ) -> WallContacts:
        """Contacts of grains at (x, y) (m) with radii ``radius`` (m), at step ``step``.

        A grain touches when its centre is inside the drum and its gap is below its radius.
        """
        index, xi, n, vw, gap = self.contact_rows(np.vstack([x, y]), radius, step=step, dt=dt,
                                                  setup=setup)
        if vw is None:
            vw = np.zeros((2, index.size))
        return WallContacts(index, xi, n.T, vw.T, gap)

    def contact_rows(
        self,
        X: np.ndarray,
        radius: np.ndarray,
        *,
        step: int = 0,
        dt: float = 0.0,
        setup: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
        """:meth:`contacts` on component-major positions ``X`` (2, k) (m): ``(index, xi, n,
        v_wall, gap)`` with ``n`` and ``v_wall`` of shape (2, k'), ``v_wall`` None when the wall
        is at rest at this step. Both components go through each operation at once; every
        value is the one the per-component formulas give (the same IEEE operations)."""
        cx, cy = self.centre
        x, y = X[0], X[1]
        lammps = self.convention == "lammps"
        if lammps:
            theta = self.angle(step, dt)
            # inverse transform into the region frame (Region::surface), surface_interior there
            xr, yr = _rotate_fast(cx, cy, x, y, math.sin(-theta), math.cos(-theta))
            d1, d2 = _shift(xr, yr, cx, cy, -1.0)
        else:
            d1, d2 = _shift(x, y, cx, cy, -1.0)
        r = d1 * d1
        r += d2 * d2
        np.sqrt(r, out=r)
        gap = self.R - r
        touch = gap < radius
        touch &= r > 0.0
        touch &= r <= self.R
        index = touch.nonzero()[0]
        r = r.take(index)
        gap = gap.take(index)
        d1 = d1.take(index)
        d2 = d2.take(index)
        if self.convention == "liggghts_primitive":
            # LIGGGHTS's operation order (primitive_wall_definitions.h, fix_wall_gran.cpp):
            # fact = (R - |d|)/|d|, delta = -d fact, en = delta / (R_i - xi)
            fact = self.R - r
            fact /= r
            delx = np.negative(d1, out=d1)
            delx *= fact
            dely = np.negative(d2, out=d2)
            dely *= fact
        else:
            scale = self.R / r
            np.subtract(1.0, scale, out=scale)
            delx = d1
            delx *= scale  # vector from the surface point to the centre
            dely = d2
            dely *= scale
        xg = x.take(index)
        yg = y.take(index)
        if lammps:
            # forward transform of the surface point, delx = xorig - xs (Region::surface)
            xs = xr.take(index)
            xs -= delx
            ys = yr.take(index)
            ys -= dely
            xs, ys = _rotate_fast(cx, cy, xs, ys, math.sin(theta), math.cos(theta))
            delx = np.subtract(xg, xs, out=xs)
            dely = np.subtract(yg, ys, out=ys)
        Rk = radius.take(index)
        xi = Rk - gap
        if self.convention == "liggghts_primitive":
            rinv = np.subtract(Rk, xi, out=Rk)
            np.divide(1.0, rinv, out=rinv)
        else:
            rinv = np.divide(1.0, gap, out=Rk)
        k = index.size
        n = np.empty((2, k))
        np.multiply(delx, rinv, out=n[0])
        np.multiply(dely, rinv, out=n[1])
        w = self.angular_velocity(step, dt, setup)
        vw = None
        if w != 0.0:
            if self.convention == "liggghts_primitive":
                px, py = _shift(xg, yg, cx, cy, -1.0)
            else:  # contact point x_c = x - del, relative to the axis
                px = np.subtract(xg, delx, out=xg)
                py = np.subtract(yg, dely, out=yg)
                px, py = _shift(px, py, cx, cy, -1.0)
            vw = np.empty((2, k))
            np.multiply(py, -w, out=vw[0])  # -(w p_y), exactly
            np.multiply(px, w, out=vw[1])
        return index, xi, n, vw, gap

    def candidate_rows(
        self,
        X6: np.ndarray,
        gap: np.ndarray,
        delta: np.ndarray,
        v_wall: np.ndarray,
        *,
        step: int = 0,
        dt: float = 0.0,
        setup: bool = False,
        work: CandidateWork | None = None,
    ) -> float:
        """The geometry of :meth:`contact_rows` for every grain, touching or not, from the rows
        x, y, y, x, x, y of their centres ``X6`` (6, k) (m): ``gap`` (k,) (m), ``delta`` (2, k),
        the vector from the contact point to the grain's centre (m; the normal is
        n = delta (1/gap) and ξ = R_i - gap), and ``v_wall`` (2, k) (m/s, zero when the wall is
        at rest at this step), written into the given arrays; the caller selects the contacts
        (0 <= gap < R_i). Conventions ``"exact"`` and ``"lammps"``; each value is the one
        :meth:`contact_rows` gives (the same IEEE operations on rows of both components).
        ``work``: optional scratch arrays from :func:`candidate_work` (fastest when ``X6`` is
        its own ``X6`` buffer, whose row views it keeps). Returns the wall's angular velocity
        used (rad/s, :meth:`angular_velocity`)."""
        if self.convention == "liggghts_primitive":
            raise ValueError("SmoothDrum.candidate_rows: conventions exact and lammps only")
        if work is None or work.X6.shape != X6.shape:
            work = candidate_work(X6.shape[1])
        if X6 is not work.X6:
            work.X6[...] = X6
        w = work
        cx, cy = self.centre
        C = None if cx == 0.0 and cy == 0.0 else np.array([[cx], [cy]])
        X = w.X2
        lammps = self.convention == "lammps"
        mul, sub, add = np.multiply, np.subtract, np.add
        Xr4 = None
        if lammps:
            theta = self.omega * (step * dt)  # self.angle(step, dt)
            # into the region frame (Region::surface): _rotate_fast about the centre by -θ
            sine, cosine = math.sin(-theta), math.cos(-theta)
            if C is None:
                # rows x_r, y_r, y_r, x_r: a cos + a_swapped (-sin, sin, sin, -sin)
                Xr4 = mul(w.X4, cosine, out=w.B4)
                w41 = w.w41
                w41[0, 0] = w41[3, 0] = -sine
                w41[1, 0] = w41[2, 0] = sine
                add(Xr4, mul(w.X4s, w41, out=w.T4), out=Xr4)
                D = w.B4_01
            else:
                Xr = _rotate_rows(C, X, sine, cosine)
                D = Xr - C
        else:
            D = X if C is None else X - C
        mul(D, D, out=w.B2)
        r = add(w.B2_0, w.B2_1, out=w.B2_0)
        np.sqrt(r, out=r)
        sub(self.R, r, out=gap)
        scale = np.divide(self.R, r, out=r)
        sub(1.0, scale, out=scale)
        if not lammps:
            Del = mul(D, scale, out=delta)  # from the surface point to the centre
        elif Xr4 is not None:
            # forward transform of the surface point (Region::surface): x - (x_s rotated back)
            S4 = mul(Xr4, scale, out=w.T4)
            sub(Xr4, S4, out=S4)
            sine, cosine = math.sin(theta), math.cos(theta)
            S = mul(w.T4_01, cosine, out=w.T2)
            w21 = w.w21
            w21[0, 0] = -sine
            w21[1, 0] = sine
            add(S, mul(w.T4_23, w21, out=w.B4_01), out=S)
            Del = sub(X, S, out=delta)
        else:
            S = sub(Xr, D * scale, out=Xr)
            S = _rotate_rows(C, S, math.sin(theta), math.cos(theta))
            Del = sub(X, S, out=delta)
        # self.angular_velocity(step, dt, setup)
        if not lammps:
            omega = self.omega
        elif setup or step <= 0:
            omega = 0.0
        else:
            omega = (theta - self.omega * ((step - 1) * dt)) / dt
        if omega != 0.0:
            Pc = sub(X, Del, out=w.T2)  # the contact point
            if C is not None:
                Pc -= C
            # v_wall = (-(ω p_y), ω p_x), exactly: the rows p_y, p_x times (-ω, ω)
            w21 = w.w21
            w21[0, 0] = -omega
            w21[1, 0] = omega
            mul(w.T2_yx, w21, out=v_wall)
        else:
            v_wall.fill(0.0)
        return omega


class CandidateWork:
    """Scratch arrays of :meth:`SmoothDrum.candidate_rows` for ``k`` grains, with the row
    views it uses made once: ``X6`` (6, k) the rows x, y, y, x, x, y of the centres (a caller
    may gather into it), ``B4``, ``T4`` (4, k), ``B2``, ``T2`` (2, k), ``w41`` (4, 1)."""

    __slots__ = (
        "B2",
        "B2_0",
        "B2_1",
        "B4",
        "B4_01",
        "T2",
        "T2_yx",
        "T4",
        "T4_01",
        "T4_23",
        "X2",
        "X4",
        "X4s",
        "X6",
        "w21",
        "w41",
    )

    def __init__(self, k: int) -> None:
        e = np.empty
        self.X6 = e((6, k))
        self.X2, self.X4, self.X4s = self.X6[0:2], self.X6[0:4], self.X6[2:6]
        self.w41 = e((4, 1))
        self.w21 = self.w41[0:2]
        self.B4 = e((4, k))
        self.B4_01 = self.B4[0:2]
        self.T4 = e((4, k))
        self.T4_01, self.T4_23 = self.T4[0:2], self.T4[2:4]
        self.B2 = e((2, k))
        self.B2_0, self.B2_1 = self.B2[0], self.B2[1]
        self.T2 = e((2, k))
        self.T2_yx = self.T2[::-1]


def candidate_work(k: int) -> CandidateWork:
    """Scratch arrays of :meth:`SmoothDrum.candidate_rows` for ``k`` grains."""
    return CandidateWork(k)


def _rotate_rows(C: np.ndarray | None, X: np.ndarray, sine: float, cosine: float) -> np.ndarray:
    """:func:`_rotate_fast` on component-major rows ``X`` (2, k) about the column ``C`` (2, 1)
    (None: the origin): x' = a_x cos + a_y (-sin), y' = a_y cos + a_x sin, a = X - C, then + C."""
    A = X if C is None else X - C
    out = A * cosine
    out[0] += A[1] * (-sine)
    out[1] += A[0] * sine
    if C is not None:
        out += C
    return out


def _shift(x: np.ndarray, y: np.ndarray, cx: float, cy: float, sign: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """(x + sign cx, y + sign cy); x and y themselves about a centre at the origin (adding or
    subtracting 0.0 changes no value but the sign of a zero)."""
    if cx == 0.0 and cy == 0.0:
        return x, y
    if sign < 0:
        return x - cx, y - cy
    return x + cx, y + cy


def _rotate_fast(px: float, py: float, x: np.ndarray, y: np.ndarray, sine: float, cosine: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_rotate` with fewer temporaries: (-a_y) sin is a_y (-sin) exactly, and the centre
    is added last as there (skipped for a centre at the origin, see :func:`_shift`)."""
    ax, ay = _shift(x, y, px, py, -1.0)
    xr = ax * cosine
    xr += ay * (-sine)
    yr = ay * cosine
    yr += ax * sine
    if px == 0.0 and py == 0.0:
        return xr, yr
    xr += px
    yr += py
    return xr, yr


def ring_positions(
    R_drum: float, r_wall: float, count: int, centre: tuple[float, float] = (0.0, 0.0)
) -> np.ndarray:
    """Centres (m) of ``count`` wall spheres of radius ``r_wall`` whose inner edges touch R_drum.

    The centres lie on the circle of radius R_drum + r_wall, evenly spaced, the first on +x.
    Neighbours overlap when 2 (R_drum + r_wall) sin(π/count) < 2 r_wall (a closed rough wall).
    """
    require(count >= 3, "count", count, "must be >= 3")
    require(r_wall > 0.0, "r_wall", r_wall, "must be > 0 (m)")
    phi = 2.0 * np.pi * np.arange(count) / count
    rc = R_drum + r_wall
    return np.column_stack([centre[0] + rc * np.cos(phi), centre[1] + rc * np.sin(phi)])


@dataclass(frozen=True)
class RigidRotation:
    """Prescribed rigid rotation of some particles about ``centre`` at ``omega`` (rad/s, +z).

    At time t = n dt (``FixMove::initial_integrate``, style rotate, LAMMPS's operation order):
    arg = Ω t, d = x0 - P, x = P + (d cos(arg) + (z × d) sin(arg)), v = Ω z × (x - P), ω = Ω.
    ``x0`` (k, 2) are the positions at t = 0. In LAMMPS Ω = 2π/period (``fix move rotate``'s
    period argument), so pass ``omega = 2 * math.pi / period`` to match it bit for bit.
    """

    index: np.ndarray
    x0: np.ndarray
    omega: float
    centre: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        require(np.isfinite(self.omega), "RigidRotation.omega", self.omega, "must be finite")
        require(
            np.asarray(self.x0).shape == (np.asarray(self.index).size, 2),
            "RigidRotation.x0.shape",
            np.asarray(self.x0).shape,
            "must be (len(index), 2)",
        )

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """(x, y, vx, vy, ω) of the particles at time t (m, m/s, rad/s)."""
        arg = self.omega * t
        s, c = math.sin(arg), math.cos(arg)
        px, py = self.centre
        ax = self.x0[:, 0] - px
        ay = self.x0[:, 1] - py
        dx = ax * c + (-ay) * s
        dy = ay * c + ax * s
        return px + dx, py + dy, self.omega * (-dy), self.omega * dx, self.omega
