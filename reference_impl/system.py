"""The particle system and the force function composed of only the active effects.

:class:`Particles` holds the per-particle constants and the initial dynamic values;
:class:`System` turns a scene's choices into a list of *effects* and evaluates their sum:

``pair``     contacts between particles (one law, optionally per type pair), over the candidate
             pairs of a :class:`~reference_impl.neighbours.NeighbourList` with a skin;
``bonds``    damped springs (the clumps' springs, :mod:`reference_impl.bonds`);
``gravity``  F = m g (skipped entirely when g = 0 or not given);
``wall``     contacts with a :class:`~reference_impl.walls.SmoothDrum` (only grains within a
             skin of the wall are examined; the candidate set is refreshed with the neighbour list).

The rough wall is not an effect of its own: its spheres are particles with ``motion =
PRESCRIBED`` moved by :class:`~reference_impl.walls.RigidRotation`, and they meet the grains
through ``pair`` (pairs of two wall spheres are excluded, LAMMPS ``neigh_modify exclude type W W``).

Effects are summed in ``order`` (default ``pair, bonds, gravity, wall``): the order of LAMMPS's
force accumulation is pair, bonds, then the fixes in deck order; keep them the same to agree with
LAMMPS to the last bit. Rotational degrees of freedom exist only when some active law has a
tangential force (or when asked for): otherwise ω and the torque are never allocated. The damping
terms of a law are skipped when its damping coefficients are zero; no wall code runs without a wall.

With the ``lammps`` law (pairs first, the wall fused with them or absent), the pairs and the
smooth wall go through :class:`~reference_impl.fused.FusedLammps`, which keeps per-contact
constants between changes of the contact set and computes the same numbers with fewer array
operations (up to :data:`KERNEL_MAX_CANDIDATES` candidates).

Motion flags (``Particles.motion``): ``FREE`` (0) integrated; ``HELD`` (1) centre fixed (v = 0),
spin free (the wall-drag test); ``PRESCRIBED`` (2) x, v, ω set from a :class:`RigidRotation` at
every step (wall spheres; LAMMPS ``fix move rotate``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from . import laws as L
from .bonds import Bonds
from .errors import require
from .fused import FusedLammps
from .neighbours import NeighbourList
from .state import State
from .walls import RigidRotation, SmoothDrum

FREE, HELD, PRESCRIBED = 0, 1, 2
EFFECT_ORDER = ("pair", "bonds", "gravity", "wall")

#: Pair and wall contacts go through one call of the law (:meth:`_PairEffect.compute_with_wall`)
#: up to this many candidate pairs: there the fixed cost of each array operation dominates. For
#: more, copying the per-contact parameters into one batch costs more than a second call saves.
#: Both evaluations give the same numbers, so the choice changes nothing but the time.
FUSE_MAX_CANDIDATES = 3000

#: The batch evaluation of :mod:`.fused` runs up to this many candidates (pairs plus wall
#: candidates). There a step costs mostly a fixed number of array operations, which it cuts;
#: for more, its gathers of many rows at once cost more than the general path's (measured:
#: 1.7x faster at 200 grains (440 candidates), 1.2x at 2400 (5500), 0.7x at 10 000 (22 000)
#: and 20 000). Both give the same numbers.
KERNEL_MAX_CANDIDATES = 8000


# --------------------------------------------------------------------------- particles


def lammps_sphere_mass(radius: np.ndarray, density: float) -> np.ndarray:
    """m = 4π/3 R^3 ρ (kg) in LAMMPS's operation order (``read_data`` density column of
    ``atom_style sphere``: ``4.0*MY_PI/3.0 * r*r*r * density``), bit-identical to LAMMPS."""
    r = np.asarray(radius, dtype=float)
    return 4.0 * math.pi / 3.0 * r * r * r * density


def lammps_disc_mass(radius: np.ndarray, areal_density: float) -> np.ndarray:
    """m = π R^2 σ (kg) with σ = ρ × thickness (kg/m^2), as LAMMPS's ``set density/disc σ``
    computes it (``MY_PI * r * r * σ``), bit-identical to LAMMPS."""
    r = np.asarray(radius, dtype=float)
    return math.pi * r * r * areal_density


@dataclass
class Particles:
    """Per-particle arrays (SI). ``x`` (N, 2) m, ``radius`` (N,) m, ``mass`` (N,) kg (``inf`` for
    an immovable wall sphere), ``v`` (N, 2) m/s, ``omega`` (N,) rad/s, ``type`` and ``mol`` ints,
    ``motion`` FREE/HELD/PRESCRIBED. Moment of inertia either ``inertia_factor`` k (I = k m R^2:
    0.5 disc, 0.4 sphere; LAMMPS ``nve/sphere [disc]`` computes the kick this way) or ``inertia``
    (N,) kg m^2."""

    x: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    v: np.ndarray | None = None
    omega: np.ndarray | None = None
    type: np.ndarray | None = None
    mol: np.ndarray | None = None
    motion: np.ndarray | None = None
    inertia_factor: float | np.ndarray | None = 0.5
    inertia: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.x = np.array(self.x, dtype=float)
        require(
            self.x.ndim == 2 and self.x.shape[1] == 2,
            "Particles.x.shape",
            self.x.shape,
            "must be (N, 2)",
        )
        n = self.x.shape[0]

        def vec(name: str, val: Any, dtype: Any, default: Any) -> np.ndarray:
            a = np.broadcast_to(np.asarray(default if val is None else val, dtype=dtype), (n,))
            return a.copy()

        self.radius = vec("radius", self.radius, float, 0.0)
        self.mass = vec("mass", self.mass, float, 0.0)
        require(
            bool(np.all(self.radius > 0)),
            "Particles.radius",
            "min " + repr(self.radius.min()),
            "must be > 0 (m)",
        )
        require(
            bool(np.all(self.mass > 0)),
            "Particles.mass",
            "min " + repr(self.mass.min()),
            "must be > 0 (kg)",
        )
        self.type = vec("type", self.type, np.int64, 1)
        self.mol = vec("mol", self.mol, np.int64, 0)
        self.motion = vec("motion", self.motion, np.int8, FREE)
        require(
            bool(np.all(np.isin(self.motion, (FREE, HELD, PRESCRIBED)))),
            "Particles.motion",
            "values " + repr(np.unique(self.motion).tolist()),
            "allowed: 0 free, 1 held, 2 prescribed",
        )
        if self.v is not None:
            self.v = np.array(self.v, dtype=float)
            require(self.v.shape == (n, 2), "Particles.v.shape", self.v.shape, f"must be ({n}, 2)")
        if self.omega is not None:
            self.omega = vec("omega", self.omega, float, 0.0)
        if self.inertia is not None:
            self.inertia = vec("inertia", self.inertia, float, 0.0)
            self.inertia_factor = None
        require(
            self.inertia is not None or self.inertia_factor is not None,
            "Particles.inertia_factor",
            None,
            "give inertia_factor or inertia",
        )

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def moment_of_inertia(self) -> np.ndarray:
        """I (kg m^2)."""
        if self.inertia is not None:
            return self.inertia
        return self.inertia_factor * self.mass * self.radius**2


# --------------------------------------------------------------------------- parameters per pair


def _params_table(table: Any, types: np.ndarray, what: str) -> tuple[Any, bool]:
    """A single params object, or a dict {(ti, tj): params} (symmetric) / {t: params} for walls."""
    if not isinstance(table, dict):
        L.law_name(table)
        return table, False
    require(len(table) > 0, what, table, "must not be empty")
    first = next(iter(table.values()))
    cls = type(first)
    for k, p in table.items():
        require(
            type(p) is cls,
            f"{what}[{k!r}]",
            type(p).__name__,
            f"all entries must be {cls.__name__}",
        )
        require(
            p.floor == first.floor, f"{what}[{k!r}].floor", p.floor, f"must equal {first.floor!r}"
        )
    return table, True


def _single_entry(table: Any, is_table: bool, types: np.ndarray, wall: bool) -> Any:
    """The one params object of a table with a single entry that covers every type in
    ``types`` (then every contact would look up the same values), or None. Using it directly
    skips the per-step subset of per-contact arrays; the arithmetic is the same (a scalar
    broadcast against the contact arrays gives the same IEEE results as an array of it)."""
    if not is_table or len(table) != 1:
        return None
    ((key, params),) = table.items()
    present = {int(t) for t in np.unique(types)}
    if wall:
        return params if present == {int(key)} else None
    ok = isinstance(key, tuple) and len(key) == 2 and key[0] == key[1]
    return params if ok and present == {int(key[0])} else None


def _lookup(table: dict, key_i: np.ndarray, key_j: np.ndarray | None, what: str) -> Any:
    """Per-contact params built from a per-type(-pair) table."""
    first = next(iter(table.values()))
    cls = type(first)
    keys_i = np.unique(key_i)
    keys_j = np.unique(key_j) if key_j is not None else None
    out: dict[str, Any] = {}
    for f in fields(cls):
        if f.name == "floor":
            continue
        arr = np.zeros(key_i.size)
        for a in keys_i:
            if key_j is None:
                require(int(a) in table, what, f"type {int(a)}", "no parameters for this type")
                arr[key_i == a] = getattr(table[int(a)], f.name)
                continue
            for b in keys_j:
                sel = (key_i == a) & (key_j == b)
                if not sel.any():
                    continue
                p = table.get((int(a), int(b)), table.get((int(b), int(a))))
                require(
                    p is not None,
                    what,
                    f"types ({int(a)}, {int(b)})",
                    "no parameters for this type pair",
                )
                arr[sel] = getattr(p, f.name)
        out[f.name] = arr
    return cls(**out, floor=first.floor)


def _take(params: Any, k: np.ndarray) -> Any:
    """The params of a subset of contacts (array fields indexed by k), without re-validation."""
    obj = object.__new__(type(params))
    for f in fields(params):
        val = getattr(params, f.name)
        if isinstance(val, np.ndarray) and val.ndim == 1:
            val = val.take(k)
        object.__setattr__(obj, f.name, val)
    # the subset keeps the parent's flags (a superset: zero coefficients give zero forces)
    obj.__dict__["tangential"] = params.tangential
    obj.__dict__["damping"] = params.damping
    return obj


class _Flags:
    """The active parts of a law, decided once (they do not change during a run)."""

    def __init__(self, params: Any, table: Any, is_table: bool) -> None:
        entries = list(table.values()) if is_table else [params]
        self.tangential = any(p.tangential for p in entries)
        self.damping = any(p.damping for p in entries)


# --------------------------------------------------------------------------- effects


class _PairEffect:
    """Contacts between particles over the neighbour list's candidate pairs."""

    name = "pair"

    def __init__(self, system: System, table: Any) -> None:
        self.sys = system
        self.table, self.is_table = _params_table(table, system.types, "contact")
        first = next(iter(self.table.values())) if self.is_table else self.table
        self.law_name = L.law_name(first)
        self.law = L.LAWS[self.law_name]
        self.flags = _Flags(first, self.table, self.is_table)
        self.params: Any = None if self.is_table else self.table
        single = _single_entry(self.table, self.is_table, system.types, wall=False)
        if single is not None:
            self.is_table, self.params = False, single
        self.I = self.J = np.zeros(0, dtype=np.int64)

    def rebuild(self, I: np.ndarray, J: np.ndarray) -> None:
        s = self.sys
        self.I, self.J = I, J
        self.Ri = s.radius.take(I)
        self.Rj = s.radius.take(J)
        self.radsum = self.Ri + self.Rj
        self.radsum2 = self.radsum * self.radsum
        self.Reff = L.effective_radius(self.Ri, self.Rj)
        self.meff = L.effective_mass(s.mass.take(I), s.mass.take(J))
        if self.is_table:
            self.params = _lookup(self.table, s.types.take(I), s.types.take(J), "contact")
        # for the fused evaluation: the i and j index of each force component in the flat
        # (components, N) force array, and the per-candidate constants as rows of one table
        n, nc = s.n, 3 if s.rotation else 2
        self._ij = np.concatenate([I + c * n for c in range(nc)] + [J + c * n for c in range(nc)]
                                  ).reshape(2 * nc, I.size)
        self._const = _const_rows(self.radsum, self.Ri, self.Rj, self.meff, self.Reff,
                                  self.params)

    def compute(self, st: State, energy: dict[str, float] | None) -> None:
        I, J = self.I, self.J
        if I.size == 0:
            return
        X0, X1 = st.X[0], st.X[1]
        dx = X0.take(I)
        dx -= X0.take(J)
        dy = X1.take(I)
        dy -= X1.take(J)
        rsq = dx * dx
        rsq += dy * dy
        k = np.flatnonzero(rsq < self.radsum2)
        if k.size == 0:
            return
        i = I.take(k)
        j = J.take(k)
        r = np.sqrt(rsq.take(k))
        rinv = 1.0 / r
        xi = self.radsum.take(k)
        xi -= r
        nk = k.size
        n = np.empty((2, nk))
        np.multiply(dx.take(k), rinv, out=n[0])
        np.multiply(dy.take(k), rinv, out=n[1])
        v = np.empty((2, nk))
        V0, V1 = st.V[0], st.V[1]
        np.subtract(V0.take(i), V0.take(j), out=v[0])
        np.subtract(V1.take(i), V1.take(j), out=v[1])
        W = st.W
        wi = wj = None
        if W is not None:
            wi = W.take(i)
            wj = W.take(j)
        params = self.params if not self.is_table else _take(self.params, k)
        res = self.law(
            xi,
            n.T,
            v.T,
            wi,
            wj,
            self.Ri.take(k),
            self.Rj.take(k),
            self.meff.take(k),
            self.Reff.take(k),
            params,
            wall=False,
            powers=energy is not None,
        )
        fx, fy = _contact_force(res, n[0], n[1])
        N = st.n
        F = st.F
        F[0] += np.bincount(i, fx, N)
        F[0] -= np.bincount(j, fx, N)
        F[1] += np.bincount(i, fy, N)
        F[1] -= np.bincount(j, fy, N)
        if st.T is not None and res.torque_i is not None:
            st.T += np.bincount(i, res.torque_i, N)
            st.T += np.bincount(j, res.torque_j, N)
        if energy is not None:
            _add_powers(energy, res)

    def compute_with_wall(self, st: State, energy: dict[str, float] | None, dt: float,
                          setup: bool, wall: _WallEffect) -> None:
        """The pair contacts and the wall contacts through one call of the law (a mixed
        batch: :mod:`.laws`), each contact with the values and operations of
        :meth:`compute` and :meth:`_WallEffect.compute`. Adds the pair forces now (the first
        effect: ``st.F`` and ``st.T`` are zero); the wall's are left in ``wall.pending`` for
        :meth:`_WallEffect.compute` to add in its place of the summation order."""
        wall.pending = None
        X = st.X
        kp = kw = 0
        if self.I.size:
            # rows dx, dy, dx dx + dy dy of every candidate pair
            G = np.empty((3, self.I.size))
            D = G[:2]
            np.subtract(X.take(self.I, axis=1), X.take(self.J, axis=1), out=D)
            D2 = D * D
            np.add(D2[0], D2[1], out=G[2])
            k = (G[2] < self.radsum2).nonzero()[0]
            kp = k.size
        c = wall.cand
        if c.size:
            index, xi_w, n_w, vw, _gap = wall.drum.contact_rows(
                X.take(c, axis=1), wall.R, step=st.step, dt=dt, setup=setup)
            kw = index.size
        if kp + kw == 0:
            return
        K = kp + kw
        xi = np.empty(K)
        n = np.empty((2, K))
        if kp:
            ij = self._ij.take(k, axis=1)
            nc = ij.shape[0] // 2
            i, j = ij[0], ij[nc]
            Gk = G.take(k, axis=1)
            r = np.sqrt(Gk[2])
            rinv = np.divide(1.0, r, out=Gk[2])
            C = self._const.take(k, axis=1)
            np.subtract(C[0], r, out=xi[:kp])
            np.multiply(Gk[0], rinv, out=n[0, :kp])
            np.multiply(Gk[1], rinv, out=n[1, :kp])
        if kw:
            ijw = wall._ij.take(index, axis=1)
            iw = ijw[0]
            xi[kp:] = xi_w
            n[:, kp:] = n_w
            Cw = wall._const.take(index, axis=1)
            C = np.concatenate((C, Cw), axis=1) if kp else Cw
            ia = np.concatenate((i, iw)) if kp else iw
        else:
            ia = i
        # velocities (and spins: one array when the integrator keeps them together) of i, j
        VW = st.V.base
        joint = (st.W is not None and VW is not None and VW.shape[0] == 3
                 and st.W.base is VW)
        A = (VW if joint else st.V).take(ia, axis=1)
        v = A[:2]
        wi = wj = None
        if kp:
            B = (VW if joint else st.V).take(j, axis=1)
            v[:, :kp] -= B[:2]
        if kw and vw is not None:
            v[:, kp:] -= vw
        if st.W is not None:
            wi = A[2] if joint else st.W.take(ia)
            wj = np.zeros(K)
            if kp:
                wj[:kp] = B[2] if joint else st.W.take(j)
        res = self.law(xi, n.T, v.T, wi, wj, C[1], C[2], C[3], C[4],
                       _params_of_rows(self.params, self.flags, C[5:]),
                       wall=slice(kp, None) if kw else False, powers=energy is not None)
        f = np.empty((2, K))
        fx, fy = f[0], f[1]
        np.multiply(res.F_n, n[0], out=fx)
        np.multiply(res.F_n, n[1], out=fy)
        if res.F_t_x is not None and res.F_t_y is not None:
            fx += res.F_t_x
            fy += res.F_t_y
        elif res.F_t is not None:
            fx -= res.F_t * n[1]
            fy += res.F_t * n[0]
        torque = st.T is not None and res.torque_i is not None
        if kp:
            N = st.n
            nt = 3 if torque else 2
            w_i = np.empty((nt, kp))
            w_j = np.empty((nt, kp))
            w_i[:2] = f[:, :kp]
            np.negative(f[:, :kp], out=w_j[:2])
            if torque:
                w_i[2] = res.torque_i[:kp]
                w_j[2] = res.torque_j[:kp]
            # F = 0 + Σ_i f - Σ_j f: the sum over j of -f is exactly minus the sum of f
            b_i = np.bincount(ij[:nt].ravel(), w_i.ravel(), nt * N)
            b_j = np.bincount(ij[nc:nc + nt].ravel(), w_j.ravel(), nt * N)
            FT = st.F.base
            if torque and FT is not None and FT.shape[0] == 3 and st.T.base is FT:
                np.add(b_i, b_j, out=FT.reshape(-1))
            else:
                np.add(b_i[:2 * N].reshape(2, N), b_j[:2 * N].reshape(2, N), out=st.F)
                if torque:
                    np.add(b_i[2 * N:], b_j[2 * N:], out=st.T)
            if energy is not None:
                _add_powers(energy, res, slice(0, kp))
        if kw:
            wall.pending = (iw, ijw[:2].ravel(), f[:, kp:], res.torque_i[kp:] if torque else None,
                            vw, res, slice(kp, None))

    def elastic_energy(self, st: State) -> float:
        I, J = self.I, self.J
        if I.size == 0:
            return 0.0
        dx = st.X[0, I] - st.X[0, J]
        dy = st.X[1, I] - st.X[1, J]
        xi = self.radsum - np.sqrt(dx * dx + dy * dy)
        k = np.flatnonzero(xi > 0)
        params = self.params if not self.is_table else _take(self.params, k)
        return float(np.sum(L.elastic_energy(self.law_name, xi[k], self.Reff[k], params)))


