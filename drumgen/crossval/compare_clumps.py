"""``drumgen compare`` for clump scenes (``grains.model = "clumps"``).

:func:`drumgen.crossval.compare.run_compare` hands a clump scene to :func:`run_compare_clumps`,
which runs
the tiers that apply to each deck engine (:func:`drumgen.crossval.clumps.applicable_tiers`)
from the scene's shared start state and writes the same ``comparison.json``, ``report.md`` and
``report.html`` as for spheres, plus the table of every (tier, engine) with whether it applies
and why (:func:`applicability`), so that no tier is skipped silently:

1. forces: :func:`drumgen.crossval.clumps.tier1` per deck engine (LAMMPS springs or
   ``fix rigid/small``; LIGGGHTS harmonic bonds or ``fix rigid molecule``), bound
   8 ε Σ|F_term| per grain;
2. never applies: the harness's analytic cases are sphere pairs (the clumps' own analytic
   cases are tests/drumgen/clumps);
3. :func:`drumgen.crossval.clumps.tier3` per deck engine, the reference running that engine's
   law (LIGGGHTS: its undamped harmonic bonds, or ``fix rigid molecule``), :data:`TIER3_STEPS`
   steps (or the scene's run if shorter) step by step, |Δx| ≤ 1e-12 R (rigid grains 1e-11 R);
4. not run (:data:`TIER4_NOT_RUN`): the tier-4 machinery (:mod:`drumgen.crossval.tier4`) proves
   its power by rejecting the engine run with μ halved, and the clumps' linear law has no
   tangential force, so μ enters no force: the μ-halved run is the very same run and the check
   could only come out ``underpowered``.

The comparison.json of a clump scene has the sphere scene's keys plus ``applicability``
(a list of ``{tier, engine, applies, why}``). Exit codes as for spheres; a selection of tiers of
which none applies is bad input (exit 2).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.crossval import checks as C
from drumgen.crossval import harness
from drumgen.crossval.clumps import (
    TIER1_SOURCE,
    TIER3_RIGID_SOURCE,
    TIER3_RIGID_TOLERANCE_R,
    TIER3_SOURCE,
    TIER3_TOLERANCE_R,
    applicable_tiers,
    inapplicable_tiers,
    tier1,
    tier3,
    variant_of,
)
from drumgen.crossval.forces import BOUND_FACTOR
from drumgen.crossval.report import write
from drumgen.crossval.results import Results
from drumgen.crossval.runs import preflight
from drumgen.crossval.tier3 import Tier3Data
from drumgen.engines.contact import fidelity
from drumgen.engines.settle import start_state
from drumgen.model.packing import Packing
from drumgen.scene import Scene

#: Tier 3's length (steps), as for spheres (the first 1000 steps), and its dump interval.
TIER3_STEPS = 1000
TIER3_EVERY = 10
#: The fraction of R at which the tier-3 report's horizon is read (as for spheres).
HORIZON_FRACTION = 0.01

TIER4_NOT_RUN = (
    "not run: tier 4's power check (drumgen/crossval/tier4.py) must reject the engine with mu "
    "halved, but the clumps' linear law has no tangential force (mu enters no force), so the "
    "mu-halved run is the same run and the check could only be underpowered; a clump "
    "perturbation for the power run is needed first")


@dataclass(frozen=True)
class Applicability:
    """One row of the report's tier table: does ``tier`` apply to ``engine``, and why."""

    tier: int
    engine: str
    applies: bool
    why: str

    def as_dict(self) -> dict[str, Any]:
        return {"tier": self.tier, "engine": self.engine, "applies": self.applies,
                "why": self.why}

    def row(self) -> list[str]:
        return [str(self.tier), self.engine, "yes" if self.applies else "no", self.why]


