"""The LIGGGHTS data file, written by Python from the shared packing at full precision.

LIGGGHTS derives each atom's mass from the data file's density column, and the rule depends
on the atom style and the dimension (measured with LIGGGHTS 3.8.0, docs/engines.md):

- ``atom_style granular``, ``dimension 2``: m = ρ π r² (an areal density);
- ``atom_style granular``, ``dimension 3``: m = ρ 4/3 π r³;
- ``atom_style hybrid granular molecular``: m = ρ 4/3 π r³ in 2D and 3D.

The moment of inertia comes from the integrator: 2D ``nve/sphere`` always uses ½ m r² (disc),
3D ``nve/sphere`` 0.4 m r² (sphere). So the scene's ``sphere`` rule (m = 4/3 π r³ ρ,
I = 0.4 m r²) runs as a 3D slab (every z = 0, periodic z, nothing ever pushes out of the plane),
and the ``disc`` rule (m = π r² t ρ, I = ½ m r²) as 2D with ``fix enforce2d``. The density
column is the packing's mass divided by the style's volume rule, so LIGGGHTS's mass equals the
scene's (to a few ulp; :func:`liggghts_volume`). Never round-trip through ``write_data``: it
writes ρ = m/(4/3 π r³) even in 2D, which then reads back as a different mass.

Wall spheres of a rough wall are written :data:`WALL_MASS_FACTOR` times heavier than the
heaviest grain, so m_eff = m_i m_w/(m_i + m_w) equals m_i to round-off (the wall is a wall).

Atoms (``granular``): ``id type diameter density x y z``; (``hybrid granular molecular``):
``id type x y z diameter density mol``. Velocities: ``id vx vy vz wx wy wz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drumgen.core.atomic import atomic_path

if TYPE_CHECKING:
    from drumgen.model.packing import Packing

#: Wall spheres are this much heavier than the heaviest grain: m_i/m_w = 2^-60 < ε/2, so
#: m_i + m_w rounds to m_w and the pair's m_eff is m_i to round-off.
WALL_MASS_FACTOR = 2.0**60

STYLES = ("granular", "hybrid granular molecular")


@dataclass(frozen=True)
class DataLayout:
    """How the packing becomes a data file: ``dimension`` (2 or 3), ``atom_style``,
    ``n_types`` (grain types + the wall type), ``box`` (3, 2) in m, ``bond_types`` (0 without
    bonds)."""

    dimension: int
    atom_style: str
    n_types: int
    box: np.ndarray
    bond_types: int = 0


def liggghts_volume(radius: np.ndarray, dimension: int, atom_style: str) -> np.ndarray:
    """The volume (m³, or m² in 2D granular) LIGGGHTS multiplies the density column by:
    π r² (granular, 2D), else 4/3 π r³; computed in LIGGGHTS's operation order."""
    r = np.asarray(radius, dtype=float)
    if atom_style == "granular" and dimension == 2:
        return math.pi * r * r
    return 4.0 * math.pi / 3.0 * r * r * r


def densities(packing: Packing, layout: DataLayout) -> np.ndarray:
    """Density column that makes LIGGGHTS's mass equal the packing's (wall spheres heavy)."""
    mass = np.array(packing.mass, dtype=float)
    g = packing.grain_mask
    if (~g).any():
        mass[~g] = WALL_MASS_FACTOR * float(mass[g].max())
    return mass / liggghts_volume(packing.radius, layout.dimension, layout.atom_style)


def engine_masses(packing: Packing, layout: DataLayout) -> np.ndarray:
    """The masses LIGGGHTS computes from :func:`densities` (kg), the wall spheres' heavy."""
    return densities(packing, layout) * liggghts_volume(packing.radius, layout.dimension,
                                                        layout.atom_style)


def _g(v: float) -> str:
    return f"{float(v):.17g}"


def write_data(path: Path, packing: Packing, layout: DataLayout,
               bonds: np.ndarray | None = None, title: str = "drumgen packing") -> Path:
    """Write the data file (atoms, velocities and, for clumps with bonds, ``Bonds`` rows
    ``(id_a, id_b, bond_type)``). Positions in the plane z = 0."""
    if layout.atom_style not in STYLES:
        raise ValueError(f"atom_style {layout.atom_style!r} (allowed: {', '.join(STYLES)})")
    rho = densities(packing, layout)
    n = packing.n
    box = layout.box
    out = [f"LAMMPS data file: {title} (written by drumgen; masses via the density column)", ""]
    out.append(f"{n} atoms")
    out.append(f"{layout.n_types} atom types")
    if bonds is not None and len(bonds):
        out.append(f"{len(bonds)} bonds")
        out.append(f"{layout.bond_types} bond types")
    out.append("")
    for k, axis in enumerate("xyz"):
        out.append(f"{_g(box[k, 0])} {_g(box[k, 1])} {axis}lo {axis}hi")
    out += ["", "Atoms", ""]
    diam = 2.0 * packing.radius
    mol_style = layout.atom_style != "granular"
    for k in range(n):
        i, t = int(packing.id[k]), int(packing.type[k])
        x, y = _g(packing.x[k]), _g(packing.y[k])
        if mol_style:
            out.append(f"{i} {t} {x} {y} 0 {_g(diam[k])} {_g(rho[k])} {int(packing.mol[k])}")
        else:
            out.append(f"{i} {t} {_g(diam[k])} {_g(rho[k])} {x} {y} 0")
    out += ["", "Velocities", ""]
    for k in range(n):
        out.append(f"{int(packing.id[k])} {_g(packing.vx[k])} {_g(packing.vy[k])} 0 0 0 "
                   f"{_g(packing.omegaz[k])}")
    if bonds is not None and len(bonds):
        out += ["", "Bonds", ""]
        for k, (a, b, t) in enumerate(np.asarray(bonds, dtype=np.int64), start=1):
            out.append(f"{k} {t} {a} {b}")
    with atomic_path(Path(path)) as tmp:
        tmp.write_text("\n".join(out) + "\n")
    return Path(path)
