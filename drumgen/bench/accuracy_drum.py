"""The drum-window case of the work-precision study: a small drum through the drumgen scene path.

Scene: the ``small`` preset with ``grains`` spheres (default 40) in a drum scaled to keep its
filling (R_drum = 23.1 mm × √(grains/200)) and its Froude number 0.01 (Ω = −√(Fr g / R_drum),
clockwise as the paper's), the paper's law and parameters (Y = 3.16e5 N/m^{3/2}, γ_N = 1.5e4 1/s,
γ_S = 3e4 1/s, μ = 0.5, the wall's the same). Start: the shared settled state
(:func:`drumgen.engines.settle.start_state`), the drum turning from t = 0. Window: ``window``
seconds
(default 1 ms), shorter than tier 3's 1000 steps of 2e-6 s over which the reference and LAMMPS
agree to 1e-12 R̄ (so inside the divergence horizon: the error is the integrator's, not chaos).

Every run is built with :func:`drumgen.engines.reference.build_system` and ``build_integrator``
(Gear with the scene's 4 rotation values, c0 = 3/16). Errors:

- ``drum_window``: RMS over grains of |x_i(T) − x_i,ref(T)| (m) against ONE shared run, Gear-6 at
  a step ``ref_factor`` times below the smallest step of the study; a second run at twice that
  step estimates the reference's own error (reported; points within 10× of it are not fitted).
- ``energy_balance``: the reference's ledger (:meth:`Simulation.energy`): residual
  = ΔE_kin + ΔE_elastic − W_gravity − W_wall + D, relative to the sum of the magnitudes of these
  terms over the window (exact value 0).

LAMMPS runs the same scene through its generated deck, which expresses the paper's law only
approximately (torque arm R − ξ/2, one K for two mean grains, the region's finite-difference wall
velocity that is zero at setup: ``fidelity.json``); its drum-window error therefore contains the
law's difference and is reported as ``law differs`` (not fitted). It has no energy ledger.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drumgen import dumps
from drumgen.bench.accuracy_cases import integrator_of
from drumgen.engines import lammps
from drumgen.engines.reference import build_integrator, build_system
from drumgen.engines.settle import start_state
from drumgen.model.effects import critical_time_step
from drumgen.scene import Scene, derived, scene_from_dict
from drumgen.scene.presets import preset_text
from reference_impl.simulation import Simulation

#: Froude number of the drum (the ``small`` preset's regime).
FROUDE = 0.01


@dataclass(frozen=True)
class DrumCase:
    """Size of the drum window: ``grains`` spheres over ``window`` s, ``points`` steps per
    method, reference step = smallest study step / ``ref_factor``."""

    grains: int = 40
    window: float = 1e-3
    points: int = 7
    ref_factor: int = 8


def drum_scene(grains: int) -> Scene:
    """The drum-window scene (see the module docstring)."""
    data = copy.deepcopy(tomllib.loads(preset_text("small")))
    data["name"] = f"accuracy-drum-{grains}"
    radius = data["drum"]["radius"] * math.sqrt(grains / data["grains"]["count"])
    data["grains"]["count"] = grains
    data["drum"]["radius"] = radius
    data["drum"]["omega"] = -math.sqrt(FROUDE * data["gravity"] / radius)
    data["run"].pop("duration", None)
    data["run"]["steps"] = 1
    data["outputs"] = {"dump_every": 1, "observables": []}
    return scene_from_dict(data, label="<accuracy drum>")


def with_method(scene: Scene, method: str) -> Scene:
    """``scene`` with the integrator of ``method`` (verlet, gear4, gear5, gear6)."""
    m = integrator_of(method)
    run = {"integrator": "verlet"} if m == "verlet" else {"integrator": "gear",
                                                          "gear_values": int(m[-1])}
    return scene.model_copy(update={"run": scene.run.model_copy(update=run)})


@dataclass(frozen=True)
class DrumSetup:
    """The prepared case: scene, settled packing, dt_crit (s) and binding effect per method,
    the contact time t_contact (s; Hertz at the scene's typical impact speed) and R̄ (m)."""

    case: DrumCase
    scene: Scene
    packing: Any
    dt_crit: dict[str, float]
    binding: dict[str, str]
    t_contact: float
    mean_radius: float


def prepare(case: DrumCase, methods: tuple[str, ...]) -> DrumSetup:
    """Scene, settled state (computed once by the default settler, then cached) and the
    critical steps of every method from the packing's assembled matrices."""
    scene = drum_scene(case.grains)
    packing = start_state(scene)
    dt_crit, binding = {}, {}
    for m in methods:
        rep = critical_time_step(scene, packing, integrator=integrator_of(m))
        dt_crit[m] = rep.dt_crit
        binding[m] = rep.binding.effect
    reg = derived.regime(scene)
    return DrumSetup(case, scene, packing, dt_crit, binding, reg.contact_time_s,
                     scene.grains.mean_radius())


@dataclass(frozen=True)
class DrumTask:
    """One run of ``method`` over the window in ``n_steps`` steps."""

    scene: Scene
    packing: Any
    method: str
    n_steps: int
    window: float
    track_energy: bool = True

    @property
    def dt(self) -> float:
        return self.window / self.n_steps

    @property
    def particles(self) -> int:
        return int(self.packing.grain_mask.sum())


def _energies(sim: Any) -> dict[str, float]:
    return {k: float(v) for k, v in sim.energy().items()}


def run_reference(task: DrumTask) -> dict[str, Any]:
    """Run ``task`` with the reference DEM; final positions (N, 2) in packing order, the
    energies at the start and the end (with ``track_energy``), ``wall_s`` of the time loop."""
    scene = with_method(task.scene, task.method)
    system = build_system(scene, task.packing, track_energy=task.track_energy)
    sim = Simulation(system, build_integrator(scene, task.dt))
    e0 = _energies(sim) if task.track_energy else {}
    t0 = time.perf_counter()
    sim.run(task.n_steps)
    wall = time.perf_counter() - t0
    e1 = _energies(sim) if task.track_energy else {}
    return {"x": sim.state.x.copy(), "e0": e0, "e1": e1, "wall_s": wall, "steps": task.n_steps}


def run_lammps(task: DrumTask, work: Path) -> dict[str, Any]:
    """Run ``task`` through the LAMMPS deck (velocity Verlet) in ``work``; final positions in
    packing order; ``wall_s`` = LAMMPS's loop time."""
    n = task.n_steps
    scene = with_method(task.scene, "verlet")
    scene = scene.model_copy(update={
        "run": scene.run.model_copy(update={"dt": task.dt, "steps": n, "duration": None,
                                            "checkpoint_every": n + 1}),
        "outputs": scene.outputs.model_copy(update={"dump_every": n, "thermo_every": n}),
    })
    with contextlib.redirect_stderr(io.StringIO()):  # dt-guard warnings near dt_crit: expected
        manifest = lammps.run(scene, work, packing=task.packing, progress=False,
                              allow_unstable_dt=True)
    if not manifest.get("completed"):
        raise RuntimeError(f"LAMMPS run incomplete: {manifest.get('failure')}")
    traj = dumps.read(work / "dump.drum")
    last = traj[len(traj) - 1]
    traj.close()
    if last.step != n:
        raise RuntimeError(f"LAMMPS's last frame is step {last.step}, expected {n}")
    pos = {int(i): (x, y) for i, x, y in zip(last["id"], last["x"], last["y"], strict=True)}
    x = np.array([pos[int(i)] for i in task.packing.id])
    return {"x": x, "e0": {}, "e1": {}, "wall_s": float(manifest["loop_s"]), "steps": n}


def window_error(x: np.ndarray, x_ref: np.ndarray, grains: np.ndarray) -> float:
    """RMS over grains of |x_i − x_i,ref| (m)."""
    d = x[grains] - x_ref[grains]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def energy_terms(e0: dict[str, float], e1: dict[str, float]) -> dict[str, float]:
    """The ledger's terms over the window (J) and the relative residual."""
    d_kin = (e1["kinetic_J"] + e1["rotational_J"]) - (e0["kinetic_J"] + e0["rotational_J"])
    d_el = e1["elastic_J"] - e0["elastic_J"]
    w_grav = -(e1["gravity_J"] - e0["gravity_J"])
    w_wall = e1["wall_work_J"] - e0["wall_work_J"]
    diss = sum(e1[k] - e0[k] for k in ("dissipated_normal_J", "dissipated_tangential_J",
                                       "dissipated_sliding_J", "dissipated_bond_J"))
    residual = d_kin + d_el - w_grav - w_wall + diss
    scale = abs(d_kin) + abs(d_el) + abs(w_grav) + abs(w_wall) + abs(diss)
    return {"residual_J": residual, "scale_J": scale,
            "relative": abs(residual) / scale if scale > 0 else math.nan}
