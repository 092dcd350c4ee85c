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
from pathlib import Path

from drumgen.core.atomic import atomic_path
from drumgen.model.bonds import BondTable
from drumgen.model.packing import Packing, rest_shape
from drumgen.scene import Scene

#: The ``read_data`` section read by ``fix property/atom`` (a name LAMMPS does not use itself).
EXTRAS_SECTION = "DrumgenAtomExtras"


def g17(v: float) -> str:
    """A float with 17 significant digits (exact round trip)."""
    return f"{float(v):.17g}"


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
