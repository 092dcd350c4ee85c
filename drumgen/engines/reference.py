"""The reference engine: a scene translated into :mod:`reference_impl` objects, run in-process,
with dumps in the shared format and the run directory of :mod:`drumgen.engines.rundir`.

Only the scene's active effects (:func:`drumgen.model.effects.active_effects`) become terms of the
force loop: a frictionless scene never allocates or integrates ω, a scene without gravity has no
gravity term, a scene without a wall no wall code.

Law mapping (``contact.law``):
- ``paper``: :class:`reference_impl.laws.PaperParams` with the scene's Y, γ_N, γ_S, μ; the wall
  with its own parameters and the exact wall velocity Ω × contact point;
- ``lammps``: the LAMMPS deck's own coefficients
(:func:`drumgen.engines.lammps.contact.coefficients`,
  one K per type pair, the wall's own K) and LAMMPS's finite-difference wall velocity, so that
  the reference runs exactly what the deck runs;
- ``liggghts``: the LIGGGHTS deck's per-type-pair properties
  (:func:`drumgen.engines.liggghts.contact.pair_coefficients`) and the primitive wall's convention
  (Ω × grain centre) or the exact one for a mesh wall;
- ``linear``: :class:`reference_impl.laws.LinearParams` (the clumps' law).
"""

from __future__ import annotations

import logging
import math
import signal
import time
import zipfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from drumgen.core.errors import DrumgenError
from drumgen.core.progress import Progress
from drumgen.core.version import __version__
from drumgen.dumps import DumpWriter, truncate_from
from drumgen.engines import rundir
from drumgen.engines import watch as run_watch
from drumgen.engines.lammps import contact as cl
from drumgen.engines.liggghts import contact as cg
from drumgen.lifecycle.folder import Refused, check_dumps
from drumgen.lifecycle.stop import Interrupted, signal_name
from drumgen.model import effects as physics
from drumgen.model.atom_types import atom_types
from drumgen.model.bonds import ClumpBonds, clump_bonds
from drumgen.model.clumps import rigid_damping_factors
from drumgen.model.outputs import dump_columns
from drumgen.model.packing import (
    Packing,
    make_packing,
    unsettled_start,
)
from drumgen.model.resolve import omega_from_period, resolve, settling_stage
from drumgen.model.resolve import skin as neighbour_skin
from drumgen.scene import Scene, derived
from reference_impl import laws
from reference_impl.bonds import Bonds
from reference_impl.integrators import Gear, VelocityVerlet
from reference_impl.rigid import RigidClumpSystem
from reference_impl.simulation import Simulation
from reference_impl.system import FREE, PRESCRIBED, Particles, System
from reference_impl.walls import RigidRotation, SmoothDrum

_logger = logging.getLogger(__name__)

DUMP_FILE = "dump.drum"
ENERGY_FILE = "energy.csv"
CHECKPOINT_FILE = "checkpoint.npz"
ENGINE = "reference"

#: Energy columns recorded per output interval (J).
ENERGY_COLUMNS = ("kinetic_J", "rotational_J", "elastic_J", "gravity_J", "wall_work_J",
                  "dissipated_normal_J", "dissipated_tangential_J", "dissipated_sliding_J",
                  "dissipated_bond_J", "balance_residual_J")


def version() -> str:
    """reference_impl version (the drumgen version; it ships in the same distribution)."""
    return f"reference_impl {__version__} (numpy {np.__version__})"


# --------------------------------------------------------------------------------------
# Translation
# --------------------------------------------------------------------------------------


