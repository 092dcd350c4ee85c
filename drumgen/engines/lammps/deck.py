"""From a scene and a packing to a LAMMPS deck folder: the template context (only what the scene's
active effects call for) and the rendered files.

Files of a deck folder: ``in.drum`` (entry; ``in.settle`` when settling, ``in.resume`` when
continuing from a restart file), ``contact.in`` (pair style and coefficients), ``bonds.in``
(clumps), ``data.drum`` (the start state, :mod:`drumgen.engines.lammps.data`),
``fidelity.json``. Decks name files only relative to their folder: LAMMPS runs with the folder as
working directory, so no user path (spaces, quotes) ever appears in a deck.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.atomic import write_json, write_text
from drumgen.core.templating import render as render_template
from drumgen.engines._deck import Deck
from drumgen.engines.contact import Fidelity, fidelity_table
from drumgen.engines.lammps import contact as catalogue
from drumgen.engines.lammps.data import EXTRAS_SECTION, write_data
from drumgen.model.atom_types import atom_types
from drumgen.model.bonds import BondTable, clump_bonds, typed
from drumgen.model.clumps import rigid_damping_factors
from drumgen.model.effects import Effects, _contact_pairs, active_effects
from drumgen.model.outputs import dump_columns, thermo_every
from drumgen.model.packing import Packing
from drumgen.model.resolve import drum_rotation, settling_stage
from drumgen.model.resolve import skin as neighbour_skin
from drumgen.scene import Scene, derived

ENTRY = "in.drum"
SETTLE_ENTRY = "in.settle"
RESUME_ENTRY = "in.resume"
DATA_FILE = "data.drum"
DUMP_FILE = "dump.drum"
SETTLED_FILE = "settled.dump"
FIDELITY_FILE = "fidelity.json"
FORCES_ENTRY = "in.forces"
FORCES_FILE = "forces.dump"
#: The restart files a run writes (two alternating, every checkpoint; the third when a stop
#: request halts the run, :data:`STOP_FILE`); a resume reads the newest readable one.
RESTART_FILES = ("restart.a.drum", "restart.b.drum", "restart.stop.drum")
STOP_RESTART = RESTART_FILES[2]
#: The file whose appearance asks a running deck to stop (``fix halt`` on ``is_file``): drumgen
#: creates it on SIGINT, SIGTERM or SIGHUP (:mod:`drumgen.lifecycle.supervise`).
STOP_FILE = ".drumgen.stop"
#: The deck's one command after the run that is not made of filtered values: when the run was
#: halted by the stop file before its last step, write the stop restart and end without the
#: completion marker (a constant: no scene value enters it).
STOP_COMMAND = 'if "${drumgen_halted} > 0" then "write_restart restart.stop.drum" "quit 0"'

#: Columns of the settled state written by the settling deck (the packing's dump columns that
#: LAMMPS knows; ``fixed`` is restored from the packing).
SETTLED_COLUMNS_SPHERES = ("id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz",
                           "omegaz")

#: Steps between load-balancing checks (fix balance) on more than one rank.
BALANCE_EVERY = 1000

#: Largest thermo interval (steps) when the scene does not set one: progress at least this often.
MAX_THERMO_EVERY = 5000


def _law_summary(scene: Scene, coeffs: dict[str, Any]) -> str:
    law = scene.contact.law
    if law == "linear":
        return "The clumps' linear law Y xi + gamma_n m_eff v_n, no tangential force (exact)."
    what = {"paper": "the paper's law (Hertz + normal dashpot + viscous shear capped by Coulomb)",
            "lammps": "LAMMPS's own granular law"}[law]
    how = ("one atom type per radius level, K per type pair (exact)" if coeffs["radius_levels"]
           else "one K for two mean grains")
    return f"Scene law: {what}; {how}. Verdicts per term: fidelity.json."


def is_rigid(scene: Scene) -> bool:
    """True for rigid clumps (``grains.clump_body = "rigid"``): ``fix rigid/small molecule``,
    no bonds, no contacts inside a grain (``neigh_modify exclude molecule/intra all``)."""
    return scene.grains.model == "clumps" and scene.grains.clump_body == "rigid"


def data_bonds(scene: Scene, packing: Packing, effects: Effects) -> BondTable | None:
    """The bonds written to the data file: the springs of deformable clumps, an empty table for
    rigid clumps (molecule ids, no Bonds section), None for spheres."""
    if scene.grains.model != "clumps":
        return None
    table = typed(clump_bonds(scene, packing, effects), "gamma")
    if is_rigid(scene):
        return replace(table, rows=table.rows[:0], gamma=[], kind=[])
    return table


def rigid_coefficients(scene: Scene, coeffs: dict[str, Any]) -> dict[str, Any]:
    """The contact coefficients of rigid clumps: LAMMPS's granular pair style takes m_eff from
    the rigid bodies' masses (``fix rigid/small`` exports them), the scene's law from the two
    spheres' masses, so each pair's dashpot eta is scaled per atom-type pair by
    m_eff(spheres)/m_eff(bodies) of the mean clump
    (:func:`drumgen.model.clumps.rigid_damping_factors`). Exact for corner-corner,
    middle-middle and wall pairs (every clump has the same sphere/body mass ratios, L/r being
    fixed); corner-middle pairs of two grains of different size are approximate
    (:func:`rigid_fidelity` measures it)."""
    factors = rigid_damping_factors(scene, coeffs["n_types"])
    pairs = [replace(p, eta=p.eta * float(factors[p.i - 1, p.j - 1]),
                     note=f"{p.note}; rigid bodies: eta x {float(factors[p.i - 1, p.j - 1]):.6g} "
                     "(m_eff of spheres / of bodies)")
             for p in coeffs["pairs"]]
    return {**coeffs, "pairs": pairs}


def rigid_meff_ratio(scene: Scene, packing: Packing, i: np.ndarray, j: np.ndarray
                     ) -> np.ndarray:
    """Per contact (atom indices ``i``, ``j`` of the packing): the deck's dashpot mass
    factor x m_eff(bodies) over the scene's m_eff(spheres) (1 = exact)."""
    nt = atom_types(scene).atom_types
    factors = rigid_damping_factors(scene, nt)
    grain = packing.grain_mask
    body = np.zeros(packing.n)
    for m in np.unique(packing.mol[packing.mol > 0]):
        sel = packing.mol == m
        body[sel] = packing.mass[sel].sum()
    mi = np.where(grain[i], packing.mass[i], np.inf)
    mj = np.where(grain[j], packing.mass[j], np.inf)
    bi = np.where(grain[i], body[i], np.inf)
    bj = np.where(grain[j], body[j], np.inf)

    def meff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        # a wall sphere (inf) against a grain: m_eff = the grain's mass
        with np.errstate(invalid="ignore"):
            return np.where(np.isinf(a), b, np.where(np.isinf(b), a, a * b / (a + b)))

    f = factors[packing.type[i] - 1, packing.type[j] - 1]
    return f * meff(bi, bj) / meff(mi, mj)


