"""One evaluation of the ``lammps`` law for the pair and smooth-wall contacts, with a small fixed
number of array operations per step.

The candidates (the neighbour list's pairs, then the grains within a skin of the smooth wall)
are the columns of one float table whose constant rows (R_i + R_j, R_i, R_j, R_eff, K,
eta m_eff, x_t eta m_eff, mu, the torque arm's ξ factor) are filled once per neighbour rebuild.
Each step writes the geometry rows of every candidate (pairs: d = r_i - r_j and |d|^2; wall:
gap, ξ, n from :meth:`~reference_impl.walls.SmoothDrum.candidate_rows`), finds the contacts of
both kinds with one comparison, gathers their columns with one ``take`` (pairs first, then the
wall, each in candidate order: the order of the contacts of :mod:`reference_impl.system`'s
evaluation) and runs the law on (2, k) arrays.

Every force, torque and their sums are the IEEE results of :func:`reference_impl.laws.lammps`
and of :mod:`reference_impl.system`'s summation: the same operations on the same operands in the
same order. The rewrites used are exact identities: a product computed once per rebuild instead
of once per step (eta m_eff, x_t (eta m_eff)); ``a + s n_y`` as ``a + (n_y s)``; ``0 <= x < c``
for non-negative floats as the same comparison of their bit patterns as unsigned integers (a
NaN or a negative number compares larger); the wall's torque arm R_i - 0 ξ = R_i; the wall's
ω_j = 0 and v_j = v_wall through extra columns of the velocity table (v - 0 is v).

Used by :class:`reference_impl.system.System` when the pair effect is first in the summation
order, both the pairs and the wall (if any) use the ``lammps`` law with the same active parts,
and no energy is recorded (the powers need the general path).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .laws import _TINY
from .state import State

# rows of the candidate table
_Q, _D, _XI, _RR, _REFF, _K, _DP, _XTDP, _MU, _HF = 0, 1, 3, 4, 6, 7, 8, 9, 10, 11
_ROWS = 12


class FusedLammps:
    """The pair contacts and the smooth-wall contacts of a :class:`System` in one batch.

    ``pair`` and ``wall`` are the system's effects (``wall`` may be None). :meth:`compute`
    replaces the pair effect's evaluation; the wall's forces are left in ``wall.pending`` for
    the wall effect to add in its place of the summation order.
    """

    def __init__(self, system: Any, pair: Any, wall: Any | None) -> None:
        self.sys = system
        self.pair = pair
        self.wall = wall
        self.floor_zero = pair.params.floor == "zero" if not pair.is_table else (
            next(iter(pair.table.values())).floor == "zero")
        self.damping = pair.flags.damping
        self.tangential = pair.flags.tangential and self.damping
        self.dirty = True
        self._sign = np.array([[1.0], [-1.0]])

    # ------------------------------------------------------------------ per rebuild

    def build(self, st: State) -> None:
        """Fill the candidate tables from the current neighbour list and wall candidates."""
        s, pair, wall = self.sys, self.pair, self.wall
        N = s.n
        I, J = pair.I, pair.J
        P = I.size
        c = wall.cand if wall is not None else np.zeros(0, dtype=np.int64)
        Wc = c.size
        M = P + Wc
        self.torque = st.T is not None and self.tangential
        nt = 3 if self.torque else 2
        self.nt = nt
        self.rot = st.W is not None
        T = np.zeros((_ROWS, M))
        pp = pair.params
        T[_XI, :P] = pair.radsum
        T[_RR, :P] = pair.Ri
        T[_RR + 1, :P] = pair.Rj
        T[_REFF, :P] = pair.Reff
        T[_K, :P] = pp.K
        dp = pp.eta * pair.meff
        T[_DP, :P] = dp
        T[_XTDP, :P] = pp.x_t * dp
        T[_MU, :P] = pp.mu
        T[_HF, :P] = 0.5
        qmax = np.empty(M)
        qmax[:P] = pair.radsum2
        # index rows: 0 j (velocity table: the wall's j is column N + w), 1 i; then the flat
        # (component-major) force indices of i and of j for the pair sums (a wall contact sends
        # its part to the spare bin nt N), then those of the wall contacts
        IJ = np.zeros((2 + 3 * nt, M), dtype=np.int64)
        IJ[0, :P] = J
        IJ[1, :P] = I
        for r in range(nt):
            IJ[2 + r, :P] = I + r * N
            IJ[2 + nt + r, :P] = J + r * N
        IJ[2:2 + 2 * nt, P:] = nt * N
        pairs = np.empty((2, P), dtype=np.int64)
        pairs[0] = I
        pairs[1] = J
        self.pairs = pairs
        if Wc:
            wp = wall.params_c if wall.is_table else wall.params
            T[_RR, P:] = wall.R
            T[_RR + 1, P:] = wall.drum.R_wall
            T[_REFF, P:] = wall.Reff
            T[_K, P:] = wp.K
            dpw = wp.eta * wall.m
            T[_DP, P:] = dpw
            T[_XTDP, P:] = wp.x_t * dpw
            T[_MU, P:] = wp.mu
            T[_HF, P:] = 0.0
            qmax[P:] = wall.R
            IJ[0, P:] = N + np.arange(Wc)
            IJ[1, P:] = c
            for r in range(nt):
                IJ[2 + 2 * nt + r, P:] = c + r * N
            # 0 <= gap < R_i implies |x - centre| > 0 (the general test) when R_i < R_drum;
            # otherwise the system uses its general evaluation
            self.wall_ok = bool(np.all(wall.R < wall.drum.R))
        else:
            self.wall_ok = True
        self.P, self.Wc, self.M, self.N = P, Wc, M, N
        self.T = T
        self.Qu = T[_Q].view(np.uint64)
        self.qmax_u = qmax.view(np.uint64).copy()
        self.mask = np.empty(M, dtype=bool)
        self.IJ = IJ
        self.c = c
        rows_v = 3 if self.rot else 2
        self.Vx = np.zeros((rows_v, N + Wc))
        # per-step views
        self.T_D_p = T[_D:_D + 2, :P]
        self.T_Q_p = T[_Q, :P]
        self.D2_p = np.empty((2, P))
        self.XX_p = np.empty((2, 2, P))
        self.rot_buf = np.empty((2, 1))
        self.wall_out = (T[_Q, P:], T[_D:_D + 2, P:], T[_XI, P:], self.Vx[:2, N:])
        self.Xc = np.empty((2, Wc))
        self.R_c = wall.R if wall is not None else None
        self.dirty = False

    # ------------------------------------------------------------------ per step

    def compute(self, st: State, dt: float, setup: bool) -> None:
        """The pair forces into ``st.F``/``st.T`` (overwritten: the pair effect comes first) and
        the wall's into ``wall.pending``."""
        if self.dirty:
            self.build(st)
        wall = self.wall
        if wall is not None:
            wall.pending = wall.pending_fused = None
        P, Wc, N, nt = self.P, self.Wc, self.N, self.nt
        X = st.X
        if P:
            XX = X.take(self.pairs, axis=1, out=self.XX_p)  # [component, i or j, pair]
            D = self.T_D_p
            np.subtract(XX[:, 0], XX[:, 1], out=D)
            D2 = np.multiply(D, D, out=self.D2_p)
            np.add(D2[0], D2[1], out=self.T_Q_p)
        if Wc:
            X.take(self.c, axis=1, out=self.Xc)
            wall.drum.candidate_rows(self.Xc, self.R_c, *self.wall_out, step=st.step, dt=dt,
                                     setup=setup, work=self.rot_buf)
        # pairs: |d|^2 < (R_i + R_j)^2; wall: 0 <= gap < R_i (both as unsigned bit patterns)
        k = np.less(self.Qu, self.qmax_u, out=self.mask).nonzero()[0]
        K = k.size
        FT = st.F.base
        joint = (self.torque and FT is not None and FT.shape[0] == 3 and st.T.base is FT
                 and FT.flags.c_contiguous)
        if K == 0:
            st.F.fill(0.0)
            if st.T is not None:
                st.T.fill(0.0)
            return
        kp = int(k.searchsorted(P))
        B = self.T.take(k, axis=1)
        IJ = self.IJ.take(k, axis=1)
        if kp:
            Bq = B[_Q, :kp]
            r = np.sqrt(Bq)
            rinv = np.divide(1.0, r, out=Bq)
            Bx = B[_XI, :kp]
            np.subtract(Bx, r, out=Bx)
            Bd = B[_D:_D + 2, :kp]
            np.multiply(Bd, rinv, out=Bd)
        n = B[_D:_D + 2]
        xi = B[_XI]
        # velocities (and spins) of i and j: the wall's j columns hold v_wall and ω = 0
        Vx = self.Vx
        VW = st.V.base
        if self.rot and VW is not None and VW.shape[0] == 3 and st.W.base is VW:
            Vx[:, :N] = VW
        else:
            Vx[:2, :N] = st.V
            if self.rot:
                Vx[2, :N] = st.W
        A = Vx.take(IJ[0:2], axis=1)  # (rows, 2, K): [component, j or i, contact]
        v = np.subtract(A[:2, 1], A[:2, 0])
        # laws.lammps, term by term on (2, K) rows
        vn = v * n
        vnnr = np.add(vn[0], vn[1])
        F_el = np.multiply(xi, B[_REFF])
        np.sqrt(F_el, out=F_el)
        np.multiply(B[_K], F_el, out=F_el)
        F_el *= xi
        if self.damping:
            F = np.multiply(B[_DP], vnnr)
            np.subtract(F_el, F, out=F)
        else:
            F = F_el
        if self.floor_zero:
            np.maximum(F, 0.0, out=F)
        # the weights of the sums: rows f_x, f_y (, τ_i) of i, then -f_x, -f_y (, τ_j) of j
        WT = np.empty((2 * nt, K))
        f = WT[0:2]
        np.multiply(n, F, out=f)
        if self.tangential:
            vt = np.multiply(n, vnnr)
            np.subtract(v, vt, out=vt)
            if self.rot:
                # spin = R_i ω_i + R_j ω_j; v_tr = (v_t,x + spin n_y, v_t,y - spin n_x)
                RW = np.multiply(B[_RR:_RR + 2], A[2, ::-1])
                spin = np.add(RW[0], RW[1])
                sn = np.multiply(n[::-1], spin)
                sn *= self._sign
                vt += sn
            vr = np.multiply(vt, vt)
            vrel = np.add(vr[0], vr[1])
            np.sqrt(vrel, out=vrel)
            cap = np.abs(F)
            np.multiply(B[_MU], cap, out=cap)
            fsmag = np.multiply(B[_XTDP], vrel)
            Ft = np.minimum(cap, fsmag, out=cap)
            np.maximum(vrel, _TINY, out=vrel)
            Ft /= vrel
            np.negative(Ft, out=Ft)
            fs = np.multiply(vt, Ft, out=vt)
            f += fs
            if self.torque:
                # F_t = fs_y n_x - fs_x n_y; torques (R - hf ξ)(-F_t), hf = 1/2 (pairs), 0 (wall)
                c2 = np.multiply(fs[::-1], n)
                cr = np.subtract(c2[0], c2[1])
                np.negative(cr, out=cr)
                half = np.multiply(B[_HF], xi)
                arm = np.subtract(B[_RR:_RR + 2], half)
                np.multiply(arm, cr, out=WT[nt - 1::nt])
        np.negative(f, out=WT[nt:nt + 2])
        if kp:
            ntn = nt * N
            b_i = np.bincount(IJ[2:2 + nt].ravel(), WT[:nt].ravel(), ntn + 1)
            b_j = np.bincount(IJ[2 + nt:2 + 2 * nt].ravel(), WT[nt:].ravel(), ntn + 1)
            if joint:
                np.add(b_i[:ntn], b_j[:ntn], out=FT.reshape(-1))
            else:
                np.add(b_i[:2 * N].reshape(2, N), b_j[:2 * N].reshape(2, N), out=st.F)
                if st.T is not None:
                    if self.torque:
                        np.add(b_i[2 * N:ntn], b_j[2 * N:ntn], out=st.T)
                    else:
                        st.T.fill(0.0)
        else:
            st.F.fill(0.0)
            if st.T is not None:
                st.T.fill(0.0)
        if kp < K:
            wall.pending_fused = (IJ[2 + 2 * nt:, kp:], WT[:nt, kp:], joint)