def scene_contact_law(scene: Scene, packing: Packing, effects: physics.Effects | None = None
                      ) -> tuple[Any, Any, str]:
    """(grain contact params or {(ti, tj): params}, wall params or {type: params}, convention)."""
    eff = physics.active_effects(scene) if effects is None else effects
    c = scene.contact
    wc = scene.drum.wall_contact
    floor = c.normal_force_floor
    damping = eff.has("normal_damping")
    friction = eff.has("tangential_force")
    wall_friction = eff.has("wall_tangential_force")
    law = c.law
    if law == "paper":
        grain = laws.PaperParams(Y=c.youngs, gamma_n=c.gamma_n if damping else 0.0,
                                 gamma_s=c.gamma_s if friction else 0.0,
                                 mu=c.mu if friction else 0.0, floor=floor)
        wall = None if wc is None else laws.PaperParams(
            Y=wc.youngs, gamma_n=wc.gamma_n if damping else 0.0,
            gamma_s=wc.gamma_s if wall_friction else 0.0, mu=wc.mu if wall_friction else 0.0,
            floor=floor)
        return grain, wall, "exact"
    if law == "linear":
        grain = laws.LinearParams(Y=c.youngs, gamma_n=c.gamma_n if damping else 0.0, floor=floor)
        wall = None if wc is None else laws.LinearParams(
            Y=wc.youngs, gamma_n=wc.gamma_n if damping else 0.0, floor=floor)
        return grain, wall, "exact"
    if law == "lammps":
        coeffs = cl.coefficients(scene, packing, eff)
        fl = "zero" if coeffs["limit_damping"] else "none"

        def lp(p: Any, fric: bool) -> Any:
            return laws.LammpsParams(K=p.K, eta=p.eta if damping else 0.0,
                                     x_t=p.x_t if fric else 0.0, mu=p.mu if fric else 0.0,
                                     floor=fl)

        grain_t = {(p.i, p.j): lp(p, friction) for p in coeffs["pairs"]}
        wall_t: Any = None
        if coeffs["walls"]:
            by_type = {w.grain_type: w for w in coeffs["walls"]}
            types = sorted({int(t) for t in packing.type[packing.grain_mask]})
            wall_t = {t: lp(by_type.get(t, by_type.get(None)), wall_friction) for t in types}
        return grain_t, wall_t, "lammps"
    if law == "liggghts":
        props = cg.pair_coefficients(scene, packing)
        nt = props["kn"].shape[0]

        def gp(i: int, j: int, fric: bool) -> Any:
            return laws.LiggghtsParams(
                kn=float(props["kn"][i, j]),
                gamman=float(props["gamman"][i, j]) if damping else 0.0,
                gammat=float(props["gammat"][i, j]) if fric else 0.0,
                mu=float(props["coefficientFriction"][i, j]) if fric else 0.0, floor=floor)

        grain_t = {(i + 1, j + 1): gp(i, j, friction) for i in range(nt) for j in range(i, nt)}
        wall_t = None
        conv = "exact"
        if scene.drum.wall == "smooth":
            wt = atom_types(scene).wall_type
            types = sorted({int(t) for t in packing.type[packing.grain_mask]})
            col = (wt or nt) - 1
            wall_t = {t: gp(t - 1, col, wall_friction) for t in types}
            conv = ("liggghts_primitive" if scene.engines.liggghts.wall_style == "primitive"
                    else "exact")
        return grain_t, wall_t, conv
    raise DrumgenError(f"contact.law: {law!r} has no reference translation")


def is_rigid(scene: Scene) -> bool:
    """Rigid clumps (``grains.clump_body = "rigid"``): no springs, no contacts inside a grain,
    every grain a rigid body (:mod:`reference_impl.rigid`)."""
    return scene.grains.model == "clumps" and scene.grains.clump_body == "rigid"


#: The deck engines' order of the force terms of one evaluation (the tiers sum in it).
DECK_ORDER = ("pair", "bonds", "wall", "gravity")


