"""Cross-validation of the engines against the reference in four tiers, composed by
``drumgen compare`` (:mod:`drumgen.crossval.compare`):

- :mod:`~drumgen.crossval.checks`: one check (tier, name, engines, metric, value, tolerance,
  tolerance_source, status passed/failed/underpowered) and ``comparison.json``;
- :mod:`~drumgen.crossval.runs`: running engines through their own ``run`` on a given start
  state, the baseline scene (the reference with the engine's own law), reading dumps back;
- tier 1, forces: :mod:`~drumgen.crossval.forces` (LAMMPS ``run 0`` against the reference,
  per grain |ΔF| ≤ 8 ε Σ|F_term|) and :mod:`~drumgen.crossval.tier1` (both deck engines, the
  random state and the hand-made contacts);
- tier 2, analytic few-body cases: :mod:`~drumgen.crossval.tier2` with the high-accuracy ODE
  solutions of :mod:`~drumgen.crossval.ode`;
- tier 3, short trajectories: :mod:`~drumgen.crossval.tier3`;
- tier 4, ensembles with a power check: :mod:`~drumgen.crossval.tier4`;
- the paper's law against each engine's law, per term: :mod:`~drumgen.crossval.lawdiff`;
- everything one comparison produced: :mod:`~drumgen.crossval.results`.
"""

# (the force comparison itself is drumgen.crossval.forces.compare: the name `compare` here is the
# `drumgen compare` command module, drumgen.crossval.compare)
from drumgen.crossval.forces import BOUND_FACTOR, ForceCheck, lammps_tier1, random_state

__all__ = ["BOUND_FACTOR", "ForceCheck", "lammps_tier1", "random_state"]
