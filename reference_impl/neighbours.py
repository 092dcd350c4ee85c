"""Neighbour search: a cell list with a skin, rebuilt only when needed.

A pair (i, j) is a *candidate* when |r_i - r_j| < R_i + R_j + skin (LAMMPS's size-aware granular
neighbour cutoff ``radi + radj + skin`` with ``neighbor skin bin``). The list is rebuilt when some
grain has moved more than skin/2 since the last build (LAMMPS ``neigh_modify delay 0 every 1 check
yes``: trigger ``|Δr|^2 > (skin/2)^2``); then every true contact is among the candidates, because
two grains approach each other by at most skin between builds.

Building is a cell list over a square grid of cells of side >= 2 R_max + skin: grains are sorted by
cell key and every grain looks at its own cell and four neighbouring cells (a half stencil), so
each pair is generated once. Cost O(N) per build apart from one integer sort; the per-step check is
O(N) and allocation-free. Pairs come out with i < j, sorted by (i, j).
"""

from __future__ import annotations

import numpy as np

from .errors import require

# half stencil: own cell (only later grains) and four neighbours, so every pair appears once
_HALF_STENCIL = ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1))
# cells are made this much larger than the cutoff so that rounding in (x - lo) / size can never
# put two grains closer than the cutoff two cells apart
_CELL_MARGIN = 1.0 + 1e-9


def _as_xy(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float)
    require(x.ndim == 2 and x.shape[1] == 2, "x.shape", x.shape, "must be (N, 2)")
    return x[:, 0], x[:, 1]


def _exclusion(
    i: np.ndarray,
    j: np.ndarray,
    exclude_group: np.ndarray | None,
    mol: np.ndarray | None,
) -> np.ndarray | None:
    keep = None
    if exclude_group is not None:
        keep = ~(exclude_group[i] & exclude_group[j])
    if mol is not None:
        same = (mol[i] == mol[j]) & (mol[i] != 0)
        keep = ~same if keep is None else keep & ~same
    return keep