def reference_particles(scene: Scene, packing: Packing, *, rotation: bool
                        ) -> tuple[Particles, list[RigidRotation]]:
    """The reference's particles of ``packing`` and what moves them by prescription: the wall's
    spheres (infinitely heavy) turned as the decks turn them, at the rate a drive given the
    period 2π/|Ω| turns at (:func:`drumgen.model.resolve.omega_from_period`), and fixed grains
    held in place (a rigid rotation at rate 0). ``rotation``: the grains carry ω (rad/s)."""
    wall_mask = ~packing.grain_mask
    motion = np.where(wall_mask, PRESCRIBED, FREE).astype(np.int64)
    fixed_grains = packing.fixed & packing.grain_mask
    if fixed_grains.any():
        motion[fixed_grains] = PRESCRIBED
    x = np.column_stack([packing.x, packing.y])
    parts = Particles(
        x=x, radius=packing.radius, mass=np.where(wall_mask, np.inf, packing.mass),
        v=np.column_stack([packing.vx, packing.vy]),
        omega=packing.omegaz if rotation else None,
        type=packing.type, mol=packing.mol, motion=motion,
        inertia_factor=derived.inertia_factor(scene),
    )
    prescribed = []
    if wall_mask.any():
        idx = np.flatnonzero(wall_mask)
        prescribed.append(RigidRotation(idx, x[idx], omega=omega_from_period(scene.drum.omega)))
    if fixed_grains.any():
        idx = np.flatnonzero(fixed_grains)
        prescribed.append(RigidRotation(idx, x[idx], omega=0.0))
    return parts, prescribed


def reference_system(scene: Scene, packing: Packing, *, contact: Any, wall_contact: Any,
                     convention: str, bonds: Any = None, rotation: bool | None = None,
                     order: tuple[str, ...] | None = None, exclude_same_mol: bool = False,
                     track_energy: bool = False, carry_omega: bool | None = None,
                     effects: physics.Effects | None = None) -> System:
    """The :class:`reference_impl.system.System` of ``scene`` on ``packing`` with the contact
    law given: ``contact`` (grain params, or params per type pair), ``wall_contact`` (the
    smooth wall's, per grain type or one) in the wall ``convention`` of
    :class:`reference_impl.walls.SmoothDrum`; ``bonds`` (a
    :class:`reference_impl.bonds.Bonds` or None); ``rotation`` (default: the scene's rotation
    effect); ``carry_omega``: the particles carry the packing's ω (default: ``rotation``; rigid
    bodies carry it for their own turning); ``order``: the order of force terms (default the
    reference's own; the tiers pass :data:`DECK_ORDER`). The one builder of a reference
    system: the engine's own law (:func:`build_system`) and every tier's engine-law variant go
    through it. ``effects``: the scene's active effects if resolved already."""
    eff = physics.active_effects(scene) if effects is None else effects
    rot = eff.has("rotation") if rotation is None else rotation
    parts, prescribed = reference_particles(scene, packing,
                                            rotation=rot if carry_omega is None else carry_omega)
    wall = None
    if eff.has("smooth_wall"):
        wall = SmoothDrum(scene.drum.radius, omega=scene.drum.omega, convention=convention)
    gravity = (0.0, -scene.gravity) if eff.has("gravity") else None
    extra = {} if order is None else {"order": order}
    return System(parts, contact=contact, wall=wall,
                  wall_contact=wall_contact if wall else None, gravity=gravity, bonds=bonds,
                  prescribed=prescribed or None, skin=neighbour_skin(scene), rotation=rot,
                  exclude_same_mol=exclude_same_mol, track_energy=track_energy, **extra)


