"""The paper's five-sphere grains in LIGGGHTS-PUBLIC 3.8.0, as far as this build can go.

Two variants (``clump_model``), both approximations of the paper's damped springs, flagged so in
``fidelity.json``:

- ``bonds``: every one of a grain's 8 springs (4 edges of rest length L, 4 spokes L/√2) is a
  ``bond_style harmonic`` bond, E = K (r − r0)², so K = α/2 gives the paper's force α (r0 − r).
  Rest lengths come from the packing (grains are built at rest shape) with one bond type per
  distinct rest length (grains differ in side). No damped bond style exists in this build, so
  γ_Sp is dropped. Contacts between one grain's spheres stay in the pair force, as in the paper:
  ``special_bonds`` does not remove granular contacts (``neigh_modify exclude molecule all``
  would, which is the pitfall).
- ``rigid``: each grain is a rigid body (``fix rigid molecule``); intra-grain pairs are excluded
  from the neighbour list. LIGGGHTS then uses the bodies' masses in m_eff; the dashpots are
  corrected per type pair for the mean clump (:func:`rigid_damping_factors`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drumgen.core.atomic import atomic_path
from drumgen.core.errors import SceneError
from drumgen.model.bonds import BondTable
from drumgen.scene import derived

if TYPE_CHECKING:
    from drumgen.scene import Scene

CLUMP_MODELS = ("bonds", "rigid")

#: Default variant (until the scene carries ``engines.liggghts.clump_model``).
DEFAULT_CLUMP_MODEL = "bonds"


def clump_model(scene: Scene) -> str:
    """The LIGGGHTS variant of the scene's clumps: ``rigid`` for rigid grains
    (``grains.clump_body = "rigid"``: ``fix rigid molecule``, the scene's own model up to the
    dashpot masses); for the paper's deformable grains (``"springs"``) the scene's
    ``engines.liggghts.clump_model`` (default :data:`DEFAULT_CLUMP_MODEL`: undamped harmonic
    bonds), both approximations of damped springs."""
    if getattr(scene.grains, "clump_body", "springs") == "rigid":
        return "rigid"
    value = getattr(scene.engines.liggghts, "clump_model", None) or DEFAULT_CLUMP_MODEL
    if value not in CLUMP_MODELS:
        raise SceneError("<scene>", "engines.liggghts.clump_model",
                         f"{value!r} (allowed: {', '.join(CLUMP_MODELS)})")
    return value


def write_bond_coeffs(path: Path, table: BondTable) -> Path:
    """The include file with one ``bond_coeff t K r0`` line per bond type."""
    lines = ["# bond coefficients: E = K (r - r0)^2 with K = alpha/2 (harmonic), r0 per type (m)"]
    lines += [f"bond_coeff {t} {table.stiffness:.17g} {r0:.17g}"
              for t, r0 in enumerate(table.rest_lengths, start=1)]
    with atomic_path(Path(path)) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)


def mean_clump_masses(scene: Scene) -> tuple[float, float, float]:
    """(corner sphere, middle sphere, whole clump) masses (kg) of the mean clump."""
    g = scene.grains
    assert g.side_to_radius is not None
    r = g.mean_radius()
    side = r * g.side_to_radius
    m_c = derived.mass(scene, r)
    m_m = derived.mass(scene, side / math.sqrt(2.0) - r)
    return m_c, m_m, 4.0 * m_c + m_m


def rigid_damping_factors(scene: Scene, n_types: int) -> np.ndarray:
    """Per type pair, m_eff(spheres)/m_eff(bodies) for the mean clump: the factor that turns
    LIGGGHTS's body-mass dashpot into the paper's sphere-mass one. Types: 1 corner, 2 middle,
    3 the wall (infinitely heavy: m_eff = the grain's)."""
    m_c, m_m, big_m = mean_clump_masses(scene)
    masses = [m_c, m_m]
    out = np.ones((n_types, n_types))
    for i in range(n_types):
        for j in range(n_types):
            if i < 2 and j < 2:
                sph = masses[i] * masses[j] / (masses[i] + masses[j])
                out[i, j] = sph / (0.5 * big_m)
            elif i < 2 or j < 2:
                out[i, j] = masses[min(i, j)] / big_m
    return out
