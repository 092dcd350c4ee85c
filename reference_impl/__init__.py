"""Pure-numpy reference DEM engine for 2D grains in a rotating drum (drumgen's bottom floor).

numpy only (no compiled code, no scipy in the time loop) and no import from ``drumgen``.
See ``reference_impl/README.md`` for the API. Modules:

``laws``          contact laws as pure functions of arrays (paper, lammps, liggghts, linear)
``neighbours``    cell list with a skin, rebuilt only when needed
``walls``         smooth rotating drum (three velocity conventions), rough wall ring, rigid rotation
``bonds``         damped springs of the clumps
``system``        particles and the force function composed of only the active effects
``integrators``   velocity Verlet (LAMMPS order) and Gear predictor-corrector, dense output
``stability``     amplification matrices and stability limits from the integrators' own steps
``simulation``    the driver: run with callbacks, checkpoint/restore, energy bookkeeping
``bench``         throughput on a settled bed
"""

from .bonds import Bonds
from .errors import ReferenceImplError
from .integrators import Gear, VelocityVerlet, hermite, make_integrator
from .laws import (
    ContactForces,
    LammpsParams,
    LiggghtsParams,
    LinearParams,
    PaperParams,
    effective_mass,
    effective_radius,
    wall_effective_radius,
)
from .neighbours import NeighbourList, brute_force_pairs, cell_list_pairs
from .simulation import Simulation
from .stability import amplification_matrix, spectral_radius, stability_limit
from .state import State
from .system import FREE, HELD, PRESCRIBED, Particles, System
from .walls import RigidRotation, SmoothDrum, ring_positions

__all__ = [
    "FREE",
    "HELD",
    "PRESCRIBED",
    "Bonds",
    "ContactForces",
    "Gear",
    "LammpsParams",
    "LiggghtsParams",
    "LinearParams",
    "NeighbourList",
    "PaperParams",
    "Particles",
    "ReferenceImplError",
    "RigidRotation",
    "Simulation",
    "SmoothDrum",
    "State",
    "System",
    "VelocityVerlet",
    "amplification_matrix",
    "brute_force_pairs",
    "cell_list_pairs",
    "effective_mass",
    "effective_radius",
    "hermite",
    "make_integrator",
    "ring_positions",
    "spectral_radius",
    "stability_limit",
    "wall_effective_radius",
]
