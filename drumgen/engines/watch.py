"""The runtime watch: every engine run is checked while it runs, and stopped at the first state
that is not physical.

Checks on a state (per-atom arrays ``id type radius mass x y vx vy omegaz``, in SI), in this
order; the first violation is returned as one line naming the step, the grain (atom id) and the
quantity:

1. **finite**: x, y, vx, vy, ω_z of every atom are finite (no NaN, no ±inf);
2. **inside**: every grain (not a wall sphere) within ``R_drum − R_i + f_wall R_i`` of the drum
   axis (``f_wall`` = :data:`WALL_FRACTION`); without a wall, inside the box the engines
   simulate (the drum's square); a dump that lost atoms fails here;
3. **overlap**: no grain–grain or grain–wall-sphere overlap ``R_i + R_j − d`` deeper than
   ``f_overlap min(R_i, R_j)`` (``f_overlap`` = :data:`OVERLAP_FRACTION`); spheres of one clump
   and pairs of wall spheres are skipped (they overlap by construction);
4. **energy**: the kinetic energy (translation + rotation, I = k m R², mobile grains) stays
   within the work put in:

       KE(t) ≤ (1 + ε_rel) [KE(0) + E_el(0) + (PE(0) − PE(t)) + W_wall(t)] + ε_abs

   with E_el(0) the elastic energy stored at the start (:func:`initial_elastic_energy`): the
   contacts' (:func:`contact_energy`: 2/5 Y ξ^{5/2} for the Hertz laws, ½ Y ξ² for the linear
   law, the wall's Y for wall contacts; for deformable clumps also the contacts between spheres
   of one grain, which the engines keep) and the clump springs' (:func:`spring_energy`:
   ½ α (r − C)², rest lengths C from each grain's rest shape, :func:`clump_springs`, as the
   engines set them); PE = Σ m g y (gravity along −y); and W_wall the work of a moving wall:
   the energy ledger's exact value where the engine keeps one (the reference), else a bound
   integrated over the watched states by the trapezoid rule, P_wall ≤ |Ω| R_w Σ c |F_n| over
   wall contacts (smooth wall: c = μ_wall, only friction does work on a wall moving
   tangentially; rough wall: c = 1 + μ_wall, R_w the ring radius), |F_n| from the state's
   overlaps and normal velocities (elastic + dashpot), times :data:`WALL_WORK_SAFETY` for the
   sampling. A drum at rest does no work (W_wall = 0). Every other term of the energy balance
   (elastic energy at t, dissipation) is ≥ 0, so the inequality holds for an exact integration.

   ε_rel = :data:`ENERGY_REL_FLOOR` + ε_int(ω dt) (:func:`integrator_energy_error`), the
   integrator's bounded energy error at the run's dt, with ω the dt guard's stiffest mode (the
   largest ``spring`` rate of :func:`drumgen.model.effects.critical_time_step` on the start state):
   velocity Verlet conserves a shadow energy exactly on a linear mode, H̃ = ½ m v² + ½ k x²
   (1 − (ω dt)²/4), so the true energy oscillates between H̃ and H̃ / (1 − (ω dt)²/4); a contact
   that opens at another phase than it closed keeps up to half that range,
   ε_int = (ω dt)² / (8 (1 − (ω dt)²/4)) ≈ (ω dt)²/8, of the energy it held (bounded by the
   budget). Gear: (ω dt)²/8 inside its stability interval (an upper estimate: its measured
   per-collision gains are below it). Beyond the integrator's interval (ω dt ≥ c_spring: a
   run forced past the guard) the error is unbounded and ε_int = 0.
   ε_abs = :data:`ENERGY_ABS_FRACTION` × E_scale,
   E_scale = KE(0) + E_el(0) + M g 2 R_drum + ½ M (Ω R_drum)² (+ :data:`ENERGY_FLOOR_J`).

For the deck engines (LAMMPS, LIGGGHTS) :class:`EngineMonitor` follows the run from its output:
every screen line is offered to it; thermo rows are checked for NaN/inf in any column, and the
dump file is tailed (complete frames only, parsed as they are flushed) and each new frame goes
through the checks above (a resumed run's from the dump's size at its start: the earlier
frames were checked by the runs that wrote them, and its energy budget starts at its first
frame, the restart's state, :meth:`Watch.rebase`). On a violation the engine process is
stopped. LAMMPS's own lost-atom
check stays on (``thermo_modify lost error`` is LAMMPS's default; the LIGGGHTS deck sets it):
an atom leaving the box is a LAMMPS ``ERROR``.

The thresholds and what was checked go into the run manifest under ``watch``
(:meth:`Watch.describe`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.dumps.tail import DumpTail
from drumgen.model import effects as physics
from drumgen.model.bonds import clump_bonds
from drumgen.model.rough_wall import pocket_radius_of, ring_count
from drumgen.scene import derived
from reference_impl.neighbours import cell_list_pairs

if TYPE_CHECKING:
    from drumgen.model.packing import Packing
    from drumgen.scene import Scene

#: Deepest allowed overlap, as a fraction of the smaller radius. The paper's beds overlap by
#: ~1-3 % of a radius and the hard cases reach 10-20 % on purpose; beyond a quarter of a radius
#: the contact laws (small-overlap Hertz) no longer describe anything physical.
OVERLAP_FRACTION = 0.25

#: How far beyond R_drum − R_i a grain's centre may be, as a fraction of its radius: a wall
#: overlap deeper than the pair limit above.
WALL_FRACTION = 0.25

#: Relative tolerance of the energy check on top of the integrator's own bounded error
#: (:func:`integrator_energy_error`): what that term does not cover — contacts deeper (stiffer)
#: than the guard's linearisation, the deck engines' approximations of the laws. A gain of
#: 1 % of the whole budget beyond the integrator's error is an instability, not round-off.
ENERGY_REL_FLOOR = 0.01

#: Absolute tolerance of the energy check, as a fraction of the energy scale (round-off of sums
#: of ~1e3 terms of that scale is ~1e-13 of it; 1e-9 leaves a wide margin).
ENERGY_ABS_FRACTION = 1e-9

#: Smallest absolute energy tolerance (J), for a system with no energy at all (grains at rest,
#: no gravity): far below any kinetic energy an engine can represent for grains of 1e-12 kg
#: moving at 1e-9 m/s (5e-31 J).
ENERGY_FLOOR_J = 1e-30

#: Factor on the sampled wall-work bound: the trapezoid rule over watched states can miss a
#: peak of the wall force between two states.
WALL_WORK_SAFETY = 2.0

#: The reference engine checks its state at least every this many steps.
WATCH_EVERY = 100

#: The deck engines' dump is polled at most this often (s) while output lines arrive.
POLL_S = 0.2

PREFIX = "watch"


class WatchStop(Exception):
    """Raised inside a run loop to stop it at a violation; ``str(exc)`` is the message."""


@dataclass(frozen=True)
class Thresholds:
    """The watch's limits (see the module docstring): fractions of a radius, the relative
    energy tolerance's floor (the integrator's term is added per run), the absolute energy
    tolerance, the wall-work safety factor."""

    overlap_fraction: float = OVERLAP_FRACTION
    wall_fraction: float = WALL_FRACTION
    energy_rel_floor: float = ENERGY_REL_FLOOR
    energy_abs_fraction: float = ENERGY_ABS_FRACTION
    energy_floor_J: float = ENERGY_FLOOR_J
    wall_work_safety: float = WALL_WORK_SAFETY


@dataclass(frozen=True)
class Geometry:
    """What the checks need from a scene (SI): drum radius R (m), wall kind, Ω (rad/s), the box
    (3, 2) of the engines (m), g (m/s², along −y; 0 when gravity is off), the law's Y for pairs
    and the wall (N/m^1.5, or N/m for ``linear``), normal dashpots γ_N (1/s), wall friction μ,
    the inertia factor k (I = k m R²), the rough wall's ring radius (m) and wall types."""

    drum_radius: float
    wall: str
    omega: float
    box: np.ndarray
    gravity: float
    linear: bool
    youngs: float
    gamma_n: float
    wall_youngs: float
    wall_gamma_n: float
    wall_mu: float
    inertia_factor: float
    ring_radius: float
    wall_types: tuple[int, ...]
    wall_sphere_radius: float = 0.0
    ring_count: int = 0

    def outer_limit(self, radius: np.ndarray) -> np.ndarray:
        """The contact-free outer limit (m) of grain centres of radius ``radius`` (m): R − R_i
        for the smooth wall, the bottom of the pockets between wall spheres for the rough one
        (:mod:`drumgen.model.rough_wall`; ``inf`` where a grain fits through a gap)."""
        smooth = self.drum_radius - radius
        if self.wall != "rough" or self.ring_count == 0:
            return smooth

        return np.maximum(smooth, pocket_radius_of(self.ring_radius, self.wall_sphere_radius,
                                                   self.ring_count, radius))

    @classmethod
    def from_scene(cls, scene: Scene, box: np.ndarray, wall_types: tuple[int, ...] = ()
                   ) -> Geometry:
        eff = physics.active_effects(scene)
        wc = scene.drum.wall_contact
        c = scene.contact
        ring, r_w, count = 0.0, 0.0, 0
        if scene.drum.wall == "rough":
            assert scene.drum.wall_sphere_radius is not None
            r_w = scene.drum.wall_sphere_radius
            ring = scene.drum.radius + r_w
            count = ring_count(scene)
        return cls(
            drum_radius=scene.drum.radius, wall=scene.drum.wall,
            omega=scene.drum.omega if eff.has("drum_rotation") else 0.0,
            box=np.array(box, dtype=float), gravity=scene.gravity if eff.has("gravity") else 0.0,
            linear=c.law == "linear", youngs=c.youngs,
            gamma_n=c.gamma_n if eff.has("normal_damping") else 0.0,
            wall_youngs=wc.youngs if wc is not None else c.youngs,
            wall_gamma_n=wc.gamma_n if (wc is not None and eff.has("normal_damping")) else 0.0,
            wall_mu=wc.mu if (wc is not None and eff.has("wall_tangential_force")) else 0.0,
            inertia_factor=derived.inertia_factor(scene), ring_radius=ring,
            wall_types=tuple(int(t) for t in wall_types), wall_sphere_radius=r_w,
            ring_count=count,
        )


