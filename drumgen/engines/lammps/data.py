"""The LAMMPS data file of a deck, written by Python at full precision (``%.17g``: every float64
survives the round trip bitwise).

Sections (``read_data data.drum fix extras NULL DrumgenAtomExtras``):

- ``Atoms # sphere``: ``id type diameter density x y z``; ``Atoms # bpm/sphere``:
  ``id mol type diameter density x y z``. The density column is m / (4/3 π r³), so the data file
  alone gives the right masses under ``read_data``'s 3D rule to round-off; the deck then sets the
  masses exactly from the extras section (never from the rule).
- ``Velocities``: ``id vx vy vz wx wy wz`` (m/s, rad/s).
- ``DrumgenAtomExtras`` (read by ``fix property/atom``): ``id mass`` and, for clumps, the
  rest-shape position ``x_rest y_rest`` that gives each bond its reference length r0 (bpm bonds
  take r0 from the positions when the first run starts; see the deck's ``bond_reference``
  block).
- ``Bonds`` (clumps): ``id type atom1 atom2``; bond types are the distinct damping coefficients
  γ_b = γ_Sp m/2 (with the mass the scene chose), coefficients in the deck's ``bonds.in``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drumgen.core.atomic import atomic_path
from drumgen.model.effects import active_effects
from drumgen.model.packing import CLUMP_BONDS, Packing, rest_shape
from drumgen.scene import Scene

#: The ``read_data`` section read by ``fix property/atom`` (a name LAMMPS does not use itself).
EXTRAS_SECTION = "DrumgenAtomExtras"


def g17(v: float) -> str:
    """A float with 17 significant digits (exact round trip)."""
    return f"{float(v):.17g}"


@dataclass(frozen=True)
class BondTable:
    """The bonds of a clump packing: ``rows`` (n, 3) of (atom a, atom b, bond type), ``gamma``
    (N s/m) per bond type (index 0 = type 1), ``kind`` per type ("edge" | "spoke" | "edge+spoke"),
    ``alpha`` (N/m)."""

    rows: np.ndarray
    gamma: list[float]
    kind: list[str]
    alpha: float


def bond_table(scene: Scene, packing: Packing) -> BondTable:
    """Bonds of every clump with their damping γ_b = γ_Sp m_i / 2 (N s/m): m_i is the corner mass
    on edges and, on spokes, the corner or middle mass as ``grains.spoke_damping_mass`` says;
    γ_b = 0 without bond damping. Bond types are the distinct γ_b values in order of appearance."""
    assert scene.bonds is not None
    damped = "bond_damping" in active_effects(scene)
    gamma_sp = scene.bonds.gamma_sp if damped else 0.0
    types: dict[float, int] = {}
    kinds: list[set[str]] = []
    rows = []
    for m in np.unique(packing.mol[packing.mol > 0]):
        sel = np.flatnonzero(packing.mol == m)
        sel = sel[np.argsort(packing.id[sel])]
        ids, masses = packing.id[sel], packing.mass[sel]
        for a, b, frac in CLUMP_BONDS:
            edge = frac == 1.0
            mass = masses[a] if edge or scene.grains.spoke_damping_mass == "corner" else masses[4]
            gam = gamma_sp * mass / 2.0
            if gam not in types:
                types[gam] = len(types) + 1
                kinds.append(set())
            kinds[types[gam] - 1].add("edge" if edge else "spoke")
            rows.append((ids[a], ids[b], types[gam]))
    return BondTable(
        rows=np.array(rows, dtype=np.int64).reshape(-1, 3),
        gamma=list(types), kind=["+".join(sorted(k)) for k in kinds], alpha=scene.bonds.alpha,
    )


def write_data(path: Path, scene: Scene, packing: Packing, *, n_types: int,
               bonds: BondTable | None = None, zero_wall_velocity: bool = False) -> None:
    """Write the data file of ``packing`` to ``path`` (atomically).

    ``n_types``: atom types of the deck (grain types + the wall type); ``bonds``: the clumps'
    bonds (then ``atom_style bpm/sphere``; rigid clumps pass an empty table: molecule ids, no
    Bonds section); ``zero_wall_velocity``: wall spheres at rest (settling
    with the drum at rest)."""
    clumps = bonds is not None
    n = packing.n
    box = packing.box
    lines = [
        f"# drumgen data file: scene {scene.name}, {n} atoms "
        f"({'bpm/sphere' if clumps else 'sphere'}; masses in section {EXTRAS_SECTION})",
        "",
        f"{n} atoms",
        f"{n_types} atom types",
    ]
    if clumps and bonds.rows.shape[0]:
        lines += [f"{bonds.rows.shape[0]} bonds", f"{len(bonds.gamma)} bond types"]
    lines += [
        "",
        f"{g17(box[0, 0])} {g17(box[0, 1])} xlo xhi",
        f"{g17(box[1, 0])} {g17(box[1, 1])} ylo yhi",
        f"{g17(box[2, 0])} {g17(box[2, 1])} zlo zhi",
        "",
        f"Atoms # {'bpm/sphere' if clumps else 'sphere'}",
        "",
    ]
    r = packing.radius
    density = packing.mass / (4.0 / 3.0 * math.pi * r**3)
    xr, yr = rest_shape(scene, packing) if clumps else (packing.x, packing.y)
    for k in range(n):
        pos = f"{g17(2.0 * r[k])} {g17(density[k])} {g17(packing.x[k])} {g17(packing.y[k])} 0"
        if clumps:
            lines.append(f"{packing.id[k]} {packing.mol[k]} {packing.type[k]} {pos}")
        else:
            lines.append(f"{packing.id[k]} {packing.type[k]} {pos}")
    lines += ["", "Velocities", ""]
    wall = ~packing.grain_mask
    for k in range(n):
        if zero_wall_velocity and wall[k]:
            lines.append(f"{packing.id[k]} 0 0 0 0 0 0")
        else:
            lines.append(f"{packing.id[k]} {g17(packing.vx[k])} {g17(packing.vy[k])} 0 0 0 "
                         f"{g17(packing.omegaz[k])}")
    lines += ["", EXTRAS_SECTION, ""]
    for k in range(n):
        extra = f" {g17(xr[k])} {g17(yr[k])}" if clumps else ""
        lines.append(f"{packing.id[k]} {g17(packing.mass[k])}{extra}")
    if clumps and bonds.rows.shape[0]:
        # rigid clumps have no bonds (an empty Bonds section is a read_data error)
        lines += ["", "Bonds", ""]
        for b, (a1, a2, t) in enumerate(bonds.rows, start=1):
            lines.append(f"{b} {t} {a1} {a2}")
    with atomic_path(Path(path)) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