def _contact_force(res: L.ContactForces, nx: np.ndarray, ny: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The force on i of each contact (N): F_n n + F_t t, or F_n n + (F_t_x, F_t_y) when the law
    formed the tangential force as a vector (LAMMPS's ``forces = Fntot n + fs``)."""
    fx = res.F_n * nx
    fy = res.F_n * ny
    if res.F_t_x is not None and res.F_t_y is not None:
        fx += res.F_t_x
        fy += res.F_t_y
    elif res.F_t is not None:
        fx -= res.F_t * ny
        fy += res.F_t * nx
    return fx, fy


def _add_powers(energy: dict[str, float], res: L.ContactForces,
                part: slice = slice(None)) -> None:
    """Add the dissipated powers of the contacts ``part`` of ``res`` (W) to ``energy``."""
    if res.P_normal is not None:
        energy["normal"] += float(res.P_normal[part].sum())
    if res.P_tangential is not None and res.sliding is not None:
        P = res.P_tangential[part]
        slide = res.sliding[part]
        energy["sliding"] += float(P[slide].sum())
        energy["tangential"] += float(P[~slide].sum())


def _const_rows(radsum: np.ndarray, R_i: np.ndarray, R_j: Any, m_eff: np.ndarray,
                R_eff: np.ndarray, params: Any) -> np.ndarray:
    """The per-candidate constants of a fused evaluation as rows of one (5 + fields, k) table:
    R_i + R_j, R_i, R_j, m_eff, R_eff, then the law's numeric parameters (scalars repeated)."""
    names = [f.name for f in fields(params) if f.name != "floor"]
    rows = [radsum, R_i, R_j, m_eff, R_eff] + [getattr(params, nm) for nm in names]
    out = np.empty((len(rows), np.size(R_i)))
    for r, val in enumerate(rows):
        out[r] = val
    return out


def _params_of_rows(like: Any, flags: _Flags, rows: np.ndarray) -> Any:
    """A parameter object of ``like``'s law whose fields are ``rows`` (per contact), without
    re-validation (every value came from a validated object), with the law's active parts."""
    cls = type(like)
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in fields(like) if f.name != "floor")
    obj = object.__new__(cls)
    d = obj.__dict__
    for r, name in enumerate(names):
        d[name] = rows[r]
    d["floor"] = like.floor
    d["tangential"] = flags.tangential
    d["damping"] = flags.damping
    return obj


_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


class _BondEffect:
    name = "bonds"

    def __init__(self, system: System, bonds: Bonds) -> None:
        self.sys = system
        self.bonds = bonds
        require(
            bool(np.all(bonds.j < system.n)), "Bonds.j", int(bonds.j.max()), "index out of range"
        )

    def compute(self, st: State, energy: dict[str, float] | None) -> None:
        b = self.bonds
        fb, dx, dy = b.forces(st.X, st.V)
        N = st.n
        fx = dx * fb
        fy = dy * fb
        st.F[0] += np.bincount(b.i, fx, N)
        st.F[0] -= np.bincount(b.j, fx, N)
        st.F[1] += np.bincount(b.i, fy, N)
        st.F[1] -= np.bincount(b.j, fy, N)
        if energy is not None:
            energy["bond"] += b.dissipation_power(st.X, st.V)


class _GravityEffect:
    name = "gravity"

    def __init__(self, system: System, g: tuple[float, float]) -> None:
        self.g = (float(g[0]), float(g[1]))
        m = np.where(system.motion == FREE, system.mass, 0.0)
        self.mg = [
            m * self.g[0] if self.g[0] != 0.0 else None,
            m * self.g[1] if self.g[1] != 0.0 else None,
        ]
        self.m = m

    def compute(self, st: State, energy: dict[str, float] | None) -> None:
        if self.mg[0] is not None:
            st.F[0] += self.mg[0]
        if self.mg[1] is not None:
            st.F[1] += self.mg[1]

    def potential(self, st: State) -> float:
        """-Σ m g · x (J) over free grains."""
        return -float(np.sum(self.m * (self.g[0] * st.X[0] + self.g[1] * st.X[1])))


class _WallEffect:
    name = "wall"

    def __init__(self, system: System, drum: SmoothDrum, table: Any) -> None:
        self.sys = system
        self.drum = drum
        self.table, self.is_table = _params_table(table, system.types, "wall_contact")
        first = next(iter(self.table.values())) if self.is_table else self.table
        self.law_name = L.law_name(first)
        self.law = L.LAWS[self.law_name]
        self.flags = _Flags(first, self.table, self.is_table)
        self.params: Any = None if self.is_table else self.table
        self.grains = np.flatnonzero(system.motion != PRESCRIBED)
        single = _single_entry(self.table, self.is_table, system.types[self.grains], wall=True)
        if single is not None:
            self.is_table, self.params = False, single
        self.cand = self.grains
        self.fused = False  # set by the system when the pair effect evaluates the wall too
        self.pending: tuple[Any, ...] | None = None
        self.pending_fused: tuple[Any, ...] | None = None  # left by :class:`FusedLammps`

    def rebuild(self, X: np.ndarray, skin: float) -> None:
        s = self.sys
        g = self.grains
        gap = self.drum.gap(X[0, g], X[1, g])
        self.cand = g[gap < s.radius[g] + skin]
        c = self.cand
        self.R = s.radius.take(c)
        self.m = s.mass.take(c)
        self.Reff = L.wall_effective_radius(self.law_name, self.R, self.drum.R_wall)
        if self.is_table:
            self.params_c = _lookup(self.table, s.types.take(c), None, "wall_contact")
        params = self.params_c if self.is_table else self.params
        self._const = _const_rows(np.zeros(c.size), self.R, self.drum.R_wall, self.m, self.Reff,
                                  params)
        self._ij = np.concatenate([c, c + s.n]).reshape(2, c.size)

    def compute(self, st: State, energy: dict[str, float] | None, dt: float, setup: bool) -> None:
        if self.fused:
            self._add_pending(st, energy)
            return
        c = self.cand
        if c.size == 0:
            return
        wc = self.drum.contacts(
            st.X[0].take(c), st.X[1].take(c), self.R, step=st.step, dt=dt, setup=setup
        )
        k = wc.index
        if k.size == 0:
            return
        idx = c.take(k)
        v = np.empty((2, k.size))
        np.subtract(st.V[0].take(idx), wc.v_wall[:, 0], out=v[0])
        np.subtract(st.V[1].take(idx), wc.v_wall[:, 1], out=v[1])
        wi = st.W.take(idx) if st.W is not None else None
        params = self.params if not self.is_table else _take(self.params_c, k)
        R = self.R.take(k)
        res = self.law(
            wc.xi,
            wc.n,
            v.T,
            wi,
            None,
            R,
            self.drum.R_wall,
            self.m.take(k),
            self.Reff.take(k),
            params,
            wall=True,
            powers=energy is not None,
        )
        fx, fy = _contact_force(res, wc.n[:, 0], wc.n[:, 1])
        st.F[0, idx] += fx
        st.F[1, idx] += fy
        if st.T is not None and res.torque_i is not None:
            st.T[idx] += res.torque_i
        if energy is not None:
            _add_powers(energy, res)
            energy["wall"] += float(np.sum(fx * wc.v_wall[:, 0] + fy * wc.v_wall[:, 1]))

    def _add_pending(self, st: State, energy: dict[str, float] | None) -> None:
        """Add the wall forces the fused evaluation left (:meth:`_PairEffect.compute_with_wall`)."""
        pending, self.pending = self.pending, None
        if pending is None:
            return
        idx, flat, f, torque, vw, res, part = pending
        # F[:, idx] += f (each grain touches the wall once): through the flat force array
        F = st.F.reshape(-1)
        g = F.take(flat)
        g.reshape(f.shape)[...] += f
        F.put(flat, g)
        if torque is not None and st.T is not None:
            st.T.put(idx, st.T.take(idx) + torque)
        if energy is not None:
            _add_powers(energy, res, part)
            if vw is not None:  # a wall at rest does no work
                energy["wall"] += float(np.sum(f[0] * vw[0] + f[1] * vw[1]))

    def add_fused(self, st: State, energy: dict[str, float] | None = None) -> None:
        """Add the wall forces and torques :class:`FusedLammps` left: F[idx] += f through the
        flat (components, N) arrays (each grain touches the wall once). ``flat`` and ``w`` are
        (components, k): flat indices and f_x, f_y (, τ). The powers were added by the kernel
        (``energy`` is unused)."""
        pending, self.pending_fused = self.pending_fused, None
        if pending is None:
            return
        flat, w, FT = pending
        if FT is not None:  # F and T as one flat array
            g = FT.take(flat)
            g += w
            FT.put(flat, g)
            return
        idx = flat[0]
        st.F[:, idx] += w[:2]
        if flat.shape[0] == 3 and st.T is not None:
            st.T[idx] += w[2]

    def elastic_energy(self, st: State) -> float:
        c = self.cand
        if c.size == 0:
            return 0.0
        wc = self.drum.contacts(st.X[0, c], st.X[1, c], self.R, step=st.step, dt=0.0, setup=True)
        k = wc.index
        params = self.params if not self.is_table else _take(self.params_c, k)
        return float(np.sum(L.elastic_energy(self.law_name, wc.xi, self.Reff[k], params)))


# --------------------------------------------------------------------------- the system


POWER_KEYS = ("wall", "normal", "tangential", "sliding", "bond")


class System:
    """Particles plus the active effects; :meth:`compute_forces` is the force function.

    Parameters (all SI):
      ``particles``: :class:`Particles`.
      ``contact``: params of one law (``laws.PaperParams`` / ``LammpsParams`` / ``LiggghtsParams`` /
      ``LinearParams``) for all pairs, or ``{(type_i, type_j): params}`` (symmetric; e.g. one
      ``K`` per pair of radius levels); ``None``: no contacts.
      ``wall``: a :class:`~reference_impl.walls.SmoothDrum` or ``None``; ``wall_contact``: its
      params, or ``{type: params}``.
      ``gravity``: (g_x, g_y) in m/s^2 or ``None``.
      ``bonds``: :class:`~reference_impl.bonds.Bonds` or ``None``.
      ``prescribed``: :class:`~reference_impl.walls.RigidRotation` (or a list) moving the
      ``PRESCRIBED`` particles.
      ``skin`` (m): neighbour skin (LAMMPS ``neighbor``).
      ``rotation``: integrate ω? Default: exactly when some law has a tangential force.
      ``order``: summation order of the effects.
      ``exclude_same_mol``: drop contacts inside a molecule (rigid clumps).
      ``track_energy``: fill :attr:`powers` at each evaluation (costs a few array passes).
    """

    def __init__(
        self,
        particles: Particles,
        *,
        contact: Any = None,
        wall: SmoothDrum | None = None,
        wall_contact: Any = None,
        gravity: tuple[float, float] | None = None,
        bonds: Bonds | None = None,
        prescribed: RigidRotation | list[RigidRotation] | None = None,
        skin: float = 2e-4,
        rotation: bool | None = None,
        order: tuple[str, ...] = EFFECT_ORDER,
        exclude_same_mol: bool = False,
        track_energy: bool = False,
    ) -> None:
        p = particles
        self.particles = p
        self.wall = wall  # the smooth drum (None without one)
        self.n = p.n
        self.radius = p.radius
        self.mass = p.mass
        self.types = p.type
        self.motion = p.motion
        self.skin = float(skin)
        for name in order:
            require(name in EFFECT_ORDER, "order", name, f"allowed: {', '.join(EFFECT_ORDER)}")
        self.order = tuple(order)

        self.prescribed: list[RigidRotation] = (
            []
            if prescribed is None
            else list(prescribed)
            if isinstance(prescribed, list)
            else [prescribed]
        )
        covered = np.zeros(self.n, dtype=bool)
        for rr in self.prescribed:
            covered[np.asarray(rr.index)] = True
        require(
            bool(np.array_equal(covered, self.motion == PRESCRIBED)),
            "prescribed",
            f"{int(covered.sum())} particles",
            f"must cover exactly the {int((self.motion == PRESCRIBED).sum())} PRESCRIBED particles",
        )

        self._effects: dict[str, Any] = {}
        if contact is not None:
            self._effects["pair"] = _PairEffect(self, contact)
        if bonds is not None and bonds.i.size:
            self._effects["bonds"] = _BondEffect(self, bonds)
        if gravity is not None and (gravity[0] != 0.0 or gravity[1] != 0.0):
            self._effects["gravity"] = _GravityEffect(self, gravity)
        if wall is not None:
            require(
                wall_contact is not None, "wall_contact", None, "a wall needs contact parameters"
            )
            self._effects["wall"] = _WallEffect(self, wall, wall_contact)
        tangential = any(
            e.flags.tangential for k, e in self._effects.items() if k in ("pair", "wall")
        )
        self.rotation = tangential if rotation is None else bool(rotation)
        self.neighbours: NeighbourList | None = None
        if "pair" in self._effects or "wall" in self._effects:
            self.neighbours = NeighbourList(
                self.skin,
                exclude_group=self.motion == PRESCRIBED,
                mol=p.mol if exclude_same_mol else None,
            )
        self.track_energy = bool(track_energy)
        self.powers: dict[str, float] = dict.fromkeys(POWER_KEYS, 0.0)
        self._sequence = [self._effects[k] for k in self.order if k in self._effects]
        self._fused = self._fusable()
        if self._fused:
            self._effects["wall"].fused = True
        self._kernel = self._fused_kernel()
        # the effects after the pair effect, when the kernel evaluated pairs and wall
        self._after_kernel = [e.add_fused if e.name == "wall" else e.compute
                              for e in self._sequence[1:]]

        free = self.motion == FREE
        self.inverse_mass = np.where(free, 1.0 / self.mass, 0.0)
        self.inverse_inertia = None
        if self.rotation:
            self.inverse_inertia = np.where(
                self.motion != PRESCRIBED, 1.0 / p.moment_of_inertia(), 0.0
            )
        self.constrained = np.flatnonzero(self.motion != FREE)

    def _fusable(self) -> bool:
        """Can the pair and wall contacts go through one call of the law? Both effects present,
        the pair first in the summation order (it starts from zero forces) and the wall after it,
        one law with the same active parts and floor for both."""
        pair, wall = self._effects.get("pair"), self._effects.get("wall")
        if pair is None or wall is None or self._sequence[0] is not pair:
            return False
        pp = pair.params if not pair.is_table else next(iter(pair.table.values()))
        wp = wall.params if not wall.is_table else next(iter(wall.table.values()))
        return (pair.law_name == wall.law_name and pp.floor == wp.floor
                and pair.flags.tangential == wall.flags.tangential
                and pair.flags.damping == wall.flags.damping)

    def _fused_kernel(self) -> FusedLammps | None:
        """The one-batch evaluation of :mod:`.fused` when it computes this system: the pair
        effect first, the ``lammps`` law, and a smooth wall (if any) fused with the pairs in the
        ``exact`` or ``lammps`` convention."""
        pair, wall = self._effects.get("pair"), self._effects.get("wall")
        if pair is None or self._sequence[0] is not pair or pair.law_name != "lammps":
            return None
        if wall is not None and not (self._fused
                                     and wall.drum.convention in ("exact", "lammps")):
            return None
        return FusedLammps(self, pair, wall)

    # ------------------------------------------------------------------ description

    @property
    def effects(self) -> list[str]:
        """Names of the active effects in summation order (+ ``rotation`` when ω is integrated)."""
        out = []
        for e in self._sequence:
            if e.name in ("pair", "wall"):
                parts = [e.law_name]
                if e.flags.damping:
                    parts.append("damping")
                if e.flags.tangential:
                    parts.append("tangential")
                label = f"{e.name}:{'+'.join(parts)}"
                if e.name == "wall":
                    label += f"({e.drum.convention})"
                out.append(label)
            else:
                out.append(e.name)
        if self.prescribed:
            out.append("prescribed")
        if self.rotation:
            out.append("rotation")
        return out

    # ------------------------------------------------------------------ state

    def initial_state(self) -> State:
        """The state at step 0 from the particle arrays as given (HELD velocities zeroed).

        PRESCRIBED particles keep the given x, v, ω for the setup evaluation (as LAMMPS's
        ``fix move`` leaves them until the first step); give them ``RigidRotation.at(0)`` values
        for a moving wall already at step 0.
        """
        p = self.particles
        st = State.create(p.x, p.v, p.omega, rotation=self.rotation)
        st.V[:, self.motion == HELD] = 0.0
        return st

    def prescribe(self, st: State) -> None:
        """Set x, v, ω of the PRESCRIBED particles at ``st.t``; zero v of HELD particles."""
        for rr in self.prescribed:
            x, y, vx, vy, w = rr.at(st.t)
            idx = rr.index
            st.X[0, idx] = x
            st.X[1, idx] = y
            st.V[0, idx] = vx
            st.V[1, idx] = vy
            if st.W is not None:
                st.W[idx] = w

    def verlet_factors(self, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        """LAMMPS ``nve/sphere`` kick factors: dtfm = dtf/m and dtirotate = (dtf/k)/(R R m).

        dtf = 0.5 dt; zero for particles that are not integrated (HELD: translation only).
        """
        dtf = 0.5 * dt
        free = self.motion == FREE
        dtfm = np.where(free, dtf / self.mass, 0.0)
        dtir = None
        if self.rotation:
            p = self.particles
            if p.inertia is not None:
                dtir = dtf / p.inertia
            else:
                dtir = (dtf / np.asarray(p.inertia_factor, dtype=float)) / (
                    self.radius * self.radius * self.mass
                )
            dtir = np.where(self.motion != PRESCRIBED, dtir, 0.0)
        return dtfm, dtir

    # ------------------------------------------------------------------ forces

    def compute_forces(self, st: State, dt: float, setup: bool = False) -> None:
        """Evaluate all active effects at ``st`` (positions, velocities, ω, ``st.step``, ``st.t``)
        into ``st.F`` (N) and ``st.T`` (N m). Updates the neighbour list first when needed.

        ``setup=True`` marks a setup evaluation (LAMMPS ``run`` start: the region velocity is 0).
        """
        nb = self.neighbours
        if nb is not None and (nb.moved_too_far(st.x) or (setup and nb.builds == 0)):
            self.rebuild(st)
        kernel = self._kernel
        if kernel is not None and kernel.in_use:
            if kernel.dirty:
                kernel.build(st)
            if kernel.wall_ok:
                energy = None
                if self.track_energy:
                    energy = self.powers
                    for k in energy:
                        energy[k] = 0.0
                kernel.compute(st, dt, setup, energy)
                for add in self._after_kernel:
                    add(st, energy)
                if energy is not None and self.prescribed:
                    self._prescribed_power(st, energy)
                return
        st.F.fill(0.0)
        if st.T is not None:
            st.T.fill(0.0)
        energy = None
        if self.track_energy:
            energy = self.powers
            for k in energy:
                energy[k] = 0.0
        fused = self._fused and self._effects["pair"].I.size <= FUSE_MAX_CANDIDATES
        if self._fused:
            self._effects["wall"].fused = fused
        for e in self._sequence:
            if e.name == "wall":
                e.compute(st, energy, dt, setup)
            elif fused and e.name == "pair":
                e.compute_with_wall(st, energy, dt, setup, self._effects["wall"])
            else:
                e.compute(st, energy)
        if energy is not None and self.prescribed:
            self._prescribed_power(st, energy)

    def _prescribed_power(self, st: State, energy: dict[str, float]) -> None:
        """Subtract the power delivered by the driven wall spheres, -(F_w · v_w + τ_w ω_w) (W),
        from ``energy["wall"]``."""
        idx = self.constrained[self.motion[self.constrained] == PRESCRIBED]
        P = st.F[0, idx] * st.V[0, idx] + st.F[1, idx] * st.V[1, idx]
        if st.T is not None:
            P = P + st.T[idx] * st.W[idx]
        energy["wall"] -= float(P.sum())

    def rebuild(self, st: State) -> None:
        """Rebuild the neighbour list and the wall candidates from ``st``'s positions."""
        nb = self.neighbours
        if nb is None:
            return
        nb.build(st.x, self.radius)
        if "pair" in self._effects:
            self._effects["pair"].rebuild(nb.i, nb.j)
        if "wall" in self._effects:
            self._effects["wall"].rebuild(st.X, self.skin)
        if self._kernel is not None:
            self._kernel.dirty = True
            self._kernel.in_use = self._kernel.candidates() <= KERNEL_MAX_CANDIDATES

    def after_restore(self) -> None:
        """Recompute the per-pair constants after a neighbour list was loaded from a checkpoint."""
        nb = self.neighbours
        if nb is None:
            return
        if "pair" in self._effects:
            self._effects["pair"].rebuild(nb.i, nb.j)
        if "wall" in self._effects and nb._ref is not None:
            # wall candidates from the reference positions of the last build, as in the run
            self._effects["wall"].rebuild(nb._ref, self.skin)
        if self._kernel is not None:
            self._kernel.dirty = True
            self._kernel.in_use = self._kernel.candidates() <= KERNEL_MAX_CANDIDATES

    # ------------------------------------------------------------------ energy

    def kinetic_energy(self, st: State) -> tuple[float, float]:
        """(translational, rotational) kinetic energy of the non-prescribed particles (J)."""
        g = self.motion != PRESCRIBED
        m = self.mass[g]
        ke = 0.5 * float(np.sum(m * (st.V[0, g] ** 2 + st.V[1, g] ** 2)))
        kr = 0.0
        if st.W is not None:
            kr = 0.5 * float(np.sum(self.particles.moment_of_inertia()[g] * st.W[g] ** 2))
        return ke, kr

    def potential_energy(self, st: State) -> dict[str, float]:
        """Elastic energy in contacts and bonds, and gravitational potential -Σ m g·x (J)."""
        out = {"elastic": 0.0, "gravity": 0.0}
        if "pair" in self._effects:
            out["elastic"] += self._effects["pair"].elastic_energy(st)
        if "wall" in self._effects:
            out["elastic"] += self._effects["wall"].elastic_energy(st)
        if "bonds" in self._effects:
            out["elastic"] += self._effects["bonds"].bonds.energy(st.X)
        if "gravity" in self._effects:
            out["gravity"] = self._effects["gravity"].potential(st)
        return out