# --------------------------------------------------------------------------------------
# Per-state quantities
# --------------------------------------------------------------------------------------


def contact_energy(youngs: float, xi: np.ndarray, linear: bool) -> np.ndarray:
    """Stored elastic energy (J) of contacts at overlap ξ (m, ≤ 0: no contact): ½ Y ξ² for
    the linear law (Y in N/m), 2/5 Y ξ^{5/2} for the Hertz laws (Y in N/m^1.5)."""
    xi = np.maximum(np.asarray(xi, dtype=float), 0.0)
    return 0.5 * youngs * xi**2 if linear else 0.4 * youngs * xi**2.5


_elastic = contact_energy


def spring_energy(alpha: np.ndarray | float, r: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Stored elastic energy (J) of clump springs: ½ α (r − C)² with α (N/m), length r (m) and
    rest length C (m) (:class:`reference_impl.bonds.Bonds`, LAMMPS's bpm/spring)."""
    r = np.asarray(r, dtype=float)
    return 0.5 * np.asarray(alpha, dtype=float) * (r - np.asarray(rest, dtype=float)) ** 2


@dataclass(frozen=True)
class Springs:
    """The clump springs of a packing: atom indices ``i``, ``j`` (packing order), rest lengths
    ``rest`` C (m) and spring constant ``alpha`` (N/m)."""

    i: np.ndarray
    j: np.ndarray
    rest: np.ndarray
    alpha: float

    def energy(self, x: np.ndarray, y: np.ndarray) -> float:
        """Σ ½ α (r − C)² (J) at positions x, y (m, packing order)."""
        dx, dy = x[self.i] - x[self.j], y[self.i] - y[self.j]
        return float(spring_energy(self.alpha, np.sqrt(dx * dx + dy * dy), self.rest).sum())


SPRING_RESTS = ("rest_shape", "start")


def clump_springs(scene: Scene, packing: Packing, rest: str = "rest_shape") -> Springs | None:
    """The eight springs of every deformable clump (``grains.clump_body = "springs"``) of
    ``packing``; None without springs (spheres, rigid clumps, or the bonds effect off).
    Rest lengths C = √(dx dx + dy dy) of (``rest``) ``"rest_shape"``: each grain rebuilt at its
    rest shape (:func:`drumgen.model.packing.rest_shape`; the reference and LAMMPS's
    bpm/spring), or ``"start"``: the packing's own distances (LIGGGHTS's harmonic bonds: no
    spring energy at the start); both from :func:`drumgen.model.bonds.clump_bonds`."""
    if rest not in SPRING_RESTS:
        raise DrumgenError(f"watch: spring rest lengths {rest!r} (allowed: "
                           f"{', '.join(SPRING_RESTS)})")

    if scene.grains.model != "clumps" or scene.grains.clump_body == "rigid":
        return None
    eff = physics.active_effects(scene)
    if not eff.has("bonds"):
        return None
    bonds = clump_bonds(scene, packing, eff)
    return Springs(i=bonds.index_a, j=bonds.index_b,
                   rest=bonds.rest if rest == "rest_shape" else bonds.start, alpha=bonds.alpha)


def integrator_energy_error(method: str, omega_dt: float, interval: float) -> float:
    """The integrator's bounded relative energy error ε_int at ω dt = ``omega_dt`` on a mode of
    frequency ω, for ``method`` (``verlet``, ``gear4``-``gear6``) with spring stability
    interval ``interval`` (ω dt ≤ c):

    - velocity Verlet: on x'' = −ω² x it conserves H̃ = ½ v² + ½ ω² x² (1 − (ω dt)²/4)
      exactly (the shadow Hamiltonian), so E = ½ v² + ½ ω² x² runs between H̃ and
      H̃ / (1 − (ω dt)²/4); half that range, (ω dt)² / (8 (1 − (ω dt)²/4)) ≈ (ω dt)²/8, is what
      a contact that opens at another phase than it closed can keep;
    - Gear: (ω dt)²/8, the same leading term as an upper estimate (Gear conserves no shadow
      energy; its per-collision gains on a Hertz pair are below it: measured 0.29 % at
      ω dt = 0.3 against 1.1 %, tests/drumgen/engines/test_watch_budget.py);
    - 0 at or beyond the interval: the error grows without bound there and no allowance is
      made."""
    z = float(omega_dt)
    if not math.isfinite(z) or z <= 0.0 or z >= interval:
        return 0.0
    if method == "verlet":
        return z * z / (8.0 * (1.0 - 0.25 * z * z))
    return z * z / 8.0


def initial_elastic_energy(scene: Scene, packing: Packing) -> dict[str, float]:
    """Elastic energy (J) stored in ``packing`` as the watch counts it: ``contacts`` (pairs,
    wall spheres, the smooth wall; contacts inside a deformable clump included), ``springs``
    (:func:`clump_springs`) and their ``total``."""
    w = Watch(scene, packing, guard=_NO_GUARD)
    return {"contacts": w.eel0_contacts, "springs": w.eel0_springs, "total": w.eel0}


#: Tells :class:`Watch` not to evaluate the dt guard (no integrator term).
_NO_GUARD = object()


def _normal_force(youngs: float, xi: np.ndarray, linear: bool) -> np.ndarray:
    xi = np.maximum(xi, 0.0)
    return youngs * xi if linear else youngs * xi**1.5


def _pairs(x: np.ndarray, y: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Index pairs (i < j) closer than R_i + R_j, (k, 2) sorted by (i, j): the reference's
    cell list (:func:`reference_impl.neighbours.cell_list_pairs`)."""
    i, j = cell_list_pairs(np.column_stack([x, y]), r, 0.0)
    return np.column_stack([i, j])


@dataclass
class _Arrays:
    """A state aligned with the start packing (index = packing order)."""

    id: np.ndarray
    type: np.ndarray
    mol: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray | None
    vy: np.ndarray | None
    omegaz: np.ndarray | None


def _fmt(v: float) -> str:
    return f"{v:.6g}"


# --------------------------------------------------------------------------------------
# The watch
# --------------------------------------------------------------------------------------


@dataclass
class Watch:
    """Checks states of one run against its start state (``start``: the packing the run begins
    from). :meth:`check` returns the first violation as a one-line message (and keeps it in
    ``failure``), or None. ``wall_work_J`` passed to :meth:`check` (an engine's exact ledger)
    replaces the sampled wall-work bound. ``guard``: the dt guard's report on ``start``
    (:func:`drumgen.model.effects.critical_time_step`; computed when None) for the integrator term
    of the energy tolerance. ``spring_rest``: where the engine's clump springs take their rest
    lengths (:func:`clump_springs`)."""

    scene: Scene
    start: Packing
    thresholds: Thresholds = field(default_factory=Thresholds)
    guard: Any = None
    spring_rest: str = "rest_shape"
    failure: str | None = None
    states: int = 0
    energy_checked: bool = False
    wall_work: str = "none"
    last_step: int | None = None
    rebased_at: int | None = None
    _w_est: float = 0.0
    _p_last: float | None = None
    _t_last: float | None = None

    def __post_init__(self) -> None:
        pk = self.start
        self.geometry = Geometry.from_scene(self.scene, pk.box, tuple(pk.wall_types))
        g = self.geometry
        grain = pk.grain_mask
        self._grain = grain
        self._mobile = grain & ~pk.fixed.astype(bool)
        self._ids = np.asarray(pk.id, dtype=np.int64)
        self._order = np.argsort(self._ids, kind="stable")
        self._mass = np.asarray(pk.mass, dtype=float)
        self._radius = np.asarray(pk.radius, dtype=float)
        self._mol = np.asarray(pk.mol, dtype=np.int64)
        m = self._mass[self._mobile]
        self._m_total = float(m.sum())
        init = _Arrays(id=self._ids, type=np.asarray(pk.type), mol=self._mol, radius=self._radius,
                       mass=self._mass, x=np.asarray(pk.x, float), y=np.asarray(pk.y, float),
                       vx=np.asarray(pk.vx, float), vy=np.asarray(pk.vy, float),
                       omegaz=np.asarray(pk.omegaz, float))
        self._springs = clump_springs(self.scene, pk, self.spring_rest)
        self._intra = self._springs is not None  # deformable clumps keep contacts inside
        self.ke0 = self._kinetic(init)[0]
        self.eel0_contacts = self._elastic_energy(init)
        self.eel0_springs = (self._springs.energy(init.x, init.y) if self._springs is not None
                             else 0.0)
        self.eel0 = self.eel0_contacts + self.eel0_springs
        self.pe0 = self._potential(init)
        self.e_scale = (self.ke0 + self.eel0 + self._m_total * g.gravity * 2.0 * g.drum_radius
                        + 0.5 * self._m_total * (g.omega * g.drum_radius) ** 2)
        th = self.thresholds
        self.e_abs = th.energy_abs_fraction * self.e_scale + th.energy_floor_J
        self._set_energy_tolerance()
        if g.omega != 0.0 and g.wall != "none":
            self.wall_work = "sampled bound"

    def _set_energy_tolerance(self) -> None:
        """ε_rel = floor + ε_int(ω dt), ω the guard's stiffest mode at the scene's dt."""
        method = physics.integrator_key(self.scene)
        dt = float(self.scene.run.dt)
        self.integrator = method
        self.omega_max = math.nan
        self.omega_dt = math.nan
        self.spring_interval = physics.stability_interval(method, "spring")
        self.integrator_error = 0.0
        if self.guard is not _NO_GUARD:
            rep = self.guard if self.guard is not None else physics.critical_time_step(
                self.scene, self.start)
            springs = [lim.rate for lim in rep.limits if lim.kind == "spring"]
            if springs:
                self.omega_max = float(max(springs))
                self.omega_dt = self.omega_max * dt
                self.integrator_error = integrator_energy_error(method, self.omega_dt,
                                                                self.spring_interval)
        self.energy_rel_tol = self.thresholds.energy_rel_floor + self.integrator_error

    # ------------------------------------------------------------------ quantities
    def _kinetic(self, a: _Arrays) -> tuple[float, int | None]:
        """Kinetic energy (J) of the mobile grains and the atom id with the most of it."""
        if a.vx is None or a.vy is None:
            return math.nan, None
        mob = self._mobile
        m = a.mass[mob]
        e = 0.5 * m * (a.vx[mob] ** 2 + a.vy[mob] ** 2)
        if a.omegaz is not None:
            e = e + 0.5 * self.geometry.inertia_factor * m * a.radius[mob] ** 2 * a.omegaz[mob] ** 2
        if e.size == 0:
            return 0.0, None
        k = int(np.argmax(e))
        return float(e.sum()), int(a.id[mob][k])

    def _potential(self, a: _Arrays) -> float:
        """Gravitational energy Σ m g y (J) of the mobile grains."""
        mob = self._mobile
        return float(self.geometry.gravity * np.dot(a.mass[mob], a.y[mob]))

    def _wall_overlaps(self, a: _Arrays) -> tuple[np.ndarray, np.ndarray]:
        """Smooth wall: (grain indices, overlaps) of grains pressing on the drum."""
        g = self.geometry
        if g.wall != "smooth":
            return np.zeros(0, np.int64), np.zeros(0)
        d = np.hypot(a.x, a.y)
        xi = d + a.radius - g.drum_radius
        idx = np.flatnonzero(self._grain & (xi > 0))
        return idx, xi[idx]

    def _contact_pairs(self, a: _Arrays, intra: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Touching pairs that count (not two wall spheres; not inside one clump unless
        ``intra``) and their overlaps (m)."""
        pairs = _pairs(a.x, a.y, a.radius)
        if pairs.size:
            i, j = pairs[:, 0], pairs[:, 1]
            same = (self._mol[i] == self._mol[j]) & (self._mol[i] > 0)
            walls = ~self._grain[i] & ~self._grain[j]
            pairs = pairs[~walls] if intra else pairs[~same & ~walls]
        if pairs.size == 0:
            return pairs, np.zeros(0)
        i, j = pairs[:, 0], pairs[:, 1]
        xi = a.radius[i] + a.radius[j] - np.hypot(a.x[i] - a.x[j], a.y[i] - a.y[j])
        return pairs, xi

    def _elastic_energy(self, a: _Arrays) -> float:
        """Elastic energy (J) of the contacts of state ``a`` (inside deformable clumps too)."""
        g = self.geometry
        pairs, xi = self._contact_pairs(a, intra=self._intra)
        e = 0.0
        if pairs.size:
            wall_pair = ~self._grain[pairs[:, 0]] | ~self._grain[pairs[:, 1]]
            e += float(_elastic(g.youngs, xi[~wall_pair], g.linear).sum())
            e += float(_elastic(g.wall_youngs, xi[wall_pair], g.linear).sum())
        _idx, xw = self._wall_overlaps(a)
        e += float(_elastic(g.wall_youngs, xw, g.linear).sum())
        return e

    def _wall_power_bound(self, a: _Arrays) -> float:
        """Upper bound (W) of the power a moving wall puts into the grains in state ``a``."""
        g = self.geometry
        if g.omega == 0.0 or g.wall == "none":
            return 0.0
        speed_v = a.vx is not None and a.vy is not None
        if g.wall == "smooth":
            idx, xi = self._wall_overlaps(a)
            if idx.size == 0 or g.wall_mu == 0.0:
                return 0.0
            f = _normal_force(g.wall_youngs, xi, g.linear)
            if speed_v and g.wall_gamma_n > 0:
                assert a.vx is not None
                assert a.vy is not None
                d = np.hypot(a.x[idx], a.y[idx])
                vn = (a.vx[idx] * a.x[idx] + a.vy[idx] * a.y[idx]) / np.maximum(d, 1e-300)
                f = f + g.wall_gamma_n * a.mass[idx] * np.abs(vn)
            return float(abs(g.omega) * g.drum_radius * g.wall_mu * f.sum())
        pairs, xi = self._contact_pairs(a)
        if pairs.size == 0:
            return 0.0
        wall_pair = ~self._grain[pairs[:, 0]] | ~self._grain[pairs[:, 1]]
        pairs, xi = pairs[wall_pair], xi[wall_pair]
        f = _normal_force(g.wall_youngs, xi, g.linear)
        if speed_v and g.wall_gamma_n > 0:
            assert a.vx is not None
            assert a.vy is not None
            i, j = pairs[:, 0], pairs[:, 1]
            grain_end = np.where(self._grain[i], i, j)
            f = f + g.wall_gamma_n * a.mass[grain_end] * np.hypot(
                a.vx[i] - a.vx[j], a.vy[i] - a.vy[j])
        return float(abs(g.omega) * g.ring_radius * (1.0 + g.wall_mu) * f.sum())

    # ------------------------------------------------------------------ alignment
    def _align(self, arrays: Mapping[str, Any]) -> _Arrays | str:
        """The state's arrays in packing order, or a message naming the lost atoms."""
        ids = np.asarray(arrays["id"], dtype=np.int64) if "id" in arrays else self._ids
        n = self._ids.size
        if ids.size != n or not np.array_equal(np.sort(ids), self._ids[self._order]):
            missing = np.setdiff1d(self._ids, ids)
            which = ", ".join(str(int(k)) for k in missing[:5]) or "?"
            return (f"grain {which}: atom count = {ids.size} (expected {n}; atoms lost from the "
                    "run)")
        if np.array_equal(ids, self._ids):
            pos = np.arange(n)
        else:
            # where each packing atom sits in the state arrays
            by_id = np.argsort(ids, kind="stable")
            pos = np.empty(n, np.int64)
            pos[self._order] = by_id

        def col(name: str) -> np.ndarray | None:
            if name not in arrays or arrays[name] is None:
                return None
            return np.asarray(arrays[name], dtype=float)[pos]

        x, y = col("x"), col("y")
        if x is None or y is None:
            raise DrumgenError("watch: a state needs x and y (m)")
        return _Arrays(id=self._ids, type=np.asarray(self.start.type), mol=self._mol,
                       radius=self._radius, mass=self._mass, x=x, y=y, vx=col("vx"),
                       vy=col("vy"), omegaz=col("omegaz"))

    # ------------------------------------------------------------------ the checks
    def rebase(self, step: int, arrays: Mapping[str, Any], *,
               time_s: float | None = None) -> None:
        """Take the state at ``step`` as the energy budget's start: a run resumed from a
        restart file whose earlier states are not at hand (its dump was dropped, e.g. carried
        to another machine: :mod:`drumgen.sweep.carry`). Its kinetic, elastic and potential
        energies replace the start state's, and the wall's work counts from this state on."""
        a = self._align(arrays)
        if isinstance(a, str):
            self.failure = f"{PREFIX}: step {int(step)}: {a}"
            return
        ke = self._kinetic(a)[0]
        if math.isnan(ke):
            return  # no velocities: the energy is not checked anyway
        self.ke0 = ke
        self.eel0_contacts = self._elastic_energy(a)
        self.eel0_springs = (self._springs.energy(a.x, a.y) if self._springs is not None
                             else 0.0)
        self.eel0 = self.eel0_contacts + self.eel0_springs
        self.pe0 = self._potential(a)
        self._w_est = 0.0
        self._p_last = None
        self._t_last = float(step) * self.scene.run.dt if time_s is None else float(time_s)
        self._p_last = self._wall_power_bound(a)
        self.rebased_at = int(step)

    def check(self, step: int, arrays: Mapping[str, Any], *, time_s: float | None = None,
              wall_work_J: float | None = None) -> str | None:
        """Check one state at ``step`` (``time_s`` = simulated time, default step × dt);
        returns the first violation as one line (also kept in ``failure``), or None."""
        if self.failure is not None:
            return self.failure
        msg = self._check(step, arrays, time_s, wall_work_J)
        self.states += 1
        self.last_step = int(step)
        if msg is not None:
            self.failure = f"{PREFIX}: step {int(step)}: {msg}"
        return self.failure

    def _check(self, step: int, arrays: Mapping[str, Any], time_s: float | None,
               wall_work: float | None) -> str | None:
        g = self.geometry
        th = self.thresholds
        a = self._align(arrays)
        if isinstance(a, str):
            return a
        for name in ("x", "y", "vx", "vy", "omegaz"):
            v = getattr(a, name)
            if v is None:
                continue
            bad = ~np.isfinite(v)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                return f"grain {int(a.id[k])}: {name} = {v[k]} (not finite)"
        grain = self._grain
        if g.wall == "none":
            box = g.box
            out = grain & ((a.x < box[0, 0]) | (a.x > box[0, 1]) | (a.y < box[1, 0])
                           | (a.y > box[1, 1]))
            if out.any():
                k = int(np.flatnonzero(out)[0])
                return (f"grain {int(a.id[k])}: position ({_fmt(a.x[k])}, {_fmt(a.y[k])}) m "
                        f"outside the box [{_fmt(box[0, 0])}, {_fmt(box[0, 1])}] x "
                        f"[{_fmt(box[1, 0])}, {_fmt(box[1, 1])}] m")
        else:
            d = np.hypot(a.x, a.y)
            limit = g.outer_limit(a.radius) + th.wall_fraction * a.radius
            beyond = grain & (d > limit)
            if beyond.any():
                k = int(np.flatnonzero(beyond)[0])
                rest = ("R_drum - R_i" if g.wall != "rough" else
                        "the rough wall's pocket bottom for R_i")
                return (f"grain {int(a.id[k])}: distance from the drum axis {_fmt(d[k])} m > "
                        f"{rest} + {th.wall_fraction:g} R_i = {_fmt(limit[k])} m "
                        "(outside the drum)")
        pairs, xi = self._contact_pairs(a)
        if pairs.size:
            i, j = pairs[:, 0], pairs[:, 1]
            rmin = np.minimum(a.radius[i], a.radius[j])
            deep = xi > th.overlap_fraction * rmin
            if deep.any():
                k = int(np.flatnonzero(deep)[0])
                return (f"grains {int(a.id[i[k]])} and {int(a.id[j[k]])}: overlap "
                        f"{_fmt(xi[k])} m = {xi[k] / rmin[k]:.3g} R_min > "
                        f"{th.overlap_fraction:g} R_min")
        return self._check_energy(step, a, time_s, wall_work)

    def _check_energy(self, step: int, a: _Arrays, time_s: float | None,
                      wall_work: float | None) -> str | None:
        th = self.thresholds
        ke, fastest = self._kinetic(a)
        t = float(step) * self.scene.run.dt if time_s is None else float(time_s)
        p = self._wall_power_bound(a)
        if self._p_last is not None and self._t_last is not None and t > self._t_last:
            self._w_est += 0.5 * (p + self._p_last) * (t - self._t_last)
        self._p_last, self._t_last = p, t
        if math.isnan(ke):
            return None
        self.energy_checked = True
        if wall_work is not None:
            w = max(float(wall_work), 0.0)
            if self.wall_work != "none":
                self.wall_work = "energy ledger (exact)"
        else:
            w = th.wall_work_safety * self._w_est
        released = self.pe0 - self._potential(a)
        budget = self.ke0 + self.eel0 + released + w
        limit = (1.0 + self.energy_rel_tol) * budget + self.e_abs
        if ke > limit:
            who = f"grain {fastest}" if fastest is not None else "all grains"
            return (f"{who}: kinetic energy {_fmt(ke)} J > work bound {_fmt(limit)} J (initial "
                    f"KE {_fmt(self.ke0)} + elastic {_fmt(self.eel0)} (springs "
                    f"{_fmt(self.eel0_springs)}) + potential released {_fmt(released)} + wall "
                    f"work {_fmt(w)} J, times 1 + {self.energy_rel_tol:.3g}; {who} carries the "
                    "most)")
        return None

    def check_thermo(self, step: int | None, values: Mapping[str, float]) -> str | None:
        """Check one thermo row: every value finite."""
        if self.failure is not None:
            return self.failure
        for name, v in values.items():
            if not math.isfinite(v):
                at = f"step {step}" if step is not None else "a thermo row"
                self.failure = (f"{PREFIX}: {at}: all grains: thermo {name} = {v} (not finite; "
                                "the engine's state holds NaN or inf)")
                return self.failure
        return None

    def describe(self, source: str) -> dict[str, Any]:
        """The manifest's ``watch`` entry: what was checked, the thresholds, how many states."""
        th = asdict(self.thresholds)
        checks = ["finite", "inside_box" if self.geometry.wall == "none" else "inside_drum",
                  "overlap",
                  "energy" if self.energy_checked or self.states == 0
                  else "energy skipped (the states have no velocities)"]
        return {
            "source": source,
            "checks": checks,
            "thresholds": th,
            "energy_budget_J": {"kinetic0": self.ke0, "elastic0": self.eel0,
                                "elastic0_contacts": self.eel0_contacts,
                                "elastic0_springs": self.eel0_springs,
                                "spring_rest": self.spring_rest, "abs_tol": self.e_abs},
            "energy_tolerance": {
                "rel_tol": self.energy_rel_tol, "floor": self.thresholds.energy_rel_floor,
                "integrator_term": self.integrator_error, "integrator": self.integrator,
                "omega_max_rad_per_s": self.omega_max, "omega_dt": self.omega_dt,
                "spring_interval": self.spring_interval,
                "formula": ("floor + (omega dt)^2 / (8 (1 - (omega dt)^2/4)) (velocity Verlet) "
                            "or (omega dt)^2/8 (Gear) for omega dt below the spring interval, "
                            "else floor; omega: the dt guard's stiffest spring rate")},
            "wall_work": self.wall_work,
            "states_checked": self.states,
            "last_step": self.last_step,
            # a resumed run without its earlier frames: the energy budget starts here
            "energy_budget_from_step": self.rebased_at if self.rebased_at is not None else 0,
            "energy_checked": self.energy_checked,
            "failure": self.failure,
        }


# --------------------------------------------------------------------------------------
# The reference engine's hook
# --------------------------------------------------------------------------------------


def sim_arrays(sim: Any, packing: Packing) -> dict[str, np.ndarray]:
    """The current state of a :class:`reference_impl.simulation.Simulation` as watch arrays
    (packing order)."""
    st = sim.state
    return {"id": packing.id, "x": st.x[:, 0], "y": st.x[:, 1], "vx": st.v[:, 0],
            "vy": st.v[:, 1], "omegaz": st.W if st.W is not None else None}


# --------------------------------------------------------------------------------------
# Deck engines: the output monitor (the dump's tail: drumgen.dumps.tail)
# --------------------------------------------------------------------------------------


class EngineMonitor:
    """Follows a deck engine's run: :meth:`feed` each screen line (returns the violation
    message when the run must stop), :meth:`finish` after the process ended (checks the frames
    written last). Thermo rows are recognised by their ``Step ...`` header line."""

    def __init__(self, watch: Watch, dump_path: Path, *, poll_s: float = POLL_S,
                 rebase_on_first_frame: bool = False, start_offset: int = 0) -> None:
        """``rebase_on_first_frame``: the run resumes from a restart file; the first frame it
        writes (the restart's state) starts the energy budget (:meth:`Watch.rebase`).
        ``start_offset``: the dump's size when the run starts (its earlier frames, checked by
        the runs that wrote them, are skipped unread: re-reading them on every resume cost a
        long run's monitor half a core)."""
        self.watch = watch
        self.tail = DumpTail(dump_path, start_offset)
        self._rebase = rebase_on_first_frame
        self.poll_s = poll_s
        self._last_poll = 0.0
        self._thermo: list[str] | None = None
        self.frames = 0
        self.thermo_rows = 0

    @property
    def failure(self) -> str | None:
        return self.watch.failure

    def feed(self, line: str) -> str | None:
        """Digest one line of engine output; returns the violation message if the run must stop."""
        if self.watch.failure is not None:
            return self.watch.failure
        toks = line.split()
        if toks and toks[0] == "Step":
            self._thermo = toks
        elif toks and self._thermo is not None:
            if len(toks) == len(self._thermo) and _numeric(toks):
                self.thermo_rows += 1
                values = {n: float(v) for n, v in zip(self._thermo[1:], toks[1:], strict=True)}
                step = int(float(toks[0])) if math.isfinite(float(toks[0])) else None
                if self.watch.check_thermo(step, values):
                    return self.watch.failure
            else:
                self._thermo = None
        now = time.monotonic()
        if now - self._last_poll >= self.poll_s:
            self._last_poll = now
            return self.poll()
        return None

    def poll(self) -> str | None:
        """Check the dump's newly completed frames."""
        for step, t, cols in self.tail.new_frames():
            self.frames += 1
            if self._rebase:
                self._rebase = False
                self.watch.rebase(step, cols, time_s=t)
            if self.watch.check(step, cols, time_s=t):
                return self.watch.failure
        return self.watch.failure

    def finish(self) -> str | None:
        """After the engine stopped: check the frames not seen yet."""
        if self.watch.failure is None:
            self.poll()
        return self.watch.failure

    def describe(self, lost_atoms: str) -> dict[str, Any]:
        d = self.watch.describe("dump frames + thermo rows")
        d.update(frames_checked=self.frames, thermo_rows_checked=self.thermo_rows,
                 dump_read_from_byte=self.tail.start_offset, lost_atoms=lost_atoms)
        return d


def _numeric(toks: list[str]) -> bool:
    try:
        for t in toks:
            float(t)
    except ValueError:
        return False
    return True


def stop_process(proc: Any, timeout: float = 10.0) -> None:
    """Terminate an engine process (SIGTERM, then SIGKILL after ``timeout`` s)."""
    import subprocess

    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
