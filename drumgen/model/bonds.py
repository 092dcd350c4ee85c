"""The springs of the paper's five-sphere grains, derived once for every engine and tier.

Each grain has eight springs (:data:`drumgen.model.packing.CLUMP_BONDS`): the four edges of its
square (rest length L) and the four spokes from the corners to the middle sphere (L/√2). The
paper's spring force is α (C − r) + γ_b v_rel along the bond with γ_b = γ_Sp m_i / 2 (N s/m):
m_i the corner's mass on edges and, on spokes, the corner's or the middle sphere's as
``grains.spoke_damping_mass`` says (0 without bond damping).

:func:`clump_bonds` lists them (:class:`ClumpBonds`); :func:`typed` groups them into the bond
types a deck declares (:class:`BondTable`): LAMMPS's damped ``bpm/spring`` bonds by their γ_b,
LIGGGHTS's undamped ``harmonic`` bonds by their rest length.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from drumgen.model.effects import Effects
from drumgen.model.packing import CLUMP_BONDS, Packing, rest_shape
from drumgen.scene import Scene


@dataclass(frozen=True)
class ClumpBonds:
    """Every spring of a clump packing, grain by grain (molecule ids ascending; a grain's spheres
    in id order, its springs in :data:`~drumgen.model.packing.CLUMP_BONDS` order).

    ``a``, ``b``: the atom ids; ``index_a``, ``index_b``: their packing indices; ``edge``: true
    for an edge, false for a spoke; ``rest`` (m): the rest shape's lengths
    √(dx dx + dy dy) (:func:`~drumgen.model.packing.rest_shape`: no spring force at rest shape;
    what LAMMPS's ``bpm/spring`` takes at its first set-up from a deck written at rest shape);
    ``start`` (m): the packing's own distances √(dx dx + dy dy + 0 · 0), the operations LIGGGHTS's
    ``bond_style harmonic`` measures r with (so a bond at its start length has exactly no force);
    ``gamma`` (N s/m): γ_b; ``alpha`` (N/m): α."""

    a: np.ndarray
    b: np.ndarray
    index_a: np.ndarray
    index_b: np.ndarray
    edge: np.ndarray
    rest: np.ndarray
    start: np.ndarray
    gamma: np.ndarray
    alpha: float


def clump_bonds(scene: Scene, packing: Packing, effects: Effects) -> ClumpBonds:
    """The :class:`ClumpBonds` of a clump scene on ``packing`` (γ_b = 0 unless ``effects`` has
    bond damping)."""
    assert scene.bonds is not None
    gamma_sp = scene.bonds.gamma_sp if effects.has("bond_damping") else 0.0
    ia: list[int] = []
    ib: list[int] = []
    edge: list[bool] = []
    gamma: list[float] = []
    for m in np.unique(packing.mol[packing.mol > 0]):
        members = np.flatnonzero(packing.mol == m)
        members = members[np.argsort(packing.id[members], kind="stable")]
        for a, b, frac in CLUMP_BONDS:
            is_edge = frac == 1.0
            corner_mass = is_edge or scene.grains.spoke_damping_mass == "corner"
            m_i = packing.mass[members[a]] if corner_mass else packing.mass[members[b]]
            ia.append(int(members[a]))
            ib.append(int(members[b]))
            edge.append(is_edge)
            gamma.append(gamma_sp * m_i / 2.0)
    index_a = np.array(ia, dtype=np.int64)
    index_b = np.array(ib, dtype=np.int64)
    xr, yr = rest_shape(scene, packing)
    dxr, dyr = xr[index_a] - xr[index_b], yr[index_a] - yr[index_b]
    dx, dy = packing.x[index_a] - packing.x[index_b], packing.y[index_a] - packing.y[index_b]
    return ClumpBonds(
        a=packing.id[index_a].astype(np.int64), b=packing.id[index_b].astype(np.int64),
        index_a=index_a, index_b=index_b, edge=np.array(edge, dtype=bool),
        rest=np.sqrt(dxr * dxr + dyr * dyr), start=np.sqrt(dx * dx + dy * dy + 0.0 * 0.0),
        gamma=np.array(gamma, dtype=float), alpha=float(scene.bonds.alpha))


@dataclass(frozen=True)
class BondTable:
    """Bonds as a deck declares them: ``rows`` (n, 3) of (id a, id b, bond type); per bond type
    (index type − 1) its ``gamma`` γ_b (N s/m), its ``rest_lengths`` (m) and its ``kind``
    ("edge", "spoke" or "edge+spoke"); ``alpha`` (N/m)."""

    rows: np.ndarray
    gamma: list[float]
    rest_lengths: np.ndarray
    kind: list[str]
    alpha: float

    @property
    def stiffness(self) -> float:
        """K (N/m) of ``bond_style harmonic``, E = K (r − r0)²: K = α/2 gives the force
        α (r0 − r)."""
        return 0.5 * self.alpha


def typed(bonds: ClumpBonds, by: Literal["gamma", "start"]) -> BondTable:
    """Group ``bonds`` into bond types: ``by="gamma"`` one type per distinct γ_b in order of
    appearance (LAMMPS's ``bpm/spring``, whose r0 comes from the deck's state, so
    ``rest_lengths`` holds each type's first rest length only as a record); ``by="start"`` one
    type per distinct start length in increasing order (LIGGGHTS's ``harmonic``, r0 per
    type)."""
    if by == "gamma":
        order: dict[float, int] = {}
        for g in bonds.gamma.tolist():
            order.setdefault(g, len(order))
        types = np.array([order[g] for g in bonds.gamma.tolist()], dtype=np.int64)
        first = np.array([int(np.flatnonzero(types == t)[0]) for t in range(len(order))],
                         dtype=np.int64)
        rest = bonds.rest[first] if first.size else np.zeros(0)
    elif by == "start":
        rest, types = np.unique(bonds.start, return_inverse=True)
        types = types.astype(np.int64)
        first = np.array([int(np.flatnonzero(types == t)[0]) for t in range(rest.size)],
                         dtype=np.int64)
    else:
        raise ValueError(f"by: {by!r} (allowed: gamma, start)")
    kinds = [sorted({"edge" if e else "spoke" for e in bonds.edge[types == t]})
             for t in range(first.size)]
    return BondTable(
        rows=np.column_stack([bonds.a, bonds.b, types + 1]).astype(np.int64).reshape(-1, 3),
        gamma=[float(bonds.gamma[k]) for k in first], rest_lengths=np.asarray(rest, dtype=float),
        kind=["+".join(k) for k in kinds], alpha=bonds.alpha)
