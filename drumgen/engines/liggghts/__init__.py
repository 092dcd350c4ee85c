"""The LIGGGHTS engine: decks from Jinja templates (``templates/liggghts/``) and a runner for
Debian's LIGGGHTS-PUBLIC 3.8.0.

A deck is a folder: ``in.drum`` (the entry file), ``particles.data`` (the shared start state,
written by :mod:`drumgen.engines.liggghts.data`), ``drum.stl`` for the mesh wall
(:mod:`drumgen.engines.liggghts.mesh`), ``bonds.in`` for bonded clumps
(:mod:`drumgen.model.clumps`) and ``fidelity.json`` (the catalogue's verdicts,
:mod:`drumgen.engines.liggghts.contact`, evaluated on the packing). Everything a scene does not
call for
(:func:`drumgen.model.effects.active_effects`) stays out of the deck.

Running: ``stdbuf -oL liggghts -in in.drum -echo screen -log log.liggghts`` with the deck folder
as working directory (so paths with spaces never reach LIGGGHTS), under Open MPI's own launcher
``mpirun.openmpi --allow-run-as-root -np N`` for N > 1 ranks (the venv's ``mpirun`` is mpich's
and cannot start this Open MPI build). Thermo rows drive the progress bar; an ``ERROR`` line
(``ERROR on proc N`` included) becomes a one-line :class:`~drumgen.core.errors.EngineError`; a run
without the completion marker is incomplete. The dt guard applies before anything runs.
"""

from __future__ import annotations

import functools
import logging
import math
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.atomic import write_json, write_text
from drumgen.core.errors import DrumgenError, EngineError
from drumgen.core.progress import Progress
from drumgen.core.templating import render as render_template
from drumgen.engines import rundir
from drumgen.engines._deck import Deck
from drumgen.engines.contact import fidelity_table
from drumgen.engines.liggghts import contact as catalogue
from drumgen.engines.liggghts import data as liggghts_data
from drumgen.engines.liggghts import mesh as liggghts_mesh
from drumgen.engines.liggghts.log import LogState, parse_version
from drumgen.engines.watch import EngineMonitor, Watch
from drumgen.model import clumps as liggghts_clumps
from drumgen.model import effects as physics
from drumgen.model.atom_types import atom_types
from drumgen.model.bonds import clump_bonds, typed
from drumgen.model.effects import check_time_step
from drumgen.model.outputs import dump_columns, thermo_every
from drumgen.model.packing import Packing, unsettled_start
from drumgen.model.resolve import drum_rotation
from drumgen.model.resolve import skin as neighbour_skin
from drumgen.scene import Scene

_logger = logging.getLogger(__name__)

ENGINE = "liggghts"
ENTRY = "in.drum"
TEMPLATE = "liggghts/in.drum.j2"
JOB_TEMPLATES = {"slurm": "liggghts/job_slurm.sh.j2"}
DATA_FILE = "particles.data"
STL_FILE = "drum.stl"
BONDS_FILE = "bonds.in"
DUMP_FILE = "dump.drum"
LOG_FILE = "log.liggghts"
STDOUT_FILE = "liggghts.out"
FIDELITY_FILE = "fidelity.json"
INSTALL_HINT = "apt-get install -y liggghts"

#: Columns written as integers.
INT_COLUMNS = frozenset({"id", "type", "mol"})

#: Columns of the force-evaluation dump (tier-1 cross-validation).
FORCE_COLUMNS = ("vx", "vy", "vz", "omegaz", "fx", "fy", "fz", "tqz")

#: Smallest periodic z half-width of a mesh deck (m): a narrower box can trip (docs/engines.md)
#: ``assertion failed (region_neighbor_list_I.h:165)``.
MESH_MIN_HALF_Z = 0.01


# --------------------------------------------------------------------------------------
# The binary
# --------------------------------------------------------------------------------------


