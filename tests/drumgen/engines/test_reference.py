"""The reference engine: scene translation, run directory, dumps, resume, effects on demand."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.cli import main
from drumgen.engines import reference, rundir
from drumgen.model.packing import make_packing
from drumgen.scene import scene_from_dict


@pytest.fixture
def short_dict(small_dict):  # type: ignore[no-untyped-def]
    small_dict["run"].pop("duration")
    small_dict["run"]["steps"] = 600
    small_dict["outputs"]["dump_every"] = 100
    small_dict.pop("settle")
    return small_dict


def test_run_fills_the_run_directory(short_dict, write_scene, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    path = write_scene(short_dict)
    out = tmp_path / "run dir with spaces"
    assert main(["run", str(path), "--engine", "reference", "--out", str(out), "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    for key in rundir.REQUIRED_KEYS:
        assert key in manifest, key
    assert manifest["completed"] is True
    assert manifest["failure"] is None
    assert manifest["steps"] == 600
    assert manifest["particles"] == 200
    assert (out / "scene.toml").read_text() == path.read_text()
    traj = dumps.read(out / manifest["dumps"][0])
    assert list(traj.steps) == list(range(0, 601, 100))
    frame = traj[-1]
    # always-present columns plus what the small preset's observables need
    for col in ("id", "type", "radius", "mass", "x", "y", "z", "vx", "vy"):
        assert col in frame.columns
    # the drum's centre is the origin, the box its square
    np.testing.assert_array_equal(frame.box[:2], [[-0.0231, 0.0231], [-0.0231, 0.0231]])
    assert np.all(np.hypot(frame["x"], frame["y"]) + frame["radius"] < 0.0231 * 1.01)


def test_start_state_is_the_packing(short_dict) -> None:  # type: ignore[no-untyped-def]
    scene = scene_from_dict(short_dict)
    pk = make_packing(scene)
    system = reference.build_system(scene, pk)
    np.testing.assert_array_equal(system.particles.x[:, 0], pk.x)
    np.testing.assert_array_equal(system.mass, pk.mass)


@pytest.mark.parametrize(("mu", "gravity", "wall"), [(0.0, 0.0, "none"), (0.5, 9.81, "smooth")])
def test_only_the_active_effects_are_built(short_dict, mu, gravity, wall) -> None:  # type: ignore[no-untyped-def]
    short_dict["contact"]["mu"] = mu
    short_dict["gravity"] = gravity
    short_dict["drum"]["wall"] = wall
    if wall == "none":
        del short_dict["drum"]["wall_contact"]
    else:
        short_dict["drum"]["wall_contact"]["mu"] = mu
    scene = scene_from_dict(short_dict)
    system = reference.build_system(scene, make_packing(scene))
    names = " ".join(system.effects)
    assert ("gravity" in names) == (gravity > 0)
    assert ("wall" in names) == (wall != "none")
    assert ("tangential" in names) == (mu > 0)
    assert system.rotation == (mu > 0)
    from reference_impl.simulation import Simulation

    sim = Simulation(system, reference.build_integrator(scene))
    assert (sim.state.W is None) == (mu == 0)  # a frictionless scene never allocates omega


def _interrupt_at(monkeypatch, at: int):  # type: ignore[no-untyped-def]
    """Make the progress bar raise KeyboardInterrupt (a Ctrl-C) once the run reaches step
    ``at``; returns the function that undoes it (call it before the resume)."""
    from drumgen.core import progress

    real = progress.Progress.update_to

    def interrupt(self, step):  # type: ignore[no-untyped-def]
        real(self, step)
        if step == at:
            raise KeyboardInterrupt

    monkeypatch.setattr(progress.Progress, "update_to", interrupt)
    return lambda: monkeypatch.setattr(progress.Progress, "update_to", real)


def test_resume_is_bitwise_equal(short_dict, write_scene, tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    short_dict["run"]["checkpoint_every"] = 200
    path = write_scene(short_dict)
    scene = scene_from_dict(short_dict)
    whole = tmp_path / "whole"
    reference.run(scene, whole, scene_path=path, progress=False)

    restore = _interrupt_at(monkeypatch, 300)
    part = tmp_path / "part"
    m = reference.run(scene, part, scene_path=path, progress=False)
    assert m["completed"] is False
    assert "interrupted at step 300" in m["failure"]
    assert dumps.read(part / "dump.drum").steps[-1] == 300  # complete frames kept
    restore()
    assert main(["run", "--resume", str(part), "--engine", "reference", "--quiet"]) == 0
    assert (part / "dump.drum").read_bytes() == (whole / "dump.drum").read_bytes()
    assert (part / "energy.csv").read_text() == (whole / "energy.csv").read_text()
    # each run of the folder is recorded: the interrupted one to step 300, the resume from
    # there (an interrupt writes its checkpoint); the summed wall time is their sum (the same
    # additions, so exact)
    runs = json.loads((part / "manifest.json").read_text())["runs"]
    assert [(r["from_step"], r["to_step"]) for r in runs] == [(0, 300), (300, 600)]
    assert json.loads((part / "manifest.json").read_text())["wall_s"] == (
        0.0 + runs[0]["wall_s"] + runs[1]["wall_s"])
    # with the energy ledger (checkpointed) the resumed watch keeps the budget from step 0
    assert json.loads((part / "manifest.json").read_text())["watch"][
        "energy_budget_from_step"] == 0


def test_resume_without_ledger_rebases_the_watch(short_dict, tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Without the energy ledger the watch's wall work is a bound sampled by the run itself,
    which a resumed run has only from its checkpoint on: its budget starts there."""
    short_dict["run"]["checkpoint_every"] = 200
    scene = scene_from_dict(short_dict)
    restore = _interrupt_at(monkeypatch, 300)
    part = tmp_path / "part"
    m = reference.run(scene, part, progress=False, track_energy=False)
    assert m["completed"] is False
    restore()
    m = reference.run(scene, part, progress=False, track_energy=False, resume=True)
    assert m["completed"], m.get("failure")
    assert m["watch"]["energy_budget_from_step"] == 300
    assert m["watch"]["energy_checked"] is True


def test_energy_recorded_per_output_interval(short_dict, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    import pandas as pd

    scene = scene_from_dict(short_dict)
    reference.run(scene, tmp_path / "r", progress=False)
    table = pd.read_csv(tmp_path / "r" / "energy.csv")
    assert list(table["step"]) == list(range(0, 601, 100))
    for col in reference.ENERGY_COLUMNS:
        assert col in table.columns
    # gravity does work as the lattice falls: the gravitational energy decreases
    assert table["gravity_J"].iloc[-1] < table["gravity_J"].iloc[0]


def test_ranks_refused(short_dict, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from drumgen.core.errors import DrumgenError

    with pytest.raises(DrumgenError, match="serial"):
        reference.run(scene_from_dict(short_dict), tmp_path / "r", ranks=2, progress=False)


def test_dt_guard_applies(short_dict, write_scene, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    short_dict["run"]["dt"] = 2e-5
    path = write_scene(short_dict)
    code = main(["run", str(path), "--engine", "reference", "--out", str(tmp_path / "r"),
                 "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1
    assert "run.dt" in err[0]
    assert "largest allowed dt" in err[0]