def build_system(scene: Scene, packing: Packing, *, track_energy: bool = True,
                 rigid_meff: str = "spheres", rigid_rotation: str = "exact",
                 effects: physics.Effects | None = None) -> Any:
    """The :class:`reference_impl.system.System` of a scene started from ``packing``, with the
    scene's own contact law.

    Clumps: deformable grains (``grains.clump_body = "springs"``, the paper's) get the eight
    damped springs per grain and keep the contacts between spheres of one grain; rigid grains
    (``"rigid"``) get a :class:`reference_impl.rigid.RigidClumpSystem` (no springs, contacts
    inside a grain excluded) with m_eff from the spheres (``rigid_meff = "spheres"``, the scene's
    law) or from the bodies (``"bodies"``, what LAMMPS and LIGGGHTS compute), turned exactly
    (``rigid_rotation = "exact"``) or by LAMMPS's Richardson iteration (``"richardson"``).
    ``effects``: the scene's active effects if resolved already."""
    eff = physics.active_effects(scene) if effects is None else effects
    rigid = is_rigid(scene)
    grain, wall_params, convention = scene_contact_law(scene, packing, eff)
    if scene.grains.model == "spheres" and eff.has("rough_wall") and not isinstance(grain, dict):
        grain = _rough_wall_table(scene, grain, wall_params)
    if scene.grains.model == "clumps":
        grain = _clump_contact_table(scene, packing, grain, wall_params, rigid and (
            rigid_meff == "bodies"))
    bonds = None
    if eff.has("bonds") and not rigid:
        bonds = reference_bonds(clump_bonds(scene, packing, eff))
    system = reference_system(scene, packing, contact=grain, wall_contact=wall_params,
                              convention=convention, bonds=bonds, exclude_same_mol=rigid,
                              track_energy=track_energy,
                              carry_omega=eff.has("rotation") or rigid, effects=eff)
    if rigid:
        if scene.run.integrator != "verlet":
            raise DrumgenError(f"run.integrator: {scene.run.integrator!r} with rigid clumps "
                               "(allowed: verlet; the rigid-body step is velocity Verlet)")
        return RigidClumpSystem(system, meff=rigid_meff, rotation=rigid_rotation)
    return system


def _rough_wall_table(scene: Scene, grain: Any, wall_params: Any) -> dict[tuple[int, int], Any]:
    """Per-type-pair params for spheres with a rough wall: grain types with each other by the
    grains' law, with the wall spheres' type by the wall's own (``drum.wall_contact``), as the
    decks have it."""
    nt = atom_types(scene).grain_types
    wt = atom_types(scene).sphere_wall_type
    assert wt is not None
    table = {(i, j): grain for i in range(1, nt + 1) for j in range(i, nt + 1)}
    table.update({(i, wt): wall_params for i in range(1, nt + 1)})
    table[(wt, wt)] = wall_params
    return table


def _clump_contact_table(scene: Scene, packing: Packing, grain: Any, wall_params: Any,
                         body_masses: bool) -> Any:
    """The clumps' contact law per atom-type pair: corner (1) and middle (2) spheres with each
    other by the grains' law, with the rough wall's spheres (type 3) by the wall's
    (``drum.wall_contact``, as the decks have it). ``body_masses``: rigid grains whose m_eff is
    taken from the bodies (what LAMMPS's and LIGGGHTS's granular styles do with rigid bodies),
    with each pair's dashpot scaled by m_eff(spheres)/m_eff(bodies) of the mean clump, as the
    decks correct it (:func:`drumgen.engines.lammps.deck.rigid_coefficients`)."""
    if isinstance(grain, dict):
        table = dict(grain)
    else:
        table = {(1, 1): grain, (1, 2): grain, (2, 2): grain}
        wt = atom_types(scene).sphere_wall_type
        if wt is not None and wall_params is not None and not isinstance(wall_params, dict):
            table.update({(1, wt): wall_params, (2, wt): wall_params, (wt, wt): wall_params})
    if body_masses:
        types = max(max(k) for k in table)
        f = rigid_damping_factors(scene, types)
        def scaled(p: Any, factor: float) -> Any:
            name = next(n for n in ("gamma_n", "eta", "gamman") if hasattr(p, n))
            return replace(p, **{name: getattr(p, name) * factor})

        table = {k: scaled(p, float(f[k[0] - 1, k[1] - 1])) for k, p in table.items()}
    return table


