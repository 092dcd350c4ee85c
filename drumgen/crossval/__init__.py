"""Cross-validation of the engines against the reference (DESIGN.md, four tiers).

- Tier 1, forces: :mod:`drumgen.crossval.forces` (one force evaluation on the same packing with
  seeded random velocities; per grain |ΔF| ≤ 8 ε Σ|F_term|).

The harness that runs every tier and writes the report is ``drumgen compare`` (issue 9).
"""

from drumgen.crossval.forces import BOUND_FACTOR, ForceCheck, compare, lammps_tier1, random_state

__all__ = ["BOUND_FACTOR", "ForceCheck", "compare", "lammps_tier1", "random_state"]