def applicability(scene: Scene, engines: list[str], tiers: list[int]) -> list[Applicability]:
    """Every (tier, deck engine) of the selection: whether compare runs it and why
    (:func:`drumgen.crossval.clumps.applicable_tiers`; tier 4: :data:`TIER4_NOT_RUN`)."""
    rows = []
    for e in engines:
        if e == "reference":
            continue
        yes, no = applicable_tiers(scene, e), inapplicable_tiers(scene, e)
        for t in tiers:
            if t == 4 and t in yes:
                rows.append(Applicability(t, e, False, f"{TIER4_NOT_RUN} (in principle: "
                                                       f"{yes[t]})"))
            elif t in yes:
                rows.append(Applicability(t, e, True, yes[t]))
            else:
                rows.append(Applicability(t, e, False, no[t]))
    return rows


def check_selection(scene: Scene, scene_path: Path, engines: list[str],
                    tiers: list[int]) -> list[Applicability]:
    """The applicability rows; raises :class:`DrumgenError` when no selected tier applies."""
    rows = applicability(scene, engines, tiers)
    if not any(r.applies for r in rows):
        why = "; ".join(f"tier {r.tier} ({r.engine}): {r.why}" for r in rows) or (
            "every tier compares a deck engine, lammps or liggghts, with the reference")
        raise DrumgenError(f"{scene_path}: --tiers {','.join(map(str, tiers))} --engines "
                           f"{','.join(engines)}: no check applies to a clump scene ({why})")
    return rows


def run_compare_clumps(scene: Scene, scene_path: Path, engines: list[str], tiers: list[int],
                       out: Path) -> bool:
    """Run the comparison of a clump scene (module docstring); True iff every check passed.
    ``engines`` and ``tiers`` are validated already (:func:`drumgen.crossval.harness.parse_engines`,
    :func:`~drumgen.crossval.harness.parse_tiers`)."""
    t_start, c_start = time.perf_counter(), harness.cpu_seconds()
    rows = check_selection(scene, scene_path, engines, tiers)
    versions = preflight(engines)
    out = harness.prepare_out(Path(out))
    runs = out / harness.RUNS
    res = Results(scene=scene, scene_path=scene_path, out=out, engines=engines, tiers=tiers,
                  versions=versions)
    res.applicability = [r.row() for r in rows]
    t0 = time.perf_counter()
    packing = start_state(scene)
    res.timings_s["start state (settle)"] = time.perf_counter() - t0
    n_grains = int(np.unique(packing.mol[packing.mol > 0]).size)
    harness.log(f"compare {scene.name}: {n_grains} clumps, {packing.n} atoms, engines "
                f"{', '.join(engines)}, tiers {','.join(map(str, tiers))}")
    for r in rows:
        if not r.applies:
            harness.log(f"tier {r.tier} ({r.engine}): does not apply: {r.why}")
    runnable = {(r.tier, r.engine) for r in rows if r.applies}
    _tier1(res, scene, packing, engines, runnable, runs / "tier1")
    _tier3(res, scene, packing, engines, runnable, runs / "tier3")
    harness.run_accuracy_study(res)
    _fidelity(res, scene, packing, engines)
    res.timings_s["total"] = time.perf_counter() - t_start
    res.cpu_s["total (this process and every child)"] = harness.cpu_seconds() - c_start
    _write(res, rows)
    harness.print_result(res)
    return res.passed


def _tier1(res: Results, scene: Scene, packing: Packing, engines: list[str],
           runnable: set[tuple[int, str]], work: Path) -> None:
    todo = [e for e in engines if (1, e) in runnable]
    if not todo:
        return
    t0, c0 = time.perf_counter(), harness.cpu_seconds()
    chk: list[C.Check] = []
    for e in todo:
        try:
            r = tier1(scene, packing, work / e, engine=e)
        except DrumgenError as exc:
            chk.append(C.failed_check(1, f"clump forces ({variant_of(scene, e)})",
                                      ("reference", e), "max over grains of |dF| / "
                                      "(eps sum|F_term|)", str(exc), BOUND_FACTOR,
                                      TIER1_SOURCE))
            continue
        res.tier1.append(r)
        chk.append(r.to_check())
    res.checks += chk
    res.timings_s["tier 1"] = time.perf_counter() - t0
    res.cpu_s["tier 1"] = harness.cpu_seconds() - c0
    harness.log(f"tier 1: {harness.counts(chk)} ({res.timings_s['tier 1']:.1f} s)")