def rigid_fidelity(scene: Scene, packing: Packing) -> list[Fidelity]:
    """The verdicts on rigid clumps: the normal dashpot (see :func:`rigid_coefficients`),
    measured over the packing's pairs of spheres of different grains closer than one corner
    radius; and the bodies' inertia (fix rigid/small gives each sphere its own 2/5 m r², the
    scene's disc rule ½ m r²)."""
    rows = [_rigid_dashpot(scene, packing)]
    if scene.grains.shape_2d == "disc":
        dev = _rigid_inertia_deviation(packing, 0.5, 0.4)
        rows.append(Fidelity("rigid_inertia", "approximate", dev,
                             "fix rigid/small adds 2/5 m r^2 per sphere to a body's inertia, "
                             "the scene's disc rule 1/2 m r^2: the bodies' moments of inertia "
                             f"are up to {dev:.3g} low"))
    return rows


def _rigid_inertia_deviation(packing: Packing, k_scene: float, k_engine: float) -> float:
    """Largest relative difference of the bodies' moments of inertia with the spheres' own
    inertia factor ``k_engine`` instead of ``k_scene``."""
    worst = 0.0
    for m in np.unique(packing.mol[packing.mol > 0]):
        sel = packing.mol == m
        mass, r = packing.mass[sel], packing.radius[sel]
        xc = float(np.dot(mass, packing.x[sel]) / mass.sum())
        yc = float(np.dot(mass, packing.y[sel]) / mass.sum())
        orbit = float(np.sum(mass * ((packing.x[sel] - xc) ** 2 + (packing.y[sel] - yc) ** 2)))
        own = float(np.sum(mass * r * r))
        worst = max(worst, abs(k_engine - k_scene) * own / (orbit + k_scene * own))
    return worst


