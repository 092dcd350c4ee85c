"""Contact laws as pure functions of arrays of contacts (SI units throughout).

Every law has the same signature::

    law(xi, n, v_ij, omega_i, omega_j, R_i, R_j, m_eff, R_eff, params, *, wall=False, powers=False)
        -> ContactForces

with, per contact k (all arrays of shape ``(k,)`` unless noted; scalars broadcast):

``xi``       overlap ξ = R_i + R_j - |r_i - r_j| (m), > 0 for a contact; for a wall contact
             ξ = R_i - (distance from the centre of i to the wall surface).
``n``        unit normal from j to i, shape ``(k, 2)`` (for a wall: from the wall into the grain).
``v_ij``     relative velocity of the centres v_i - v_j, shape ``(k, 2)`` (m/s); for a wall
             v_j is the wall's velocity at the contact (see ``walls.py``).
``omega_i``, ``omega_j``  angular velocities about z (rad/s), or ``None`` when the scene has no
             rotational degrees of freedom (then no rotational term is computed); ``omega_j`` is
             ``None`` for a wall.
``R_i``, ``R_j``  radii (m); for a wall ``R_j`` is the wall's signed radius as the engine defines
             it (LAMMPS region cylinder, inside: ``-2 R_drum``); only ``lammps`` uses it (through
             ``R_eff``, see :func:`wall_effective_radius`).
``m_eff``    effective mass (kg): m_i m_j / (m_i + m_j) for a pair, m_i for a wall.
``R_eff``    effective radius (m): :func:`effective_radius` for a pair,
             :func:`wall_effective_radius` for a wall.
``params``   a frozen parameter dataclass of the law (fields may be per-contact arrays).
``wall``     True for grain-wall contacts (changes the torque arm of ``lammps``).
``powers``   also return the dissipated powers (energy bookkeeping).

Conventions: the tangent is t = z × n = (-n_y, n_x); ``F_n`` is the normal force on i along n
(positive = repulsive), ``F_t`` the tangential force on i along t; the force on i is
F_n n + F_t t and the force on j is its negative. The relative tangential surface velocity is

    v_t = v_ij · t - (a_i ω_i + a_j ω_j)

with the law's "velocity arms" a (R for ``paper`` and ``lammps``, R - ξ/2 for ``liggghts``). The
normal relative velocity ``vnnr = v_ij · n`` is negative on approach (LAMMPS's ``vnnr``);
the paper's approach-positive v_n is ``-vnnr``.

Each law's normal-force floor (``params.floor``): ``"none"`` leaves an attractive total normal
force (elastic + dashpot) as it is; ``"zero"`` clamps a negative total to 0 (LAMMPS
``limit_damping``, LIGGGHTS ``limitForce on``: both clamp the total normal force, and the
Coulomb cap μ|F_n| then uses the clamped value, so an unloaded contact has no friction either).

Formulas for the engine laws follow the engines' source (LAMMPS 22 Jul 2025 ``granular_model.cpp``,
``gran_sub_mod_{normal,damping,tangential}.cpp``; LIGGGHTS-PUBLIC 3.8
``normal_model_hertz_stiffness.h``, ``tangential_model_no_history.h``) and were checked against the
engines to round-off (``docs/engines.md``; ``tests/reference_impl/test_lammps_agreement.py``).
Operations are ordered as the engines order them where that is cheap (e.g. LAMMPS's
``F = (K a) ξ`` with ``a = sqrt(ξ R_eff)``), so forces agree to the last bits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np

from .errors import require

FLOORS = ("none", "zero")

Array = np.ndarray


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class ContactForces:
    """Forces of one law on a batch of contacts (arrays of shape ``(k,)``).

    ``F_n``: total normal force on i along n (N), after the floor.
    ``F_n_elastic``: its elastic part (N).
    ``F_t``: tangential force on i along t = z × n (N), ``None`` if the law has no tangential force.
    ``torque_i``, ``torque_j``: torques about z on i and j (N m), ``None`` without tangential force
    (``torque_j`` is ``None`` for walls).
    ``sliding``: bool, True where the Coulomb cap μ|F_n| binds (``None`` without tangential force).
    ``P_normal``: power dissipated by the normal force (W, >= 0): -(F_n - F_n_elastic) vnnr, i.e.
    the dashpot plus the elastic energy lost when the floor clamps (``None`` unless ``powers``).
    ``P_tangential``: power dissipated by the tangential force (W):
    -(F_t v_ij·t + τ_i ω_i + τ_j ω_j), the true mechanical power of the pair of torques and forces
    (it differs from -F_t v_t when the torque arm differs from the velocity arm, as in ``lammps``).
    ``F_t_x``, ``F_t_y``: the tangential force on i as a vector (N), for a law that forms it as
    one (``lammps``: f_s = -(min(..)/|v_tr|) v_tr with v_tr the relative surface velocity as a
    vector); then ``F_t`` is its component along t and the force on i is
    F_n n + (F_t_x, F_t_y), which is what the engine adds (``None`` for the scalar laws).
    """

    F_n: Array
    F_n_elastic: Array
    F_t: Array | None = None
    torque_i: Array | None = None
    torque_j: Array | None = None
    sliding: Array | None = None
    P_normal: Array | None = None
    P_tangential: Array | None = None
    F_t_x: Array | None = None
    F_t_y: Array | None = None


# --------------------------------------------------------------------------- parameters


def _check_nonneg(obj: object, name: str, value: Any) -> None:
    arr = np.asarray(value, dtype=float)
    require(bool(np.all(np.isfinite(arr))), f"{type(obj).__name__}.{name}", value, "must be finite")
    require(bool(np.all(arr >= 0.0)), f"{type(obj).__name__}.{name}", value, "must be >= 0")


def _check_floor(obj: object, floor: str) -> None:
    require(floor in FLOORS, f"{type(obj).__name__}.floor", floor, f"allowed: {', '.join(FLOORS)}")


def _any_positive(*values: Any) -> bool:
    return all(bool(np.any(np.asarray(v) > 0.0)) for v in values)


class _Params:
    """Common validation: every numeric field is finite and >= 0; ``floor`` is known.

    ``tangential`` and ``damping`` (is any coefficient of that part positive?) are computed once
    per object (``cached_property``), so the laws skip inactive parts at no per-call cost.
    """

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.name == "floor":
                _check_floor(self, value)
            else:
                _check_nonneg(self, f.name, value)


@dataclass(frozen=True)
class PaperParams(_Params):
    """The paper's sphere law (Pöschel & Buchholtz 1995, eqs. 2-8, as read in docs/physics.md).

    ``Y`` (N/m^1.5) Hertz prefactor, ``gamma_n`` (1/s) normal dashpot per unit effective mass,
    ``gamma_s`` (1/s) shear damping per unit effective mass, ``mu`` Coulomb coefficient.
    """

    Y: Any
    gamma_n: Any
    gamma_s: Any
    mu: Any
    floor: str = "none"

    @cached_property
    def tangential(self) -> bool:
        return _any_positive(self.gamma_s, self.mu)

    @cached_property
    def damping(self) -> bool:
        return _any_positive(self.gamma_n)


@dataclass(frozen=True)
class LammpsParams(_Params):
    """LAMMPS ``pair_style granular`` / ``fix wall/gran/region granular``::

        hertz K eta damping mass_velocity tangential linear_nohistory x_t mu [limit_damping]

    ``K`` (N/m^2): F_el = K sqrt(R_eff ξ) ξ (so K = Y / sqrt(R_eff) reproduces the paper's Y ξ^1.5);
    ``eta`` (1/s): F_damp = -eta m_eff vnnr; ``x_t`` (dimensionless): tangential damping
    x_t eta m_eff (so x_t = gamma_s / gamma_n); ``mu``: Coulomb cap on the TOTAL normal force.
    ``floor="zero"`` is ``limit_damping``. A wall needs its own K (its R_eff differs).
    """

    K: Any
    eta: Any
    x_t: Any
    mu: Any
    floor: str = "none"

    @cached_property
    def tangential(self) -> bool:
        return _any_positive(self.x_t, self.eta, self.mu)

    @cached_property
    def damping(self) -> bool:
        return _any_positive(self.eta)


@dataclass(frozen=True)
class LiggghtsParams(_Params):
    """LIGGGHTS ``pair_style gran model hertz/stiffness tangential no_history`` (kt = 0)::

        F_n   = kn s ξ - gamman s m_eff vnnr,          s = sqrt(R* ξ)
        F_t   = -min(mu |F_n|, gammat s m_eff |v_t|) sign(v_t)

    ``kn`` (N/m^2), ``gamman`` and ``gammat`` (1/(s m): the dashpots are gamman s m_eff and
    gammat s m_eff in kg/s), ``mu`` (``coefficientFriction``). Contact radius R - ξ/2 in v_t and in
    the torque arm (pairs and walls); for a wall R* = R_i and m_eff = m_i.
    ``floor="zero"`` is ``limitForce on``.
    """

    kn: Any
    gamman: Any
    gammat: Any
    mu: Any
    floor: str = "none"

    @cached_property
    def tangential(self) -> bool:
        return _any_positive(self.gammat, self.mu)

    @cached_property
    def damping(self) -> bool:
        return _any_positive(self.gamman)


@dataclass(frozen=True)
class LinearParams(_Params):
    """The paper's clump contact law (eq. 12, docs/physics.md): F_n = Y ξ + gamma_n m_eff v_n.

    ``Y`` (N/m), ``gamma_n`` (1/s). No tangential force at all, no torque. LAMMPS:
    ``hooke Y gamma_n damping mass_velocity tangential linear_nohistory 0 0``.
    """

    Y: Any
    gamma_n: Any
    floor: str = "none"

    @cached_property
    def tangential(self) -> bool:
        return False

    @cached_property
    def damping(self) -> bool:
        return _any_positive(self.gamma_n)


# --------------------------------------------------------------------------- combining rules


def effective_radius(R_i: Array, R_j: Array) -> Array:
    """R_eff = R_i R_j / (R_i + R_j) (m), LAMMPS's ``Reff = radi * radj / radsum``."""
    return R_i * R_j / (R_i + R_j)


def effective_mass(m_i: Array, m_j: Array) -> Array:
    """m_eff = m_i m_j / (m_i + m_j) (kg); an infinite mass (a wall sphere) gives the other mass."""
    m_i = np.asarray(m_i, dtype=float)
    m_j = np.asarray(m_j, dtype=float)
    with np.errstate(invalid="ignore"):
        out = m_i * m_j / (m_i + m_j)
    out = np.where(np.isinf(m_i), m_j, out)
    return np.where(np.isinf(m_j), m_i, out)


def wall_effective_radius(law: str, R_i: Array, R_wall: float) -> Array:
    """Effective radius of a grain-wall contact as each engine defines it (m).

    ``lammps``: R_i R_w / (R_i + R_w) with the region's signed radius R_w (``-2 R_drum`` inside a
    cylinder; 0 for a flat wall gives R_i) - for the concave drum R·2R_c/(2R_c - R).
    ``liggghts``: R* = R_i. ``paper``, ``linear``: R_i (unused by those laws).
    """
    R_i = np.asarray(R_i, dtype=float)
    if law == "lammps" and R_wall != 0.0:
        return R_i * R_wall / (R_i + R_wall)
    return R_i.copy()


# --------------------------------------------------------------------------- helpers


def _cols(a: Array) -> tuple[Array, Array]:
    return a[:, 0], a[:, 1]


def _floor(F: Array, floor: str) -> Array:
    if floor == "zero":
        return np.maximum(F, 0.0)
    return F


def _coulomb(v_t: Array, cap: Array, gamma: Array) -> tuple[Array, Array]:
    """F_t = -sign(v_t) min(gamma |v_t|, cap) and the mask where the cap binds."""
    speed = np.abs(v_t)
    visc = gamma * speed
    sliding = visc > cap
    F_t = np.minimum(cap, visc)
    F_t *= np.sign(v_t)
    np.negative(F_t, out=F_t)
    return F_t, sliding


def _tangential_power(
    F_t: Array,
    vt_trans: Array,
    tq_i: Array,
    tq_j: Array | None,
    omega_i: Array | None,
    omega_j: Array | None,
) -> Array:
    P = F_t * vt_trans
    if omega_i is not None:
        P += tq_i * omega_i
        if omega_j is not None and tq_j is not None:
            P += tq_j * omega_j
    np.negative(P, out=P)
    return P


def _spin(arm_i: Array, omega_i: Array | None, arm_j: Array, omega_j: Array | None) -> Array | None:
    """a_i ω_i + a_j ω_j (m/s), or None without rotation."""
    if omega_i is None:
        return None
    w = arm_i * omega_i
    if omega_j is not None:
        w = w + arm_j * omega_j
    return w


# --------------------------------------------------------------------------- laws


def paper(
    xi: Array,
    n: Array,
    v_ij: Array,
    omega_i: Array | None,
    omega_j: Array | None,
    R_i: Array,
    R_j: Array,
    m_eff: Array,
    R_eff: Array,
    params: PaperParams,
    *,
    wall: bool = False,
    powers: bool = False,
) -> ContactForces:
    """The paper's sphere law (Pöschel & Buchholtz 1995, eqs. 2-8; reading of docs/physics.md).

    F_n = Y ξ^{3/2} + gamma_n m_eff v_n,   v_n = -(v_ij · n) (approach positive; dissipative),
    F_t = -sign(v_t) min(gamma_s m_eff |v_t|, mu |F_n|),   v_t = v_ij · t - (R_i ω_i + R_j ω_j),
    τ_i = -R_i F_t,  τ_j = -R_j F_t  (both torques with the same sign; torque arm R).

    Units: Y N/m^1.5, gamma_n and gamma_s 1/s, forces N, torques N m. With arm R total angular
    momentum changes by -ξ F_t per contact (d/dt Σ L = -Σ ξ F_t); the engines' arm R - ξ/2
    conserves it. ``R_eff`` is not used.
    """
    nx, ny = _cols(n)
    vx, vy = _cols(v_ij)
    vnnr = vx * nx + vy * ny
    F_el = params.Y * xi * np.sqrt(xi)
    F = F_el - (params.gamma_n * m_eff) * vnnr if params.damping else F_el
    F = _floor(F, params.floor)
    P_n = -(F - F_el) * vnnr if powers else None
    if not params.tangential:
        return ContactForces(F, F_el, P_normal=P_n)
    vt_trans = vy * nx - vx * ny
    spin = _spin(R_i, omega_i, R_j, omega_j)
    v_t = vt_trans if spin is None else vt_trans - spin
    F_t, sliding = _coulomb(v_t, params.mu * np.abs(F), params.gamma_s * m_eff)
    tq_i = -R_i * F_t
    tq_j = None if wall else -R_j * F_t
    P_t = _tangential_power(F_t, vt_trans, tq_i, tq_j, omega_i, omega_j) if powers else None
    return ContactForces(F, F_el, F_t, tq_i, tq_j, sliding, P_n, P_t)


def lammps(
    xi: Array,
    n: Array,
    v_ij: Array,
    omega_i: Array | None,
    omega_j: Array | None,
    R_i: Array,
    R_j: Array,
    m_eff: Array,
    R_eff: Array,
    params: LammpsParams,
    *,
    wall: bool = False,
    powers: bool = False,
) -> ContactForces:
    """LAMMPS ``granular``: hertz + damping mass_velocity + tangential linear_nohistory.

    a = sqrt(ξ R_eff) (contact radius), F_el = K a ξ, F_damp = -eta m_eff vnnr,
    F_n = F_el + F_damp (clamped at 0 with ``floor="zero"`` = ``limit_damping``).
    Tangential, in LAMMPS's vector form (``GranularModel::calculate_forces``)::

        v_t   = v_ij - vnnr n                      (a vector)
        w     = R_i ω_i + R_j ω_j                  (velocity arm R, also at the wall: R_i ω_i)
        v_tr  = v_t - w ẑ × n = (v_t,x + w n_y, v_t,y - w n_x),   v_rel = |v_tr|
        f_s   = -(min(mu |F_n|, x_t eta m_eff v_rel) / v_rel) v_tr   (0 when v_rel = 0)
        τ_i   = -(n_x f_s,y - n_y f_s,x) (R_i - ξ/2),  τ_j likewise with R_j - ξ/2 (pairs);
                arm R_i at a wall

    (the cap is on the TOTAL normal force). The force on i is F_n n + f_s (``F_t_x``,
    ``F_t_y``); ``F_t`` = f_s · t reports its tangential component. The same law computed as a
    scalar along t rounds differently when v_ij is nearly normal (measured at the smooth wall:
    57 ε Σ|F| against LAMMPS; the vector form: < 1 ε).

    Units: K N/m^2, eta 1/s, x_t and mu dimensionless. Source: ``GranularModel::calculate_forces``,
    ``GranSubModNormalHertz``, ``GranSubModDampingMassVelocity``,
    ``GranSubModTangentialLinearNoHistory`` (LAMMPS 22 Jul 2025). Wall: ``R_eff`` from
    :func:`wall_effective_radius` (region radius -2 R_drum), ``m_eff = m_i``. The tangential damping
    is x_t·eta: with eta = 0 there is no tangential force either. Conserves total angular momentum
    (pairs) to round-off.
    """
    nx, ny = _cols(n)
    vx, vy = _cols(v_ij)
    vnnr = vx * nx + vy * ny
    F_el = params.K * np.sqrt(xi * R_eff) * xi
    if params.damping:
        dp = params.eta * m_eff
        F = F_el + (-dp) * vnnr
    else:
        dp = None
        F = F_el
    F = _floor(F, params.floor)
    P_n = -(F - F_el) * vnnr if powers else None
    if not params.tangential or dp is None:
        return ContactForces(F, F_el, P_normal=P_n)
    # v_t = v_r - (v_r . n) n, then v_tr = v_t - w z x n (LAMMPS: sub3, scaleadd3, cross3, len3)
    vtx = vx - vnnr * nx
    vty = vy - vnnr * ny
    spin = _spin(R_i, omega_i, R_j, omega_j)
    if spin is not None:
        vtx = vtx + spin * ny
        vty = vty - spin * nx
    vrel = np.sqrt(vtx * vtx + vty * vty)
    cap = params.mu * np.abs(F)
    fsmag = (params.x_t * dp) * vrel
    sliding = fsmag > cap
    # Ft = min(cap, fsmag) / vrel, 0 where vrel = 0 (there fsmag = 0, so min(cap, fsmag) = 0)
    Ft = np.minimum(cap, fsmag)
    np.divide(Ft, vrel, out=Ft, where=vrel != 0.0)
    np.negative(Ft, out=Ft)  # LAMMPS: scale3(-Ft, vtr, fs)
    fsx = Ft * vtx
    fsy = Ft * vty
    F_t = fsy * nx - fsx * ny
    cr = -(nx * fsy - ny * fsx)
    if wall:
        tq_i = cr * R_i
        tq_j = None
    else:
        half = 0.5 * xi
        tq_i = cr * (R_i - half)
        tq_j = cr * (R_j - half)
    P_t = None
    if powers:
        P_t = fsx * vx + fsy * vy
        if omega_i is not None:
            P_t = P_t + tq_i * omega_i
            if omega_j is not None and tq_j is not None:
                P_t = P_t + tq_j * omega_j
        P_t = -P_t
    return ContactForces(F, F_el, F_t, tq_i, tq_j, sliding, P_n, P_t, fsx, fsy)


def liggghts(
    xi: Array,
    n: Array,
    v_ij: Array,
    omega_i: Array | None,
    omega_j: Array | None,
    R_i: Array,
    R_j: Array,
    m_eff: Array,
    R_eff: Array,
    params: LiggghtsParams,
    *,
    wall: bool = False,
    powers: bool = False,
) -> ContactForces:
    """LIGGGHTS ``hertz/stiffness`` (kt = 0) + ``tangential no_history``.

    s = sqrt(R* ξ), F_n = kn s ξ - gamman s m_eff vnnr (clamped at 0 with ``floor="zero"`` =
    ``limitForce on``), c_i = R_i - ξ/2 (contact radius; pairs and walls),
    v_t = v_ij · t - (c_i ω_i + c_j ω_j),
    F_t = -sign(v_t) min(mu |F_n|, gammat s m_eff |v_t|),  τ_i = -c_i F_t,  τ_j = -c_j F_t.

    Units: kn N/m^2, gamman and gammat 1/(s m) (dashpot coefficients gamman s m_eff in kg/s).
    Source: LIGGGHTS-PUBLIC 3.8 ``normal_model_hertz_stiffness.h``,
    ``tangential_model_no_history.h``,
    ``surface_model_default.h`` (contact radius). Wall: R* = R_i (pass ``R_eff = R_i``),
    m_eff = m_i. Conserves total angular momentum (pairs).
    """
    nx, ny = _cols(n)
    vx, vy = _cols(v_ij)
    vnnr = vx * nx + vy * ny
    s = np.sqrt(R_eff * xi)
    F_el = (s * params.kn) * xi
    F = F_el - (s * m_eff * params.gamman) * vnnr if params.damping else F_el
    F = _floor(F, params.floor)
    P_n = -(F - F_el) * vnnr if powers else None
    if not params.tangential:
        return ContactForces(F, F_el, P_normal=P_n)
    half = 0.5 * xi
    c_i = R_i - half
    c_j = None if wall else R_j - half
    vt_trans = vy * nx - vx * ny
    spin = _spin(c_i, omega_i, c_j if c_j is not None else 0.0, omega_j)
    v_t = vt_trans if spin is None else vt_trans - spin
    F_t, sliding = _coulomb(v_t, params.mu * np.abs(F), s * m_eff * params.gammat)
    tq_i = -F_t * c_i
    tq_j = None if c_j is None else -F_t * c_j
    P_t = _tangential_power(F_t, vt_trans, tq_i, tq_j, omega_i, omega_j) if powers else None
    return ContactForces(F, F_el, F_t, tq_i, tq_j, sliding, P_n, P_t)


def linear(
    xi: Array,
    n: Array,
    v_ij: Array,
    omega_i: Array | None,
    omega_j: Array | None,
    R_i: Array,
    R_j: Array,
    m_eff: Array,
    R_eff: Array,
    params: LinearParams,
    *,
    wall: bool = False,
    powers: bool = False,
) -> ContactForces:
    """The clumps' contact law (paper eq. 12): F_n = Y ξ + gamma_n m_eff v_n, no tangential force.

    v_n = -(v_ij · n) (approach positive). Units: Y N/m, gamma_n 1/s. LAMMPS
    ``hooke Y gamma_n damping mass_velocity tangential linear_nohistory 0 0`` computes
    F = Y ξ + (-(gamma_n m_eff)) vnnr in this order. No torque, ω unused.
    """
    nx, ny = _cols(n)
    vx, vy = _cols(v_ij)
    vnnr = vx * nx + vy * ny
    F_el = params.Y * xi
    F = F_el + (-(params.gamma_n * m_eff)) * vnnr if params.damping else F_el
    F = _floor(F, params.floor)
    P_n = -(F - F_el) * vnnr if powers else None
    return ContactForces(F, F_el, P_normal=P_n)


# --------------------------------------------------------------------------- elastic energy


def elastic_energy(law: str, xi: Array, R_eff: Array, params: Any) -> Array:
    """Elastic energy stored in each contact (J), the potential of F_el (needed for energy checks).

    ``paper``: 2/5 Y ξ^{5/2}; ``lammps``: 2/5 K sqrt(R_eff) ξ^{5/2}; ``liggghts``:
    2/5 kn sqrt(R*) ξ^{5/2}; ``linear``: 1/2 Y ξ^2.
    """
    xi = np.asarray(xi, dtype=float)
    if law == "paper":
        return 0.4 * params.Y * xi**2.5
    if law == "lammps":
        return 0.4 * params.K * np.sqrt(R_eff) * xi**2.5
    if law == "liggghts":
        return 0.4 * params.kn * np.sqrt(R_eff) * xi**2.5
    if law == "linear":
        return 0.5 * params.Y * xi**2
    require(False, "law", law, f"allowed: {', '.join(LAWS)}")
    raise AssertionError  # pragma: no cover


LawFn = Callable[..., ContactForces]

LAWS: dict[str, LawFn] = {"paper": paper, "lammps": lammps, "liggghts": liggghts, "linear": linear}
PARAMS: dict[str, type] = {
    "paper": PaperParams,
    "lammps": LammpsParams,
    "liggghts": LiggghtsParams,
    "linear": LinearParams,
}


def law_name(params: Any) -> str:
    """The law a parameter object belongs to (``"paper"``, ``"lammps"``, ...)."""
    for name, cls in PARAMS.items():
        if isinstance(params, cls):
            return name
    require(
        False,
        "params",
        type(params).__name__,
        f"allowed: {', '.join(c.__name__ for c in PARAMS.values())}",
    )
    raise AssertionError  # pragma: no cover


def get_law(params: Any) -> LawFn:
    """The law function for a parameter object."""
    return LAWS[law_name(params)]