def reference_bonds(bonds: ClumpBonds, *, rest: str = "rest", damped: bool = True) -> Bonds:
    """The reference's springs α (C − r) + γ_b v_rel of ``bonds``: C their rest-shape lengths
    (``rest="rest"``: the scene's springs, as LAMMPS's ``bpm/spring``) or their start lengths
    (``"start"``: LIGGGHTS's ``harmonic`` bonds); γ_b as derived, or 0 (``damped=False``:
    LIGGGHTS has no damped bond style)."""
    lengths = bonds.rest if rest == "rest" else bonds.start
    gamma = bonds.gamma if damped else np.zeros(bonds.gamma.size)
    return Bonds.create(bonds.index_a, bonds.index_b, lengths, bonds.alpha, gamma)


def build_integrator(scene: Scene, dt: float | None = None) -> Any:
    """Velocity Verlet (LAMMPS's order) or Gear with the scene's stored values."""
    step = scene.run.dt if dt is None else dt
    if scene.run.integrator == "verlet":
        return VelocityVerlet(step)
    return Gear(step, q=scene.run.gear_values, q_rot=scene.run.gear_rotation_values)


# --------------------------------------------------------------------------------------
# Frames
# --------------------------------------------------------------------------------------


def frame_arrays(sim: Any, packing: Packing) -> dict[str, np.ndarray]:
    """Per-atom columns of the current state (id order = packing order)."""
    st = sim.state
    n = packing.n
    zero = np.zeros(n)
    w = st.W if st.W is not None else zero
    tq = st.T if st.T is not None else zero
    return {
        "id": packing.id, "type": packing.type, "mol": packing.mol, "radius": packing.radius,
        "mass": packing.mass, "x": st.x[:, 0], "y": st.x[:, 1], "z": zero, "vx": st.v[:, 0],
        "vy": st.v[:, 1], "vz": zero, "omegaz": w, "fx": st.f[:, 0], "fy": st.f[:, 1],
        "fz": zero, "tqz": tq,
    }


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------


def run(scene: Scene, out: Path, *, scene_path: Path | None = None, ranks: int = 1,
        resume: bool = False, allow_unstable_dt: bool = False, progress: bool = True,
        templates: Path | None = None,
        packing: Packing | Callable[[], Packing] | None = None,
        force: bool = False, extra_columns: tuple[str, ...] = (),
        track_energy: bool = True) -> dict[str, Any]:
    """Run ``scene`` with the reference DEM into the run directory ``out``; returns the
    manifest. ``packing``: the start state (default: the generated packing), or a callable
    that settles it, called in the locked run folder
    (:func:`drumgen.engines.rundir.settled_start`: a run killed while settling resumes). The
    folder's
    lifecycle (:mod:`drumgen.lifecycle`): locked and owned by this run, ``force`` empties a
    folder holding another run, ``resume`` continues from the checkpoint after checking it;
    SIGINT, SIGTERM and SIGHUP stop after a complete step and a checkpoint
    (``completed: false``, ``interrupted``).
    ``ranks`` must be 1 (the reference is serial; scale out with LAMMPS on MPI ranks).
    ``track_energy``: keep the energy ledger (``energy.csv``; off in throughput benchmarks)."""
    if ranks != 1:
        raise DrumgenError(f"--ranks: {ranks} (the reference engine is serial; allowed: 1; "
                           "use --engine lammps for MPI runs)")
    del templates
    return rundir.run_in_folder(
        Path(out), scene, scene_path, engine=ENGINE, engine_version=version, resume=resume,
        force=force, checkpoint=lambda o, m: check_checkpoint(o, m, scene), start=packing,
        allow_unstable_dt=allow_unstable_dt,
        body=lambda folder, start: _run(scene, folder, allow_unstable_dt=allow_unstable_dt,
                                        progress=progress, start=start,
                                        extra_columns=extra_columns, track_energy=track_energy))