def _rigid_dashpot(scene: Scene, packing: Packing) -> Fidelity:
    g = packing.grain_mask
    r_c = float(packing.radius[packing.type == 1].mean()) if (packing.type == 1).any() else 0.0
    pairs = _contact_pairs(packing.x, packing.y, packing.radius, r_c) if packing.n > 1 else (
        np.zeros((0, 2), np.int64))
    i, j = pairs[:, 0], pairs[:, 1]
    keep = ~((packing.mol[i] == packing.mol[j]) & (packing.mol[i] > 0)) & (g[i] | g[j])
    i, j = i[keep], j[keep]
    if i.size == 0:
        return Fidelity("rigid_bodies", "approximate", None,
                        "fix rigid/small: m_eff of bodies, eta corrected per type pair for the "
                        "mean clump (no neighbouring pairs in the packing to measure)")
    dev = np.abs(rigid_meff_ratio(scene, packing, i, j) - 1.0)
    verdict = "exact" if float(dev.max()) <= 1e-12 else "approximate"
    return Fidelity("rigid_bodies", verdict, float(dev.max()) if verdict != "exact" else None,
                    f"fix rigid/small: LAMMPS's dashpot uses m_eff of the bodies, eta corrected "
                    f"per type pair for the mean clump; over {i.size} neighbouring sphere pairs "
                    f"of different grains the dashpot mass is within {dev.max():.3g} of the "
                    "spheres' m_eff (exact for equal grains; corner-middle pairs of grains of "
                    "different size differ)")


def context(scene: Scene, packing: Packing, *, phase: str = "run", resume: bool = False,
            restart_file: str | None = None, effects: Effects | None = None) -> dict[str, Any]:
    """The template context of a deck. ``phase``: "run" (the drum turns as the scene says),
    "settle" (drum at rest, settle dt and duration, write the settled state) or "forces" (the run
    deck with ``run 0`` and a force dump: tier-1 cross-validation)."""
    eff = active_effects(scene) if effects is None else effects
    coeffs = catalogue.coefficients(scene, packing, eff)
    clumps = scene.grains.model == "clumps"
    wt = atom_types(scene).sphere_wall_type
    settle = phase == "settle"
    if settle:
        stage = settling_stage(scene)
        assert stage is not None
        dt, n_steps = stage.dt, stage.steps
    else:
        dt = scene.run.dt
        n_steps = scene.run.n_steps
    rotating = "drum_rotation" in eff and not settle
    omega = scene.drum.omega
    turn = drum_rotation(omega)
    skin = neighbour_skin(scene)
    grain = packing.grain_mask
    fixed_ids = [int(i) for i in packing.id[grain & packing.fixed]]
    comm_cutoff = None
    if clumps:
        # Bonds reach across an edge of the largest grain: ghost atoms must cover 1.5 bond
        # lengths + skin (LAMMPS's own estimate for bonded systems, else it warns) and the
        # pair cutoff (largest pair + skin).
        side_max = float(packing.radius[packing.type == 1].max()) * scene.grains.side_to_radius  # type: ignore[operator]
        comm_cutoff = max(1.5 * side_max, 2.0 * float(packing.radius.max())) + 1.01 * skin
    rigid = is_rigid(scene)
    includes = ["contact.in"] + (["bonds.in"] if clumps and not rigid else [])
    bonds = None
    if clumps and not rigid:
        table = typed(clump_bonds(scene, packing, eff), "gamma")
        bonds = {"alpha": table.alpha, "gamma": table.gamma, "kind": table.kind}
    if rigid:
        coeffs = rigid_coefficients(scene, coeffs)
    ctx: dict[str, Any] = {
        "scene_name": scene.name,
        "sha": scene.sha256(),
        "purpose": ("Settling: the drum at rest, gravity on, until the bed is still; writes the "
                    "settled state." if settle else
                    "Forces: one force evaluation of the run deck (tier-1 cross-validation)."
                    if phase == "forces" else
                    ("Run, continued from a restart file." if resume else
                     "Run: the drum turning, from the shared start state.")),
        "includes": includes,
        "phase": phase,
        "resume": resume,
        "restart_file": restart_file or RESTART_FILES[0],
        "clumps": clumps,
        "rigid": rigid,
        "data_file": DATA_FILE,
        "extras_section": EXTRAS_SECTION,
        "n_atoms": packing.n,
        "n_grains": scene.grains.n_grains(),
        "n_wall": int((~grain).sum()),
        "n_grain_types": atom_types(scene).grain_types,
        "wall_type": wt,
        "fixed_ids": fixed_ids,
        "mass_rule": ("disc: m = pi r^2 t rho" if scene.grains.shape_2d == "disc"
                      else "sphere: m = 4/3 pi r^3 rho"),
        "contact": coeffs,
        "law_summary": _law_summary(scene, coeffs),
        "comm_cutoff": comm_cutoff,
        "bonds": bonds,
        "skin": skin,
        "wall": scene.drum.wall,
        "rotating": rotating,
        "omega": omega,
        "drum_radius": scene.drum.radius,
        "rotate_axis": 1 if omega > 0 else -1,
        "rotate_period": turn.period if turn is not None else 0.0,
        "gravity": scene.gravity if "gravity" in eff else 0.0,
        "dt": dt,
        "rotation": "rotation" in eff,
        "disc": scene.grains.shape_2d == "disc",
        "inertia_factor": derived.inertia_factor(scene),
        "inertia_rule": ("m r^2 / 2 (disc)" if scene.grains.shape_2d == "disc"
                         else "2/5 m r^2 (sphere)"),
        "balance": scene.engines.lammps.balance,
        "balance_every": BALANCE_EVERY,
        "thermo_every": thermo_every(scene, n_steps, MAX_THERMO_EVERY),
        "dump_file": None if settle else DUMP_FILE,
        "dump_every": scene.outputs.dump_every,
        "dump_columns": dump_columns(scene),
        "checkpoint_every": None if settle else (scene.run.checkpoint_every
                                                 or scene.outputs.dump_every),
        "n_steps": n_steps,
        "stop_file": None if settle else STOP_FILE,
        "stop_restart": STOP_RESTART,
        "stop_command": STOP_COMMAND,
        # the stop falls on a dump frame: a resumed dump then starts at its restart's step, as
        # the watch (its energy budget from the first frame) and carried segments expect
        "halt_every": scene.outputs.dump_every,
    }
    if phase == "forces":
        ctx.update(forces_file=FORCES_FILE, dump_file=None, checkpoint_every=None, n_steps=0,
                   stop_file=None)
    if settle:
        assert scene.settle is not None
        # Do not stop before the highest grain could have fallen to the bottom of the drum.
        height = float(packing.y[grain].max()) + scene.drum.radius if grain.any() else 0.0
        g = scene.gravity if scene.gravity > 0 else 9.81
        ctx.update(
            ke_per_grain=scene.settle.ke_per_grain,
            halt_every=ctx["thermo_every"],
            halt_after=min(n_steps, math.ceil(math.sqrt(2.0 * height / g) / dt)),
            settled_file=SETTLED_FILE,
            settled_columns=(list(SETTLED_COLUMNS_SPHERES[:2]) + (["mol"] if clumps else [])
                             + list(SETTLED_COLUMNS_SPHERES[2:])),
        )
    return ctx


