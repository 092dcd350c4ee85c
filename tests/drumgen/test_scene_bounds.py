"""The plausibility bounds: every preset and committed scene passes them unchanged, each bound
is documented, the lattice count agrees with the packing, and the dt guard never passes a rate
that overflowed or underflowed."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from drumgen.core.errors import DtGuardError, SceneError
from drumgen.model import effects as physics
from drumgen.model import resources
from drumgen.scene import bounds as scene_bounds
from drumgen.scene import load_scene, scene_from_dict
from drumgen.scene.presets import preset_text

ROOT = Path(__file__).resolve().parents[2]
#: committed scenes that are invalid on purpose (hard cases of the validator itself)
INVALID_ON_PURPOSE = {
    "validation/hard_cases/07a_overlap_wall.toml": "outside the drum",
    "validation/hard_cases/07b_overlap_pair.toml": "overlaps explicit grain 0",
}
#: committed records of runs planned beyond the step budget on purpose: the similarity study
#: plans its labelled runs with --allow-long (validation/paper/similarity.py); each record's
#: scene must still load and be the scene its manifest says was run to the end
ALLOWED_LONG = "validation/paper/similarity/runs/"


def _committed_scenes() -> list[str]:
    out = []
    for path in sorted((ROOT / "validation").rglob("*.toml")):
        if "drum" in tomllib.loads(path.read_text()):  # a scene (not a study's settings)
            out.append(str(path.relative_to(ROOT)))
    return out


SCENES = _committed_scenes()


def test_there_are_committed_scenes() -> None:
    assert len(SCENES) >= 60


@pytest.mark.parametrize("rel", SCENES)
def test_committed_scene_passes_the_bounds(rel: str) -> None:
    if rel in INVALID_ON_PURPOSE:
        with pytest.raises(SceneError, match=INVALID_ON_PURPOSE[rel]):
            load_scene(ROOT / rel)
        return
    scene = load_scene(ROOT / rel)
    est = resources.estimate(scene)
    if rel.startswith(ALLOWED_LONG) and est.steps > resources.STEP_BUDGET:
        run = json.loads((ROOT / rel).with_name("manifest.json").read_text())
        assert run["completed"] is True
        assert run["scene_sha256"] == scene.sha256()
        assert run["steps"] == est.steps
        return
    assert est.steps <= resources.STEP_BUDGET


@pytest.mark.parametrize("preset", ["small", "poeschel1995-spheres", "poeschel1995-clumps"])
def test_presets_pass_the_bounds(preset: str) -> None:
    scene_from_dict(tomllib.loads(preset_text(preset)))


def test_every_bound_is_documented() -> None:
    text = (ROOT / "docs" / "scene.md").read_text()
    section = text.split("## Plausibility bounds", 1)[1].split("\n## ", 1)[0]
    for b in scene_bounds.BOUNDS:
        leaf = b.path.split(".")[-1].removesuffix("[]")
        assert f"`{leaf}" in section or f".{leaf}`" in section or leaf in section, b.path


def test_lattice_capacity_counts_the_packing_sites() -> None:
    """The validator's row-by-row count is the packing's own (same arithmetic)."""
    from drumgen.model import packing

    rng = np.random.default_rng(3)
    base = tomllib.loads(preset_text("small"))
    for _ in range(40):
        drum = float(rng.uniform(0.005, 0.05))
        reach = float(rng.uniform(0.0005, 0.002))
        data = {**base, "drum": {**base["drum"], "radius": drum},
                "grains": {**base["grains"], "count": 1}}
        scene = scene_from_dict({**data, "gravity": 0.0}) if drum > 3 * reach else None
        if scene is None:
            continue
        sites = scene_bounds.lattice_capacity(drum, reach, 10**9)
        try:
            xs, _ = packing._lattice_sites(scene, sites, reach, rng, "<t>")
        except SceneError:
            pytest.fail(f"packing has fewer than {sites} sites")
        assert xs.size == sites
        with pytest.raises(SceneError, match="do not fit"):
            packing._lattice_sites(scene, sites + 1, reach, rng, "<t>")


def test_explicit_overlaps_are_found_as_by_brute_force() -> None:
    base = tomllib.loads(preset_text("small"))
    del base["grains"]["count"]
    rng = np.random.default_rng(5)
    for _ in range(20):
        pts = [{"x": float(rng.uniform(-0.015, 0.015)), "y": float(rng.uniform(-0.015, 0.015)),
                "radius": 0.001} for _ in range(12)]
        brute = next(((i, j) for j in range(len(pts)) for i in range(j)
                      if math.hypot(pts[i]["x"] - pts[j]["x"], pts[i]["y"] - pts[j]["y"])
                      < 0.002), None)
        data = {**base, "grains": {**base["grains"], "explicit": pts}}
        if brute is None:
            scene_from_dict(data)
        else:
            with pytest.raises(SceneError) as info:
                scene_from_dict(data)
            assert "overlaps explicit grain" in str(info.value)


@pytest.mark.parametrize(("field", "value"), [("youngs", 1e308), ("gamma_n", 1e308),
                                              ("gamma_s", 1e308)])
def test_dt_guard_refuses_an_infinite_or_zero_rate(field: str, value: float) -> None:
    """A scene made past the validator (model_copy does not validate): the guard refuses the
    overflowed rate instead of passing dt_crit = inf (before, youngs = 1e308 'completed')."""
    scene = scene_from_dict(tomllib.loads(preset_text("small")))
    bad = scene.model_copy(update={"contact": scene.contact.model_copy(update={field: value})})
    with pytest.raises(DtGuardError, match="not a finite positive number"):
        physics.check_time_step(bad)
