"""Shared scenes and helpers of the LIGGGHTS tests (no tests here).

Scenes are built from the presets without their ``[settle]`` block, so a test needs neither the
LAMMPS settler nor its cache: the start state is the deterministic generated packing
(:func:`drumgen.model.packing.make_packing`), identical on every machine.
"""

from __future__ import annotations

import copy
import math
import shutil
import tomllib
from typing import Any

import numpy as np
import pytest

from drumgen.model.packing import Packing, make_packing
from drumgen.scene import Scene, scene_from_dict
from drumgen.scene.presets import preset_text

HAVE_LIGGGHTS = shutil.which("liggghts") is not None

#: Mark for tests that run the real binary: skipped, with the reason shown, only when it is absent.
needs_liggghts = [
    pytest.mark.liggghts,
    pytest.mark.skipif(not HAVE_LIGGGHTS,
                       reason="Debian's liggghts is not installed (apt-get install -y liggghts)"),
]


def preset_dict(name: str) -> dict[str, Any]:
    """A preset as a dict without its settle block (a fresh copy)."""
    data = copy.deepcopy(tomllib.loads(preset_text(name)))
    data.pop("settle", None)
    return data


def set_path(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``data[a][b]... = value`` for ``dotted = "a.b..."`` (``None`` deletes the key)."""
    parts = dotted.split(".")
    cur = data
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    if value is None:
        cur.pop(parts[-1], None)
    else:
        cur[parts[-1]] = value


def scene_of(name: str, steps: int = 300, **changes: Any) -> Scene:
    """Preset ``name`` without settling, ``steps`` steps long, with dotted-key ``changes``
    (``drum__wall="rough"`` style keys: ``__`` stands for ``.``)."""
    data = preset_dict(name)
    data["run"].pop("duration", None)
    data["run"]["steps"] = steps
    for key, value in changes.items():
        set_path(data, key.replace("__", "."), value)
    return scene_from_dict(data)


def with_clump_model(scene: Scene, model: str) -> Scene:
    """The scene with ``engines.liggghts.clump_model`` set (until the schema has the field)."""
    lg = scene.engines.liggghts.model_copy(update={"clump_model": model})
    return scene.model_copy(update={"engines": scene.engines.model_copy(update={"liggghts": lg})})


def small_clumps(count: int = 24, steps: int = 300, **changes: Any) -> Scene:
    """The clumps preset shrunk to ``count`` grains (drum radius scaled to keep the filling)."""
    scale = 1.4 * math.sqrt(count / 1000.0)  # the lattice is looser than the paper's filling
    return scene_of("poeschel1995-clumps", steps=steps, grains__count=count,
                    drum__radius=0.129 * scale, **changes)


#: The golden deck cases: name -> scene factory.
GOLDEN_CASES: dict[str, Any] = {
    "spheres_primitive_hertz": lambda: scene_of("small"),
    "spheres_mesh_hertz": lambda: scene_of("small", engines__liggghts__wall_style="mesh"),
    "spheres_primitive_hooke_floor": lambda: scene_of(
        "small", engines__liggghts__normal_model="hooke", contact__normal_force_floor="zero"),
    "spheres_mesh_hooke": lambda: scene_of(
        "small", engines__liggghts__wall_style="mesh", engines__liggghts__normal_model="hooke"),
    "rough_levels_frictionless": lambda: scene_of(
        "small", drum__wall="rough", drum__wall_sphere_radius=0.0005, contact__radius_levels=4,
        contact__mu=0.0, drum__wall_contact__mu=0.0, gravity=0.0),
    "disc_2d_at_rest": lambda: scene_of(
        "small", grains__shape_2d="disc", grains__thickness=0.002, drum__omega=0.0,
        contact__gamma_n=0.0, drum__wall_contact__gamma_n=0.0),
    "clumps_bonds": lambda: small_clumps(),
    "clumps_rigid": lambda: with_clump_model(small_clumps(), "rigid"),
    "explicit_three": lambda: explicit_scene(),
}


def explicit_scene(**changes: Any) -> Scene:
    """Three hand-placed grains in a small drum (a data file small enough to keep as golden)."""
    data: dict[str, Any] = {
        "name": "explicit-three", "seed": 7, "gravity": 9.81,
        "drum": {"radius": 0.01, "omega": 1.5, "wall": "smooth",
                 "wall_contact": {"youngs": 3e5, "gamma_n": 1.5e4, "gamma_s": 3e4, "mu": 0.5}},
        "grains": {"model": "spheres", "density": 2500.0, "explicit": [
            {"x": 0.0, "y": -0.008, "radius": 0.001},
            {"x": 0.0021, "y": -0.0078, "vx": 0.01, "radius": 0.0011},
            {"x": -0.0025, "y": -0.007, "omega": 3.0, "radius": 0.0009, "fixed": True}]},
        "contact": {"law": "paper", "youngs": 3e5, "gamma_n": 1.5e4, "gamma_s": 3e4, "mu": 0.5},
        "run": {"dt": 1e-6, "steps": 200},
        "outputs": {"dump_every": 50, "columns": ["fx", "fy", "tqz"]},
    }
    for key, value in changes.items():
        set_path(data, key.replace("__", "."), value)
    return scene_from_dict(data)


def packing_of(scene: Scene) -> Packing:
    return make_packing(scene)


def compressed_packing(scene: Scene, *, pitch_factor: float = 0.985,
                       jitter: float = 2e-6, seed: int = 0) -> Packing:
    """The scene's grains moved onto a triangular patch at the drum's bottom whose pitch is
    ``pitch_factor`` × 2 R̄, so that neighbours overlap (a bed with contacts, and with the wall,
    without settling it)."""
    p = make_packing(scene)
    g = p.grain_mask
    n = int(g.sum())
    r_bar = scene.grains.mean_radius()
    big_r = scene.drum.radius
    pitch = 2.0 * r_bar * pitch_factor
    xs: list[float] = []
    ys: list[float] = []
    row = 0
    while len(xs) < n:
        y = -big_r + 0.95 * r_bar + row * pitch * math.sqrt(3.0) / 2.0
        half = math.sqrt(max(big_r**2 - y**2, 0.0)) - 0.95 * r_bar
        ks = np.arange(-200, 201) * pitch + (0.5 * pitch if row % 2 else 0.0)
        for x in ks[np.abs(ks) <= half]:
            if len(xs) < n:
                xs.append(float(x))
                ys.append(y)
        row += 1
    rng = np.random.default_rng(seed)
    x = p.x.copy()
    y = p.y.copy()
    x[g] = np.array(xs) + rng.normal(0.0, jitter, n)
    y[g] = np.array(ys) + rng.normal(0.0, jitter, n)
    return p.with_state(x, y, p.vx, p.vy, p.omegaz)
