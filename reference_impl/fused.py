"""One evaluation of the ``lammps`` law for the pair and smooth-wall contacts, with a small fixed
number of array operations per step.

The candidates (the neighbour list's pairs, then the grains within a skin of the smooth wall)
have their constants (R_i + R_j, R_i, R_j, R_eff, K, eta m_eff, x_t eta m_eff, mu, the torque
arm's ξ factor) and their index arrays laid out once per neighbour rebuild. Each step writes the
geometry of every candidate (pairs: d = r_i - r_j, |d|^2, |d|; wall: gap and the vector from
the contact point to the centre, :meth:`~reference_impl.walls.SmoothDrum.candidate_rows`), finds
the contacts of both kinds with one comparison, and evaluates the law on (2, k) rows of the
contacts (pairs first, then the wall, each in candidate order: the order of the contacts in
:mod:`reference_impl.system`'s evaluation). The constants and indices of the contacts are kept
while the set of contacts stays the same (in a settled bed it changes in a few steps of a
thousand), so a step gathers only the geometry and the velocities.

Every force, torque and their sums are the IEEE results of :func:`reference_impl.laws.lammps`
and of :mod:`reference_impl.system`'s summation: the same operations on the same operands in
the same order. The rewrites used are exact identities: a product computed once per rebuild
instead of once per step (eta m_eff, x_t (eta m_eff)); ``0 <= x < c`` for non-negative floats
as the same comparison of their bit patterns as unsigned integers (a NaN or a negative number
compares larger); the wall's torque arm R_i - 0 ξ = R_i; the wall's ω_j = 0 and v_j = v_wall
through extra entries of the velocity array (v - 0 is v, and R_wall 0 adds ±0 to R_i ω_i);
``f + (-q) v`` as ``f - q v``. The last rewrite, (-q) v = -(q v), and forming -F_t as
g_y n_x - g_x n_y from g = q v_tr can change the sign of an exact zero of a contact's
tangential force or torque, never a value; such a zero is added to a sum of ``np.bincount``
(which starts from +0, so a bin is never -0) or to one, where +0 and -0 give the same bits.

Used by :class:`reference_impl.system.System` when the pair effect is first in the summation
order, both the pairs and the wall (if any) use the ``lammps`` law with the same active parts,
with or without the energy ledger (the dissipated powers and the wall's work are added in the
general path's order).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .laws import _TINY
from .state import State
from .walls import candidate_work

# rows of the per-candidate constants (R_i + R_j or R_i, and the arm's factor of ξ, twice: they
# meet (2, k) rows)
_XI, _XI2, _HF, _HF2, _RI, _RJ, _REFF, _K, _DP, _XTDP, _MU = range(11)
_CONST_ROWS = 11

#: the column (1, -1): multiplies the rows of a (2, k) array by +1 and -1 (exact)
_PLUS_MINUS = np.array([[1.0], [-1.0]])


def _col(*values: int) -> np.ndarray:
    """A column (len, 1) of integers."""
    return np.array(values, dtype=np.int64).reshape(-1, 1)


class FusedLammps:
    """The pair contacts and the smooth-wall contacts of a :class:`System` in one batch.

    ``pair`` and ``wall`` are the system's effects (``wall`` may be None). :meth:`compute`
    replaces the pair effect's evaluation; the wall's forces are left in ``wall.pending_fused``
    for the wall effect to add in its place of the summation order.
    """

    def __init__(self, system: Any, pair: Any, wall: Any | None) -> None:
        self.sys = system
        self.pair = pair
        self.wall = wall
        first = next(iter(pair.table.values())) if pair.is_table else pair.params
        self.floor_zero = first.floor == "zero"
        self.damping = pair.flags.damping
        self.tangential = pair.flags.tangential and self.damping
        self.dirty = True
        self.in_use = False  # set by the system at each neighbour rebuild (a size limit)
        self.wall_ok = True

    def candidates(self) -> int:
        """Pairs plus wall candidates of the current neighbour list."""
        return self.pair.I.size + (self.wall.cand.size if self.wall is not None else 0)

    # ------------------------------------------------------------------ per rebuild

    def build(self, st: State) -> None:
        """Lay out the candidates of the current neighbour list and wall candidate set."""
        s, pair, wall = self.sys, self.pair, self.wall
        N = s.n
        I, J = pair.I, pair.J
        P = I.size
        c = wall.cand if wall is not None else np.zeros(0, dtype=np.int64)
        Wc = c.size
        M = P + Wc
        self.torque = st.T is not None and self.tangential
        nt = 3 if self.torque else 2
        self.rot = st.W is not None
        rv = 3 if self.rot else 2
        self.P, self.Wc, self.M, self.N, self.nt, self.rv = P, Wc, M, N, nt, rv
        self.wall_ok = True

        Tc = np.zeros((_CONST_ROWS, M))
        pp = pair.params
        Tc[_XI, :P] = pair.radsum
        Tc[_XI2, :P] = pair.radsum
        Tc[_RI, :P] = pair.Ri
        Tc[_RJ, :P] = pair.Rj
        Tc[_REFF, :P] = pair.Reff
        Tc[_K, :P] = pp.K
        dp = pp.eta * pair.meff
        Tc[_DP, :P] = dp
        Tc[_XTDP, :P] = pp.x_t * dp
        Tc[_MU, :P] = pp.mu
        Tc[_HF:_HF2 + 1, :P] = 0.5
        qmax = np.empty(M)
        qmax[:P] = pair.radsum2

        # per-step geometry, flat: [test value of all candidates (pairs |d|^2, wall gap)],
        # then pairs [|d|, d_x, d_y], then wall [del_x, del_y] (blocks of P and Wc; the wall's
        # gap is read from the test values)
        self.G = np.empty(M + 3 * P + 2 * Wc)
        G = self.G
        self.Q = G[:M]
        self.Qu = self.Q.view(np.uint64)
        o = M
        self.Rp = G[o:o + P]
        self.Dp = G[o + P:o + 3 * P].reshape(2, P)
        o = M + 3 * P
        self.Dw = G[o:o + 2 * Wc].reshape(2, Wc)
        self.D2p = np.empty((2, P))
        self.D2p_0, self.D2p_1 = self.D2p[0], self.D2p[1]
        self.XXp = np.empty((2, 2, P))
        self.XXp_i, self.XXp_j = self.XXp[0], self.XXp[1]
        self.Qp, self.Qw = self.Q[:P], self.Q[P:]

        # velocities, flat: [v_x, v_y (, ω) of the N particles], then v_wall x, y (, ω_j = 0)
        # of the wall candidates
        self.Vf = np.zeros(rv * N + rv * Wc)
        self.Vw = self.Vf[rv * N:rv * N + 2 * Wc].reshape(2, Wc)

        # i and j of each candidate (the wall's j: its v_wall entry rv N + w in Vf)
        self.Iall = np.concatenate([I, c])
        self.Jall = np.concatenate([J, rv * N + np.arange(Wc)])
        self.pidx = np.concatenate([I, I + N, J, J + N]).reshape(2, 2, P)
        if Wc:
            wp = wall.params_c if wall.is_table else wall.params
            Tc[_XI, P:] = wall.R
            Tc[_XI2, P:] = wall.R
            Tc[_RI, P:] = wall.R
            Tc[_RJ, P:] = wall.drum.R_wall
            Tc[_REFF, P:] = wall.Reff
            Tc[_K, P:] = wp.K
            dpw = wp.eta * wall.m
            Tc[_DP, P:] = dpw
            Tc[_XTDP, P:] = wp.x_t * dpw
            Tc[_MU, P:] = wp.mu
            Tc[_HF:_HF2 + 1, P:] = 0.0
            qmax[P:] = wall.R
            self.widx = np.concatenate([c, c + N, c + N, c, c, c + N]).reshape(6, Wc)
            # 0 <= gap < R_i implies |x - centre| > 0 (the general test) when R_i < R_drum;
            # otherwise the system uses its general evaluation
            self.wall_ok = bool(np.all(wall.R < wall.drum.R))
        self.Tc = Tc
        self.qmax_u = qmax.view(np.uint64).copy()
        self.mask = np.empty(M, dtype=bool)
        self.mask_bytes = b""
        self.work = candidate_work(Wc)
        self.K = -1
        self._layout: tuple[Any, ...] | None = None
        self.dirty = False

    def _bind(self, st: State) -> tuple[Any, ...]:
        """How the state keeps its arrays: (F, V, W, joint, flat F and T, flat V and ω) with
        ``joint`` when F and T are rows of one C-contiguous (3, N) array (the integrator's);
        the flat velocity source when v and ω are rows of one."""
        FT = st.F.base
        joint = bool(self.torque and FT is not None and FT.shape == (3, self.N)
                     and st.T.base is FT and FT.flags.c_contiguous
                     and st.F.flags.c_contiguous)
        VW = st.V.base
        vjoint = bool(self.rot and VW is not None and VW.shape == (3, self.N)
                      and st.W.base is VW and VW.flags.c_contiguous)
        self.Vf_particles = self.Vf[:3 * self.N] if vjoint else None
        return (st.F, st.V, st.W, joint, FT.reshape(-1) if joint else None,
                VW.reshape(-1) if vjoint else None)

    def _contacts(self) -> None:
        """The constants, index rows and work arrays of the current set of contacts
        (``self.mask``)."""
        k = self.mask.nonzero()[0]
        K = k.size
        self.K = K
        self.kp = kp = int(k.searchsorted(self.P))
        if K == 0:
            return
        P, Wc, M, N, nt, rv = self.P, self.Wc, self.M, self.N, self.nt, self.rv
        ntn = nt * N
        C = self.Tc.take(k, axis=1)
        ik = self.Iall.take(k)
        jk = self.Jall.take(k)
        # positions in G of |d| (gap) twice, d_x, d_y: pairs M + (0, 0, P, 2P) + k; wall: the
        # gap at k itself (the test values), del at M + 3P + (0, Wc) + (k - P)
        gidx = np.empty((4, K), dtype=np.int64)
        add = np.add
        add(k[:kp], _col(M, M, M + P, M + 2 * P), out=gidx[:, :kp])
        add(k[kp:], _col(0, 0, M + 2 * P, M + 2 * P + Wc), out=gidx[:, kp:])
        # in Vf: v_x,i v_y,i v_x,j v_y,j (ω_i ω_j); the wall's j entries are v_wall (and 0)
        nv = 2 * rv
        vidx = np.empty((nv, K), dtype=np.int64)
        vidx[0] = ik
        add(ik, N, out=vidx[1])
        vidx[2] = jk
        add(jk[:kp], N, out=vidx[3, :kp])
        add(jk[kp:], Wc, out=vidx[3, kp:])
        if rv == 3:
            add(ik, 2 * N, out=vidx[4])
            add(jk[:kp], 2 * N, out=vidx[5, :kp])
            add(jk[kp:], 2 * Wc, out=vidx[5, kp:])
        # the flat force indices of both sides for one bincount (j side from bin ntn + 1; the
        # wall contacts' parts to the spare bins ntn and 2 ntn + 1), and the wall's own
        rows = np.arange(nt).reshape(-1, 1) * N
        sij = np.empty((2 * nt, K), dtype=np.int64)
        add(ik[:kp], rows, out=sij[:nt, :kp])
        add(jk[:kp], rows + (ntn + 1), out=sij[nt:, :kp])
        sij[:nt, kp:] = ntn
        sij[nt:, kp:] = 2 * ntn + 1
        self.gidx, self.vidx, self.sij = gidx, vidx, sij.reshape(-1)
        self.sw = np.add(ik[kp:], rows)
        e = np.empty
        Gk = e((4, K))
        VG = e((nv, K))
        WT = e((2 * nt, K))
        vt = e((2, K))
        vr = e((2, K))
        t2 = e((2, K))
        # rows n_y, n_x of the normals (Gk[2:4] once normalised), and the rows of t2
        self.swapped = (Gk[3:1:-1], t2[0], t2[1])
        self.bufs = (
            C[_XI:_XI2 + 1], C[_RI:_RJ + 1], C[_REFF], C[_K], C[_DP], C[_XTDP], C[_MU],
            C[_HF:_HF2 + 1], Gk, Gk[0:2], Gk[2:4], VG, VG[0:2], VG[2:4],
            VG[4:6] if nv == 6 else None, WT.reshape(-1), WT[0:2], WT[nt - 1::nt], WT[nt:nt + 2],
            e((2, K)), e((2, K)), e(K), e(K), e(K), vt, e((2, K)), t2, vr, vr[0],
            e(K), e(K), e(K), e((2, K)), WT[:nt, kp:], 2 * (ntn + 1), ntn)

    def _add_powers(self, energy: dict[str, float], P_n: np.ndarray, P_t: np.ndarray | None,
                    sliding: np.ndarray | None, f: np.ndarray, v_wall: np.ndarray,
                    w_wall: float) -> None:
        """Add the pairs' and then the wall's dissipated powers (W), and the wall's work on the
        grains F · v_wall (W, when the wall turns at this step), as
        :func:`reference_impl.system._add_powers` and the wall effect do."""
        kp, K = self.kp, self.K
        for part in (slice(0, kp), slice(kp, K)):
            if part.start == part.stop:
                continue
            energy["normal"] += float(P_n[part].sum())
            if P_t is not None and sliding is not None:
                P = P_t[part]
                slide = sliding[part]
                energy["sliding"] += float(P[slide].sum())
                energy["tangential"] += float(P[~slide].sum())
        if kp < K and w_wall != 0.0:
            fw, vw = f[:, kp:], v_wall[:, kp:]
            energy["wall"] += float(np.sum(fw[0] * vw[0] + fw[1] * vw[1]))

    # ------------------------------------------------------------------ per step

    def compute(self, st: State, dt: float, setup: bool,
                energy: dict[str, float] | None = None) -> None:
        """The pair forces into ``st.F``/``st.T`` (overwritten: the pair effect comes first) and
        the wall's into ``wall.pending_fused``; with ``energy``, the dissipated powers and the
        wall's work added to it (W), the pairs' first, as the general path adds them."""
        if self.dirty:
            self.build(st)
        wall = self.wall
        if wall is not None:
            wall.pending = wall.pending_fused = None
        P, Wc, N = self.P, self.Wc, self.N
        Xf = st.X.reshape(-1)
        if P:
            Xf.take(self.pidx, out=self.XXp)  # [i or j, component, pair]
            D = np.subtract(self.XXp_i, self.XXp_j, out=self.Dp)
            np.multiply(D, D, out=self.D2p)
            Qp = np.add(self.D2p_0, self.D2p_1, out=self.Qp)
            np.sqrt(Qp, out=self.Rp)
        Vf = self.Vf
        if Wc:
            work = self.work
            X6 = Xf.take(self.widx, out=work.X6)  # rows x, y, y, x, x, y of the candidates
            Qw = self.Qw
            w_wall = wall.drum.candidate_rows(X6, Qw, self.Dw, self.Vw, step=st.step, dt=dt,
                                              setup=setup, work=work)
        # pairs: |d|^2 < (R_i + R_j)^2; wall: 0 <= gap < R_i (both as unsigned bit patterns)
        np.less(self.Qu, self.qmax_u, out=self.mask)
        mb = self.mask.tobytes()
        if mb != self.mask_bytes:
            self.mask_bytes = mb
            self._contacts()
        K, kp = self.K, self.kp
        lay = self._layout
        if lay is None or lay[0] is not st.F or lay[1] is not st.V or lay[2] is not st.W:
            lay = self._layout = self._bind(st)
        joint, FTf, Vsrc = lay[3], lay[4], lay[5]
        if K == 0:
            st.F.fill(0.0)
            if st.T is not None:
                st.T.fill(0.0)
            return
        # velocities (and spins) of i and j: the wall's j entries hold v_wall and ω = 0
        if Vsrc is not None:
            self.Vf_particles[...] = Vsrc
        else:
            Vf[:2 * N] = st.V.reshape(-1)
            if self.rot:
                Vf[2 * N:3 * N] = st.W
        (cXI2, cRR, cREFF, cK, cDP, cXTDP, cMU, cHF2, Gk, R2, n, VG, v, vj, W2, WTf,
         f, tq, fneg, xi2, vn, vnnr, F_el, F, vt, RW, t2, vr, vrel, cap, fsmag, cr,
         arm, f_wall, nbins, ntn) = self.bufs
        mul, sub, add = np.multiply, np.subtract, np.add
        # pairs: ξ = (R_i + R_j) - r, n = d (1/r); wall: ξ = R_i - gap, n = del (1/gap)
        self.G.take(self.gidx, out=Gk)
        sub(cXI2, R2, xi2)  # ξ in both rows
        xi = xi2[0]
        np.divide(1.0, R2, R2)
        mul(n, R2, n)
        Vf.take(self.vidx, out=VG)
        sub(v, vj, v)
        # laws.lammps, term by term on (2, K) rows
        mul(v, n, vn)
        add(vn[0], vn[1], vnnr)
        mul(xi, cREFF, F_el)
        np.sqrt(F_el, F_el)
        mul(cK, F_el, F_el)
        mul(F_el, xi, F_el)
        if self.damping:
            mul(cDP, vnnr, F)
            sub(F_el, F, F)
        else:
            F = F_el
        if self.floor_zero:
            np.maximum(F, 0.0, out=F)
        P_n = P_t = sliding = None
        if energy is not None:
            P_n = F - F_el  # laws.lammps: -(F - F_el) vnnr
            np.negative(P_n, out=P_n)
            P_n *= vnnr
        # the weights of the sums: rows f_x, f_y (, τ_i) of i, then -f_x, -f_y (, τ_j) of j
        mul(n, F, f)
        if self.tangential:
            mul(n, vnnr, vt)
            sub(v, vt, vt)
            if W2 is not None:
                # spin = R_i ω_i + R_j ω_j; v_tr = (v_t,x + spin n_y, v_t,y - spin n_x)
                mul(cRR, W2, RW)
                spin = add(RW[0], RW[1], RW[0])
                # t2 = (n_y spin, -(n_x spin)); v_t,y + (-(n_x spin)) is v_t,y - n_x spin exactly
                mul(self.swapped[0], spin, t2)
                mul(t2, _PLUS_MINUS, t2)
                add(vt, t2, vt)
            mul(vt, vt, vr)
            add(vr[0], vr[1], vrel)
            np.sqrt(vrel, vrel)
            np.abs(F, cap)
            mul(cMU, cap, cap)
            mul(cXTDP, vrel, fsmag)
            if energy is not None:
                sliding = fsmag > cap
            q = np.minimum(cap, fsmag, out=cap)
            np.maximum(vrel, _TINY, out=vrel)
            np.divide(q, vrel, q)
            # fs = (-q) v_tr = -g with g = q v_tr: f + fs = f - g
            g = mul(vt, q, vt)
            sub(f, g, f)
            if self.torque:
                # -F_t = -(fs_y n_x - fs_x n_y) = g_y n_x - g_x n_y; torques (R - hf ξ)(-F_t),
                # hf = 1/2 (pairs), 0 (wall)
                n_yx, g0n1, g1n0 = self.swapped
                mul(g, n_yx, t2)  # rows g_x n_y, g_y n_x
                sub(g1n0, g0n1, cr)
                half = mul(cHF2, xi2, xi2)
                sub(cRR, half, arm)
                mul(arm, cr, tq)
            if energy is not None:
                # laws.lammps: -(fs_x v_x + fs_y v_y + τ_i ω_i + τ_j ω_j), fs = -g
                fs = np.negative(g)
                P_t = fs[0] * v[0] + fs[1] * v[1]
                if W2 is not None:
                    P_t = P_t + tq[0] * W2[0]
                    P_t = P_t + tq[1] * W2[1]
                P_t = -P_t
        np.negative(f, fneg)
        if energy is not None:
            self._add_powers(energy, P_n, P_t, sliding, f, vj, w_wall if Wc else 0.0)
        if kp:
            b = np.bincount(self.sij, WTf, nbins)
            if joint:
                add(b[:ntn], b[ntn + 1:2 * ntn + 1], FTf)
            else:
                b_i, b_j = b[:ntn], b[ntn + 1:2 * ntn + 1]
                add(b_i[:2 * N].reshape(2, N), b_j[:2 * N].reshape(2, N), st.F)
                if st.T is not None:
                    if self.torque:
                        add(b_i[2 * N:], b_j[2 * N:], st.T)
                    else:
                        st.T.fill(0.0)
        else:
            st.F.fill(0.0)
            if st.T is not None:
                st.T.fill(0.0)
        if kp < K:
            wall.pending_fused = (self.sw, f_wall, FTf if joint else None)