def brute_force_pairs(
    x: np.ndarray,
    radius: np.ndarray,
    skin: float,
    *,
    exclude_group: np.ndarray | None = None,
    mol: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """All pairs i < j with |r_i - r_j| < R_i + R_j + skin, by checking every pair (O(N^2)).

    For tests. ``exclude_group``: bool (N,), pairs with both members True are left out (LAMMPS
    ``neigh_modify exclude type W W``); ``mol``: int (N,), pairs within one molecule (mol != 0) are
    left out (``neigh_modify exclude molecule/intra``).
    """
    xs, ys = _as_xy(x)
    radius = np.asarray(radius, dtype=float)
    i, j = np.triu_indices(xs.size, k=1)
    dx = xs[i] - xs[j]
    dy = ys[i] - ys[j]
    cut = radius[i] + radius[j] + skin
    ok = dx * dx + dy * dy < cut * cut
    keep = _exclusion(i, j, exclude_group, mol)
    if keep is not None:
        ok &= keep
    return i[ok], j[ok]


def cell_list_pairs(
    x: np.ndarray,
    radius: np.ndarray,
    skin: float,
    *,
    cell_size: float | None = None,
    exclude_group: np.ndarray | None = None,
    mol: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Candidate pairs i < j with |r_i - r_j| < R_i + R_j + skin, by a cell list.

    ``cell_size`` (m) defaults to (2 max R + skin) and must not be smaller. Returns int64 arrays
    sorted by (i, j). Exclusions as in :func:`brute_force_pairs`.
    """
    xs, ys = _as_xy(x)
    radius = np.asarray(radius, dtype=float)
    n = xs.size
    require(skin >= 0.0 and np.isfinite(skin), "skin", skin, "must be finite and >= 0 (m)")
    empty = np.zeros(0, dtype=np.int64)
    if n < 2:
        return empty, empty.copy()
    cutoff = 2.0 * float(radius.max()) + skin
    if cell_size is None:
        cell_size = cutoff
    require(
        cell_size >= cutoff, "cell_size", cell_size, f"must be >= 2 R_max + skin = {cutoff!r} m"
    )
    size = cell_size * _CELL_MARGIN
    require(size > 0.0, "cell_size", cell_size, "must be > 0 (all radii zero and no skin?)")
    cx = np.floor((xs - xs.min()) / size).astype(np.int64)
    cy = np.floor((ys - ys.min()) / size).astype(np.int64)
    ny = int(cy.max()) + 3  # one empty row of padding on each side
    key = (cx + 1) * ny + (cy + 1)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    pos = np.arange(n, dtype=np.int64)

    chunks_a: list[np.ndarray] = []
    chunks_b: list[np.ndarray] = []
    for dcx, dcy in _HALF_STENCIL:
        target = ks + (dcx * ny + dcy)
        lo = np.searchsorted(ks, target, side="left")
        hi = np.searchsorted(ks, target, side="right")
        if dcx == 0 and dcy == 0:
            lo = np.maximum(lo, pos + 1)
        counts = np.maximum(hi - lo, 0)
        total = int(counts.sum())
        if total == 0:
            continue
        a = np.repeat(pos, counts)
        first = np.cumsum(counts) - counts
        b = np.arange(total, dtype=np.int64) - np.repeat(first - lo, counts)
        chunks_a.append(order[a])
        chunks_b.append(order[b])
    if not chunks_a:
        return empty, empty.copy()
    a = np.concatenate(chunks_a)
    b = np.concatenate(chunks_b)
    i = np.minimum(a, b)
    j = np.maximum(a, b)
    dx = xs[i] - xs[j]
    dy = ys[i] - ys[j]
    cut = radius[i] + radius[j] + skin
    ok = dx * dx + dy * dy < cut * cut
    keep = _exclusion(i, j, exclude_group, mol)
    if keep is not None:
        ok &= keep
    i = i[ok]
    j = j[ok]
    srt = np.argsort(i * n + j, kind="stable")
    return i[srt], j[srt]


class NeighbourList:
    """Candidate pairs with a skin, rebuilt only when some grain moved more than skin/2.

    ``skin`` (m) is LAMMPS's ``neighbor`` distance. Use :meth:`build` once, then :meth:`update`
    every step: it checks the displacement since the last build and rebuilds when needed (returns
    True then). ``pairs`` holds the current (i, j); ``builds`` counts the builds.
    """

    def __init__(
        self,
        skin: float,
        *,
        exclude_group: np.ndarray | None = None,
        mol: np.ndarray | None = None,
    ) -> None:
        require(np.isfinite(skin) and skin > 0.0, "skin", skin, "must be finite and > 0 (m)")
        self.skin = float(skin)
        self.trigger_sq = 0.25 * self.skin * self.skin
        self.exclude_group = None if exclude_group is None else np.asarray(exclude_group, bool)
        self.mol = None if mol is None else np.asarray(mol)
        self.i = np.zeros(0, dtype=np.int64)
        self.j = np.zeros(0, dtype=np.int64)
        self.builds = 0
        self._ref: np.ndarray | None = None  # (2, N) positions at the last build
        self._d: np.ndarray | None = None  # (2, N) work buffer

    @property
    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        return self.i, self.j

    def build(self, x: np.ndarray, radius: np.ndarray) -> None:
        """Rebuild the candidate pairs from positions ``x`` (N, 2) (m)."""
        bad = ~np.isfinite(np.asarray(x, dtype=float)).all(axis=1)
        require(
            not bad.any(),
            "positions",
            f"{int(bad.sum())} non-finite (first index {int(np.argmax(bad)) if bad.any() else -1})",
            "must be finite (dt above the stability limit?)",
        )
        self.i, self.j = cell_list_pairs(
            x, radius, self.skin, exclude_group=self.exclude_group, mol=self.mol
        )
        xy = np.asarray(x, dtype=float)
        if self._ref is None or self._ref.shape[1] != xy.shape[0]:
            self._ref = np.empty((2, xy.shape[0]))
            self._d = np.empty((2, xy.shape[0]))
        self._ref[0] = xy[:, 0]
        self._ref[1] = xy[:, 1]
        self.builds += 1

    def moved_too_far(self, x: np.ndarray) -> bool:
        """True when some grain moved more than skin/2 since the last build (LAMMPS ``check``)."""
        if self._ref is None:
            return True
        d = self._d
        assert d is not None
        np.subtract(x.T, self._ref, out=d)
        np.multiply(d, d, out=d)
        d[0] += d[1]
        # "not <=" is also True for NaN, so a blown-up state reaches build(), which reports it
        return not bool(np.maximum.reduce(d[0]) <= self.trigger_sq)

    def update(self, x: np.ndarray, radius: np.ndarray) -> bool:
        """Rebuild if needed; return True when the list was rebuilt."""
        if self.moved_too_far(x):
            self.build(x, radius)
            return True
        return False

    # checkpointing: the pair order decides the summation order of forces, so a bitwise resume
    # needs the same list, not a fresh build
    def state(self) -> dict[str, np.ndarray]:
        ref = self._ref if self._ref is not None else np.zeros((2, 0))
        return {
            "i": self.i.copy(),
            "j": self.j.copy(),
            "ref": ref.copy(),
            "builds": np.array(self.builds),
        }

    def load(self, st: dict[str, np.ndarray]) -> None:
        self.i = np.array(st["i"], dtype=np.int64)
        self.j = np.array(st["j"], dtype=np.int64)
        ref = np.array(st["ref"], dtype=float)
        self._ref = ref if ref.size else None
        self._d = np.empty_like(ref) if ref.size else None
        self.builds = int(st["builds"])
