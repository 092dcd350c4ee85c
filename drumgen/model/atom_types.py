"""The atom types of a scene, one rule for every engine.

Grains use types 1..T: one per radius level with ``contact.radius_levels`` (else 1); clumps
1 = corner sphere, 2 = middle sphere. A drum with a wall has one more type, T + 1, the wall's:
the atom type of a rough wall's spheres, and for a smooth wall the material type that LIGGGHTS's
primitive or mesh wall is given (LAMMPS's region wall and the reference's circle take no type).
"""

from __future__ import annotations

from dataclasses import dataclass

from drumgen.scene import Scene


def _n_grain_types(scene: Scene) -> int:
    """Number of atom types used by grains (the wall, if any, takes the next one)."""
    if scene.grains.model == "clumps":
        return 2
    return max(1, scene.contact.radius_levels)


@dataclass(frozen=True)
class AtomTypes:
    """The types of a scene: ``grain_types`` T (grains are 1..T), ``wall_type`` T + 1 when the
    drum has a wall (None without one), ``wall_spheres`` true when the wall is made of atoms (a
    rough wall)."""

    grain_types: int
    wall_type: int | None
    wall_spheres: bool

    @property
    def sphere_wall_type(self) -> int | None:
        """The atom type of the wall's spheres: ``wall_type`` for a rough wall, else None."""
        return self.wall_type if self.wall_spheres else None

    @property
    def atom_types(self) -> int:
        """Atom types the packing's atoms use: the grain types plus the wall spheres' type."""
        return self.grain_types + (1 if self.wall_spheres else 0)

    @property
    def material_types(self) -> int:
        """Types a deck with a typed wall declares: the grain types plus the wall's type."""
        return self.grain_types + (0 if self.wall_type is None else 1)


def atom_types(scene: Scene) -> AtomTypes:
    """The :class:`AtomTypes` of ``scene``."""
    nt = _n_grain_types(scene)
    wall = scene.drum.wall
    return AtomTypes(grain_types=nt, wall_type=None if wall == "none" else nt + 1,
                     wall_spheres=wall == "rough")