def _tier3(res: Results, scene: Scene, packing: Packing, engines: list[str],
           runnable: set[tuple[int, str]], work: Path) -> None:
    todo = [e for e in engines if (3, e) in runnable]
    if not todo:
        return
    t0, c0 = time.perf_counter(), harness.cpu_seconds()
    steps = min(TIER3_STEPS, scene.run.n_steps)
    every = min(TIER3_EVERY, steps)
    data = Tier3Data()
    chk: list[C.Check] = []
    for e in todo:
        variant = variant_of(scene, e)
        try:
            r = tier3(scene, packing, work / e, steps=steps, dump_every=every, engine=e)
        except DrumgenError as exc:
            rigid = variant == "rigid"
            chk.append(C.failed_check(3, f"clump trajectory ({variant})", ("reference", e),
                                      "max |dx| / R over the run", str(exc),
                                      TIER3_RIGID_TOLERANCE_R if rigid else TIER3_TOLERANCE_R,
                                      TIER3_RIGID_SOURCE if rigid else TIER3_SOURCE))
            continue
        apart = np.flatnonzero(r.dx_over_R > HORIZON_FRACTION)
        h = int(r.steps[apart[0]]) if apart.size else None
        data.curves[e] = ([int(s) for s in r.steps], [float(d) for d in r.dx_over_R])
        data.horizon[e] = h
        c = r.to_check()
        c.details.update(horizon_steps=h, horizon_searched_steps=int(r.steps[-1]),
                         horizon_time_s=None if h is None else h * scene.run.dt,
                         horizon_resolution_steps=every,
                         tolerance_horizon_steps=r.horizon)
        chk.append(c)
    res.tier3 = data
    res.checks += chk
    res.notes.append(f"Tier 3 (clumps): the 1 % of R horizon was searched over the tier-3 run "
                     f"only ({steps} steps, every {every}).")
    res.timings_s["tier 3"] = time.perf_counter() - t0
    res.cpu_s["tier 3"] = harness.cpu_seconds() - c0
    harness.log(f"tier 3: {harness.counts(chk)} ({res.timings_s['tier 3']:.1f} s)")


def _fidelity(res: Results, scene: Scene, packing: Packing, engines: list[str]) -> None:
    """Each deck's verdicts (the clumps' linear law is every engine's own law, so there is no
    per-term law difference to measure; each variant's approximations are verdicts)."""
    for e in engines:
        if e == "reference":
            continue
        try:
            res.fidelity[e] = list(fidelity(scene, e, packing))
        except DrumgenError as exc:
            res.notes.append(f"fidelity of {e}: {exc}")
    if res.fidelity:
        res.notes.append("Law differences (clumps): the linear law Y xi + gamma_N m_eff v_n is "
                         "every engine's own law, so no per-term difference is measured; what "
                         "each deck approximates (rigid bodies' m_eff, LIGGGHTS's undamped "
                         "bonds) is in its verdicts.")


def _write(res: Results, rows: list[Applicability]) -> None:
    C.write(res.out / harness.COMPARISON_JSON, res.checks, scene=res.scene.name,
            scene_sha256=res.scene.sha256(), engines=res.engines, tiers=res.tiers,
            versions=res.versions, passed=res.passed, timings_s=res.timings_s,
            cpu_s=res.cpu_s,
            horizon_steps=(res.tier3.horizon if res.tier3 is not None else None),
            applicability=[r.as_dict() for r in rows])
    write(res)
