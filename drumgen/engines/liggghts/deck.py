"""From a scene and a packing to a LIGGGHTS deck folder: the template context
(:func:`deck_context`, only what the scene's active effects call for) and the rendered files
(:func:`render`).

A deck folder holds ``in.drum`` (the entry file; ``in.resume`` when a run continues from a
restart file), ``particles.data`` (the shared start state, written by
:mod:`drumgen.engines.liggghts.data`), ``drum.stl`` for the mesh wall
(:mod:`drumgen.engines.liggghts.mesh`), ``bonds.in`` for bonded clumps
(:mod:`drumgen.model.clumps`) and ``fidelity.json`` (the catalogue's verdicts,
:mod:`drumgen.engines.liggghts.contact`, evaluated on the packing). Everything a scene does not
call for (:func:`drumgen.model.effects.active_effects`) stays out of the deck.

Besides the physics a run deck carries three things for the runner:

- restart files ``restart.<step>.drum`` every ``checkpoint_every`` steps (``restart N
  restart.*.drum``: LIGGGHTS puts the step into the name), read by a resume
  (:mod:`drumgen.engines.liggghts.restart`);
- ``fix check/timestep/gran`` (LIGGGHTS's Rayleigh and Hertz time-step estimates) every thermo
  row, its fractions dt/t_Rayleigh and dt/t_Hertz as thermo columns. The check needs a
  ``youngsModulus`` and a ``poissonsRatio`` per atom type, which the ``*/stiffness`` contact
  models do not use: the deck gives the Hertz material whose normal stiffness equals the
  deck's (:func:`check_materials`), with ν = :data:`CHECK_POISSON`;
- on more than one rank, a processor grid of ``N`` slabs along x (``processors N 1 1``): this
  build has neither ``balance`` nor ``fix balance``, and its default grid for the square box
  cuts along y, which puts the bed at the drum's bottom on one rank (measured on 200 grains, 2
  ranks: 158/42 atoms per rank with the default grid, 101/99 with 2 x-slabs); bonded clumps
  there also need ghost atoms out to their longest bond (:func:`comm_cutoff`).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.atomic import write_json, write_text
from drumgen.core.templating import render as render_template
from drumgen.engines._deck import Deck
from drumgen.engines.contact import fidelity_table
from drumgen.engines.liggghts import contact as catalogue
from drumgen.engines.liggghts import data as liggghts_data
from drumgen.engines.liggghts import mesh as liggghts_mesh
from drumgen.model import clumps as liggghts_clumps
from drumgen.model import effects as physics
from drumgen.model.bonds import clump_bonds, typed
from drumgen.model.outputs import dump_columns, thermo_every
from drumgen.model.packing import Packing, unsettled_start
from drumgen.model.resolve import drum_rotation
from drumgen.model.resolve import skin as neighbour_skin
from drumgen.scene import Scene

_logger = logging.getLogger(__name__)

ENGINE = "liggghts"
ENTRY = "in.drum"
RESUME_ENTRY = "in.resume"
TEMPLATE = "liggghts/in.drum.j2"
DATA_FILE = "particles.data"
STL_FILE = "drum.stl"
BONDS_FILE = "bonds.in"
DUMP_FILE = "dump.drum"
FIDELITY_FILE = "fidelity.json"
#: The restart files of a run deck (the template writes ``restart N restart.*.drum``: LIGGGHTS
#: puts the step into the name).
RESTART_PATTERN = "restart.*.drum"

#: Columns written as integers.
INT_COLUMNS = frozenset({"id", "type", "mol"})

#: Smallest periodic z half-width of a mesh deck (m): a narrower box can trip (docs/engines.md)
#: ``assertion failed (region_neighbor_list_I.h:165)``.
MESH_MIN_HALF_Z = 0.01

#: Poisson's ratio given to ``fix check/timestep/gran`` (the contact law does not use one).
CHECK_POISSON = 0.3
#: The fix id of the time-step check; its thermo columns are ``f_dtcheck[1]`` (dt/t_Rayleigh)
#: and ``f_dtcheck[2]`` (dt/t_Hertz).
CHECK_FIX = "dtcheck"
#: Largest ``youngsModulus`` (Pa) LIGGGHTS accepts in SI units without ``hard_particles yes``.
HARD_YOUNGS = 1e9
#: The fractions the check's command takes (it would warn above them); the deck turns its
#: warnings off (``warn no``: one line per check would flood the output) and the manifest
#: records the fractions (drumgen's own dt guard, :func:`drumgen.model.effects.check_time_step`,
#: is what refuses a time step).
CHECK_WARN_FRACTION = 0.2


# --------------------------------------------------------------------------------------
# Decks
# --------------------------------------------------------------------------------------


def check_materials(coeffs: dict[str, Any]) -> list[float]:
    """Young's modulus per atom type (Pa) for ``fix check/timestep/gran``: the Hertz material
    (``poissonsRatio`` :data:`CHECK_POISSON`) whose normal stiffness equals the deck's for two
    grains of the type. LIGGGHTS's Hertz law is F = 4/3 Y* √(R* ξ) ξ with
    Y* = Y / (2 (1 − ν²)) for one material and R* = r/2, so

    - ``hertz/stiffness`` (F = kn √(R* ξ) ξ): Y = 3/2 (1 − ν²) kn;
    - ``hooke/stiffness`` (F = kn ξ): the same at the reference overlap ξ_ref,
      Y = 3/2 (1 − ν²) kn / √(R* ξ_ref).

    A wall type takes the first grain type's value (the check estimates collisions between
    grains)."""
    kn = np.asarray(coeffs["properties"]["kn"], dtype=float)
    radii = [float(r) for r in coeffs["type_radii"]]
    factor = 1.5 * (1.0 - CHECK_POISSON**2)
    values = []
    for t, r in enumerate(radii):
        k = float(kn[t, t])
        if coeffs["normal_model"] == "hooke":
            k /= math.sqrt(0.5 * r * float(coeffs["xi_ref"]))
        values.append(factor * k)
    while len(values) < int(coeffs["n_types"]):
        values.append(values[0])
    return values



def dimension(scene: Scene) -> int:
    """3 (a slab) for the sphere rule, 2 for the disc rule (see :mod:`liggghts_data`); rigid
    clumps always 3 (``fix rigid`` computes 3D body inertia either way and warns in 2D)."""
    if scene.grains.model == "clumps" and liggghts_clumps.clump_model(scene) == "rigid":
        return 3
    return 3 if scene.grains.shape_2d == "sphere" else 2


def atom_style(scene: Scene) -> str:
    return "granular" if scene.grains.model == "spheres" else "hybrid granular molecular"


def _box(scene: Scene, packing: Packing, mesh: liggghts_mesh.MeshSpec | None) -> np.ndarray:
    box = np.array(packing.box, dtype=float)
    r_max = float(packing.radius.max())
    half_z = max(abs(box[2, 0]), abs(box[2, 1]), 2.0 * r_max + neighbour_skin(scene))
    if mesh is not None:
        # the polygon's vertices lie R + s/2 from the axis: keep them inside the box
        half = max(abs(box[0, 0]), abs(box[0, 1]), mesh.vertex_radius * (1.0 + 1e-6))
        box[0] = (-half, half)
        box[1] = (-half, half)
        half_z = max(half_z, MESH_MIN_HALF_Z, 2.0 * mesh.half_height)
    box[2] = (-half_z, half_z)
    return box


def comm_cutoff(scene: Scene, packing: Packing,
                bonds: liggghts_clumps.BondTable | None) -> float | None:
    """The ghost cutoff (m) of bonded clumps on more than one rank: 1.5 × the longest bond
    (LAMMPS's own margin for bonded systems) or the largest pair, plus the skin. Without it
    LIGGGHTS 3.8.0 stops at step 0 with ``Bond atoms 73 74 missing on proc 0`` (measured on 24
    clumps, 2 ranks). None without bonds (the pair cutoff suffices)."""
    if bonds is None:
        return None
    longest = float(np.max(bonds.rest_lengths))
    return max(1.5 * longest, 2.0 * float(packing.radius.max())) + 1.01 * neighbour_skin(scene)


#: Most steps between thermo rows of a deck.
MAX_THERMO_EVERY = 10000


def deck_context(scene: Scene, packing: Packing, *, steps: int | None = None,
                 extra_columns: tuple[str, ...] = (), dump_every: int | None = None,
                 ranks: int = 1, resume: bool = False, restart_file: str | None = None,
                 effects: physics.Effects | None = None
                 ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The template context for ``scene`` on ``packing`` and the side data the renderer
    writes (layout, mesh spec, bond table). ``steps`` overrides the run length (0 = a single
    force evaluation, without restart files), ``extra_columns`` adds dump columns,
    ``dump_every`` the dump interval (steps), ``ranks`` the MPI ranks the deck is for (the
    processor grid); ``resume``: the deck continues from ``restart_file`` (``read_restart``,
    the dump appended to, ``run N upto``)."""
    eff = physics.active_effects(scene) if effects is None else effects
    coeffs = catalogue.coefficients(scene, packing, eff)
    n_steps = scene.run.n_steps if steps is None else steps
    t_grain = len(coeffs["type_radii"])
    wtype = coeffs["wall_type"]
    mesh = None
    wall: dict[str, Any] = {"kind": "none", "type": wtype, "omega": scene.drum.omega}
    if scene.drum.wall == "smooth":
        wall["radius"] = scene.drum.radius
        if scene.engines.liggghts.wall_style == "primitive":
            wall["kind"] = "primitive"
        else:
            wall["kind"] = "mesh"
            mesh = liggghts_mesh.mesh_spec(scene, catalogue.median_overlap(scene, packing),
                                           packing)
            wall.update(stl=STL_FILE, segments=mesh.segments, sag=mesh.sag,
                        curvature=mesh.curvature_deg)
    elif scene.drum.wall == "rough":
        wall["kind"] = "rough"
        wall["count"] = int((~packing.grain_mask).sum())
        turn = drum_rotation(scene.drum.omega)
        if turn is not None:
            wall["axis"] = 1 if turn.omega > 0 else -1
            wall["period"] = turn.period
    if not eff.has("drum_rotation"):
        wall["omega"] = 0.0
    box = _box(scene, packing, mesh)
    clumps = scene.grains.model == "clumps"
    variant = liggghts_clumps.clump_model(scene) if clumps else None
    bonds = typed(clump_bonds(scene, packing, eff), "start") if variant == "bonds" else None
    layout = liggghts_data.DataLayout(
        dimension=dimension(scene), atom_style=atom_style(scene), n_types=coeffs["n_types"],
        box=box, bond_types=0 if bonds is None else int(bonds.rest_lengths.size))
    frozen = [int(i) for i in packing.id[packing.fixed & packing.grain_mask]]
    props = [{"name": name, "fix_id": f"coeff_{name}", "rows": coeffs["properties"][name]}
             for name in catalogue.PROPERTIES]
    columns = dump_columns(scene, extra_columns)
    ctx = {
        "scene_name": scene.name,
        "sha": scene.sha256(),
        "dimension": layout.dimension,
        "atom_style": layout.atom_style.split(),
        "data_file": DATA_FILE,
        "n_types": layout.n_types,
        "grain_types": list(range(1, t_grain + 1)),
        "frozen_ids": frozen,
        "integrate_group": "mobile" if frozen else "grains",
        "contact": {"normal_model": coeffs["normal_model"], "limit_force": coeffs["limit_force"],
                    "xi_ref": coeffs["xi_ref"], "properties": props},
        "bonds": None if bonds is None else {"include": BONDS_FILE},
        "rigid": variant == "rigid",
        "skin": neighbour_skin(scene),
        "comm_cutoff": comm_cutoff(scene, packing, bonds) if ranks > 1 else None,
        "wall": wall,
        "gravity": scene.gravity if eff.has("gravity") else None,
        "rotation": eff.has("rotation") and variant != "rigid",
        "dt": scene.run.dt,
        "thermo_every": thermo_every(scene, max(n_steps, 1), MAX_THERMO_EVERY),
        "dump_every": dump_every or scene.outputs.dump_every,
        "dump_file": DUMP_FILE,
        "columns": columns,
        "int_columns": sorted(INT_COLUMNS),
        "steps": n_steps,
        "ranks": ranks,
        "resume": resume,
        "restart_file": restart_file,
        # restart files as LAMMPS's decks write them: every checkpoint_every steps, else at
        # every dump frame
        "checkpoint_every": (scene.run.checkpoint_every or scene.outputs.dump_every)
                            if n_steps > 0 else None,
        "check": {"fix_id": CHECK_FIX, "youngs": check_materials(coeffs),
                  "hard": max(check_materials(coeffs)) > HARD_YOUNGS,
                  "poisson": [CHECK_POISSON] * int(coeffs["n_types"]),
                  "warn_fraction": CHECK_WARN_FRACTION},
    }
    side = {"layout": layout, "mesh": mesh, "bonds": bonds, "coefficients": coeffs}
    return ctx, side


def render(scene: Scene, out: Path, *, scene_path: Path | None = None,
           templates: Path | None = None, packing: Packing | None = None,
           steps: int | None = None, extra_columns: tuple[str, ...] = (),
           dump_every: int | None = None, print_fidelity: bool = True, ranks: int = 1,
           resume: bool = False, restart_file: str | None = None) -> Deck:
    """Render the deck for ``scene`` into the folder ``out`` (created if needed): ``in.drum``,
    the data file, the mesh or bond include if the scene needs one, ``fidelity.json``; logs
    the fidelity table at INFO unless ``print_fidelity`` is false. ``packing`` defaults to the
    shared start state (:func:`drumgen.engines.settle.start_state`). With ``resume`` the entry
    is ``in.resume``, continuing from ``restart_file`` (the data file is not written again).
    ``scene_path`` is unused (decks carry the scene's hash, not its path)."""
    del scene_path
    if packing is None:
        packing = unsettled_start(scene)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    eff = physics.active_effects(scene)  # once per deck: the context and the verdicts
    ctx, side = deck_context(scene, packing, steps=steps, extra_columns=extra_columns,
                             dump_every=dump_every, ranks=ranks, resume=resume,
                             restart_file=restart_file, effects=eff)
    text = render_template(TEMPLATE, ctx, templates)
    if not resume:
        liggghts_data.write_data(out / DATA_FILE, packing, side["layout"],
                                 bonds=None if side["bonds"] is None else side["bonds"].rows,
                                 title=f"scene {scene.name}")
    data = [DATA_FILE]
    includes: list[str] = []
    if side["mesh"] is not None:
        liggghts_mesh.write_stl(out / STL_FILE, side["mesh"])
        data.append(STL_FILE)
    if side["bonds"] is not None:
        liggghts_clumps.write_bond_coeffs(out / BONDS_FILE, side["bonds"])
        includes.append(BONDS_FILE)
    rows = tuple(catalogue.fidelity(scene, packing, eff))
    write_json(out / FIDELITY_FILE, {
        "engine": ENGINE, "scene_name": scene.name, "scene_sha256": scene.sha256(),
        "law": scene.contact.law, "normal_model": side["coefficients"]["normal_model"],
        "xi_ref_m": side["coefficients"]["xi_ref"],
        "wall_style": scene.engines.liggghts.wall_style if scene.drum.wall == "smooth" else None,
        "terms": [r.as_dict() for r in rows],
    })
    data.append(FIDELITY_FILE)
    entry = out / (RESUME_ENTRY if resume else ENTRY)
    write_text(entry, text)
    table = fidelity_table(list(rows))
    if print_fidelity:
        _logger.info("LIGGGHTS fidelity for scene %s:\n%s", scene.name, table)
    return Deck(dir=out, entry=entry, includes=tuple(includes), data=tuple(data), fidelity=rows,
                fidelity_table=table, extra={"context": ctx, "side": side})
