"""Shared scenes and helpers of the LAMMPS tests (no tests here).

Scenes come from the presets without their ``[settle]`` block unless a test settles on purpose,
so the start state is the deterministic generated packing
(:func:`drumgen.model.packing.make_packing`)
and no test writes to the user's settle cache.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

from drumgen.model.packing import Packing, make_packing
from drumgen.scene import Scene, scene_from_dict
from drumgen.scene.presets import preset_text

GOLDEN = Path(__file__).resolve().parents[2] / "data" / "golden" / "lammps"


def preset_dict(name: str, *, settle: bool = False) -> dict[str, Any]:
    """A preset as a dict (a fresh copy), without its settle block unless ``settle``."""
    data = copy.deepcopy(tomllib.loads(preset_text(name)))
    if not settle:
        data.pop("settle", None)
    return data


def set_path(data: dict[str, Any], dotted: str, value: Any) -> None:
    """``data[a][b]... = value`` for ``dotted = "a.b..."``; ``None`` deletes the key."""
    parts = dotted.split(".")
    cur = data
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    if value is None:
        cur.pop(parts[-1], None)
    else:
        cur[parts[-1]] = value


def scene_of(name: str, steps: int | None = 300, *, settle: bool = False, **changes: Any) -> Scene:
    """Preset ``name`` (``steps`` steps long unless None), with changes given as keyword
    arguments whose ``__`` stands for ``.`` (``drum__wall="rough"``)."""
    data = preset_dict(name, settle=settle)
    if steps is not None:
        data["run"].pop("duration", None)
        data["run"]["steps"] = steps
    for key, value in changes.items():
        set_path(data, key.replace("__", "."), value)
    return scene_from_dict(data)


ROUGH = {"drum__wall": "rough", "drum__wall_sphere_radius": 0.0008}
NO_FRICTION = {"contact__mu": 0.0, "drum__wall_contact__mu": 0.0}


def _product_cases() -> dict[str, dict[str, Any]]:
    out = {}
    for wall in ("smooth", "rough"):
        for levels in (0, 3):
            for friction in (True, False):
                for floor in ("none", "zero"):
                    kw: dict[str, Any] = dict(ROUGH) if wall == "rough" else {}
                    kw["contact__radius_levels"] = levels
                    if not friction:
                        kw.update(NO_FRICTION)
                    kw["contact__normal_force_floor"] = floor
                    fr = "friction" if friction else "frictionless"
                    name = f"small_{wall}_levels{levels}_{fr}_floor-{floor}"
                    out[name] = kw
    return out


#: Golden cases: name -> (preset, changes). The presets as they are (their own run length and
#: outputs), the product smooth/rough × radius levels 0/3 × friction on/off × floor none/zero on
#: `small`, and a few single effects (no gravity, no wall, rotation off, disc rule, law lammps).
GOLDEN_CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "preset_small": ("small", {}),
    "preset_poeschel1995-spheres": ("poeschel1995-spheres", {}),
    "preset_poeschel1995-clumps": ("poeschel1995-clumps", {}),
    **{k: ("small", v) for k, v in _product_cases().items()},
    "small_no_gravity": ("small", {"gravity": 0.0}),
    "small_no_wall": ("small", {"drum__wall": "none", "drum__wall_contact": None,
                                "gravity": 0.0}),
    "small_rotation_off": ("small", {"effects__rotation": False}),
    "small_disc_rule": ("small", {"grains__shape_2d": "disc", "grains__thickness": 0.002}),
    "small_law_lammps_at_rest": ("small", {"contact__law": "lammps", "drum__omega": 0.0}),
    "clumps_spoke_middle": ("poeschel1995-clumps", {"grains__count": 40, "drum__radius": 0.03,
                                                    "grains__side_sd": 0.0,
                                                    "grains__spoke_damping_mass": "middle"}),
}


def golden_scene(case: str) -> Scene:
    preset, changes = GOLDEN_CASES[case]
    keep_length = case.startswith("preset_")
    return scene_of(preset, None if keep_length else 300, **changes)


def packing_of(scene: Scene) -> Packing:
    return make_packing(scene)