def render_deck(scene: Scene, out: Path, packing: Packing, *, phase: str = "run",
                templates: Path | None = None, resume: bool = False,
                restart_file: str | None = None, write_data_file: bool = True) -> Deck:
    """Render a deck folder at ``out`` for ``packing``: entry, include files, data file and
    ``fidelity.json``. Returns the :class:`Deck`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    eff = active_effects(scene)  # once per deck: the context, the data file and the verdicts
    ctx = context(scene, packing, phase=phase, resume=resume, restart_file=restart_file,
                  effects=eff)
    if phase == "settle":
        template, entry = "lammps/settle.j2", SETTLE_ENTRY
    elif phase == "forces":
        template, entry = "lammps/forces.j2", FORCES_ENTRY
    else:
        template, entry = "lammps/in.drum.j2", RESUME_ENTRY if resume else ENTRY
    write_text(out / entry, render_template(template, ctx, templates))
    write_text(out / "contact.in", render_template("lammps/contact.in.j2", ctx, templates))
    if ctx["clumps"] and not ctx["rigid"]:
        write_text(out / "bonds.in", render_template("lammps/bonds.in.j2", ctx, templates))
    data = ()
    if write_data_file and not resume:
        table = data_bonds(scene, packing, eff)
        write_data(out / DATA_FILE, scene, packing, n_types=ctx["contact"]["n_types"], bonds=table,
                   zero_wall_velocity=phase == "settle")
        data = (DATA_FILE,)
    rows = tuple(catalogue.fidelity(scene, packing, eff))
    if ctx["rigid"]:
        rows = (*rows, *rigid_fidelity(scene, packing))
    write_json(out / FIDELITY_FILE, {"engine": "lammps", "law": scene.contact.law,
                                     "terms": [r.as_dict() for r in rows]})
    return Deck(dir=out, entry=out / entry, includes=tuple(ctx["includes"]), data=data,
                fidelity=rows, fidelity_table=fidelity_table(list(rows)),
                extra={"n_steps": ctx["n_steps"], "n_atoms": packing.n,
                       "dump_columns": ctx["dump_columns"],
                       "checkpoint_every": ctx["checkpoint_every"]})
