"""Write the scenes of the paper reproduction from the presets (``drumgen/presets``).

``full``: the presets as they are (spheres: 2400 grains, drum diameter 160 R; clumps: 1000
grains, diameter ~86 L). ``pilot``: the same scenes with the grain count divided by
``PILOT_FACTOR`` and the drum radius by its square root (the filling fraction of the drum is
kept), nothing else changed. Omega and the run length are set by the sweep (``--vary
froude+revolutions=...``), so the presets' own Omega and duration do not matter here.

    python validation/paper/make_scenes.py OUT_DIR   # OUT_DIR/{spheres,clumps}{,-pilot}.toml
"""

from __future__ import annotations

import math
import sys
import tomllib
from pathlib import Path

from drumgen.scene import dump_toml, load_scene
from drumgen.scene.presets import preset_text

MODELS = {"spheres": "poeschel1995-spheres", "clumps": "poeschel1995-clumps"}
#: The pilot has 1/6 of the grains (spheres: 400 instead of 2400; clumps: 167 instead of 1000).
PILOT_FACTOR = 6


def scene_dicts() -> dict[str, dict]:
    out = {}
    for model, preset in MODELS.items():
        full = tomllib.loads(preset_text(preset))
        out[model] = full
        pilot = tomllib.loads(preset_text(preset))
        pilot["name"] = f"{preset}-pilot"
        pilot["grains"]["count"] = round(full["grains"]["count"] / PILOT_FACTOR)
        scale = math.sqrt(pilot["grains"]["count"] / full["grains"]["count"])
        pilot["drum"]["radius"] = round(full["drum"]["radius"] * scale, 6)
        out[f"{model}-pilot"] = pilot
    return out


def main(argv: list[str]) -> int:
    out = Path(argv[1] if len(argv) > 1 else ".")
    out.mkdir(parents=True, exist_ok=True)
    for name, data in scene_dicts().items():
        path = out / f"{name}.toml"
        note = ("preset " + MODELS[name.split("-")[0]] + (
            f", pilot: grains.count / {PILOT_FACTOR}, drum.radius / sqrt({PILOT_FACTOR}) "
            "(same filling), nothing else changed" if name.endswith("pilot") else ", unchanged"))
        path.write_text(dump_toml(data, {"": f"validation/paper scene {name}: {note}"}))
        scene = load_scene(path)
        print(f"{path}: {scene.grains.n_grains()} grains, drum radius {scene.drum.radius} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
