"""The ``poeschel1995-clumps`` preset's deck runs for 300 steps without errors or warnings in
LAMMPS (deformable and rigid grains) and in LIGGGHTS (its bonded variant, its rigid variant of
the deformable grains, and rigid grains), from the generated packing (no settling)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clump_support as cs

from drumgen import dumps
from drumgen.model.packing import make_packing


def _frames(path: Path) -> list[dumps.Frame]:
    with dumps.read(path) as traj:
        return [traj[k] for k in range(len(traj))]


def _moved(pk, frame) -> bool:  # type: ignore[no-untyped-def]
    """The grains fell (gravity acted): some grain sphere moved down."""
    g = pk.grain_mask
    return bool(np.min(np.asarray(frame["y"])[g] - pk.y[g]) < 0.0)


@pytest.mark.lammps
@pytest.mark.parametrize("body", ["springs", "rigid"])
def test_lammps_preset_runs(body: str, tmp_path: Path) -> None:
    from drumgen.engines import lammps

    scene = cs.preset(steps=300, grains__clump_body=body, outputs__dump_every=100)
    pk = make_packing(scene)
    m = lammps.run(scene, tmp_path / "run", packing=pk, progress=False)
    assert m["completed"], m["failure"]
    assert m["warnings"] == []
    log = (tmp_path / "run" / "log.lammps").read_text()
    assert "WARNING" not in log
    deck = (tmp_path / "run" / "in.drum").read_text()
    assert ("rigid/small molecule" in deck) == (body == "rigid")
    assert ("bpm/spring" in deck) == (body == "springs")
    assert ("rigid bodies with 5000 atoms" in log) == (body == "rigid")
    frames = _frames(tmp_path / "run" / m["dumps"][0])
    assert [f.step for f in frames] == [0, 100, 200, 300]
    assert _moved(pk, frames[-1])


@pytest.mark.liggghts
@pytest.mark.parametrize("case", ["bonds", "rigid-model", "rigid-body"])
def test_liggghts_preset_runs(case: str, tmp_path: Path) -> None:
    """``clump_model`` chooses the variant for deformable grains; ``clump_body = "rigid"``
    always runs LIGGGHTS's rigid variant."""
    if shutil.which("liggghts") is None:
        pytest.skip("Debian's liggghts is not installed")
    from drumgen.engines import liggghts
    from drumgen.model import clumps as liggghts_clumps

    changes = {"outputs__dump_every": 100}
    if case == "rigid-model":
        changes["engines__liggghts__clump_model"] = "rigid"
    if case == "rigid-body":
        changes["grains__clump_body"] = "rigid"
    scene = cs.preset(steps=300, **changes)
    assert liggghts_clumps.clump_model(scene) == ("bonds" if case == "bonds" else "rigid")
    pk = make_packing(scene)
    m = liggghts.run(scene, tmp_path / "run", progress=False, packing=pk)
    assert m["completed"], m["failure"]
    assert m["warnings"] == []
    deck = (tmp_path / "run" / "in.drum").read_text()
    assert ("rigid molecule" in deck) == (case != "bonds")
    frames = _frames(tmp_path / "run" / m["dumps"][0])
    assert frames[-1].step == 300
    assert _moved(pk, frames[-1])