def binary() -> str:
    """Path of ``liggghts``, or a one-line :class:`EngineError` saying how to install it."""
    path = shutil.which("liggghts")
    if path is None:
        raise EngineError(f"liggghts: not found on PATH (install Debian's LIGGGHTS 3.8.0: "
                          f"{INSTALL_HINT})")
    return path


def launcher(ranks: int) -> list[str]:
    """The command prefix: ``stdbuf -oL`` (keeps ``ERROR on proc N`` lines) and, for ranks > 1,
    ``mpirun.openmpi --allow-run-as-root -np N``."""
    if not isinstance(ranks, int) or ranks < 1:
        raise DrumgenError(f"--ranks: {ranks!r} (allowed: an integer >= 1)")
    cmd: list[str] = []
    stdbuf = shutil.which("stdbuf")
    if stdbuf:
        cmd += [stdbuf, "-oL"]
    if ranks > 1:
        mpirun = shutil.which("mpirun.openmpi")
        if mpirun is None:
            raise EngineError("--ranks: mpirun.openmpi (Open MPI's launcher, which the liggghts "
                              "package is linked against) not found (apt-get install -y "
                              "openmpi-bin)")
        cmd += [mpirun, "--allow-run-as-root", "-np", str(ranks)]
    return cmd


@functools.cache
def version() -> str:
    """LIGGGHTS's version from its banner, e.g. ``LIGGGHTS-PUBLIC 3.8.0``."""
    import tempfile

    # in a scratch folder: LIGGGHTS writes log.liggghts into its working directory even for -h
    with tempfile.TemporaryDirectory(prefix="drumgen-liggghts-") as scratch:
        out = subprocess.run([binary(), "-h", "-log", "none"], capture_output=True, text=True,
                             stdin=subprocess.DEVNULL, timeout=60, check=False, cwd=scratch)
    return parse_version(out.stdout + out.stderr)


# --------------------------------------------------------------------------------------
# Decks
# --------------------------------------------------------------------------------------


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


#: Most steps between thermo rows of a deck.
MAX_THERMO_EVERY = 10000