def check_checkpoint(out: Path, manifest: dict[str, Any], scene: Scene) -> bool:
    """Whether ``out`` has a checkpoint to continue from: False when the run stopped before
    writing one (killed while settling or before its first checkpoint: it starts again);
    a one-line :class:`DrumgenError` when the checkpoint is damaged or is not this run's, or
    the dump lacks frames up to it (:func:`drumgen.lifecycle.folder.check_dumps`)."""
    path = out / CHECKPOINT_FILE
    if not path.is_file():
        if int(manifest.get("steps") or 0) == 0:
            return False
        raise Refused(f"--resume: {out} has no {CHECKPOINT_FILE} to continue from")
    try:
        with np.load(path) as data:
            keys = set(data.files)
            n, dt = int(data["n"]), float(data["dt"])
            step = int(data["state.step"])
            run_id = str(data["run_id"]) if "run_id" in keys else None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise Refused(f"--resume: {path} is damaged ({type(exc).__name__}: "
                      f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'})") from None
    want_n = int(manifest.get("particles") or n)
    problems = []
    if n != want_n:
        problems.append(f"{n} particles, the run's {want_n}")
    if dt != scene.run.dt:
        problems.append(f"dt {dt!r}, the run's {scene.run.dt!r}")
    if not 0 <= step <= scene.run.n_steps:
        problems.append(f"step {step}, outside the run's 0..{scene.run.n_steps}")
    if run_id is not None and manifest.get("run_id") not in (None, run_id):
        problems.append(f"run {run_id[:12]}, the folder's {str(manifest['run_id'])[:12]}")
    if problems:
        raise Refused(f"--resume: {path} does not match the run ({'; '.join(problems)})")
    every = scene.outputs.dump_every
    check_dumps(out, manifest, (step // every) * every)
    return True


def _run(scene: Scene, folder: Any, *, allow_unstable_dt: bool, progress: bool,
         start: Packing | None, extra_columns: tuple[str, ...], track_energy: bool
         ) -> dict[str, Any]:
    out = folder.dir
    resume = folder.resume
    if start is None:
        start = unsettled_start(scene)
    model = resolve(scene, start)  # once: the dt guard, the effects, the system
    _report, warning = model.check_time_step(allow_unstable=allow_unstable_dt)
    if warning:
        _logger.warning("warning: %s", warning)
    columns = dump_columns(scene, extra_columns)
    system = build_system(scene, start, track_energy=track_energy, effects=model.effects)
    integrator = build_integrator(scene)
    ck_path = out / CHECKPOINT_FILE
    dump_path = out / DUMP_FILE
    energy_path = out / ENERGY_FILE
    n_total = scene.run.n_steps
    if resume:
        manifest = dict(folder.manifest)
        manifest.setdefault("run_id", rundir.new_run_id())
        with np.load(ck_path) as data:
            ck = {k: data[k] for k in data.files}
        sim = Simulation.from_checkpoint(system, integrator, ck)
        # a part killed earlier is closed from the folder's file times before this one writes
        rundir.open_part(out, manifest, from_step=int(sim.step), end=folder.last_write)
        truncate_from(dump_path, sim.step + 1)
        _truncate_csv(energy_path, sim.step)
        writer = DumpWriter(dump_path, columns, append=True)
        energy_fh = open(energy_path, "a")  # noqa: SIM115 - closed below
        step_before = int(sim.step)
    else:
        sim = Simulation(system, integrator)
        manifest = rundir.base_manifest(
            scene, ENGINE, version(), particles=start.n, wall_types=list(start.wall_types),
            dumps=[DUMP_FILE], energy=ENERGY_FILE, integrator=type(integrator).__name__,
            effects=model.effects.names(), reference_effects=system.effects)
        rundir.carry_over(manifest, folder.manifest)  # the same run, started again from 0
        rundir.open_part(out, manifest, from_step=0, end=folder.last_write)
        writer = DumpWriter(dump_path, columns)
        energy_fh = open(energy_path, "w")  # noqa: SIM115 - closed below
        energy_fh.write("step,time_s," + ",".join(ENERGY_COLUMNS) + "\n")
        step_before = 0
    dump_every = scene.outputs.dump_every
    ck_every = scene.run.checkpoint_every or 0
    tick = math.gcd(dump_every, 1000 if n_total >= 1000 else max(1, n_total))
    if ck_every:
        tick = math.gcd(tick, ck_every)
    # the runtime watch (drumgen.engines.watch) checks the state at least every WATCH_EVERY steps
    tick = math.gcd(tick, run_watch.WATCH_EVERY)
    # the guard's report sets the integrator term of the watch's energy tolerance
    watch = run_watch.Watch(scene, start, guard=_report)
    if resume and not system.track_energy:
        # without the ledger (checkpointed, exact from step 0) the wall's work is a bound
        # sampled by this run only: the budget starts at the checkpoint's state
        watch.rebase(sim.step, run_watch.sim_arrays(sim, start), time_s=sim.step * sim.dt)
    box = start.box

    def watch_state(s: Any) -> str | None:
        finite = bool(np.all(np.isfinite(s.state.x)))  # the ledger needs a sane state
        ledger = s.energy()["wall_work_J"] if system.track_energy and finite else None
        return watch.check(s.step, run_watch.sim_arrays(s, start), time_s=s.step * s.dt,
                           wall_work_J=ledger)

    def write_frame(s: Any) -> None:
        # no ITEM: TIME (MDAnalysis cannot read it): a frame's time is step * dt_s, as the
        # manifest's frame_time says (drumgen.dumps.frame_time)
        writer.write_frame(s.step, box, frame_arrays(s, start))
        e = s.energy() if system.track_energy else {}
        energy_fh.write(f"{s.step},{s.step * s.dt!r}," + ",".join(
            repr(float(e.get(k, math.nan))) for k in ENERGY_COLUMNS) + "\n")
        energy_fh.flush()

    t0 = [time.perf_counter()]

    def save_checkpoint(s: Any) -> None:
        tmp = ck_path.with_name(".checkpoint.tmp.npz")
        np.savez(tmp, **s.checkpoint(), run_id=np.array(manifest["run_id"]))
        tmp.replace(ck_path)
        # the part so far (a part killed later keeps it): steps to the checkpoint, its time
        rundir.progress_part(out, manifest, step=int(s.step),
                             wall_s=time.perf_counter() - t0[0])

    bar = Progress(n_total, f"reference {scene.name}", enabled=progress, initial=sim.step)

    def callback(s: Any) -> None:
        if (s.step % run_watch.WATCH_EVERY == 0 or s.step == n_total) and (
                watch_state(s) is not None):
            raise run_watch.WatchStop(watch.failure)
        if s.step % dump_every == 0:
            write_frame(s)
        if ck_every and s.step % ck_every == 0:
            save_checkpoint(s)
        bar.update_to(s.step)

    if not resume:
        write_frame(sim)
    failure: str | None = None
    # a signal before the last step stops the run (KeyboardInterrupt below: checkpoint and
    # ``interrupted``); from the end of the stepping on, the run is written whole
    phase = ["run"]

    def on_signal(signum: int, _again: bool) -> None:
        if phase[0] == "run":
            raise Interrupted(signum)

    deferral = folder.stop.deferred(on_signal)
    deferral.__enter__()
    t0[0] = time.perf_counter()
    try:
        if watch_state(sim) is not None:  # the start state itself
            raise run_watch.WatchStop(watch.failure)
        sim.run(n_total - sim.step, every=tick, callback=callback)
    except KeyboardInterrupt as exc:
        phase[0] = "final"
        signum = sim.stopped_by or getattr(exc, "signum", None) or folder.stop.signum
        failure = f"interrupted at step {sim.step}"
        manifest["interrupted"] = {"signal": signal_name(signum), "step": int(sim.step)}
        with folder.stop.deferred(_ignore):  # the checkpoint is written whole
            save_checkpoint(sim)
    except run_watch.WatchStop as stop:
        failure = str(stop)
    except (ArithmeticError, ValueError, IndexError, MemoryError):
        # a state gone wrong can crash the force loop (NaN cell indices) before the next check
        try:
            failure = watch.check(sim.step, run_watch.sim_arrays(sim, start),
                                  time_s=sim.step * sim.dt)
        except Exception:  # the original error is the one to report
            failure = None
        if failure is None:
            raise
    finally:
        phase[0] = "final"
        wall = time.perf_counter() - t0[0]
        bar.close()
        writer.close()
        energy_fh.close()
    try:
        return _finish(out, manifest, sim, system, watch, step_before, wall, failure,
                       n_total, ck_every, ck_path, scene)
    finally:
        deferral.__exit__(None, None, None)


def _ignore(_signum: int, _again: bool) -> None:
    """A stop request while the run writes its final state: it is written whole first."""


def _finish(out: Path, manifest: dict[str, Any], sim: Any, system: Any, watch: Any,
            step_before: int, wall: float, failure: str | None, n_total: int, ck_every: int,
            ck_path: Path, scene: Scene) -> dict[str, Any]:
    manifest["steps"] = int(sim.step)
    rundir.record_run(manifest, from_step=step_before, wall_s=wall)
    manifest["timestep_s"] = scene.run.dt
    wall_work = "energy ledger" if system.track_energy else "sampled wall-work bound"
    manifest["watch"] = watch.describe(
        f"simulation state every {run_watch.WATCH_EVERY} steps ({wall_work})")
    done = failure is None and sim.step >= n_total
    if done and ck_every == 0 and ck_path.exists():
        ck_path.unlink()
    return rundir.finish(out, manifest, completed=done, failure=failure)


def _truncate_csv(path: Path, step: int) -> None:
    """Keep the header and the rows of ``path`` whose first field (a step) is <= ``step``."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    kept = [lines[0]] + [ln for ln in lines[1:] if ln.split(",", 1)[0].isdigit()
                         and int(ln.split(",", 1)[0]) <= step]
    path.write_text("".join(kept))


def settle(scene: Scene, packing: Packing, out_path: Path, *, progress: bool = True) -> Path:
    """Settle ``packing`` under gravity with the drum at rest (the reference as settler; the
    default settler is LAMMPS). Stops at ``settle.duration`` or when the mean kinetic energy per
    grain falls below ``settle.ke_per_grain``; writes the settled state as a packing dump."""
    stage = settling_stage(scene)
    assert stage is not None
    still, dt, n_max = stage.scene, stage.dt, stage.steps
    system = build_system(still, packing, track_energy=False)
    sim = Simulation(system, build_integrator(still, dt))
    every = max(1, min(1000, n_max))
    grains = packing.grain_mask
    n_grains = max(1, int(grains.sum()))
    threshold = stage.ke_per_grain
    bar = Progress(n_max, f"settle {scene.name} (reference)", enabled=progress)
    old = signal.getsignal(signal.SIGINT)
    try:
        while sim.step < n_max:
            sim.run(min(every, n_max - sim.step))
            bar.update_to(sim.step)
            if threshold is not None:
                v = sim.state.v[grains]
                ke = 0.5 * float(np.sum(packing.mass[grains] * np.sum(v * v, axis=1)))
                if ke / n_grains < threshold:
                    break
    finally:
        bar.close()
        signal.signal(signal.SIGINT, old)
    st = sim.state
    w = st.W if st.W is not None else np.zeros(packing.n)
    settled = packing.with_state(st.x[:, 0].copy(), st.x[:, 1].copy(), st.v[:, 0].copy(),
                                 st.v[:, 1].copy(), np.array(w, copy=True))
    settled.write(out_path, step=0)
    return Path(out_path)


def initial_packing(scene: Scene) -> Packing:
    """The generated (unsettled) packing of a scene."""
    return make_packing(scene)
