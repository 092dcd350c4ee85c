"""The harness's runs: a run into a folder that holds an earlier run of its own."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers.lifecycle import tiny_scene

from drumgen.core.errors import DrumgenError
from drumgen.crossval.runs import run
from drumgen.model.packing import make_packing
from drumgen.scene import scene_from_dict


def test_force_runs_again_into_a_used_folder(tmp_path: Path) -> None:
    """Without force the lifecycle refuses a folder holding another run; with it (the demo's
    runs into its own folder) the run starts again there and completes."""
    scene = scene_from_dict(tiny_scene(200, dump_every=100, checkpoint_every=100))
    packing = make_packing(scene)
    out = tmp_path / "run"
    first = run("reference", scene, out, packing)
    assert first["completed"] is True
    with pytest.raises(DrumgenError, match="holds another run"):
        run("reference", scene, out, packing)
    again = run("reference", scene, out, packing, force=True)
    assert again["completed"] is True
    assert again["run_id"] != first["run_id"]