def deck_context(scene: Scene, packing: Packing, *, steps: int | None = None,
                 extra_columns: tuple[str, ...] = (), dump_every: int | None = None
                 ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The template context for ``scene`` on ``packing`` and the side data the renderer
    writes (layout, mesh spec, bond table). ``steps`` overrides the run length (0 = a single
    force evaluation), ``extra_columns`` adds dump columns, ``dump_every`` the dump interval."""
    eff = physics.active_effects(scene)
    coeffs = catalogue.coefficients(scene, packing)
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
    }
    side = {"layout": layout, "mesh": mesh, "bonds": bonds, "coefficients": coeffs}
    return ctx, side


def render(scene: Scene, out: Path, *, scene_path: Path | None = None,
           templates: Path | None = None, packing: Packing | None = None,
           steps: int | None = None, extra_columns: tuple[str, ...] = (),
           dump_every: int | None = None, print_fidelity: bool = True) -> Deck:
    """Render the deck for ``scene`` into the folder ``out`` (created if needed): ``in.drum``,
    the data file, the mesh or bond include if the scene needs one, ``fidelity.json``; logs
    the fidelity table at INFO unless ``print_fidelity`` is false. ``packing`` defaults to the
    shared start state (:func:`drumgen.engines.settle.start_state`)."""
    if packing is None:
        packing = unsettled_start(scene)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx, side = deck_context(scene, packing, steps=steps, extra_columns=extra_columns,
                             dump_every=dump_every)
    text = render_template(TEMPLATE, ctx, templates)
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
    rows = tuple(catalogue.fidelity(scene, packing))
    write_json(out / FIDELITY_FILE, {
        "engine": ENGINE, "scene_name": scene.name, "scene_sha256": scene.sha256(),
        "law": scene.contact.law, "normal_model": side["coefficients"]["normal_model"],
        "xi_ref_m": side["coefficients"]["xi_ref"],
        "wall_style": scene.engines.liggghts.wall_style if scene.drum.wall == "smooth" else None,
        "terms": [r.as_dict() for r in rows],
    })
    data.append(FIDELITY_FILE)
    entry = out / ENTRY
    write_text(entry, text)
    table = fidelity_table(list(rows))
    if print_fidelity:
        _logger.info("LIGGGHTS fidelity for scene %s:\n%s", scene.name, table)
    return Deck(dir=out, entry=entry, includes=tuple(includes), data=tuple(data), fidelity=rows,
                fidelity_table=table, extra={"context": ctx, "side": side})


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------


@dataclass
class Execution:
    """One LIGGGHTS process: return code, wall time (s) and what its output said."""

    returncode: int
    wall_s: float
    log: LogState
    #: the signal of a stop request that ended it (LIGGGHTS cannot resume: it is ended), or None
    stopped_by: int | None = None


def execute(deck_dir: Path, *, ranks: int = 1, total_steps: int | None = None,
            progress: bool = False, desc: str = "liggghts",
            timeout: float | None = None, monitor: Any = None) -> Execution:
    """Run ``in.drum`` in ``deck_dir`` (its working directory) and follow its output; the
    screen output is kept in ``liggghts.out`` beside the deck (undecodable bytes replaced:
    LIGGGHTS 3.8.0 sometimes prints freed memory after an ERROR line). ``monitor`` (a
    :class:`drumgen.engines.watch.EngineMonitor`) sees every line and stops LIGGGHTS at its first
    violation."""
    cmd = [*launcher(ranks), binary(), "-in", ENTRY, "-echo", "screen", "-log", LOG_FILE]
    deck_dir = Path(deck_dir)
    state = LogState()
    start = time.perf_counter()
    from drumgen.lifecycle import supervise

    with (
        open(deck_dir / STDOUT_FILE, "w") as keep,
        Progress(total_steps or 0, desc, enabled=progress and bool(total_steps)) as bar,
        supervise.engine(cmd, cwd=deck_dir, record_dir=deck_dir, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True,
                         errors="replace", bufsize=1) as sup,
    ):
        proc = sup.proc
        assert proc.stdout is not None
        deadline = None if timeout is None else start + timeout
        for line in proc.stdout:
            keep.write(line)
            state.feed(line)
            if state.step is not None:
                bar.update_to(state.step)
            if deadline is not None and time.perf_counter() > deadline:
                proc.kill()
                break
            if monitor is not None and monitor.feed(line) is not None:
                sup.terminate()
                break
        rc = proc.wait()
        proc.stdout.close()
    return Execution(returncode=rc, wall_s=time.perf_counter() - start, log=state,
                     stopped_by=sup.stop_requested)


def failure_message(ex: Execution, deck: Deck | None = None) -> str | None:
    """The one-line failure of an execution (None when it completed): the first ERROR with the
    deck line that raised it (``in.drum:LINE: command``, from the echoed input)."""
    err = ex.log.first_error()
    if err is not None:
        cmd = ex.log.last_command
        where = ""
        if cmd:
            loc = deck.locate(cmd) if deck is not None else None
            where = f" (at {loc}: {cmd})" if loc else f" (after: {cmd})"
        return f"liggghts: {err}{where}"
    if ex.returncode != 0:
        return (f"liggghts: exited with code {ex.returncode} without an ERROR line "
                f"(see {STDOUT_FILE})")
    if not ex.log.completed:
        return "incomplete: no completion marker in the output (killed or crashed?)"
    return None


def run(scene: Scene, out: Path, *, scene_path: Path | None = None, ranks: int = 1,
        resume: bool = False, allow_unstable_dt: bool = False, progress: bool = True,
        templates: Path | None = None, packing: Packing | None = None,
        force: bool = False) -> dict[str, Any]:
    """Render and run the deck in the run directory ``out``; return the manifest. Raises
    :class:`EngineError` on a LIGGGHTS ERROR (after writing the manifest); a run without the
    completion marker returns a manifest with ``completed = false``. The folder's lifecycle
    (:mod:`drumgen.lifecycle`): locked and owned by this run, ``force`` empties a folder
    holding another run; LIGGGHTS runs supervised, and SIGINT, SIGTERM and SIGHUP end it
    (``completed: false``, ``interrupted``: LIGGGHTS writes no restart files, so the run
    cannot be continued)."""
    from drumgen.lifecycle.folder import open_run

    if resume:
        raise EngineError("--resume: the liggghts engine does not write restart files; start "
                          "a new run")
    binary()
    launcher(ranks)
    with open_run(Path(out), scene, scene_path, engine=ENGINE, resume=False,
                  force=force) as folder:
        return _run(scene, folder.dir, scene_path=scene_path, ranks=ranks,
                    allow_unstable_dt=allow_unstable_dt, progress=progress,
                    templates=templates, packing=packing)


def _run(scene: Scene, out: Path, *, scene_path: Path | None, ranks: int,
         allow_unstable_dt: bool, progress: bool, templates: Path | None,
         packing: Packing | None) -> dict[str, Any]:
    from drumgen.lifecycle.stop import signal_name

    if packing is None:
        packing = unsettled_start(scene)
    report, warning = check_time_step(scene, packing, allow_unstable=allow_unstable_dt)
    if warning:
        _logger.warning("warning: %s", warning)
    deck = render(scene, out, scene_path=scene_path, templates=templates, packing=packing,
                  print_fidelity=progress)
    wall_types = [t] if (t := atom_types(scene).sphere_wall_type) else []
    manifest = rundir.base_manifest(
        scene, ENGINE, version(), deck=deck.entry.name, ranks=ranks, particles=packing.n,
        wall_types=wall_types, dt_crit_s=report.dt_crit, fidelity=FIDELITY_FILE,
        log=LOG_FILE)
    rundir.write_manifest(out, manifest)

    monitor = EngineMonitor(Watch(scene, packing, guard=report, spring_rest="start"),
                            out / DUMP_FILE)
    t0 = time.perf_counter()
    try:
        ex = execute(out, ranks=ranks, total_steps=scene.run.n_steps, progress=progress,
                     monitor=monitor)
    except KeyboardInterrupt:  # as LAMMPS's: the cost so far, then the interrupt goes on
        wall = time.perf_counter() - t0
        monitor.finish()
        manifest["steps"] = monitor.watch.last_step or 0
        rundir.record_run(manifest, from_step=0, wall_s=wall)
        manifest["dumps"] = [DUMP_FILE] if (out / DUMP_FILE).exists() else []
        rundir.finish(out, manifest, completed=False,
                      failure="interrupted (LIGGGHTS runs do not resume: run the scene again)")
        raise
    watched = monitor.finish()
    manifest["watch"] = monitor.describe("the deck's thermo_modify lost error: a lost atom is "
                                         "an ERROR")
    failure = watched or failure_message(ex, deck)
    if ex.stopped_by is not None and not ex.log.completed:
        manifest["steps"] = monitor.watch.last_step or 0
        manifest["interrupted"] = {"signal": signal_name(ex.stopped_by),
                                   "step": manifest["steps"]}
        rundir.record_run(manifest, from_step=0, wall_s=ex.wall_s)
        manifest["dumps"] = [DUMP_FILE] if (out / DUMP_FILE).exists() else []
        return rundir.finish(out, manifest, completed=False,
                             failure=f"interrupted by {signal_name(ex.stopped_by)} (LIGGGHTS "
                                     "runs do not resume: run the scene again with --force)")
    manifest["steps"] = ex.log.loops[-1][2] if ex.log.loops else (ex.log.step or 0)
    if watched is not None:
        manifest["steps"] = monitor.watch.last_step or manifest["steps"]
    rundir.record_run(manifest, from_step=0, wall_s=ex.wall_s)
    manifest["loop_s"] = sum(loop[0] for loop in ex.log.loops)
    manifest["warnings"] = ex.log.warnings
    manifest["dumps"] = [DUMP_FILE] if (out / DUMP_FILE).exists() else []
    done = rundir.finish(out, manifest, completed=failure is None, failure=failure)
    if failure is not None and not failure.startswith("incomplete") and watched is None:
        raise EngineError(failure)
    return done


def write_job(scene: Scene, scene_path: Path | None, out: Path, scheduler: str = "slurm",
              ranks: int = 1, templates: Path | None = None) -> Path:
    """Render the deck into ``out`` and a batch job script beside it (``job.slurm``) that runs
    it on ``ranks`` MPI ranks."""
    if scheduler not in JOB_TEMPLATES:
        raise DrumgenError(f"--job: {scheduler!r} (allowed: {', '.join(JOB_TEMPLATES)})")
    if not isinstance(ranks, int) or ranks < 1:
        raise DrumgenError(f"--ranks: {ranks!r} (allowed: an integer >= 1)")
    deck = render(scene, Path(out), scene_path=scene_path,
                  templates=Path(templates) if templates else None)
    text = render_template(JOB_TEMPLATES[scheduler], {
        "scene_name": scene.name, "ranks": ranks, "entry": deck.entry.name,
        "log": LOG_FILE, "steps": scene.run.n_steps}, Path(templates) if templates else None)
    path = Path(out) / f"job.{scheduler}"
    write_text(path, text)
    return path


# --------------------------------------------------------------------------------------
# Tier-1 cross-validation seam: one force evaluation on a packing
# --------------------------------------------------------------------------------------


def random_state(packing: Packing, seed: int, *, v_range: tuple[float, float] = (1e-3, 1e-1),
                 spin_scale: float = 1.0) -> Packing:
    """The packing with seeded random grain velocities (|v| log-uniform in ``v_range``, m/s,
    random direction) and angular velocities (ω = ±|v'|/r with an independent |v'| from the
    same range, times ``spin_scale``); wall spheres keep theirs."""
    rng = np.random.default_rng(seed)
    g = packing.grain_mask
    n = int(g.sum())
    lo, hi = np.log(v_range[0]), np.log(v_range[1])
    speed = np.exp(rng.uniform(lo, hi, n))
    ang = rng.uniform(0.0, 2.0 * math.pi, n)
    spin = np.exp(rng.uniform(lo, hi, n)) * rng.choice([-1.0, 1.0], n) * spin_scale
    vx, vy, om = packing.vx.copy(), packing.vy.copy(), packing.omegaz.copy()
    vx[g] = speed * np.cos(ang)
    vy[g] = speed * np.sin(ang)
    om[g] = spin / packing.radius[g]
    return packing.with_state(packing.x.copy(), packing.y.copy(), vx, vy, om)


def force_evaluation(scene: Scene, packing: Packing, out: Path, *,
                     templates: Path | None = None) -> Path:
    """Run LIGGGHTS's ``run 0`` on ``packing`` (velocities as given, e.g. from
    :func:`random_state`) and return the dump of that single force evaluation (columns
    ``id type radius mass x y z vx vy vz omegaz fx fy fz tqz``, step 0, full precision). This is
    the LIGGGHTS side of the tier-1 force comparison (``drumgen.crossval.forces``)."""
    out = Path(out)
    deck = render(scene, out, templates=templates, packing=packing, steps=0,
                  extra_columns=FORCE_COLUMNS, dump_every=1, print_fidelity=False)
    ex = execute(out)
    failure = failure_message(ex, deck)
    if failure is not None:
        raise EngineError(failure)
    return out / DUMP_FILE
