"""A run folder belongs to one run: reuse, --force, edited scene, other engine, damaged
checkpoint, deleted dump, locks held by another process, the throughput over the run's own
parts, sweep plans that point outside their folder and --vary keys that change nothing. Each
refusal is exit 2 with one line and writes nothing."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from helpers.lifecycle import manifest, tiny_scene, write_scene

from drumgen.cli import main
from drumgen.engines import rundir
from drumgen.lifecycle.lock import hold
from drumgen.sweep import plan as sweep_plan


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], folder: Path,
             needle: str) -> None:
    """``drumgen argv`` exits 2 with one ``error:`` line containing ``needle`` and leaves
    ``folder`` byte for byte as it was."""
    before = _snapshot(folder) if folder.exists() else None
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("error:"), err
    assert needle in err[0], err
    assert (_snapshot(folder) if folder.exists() else None) == before


@pytest.fixture
def done(scene_file: Path, tmp_path: Path) -> Path:
    out = tmp_path / "run"
    assert main(["run", str(scene_file), "--engine", "reference", "--out", str(out),
                 "--quiet"]) == 0
    return out


@pytest.fixture
def partial(scene_file: Path, tmp_path: Path) -> Path:
    """A run stopped at step 1750 (manifest not complete, checkpoint at 1500 and frames to
    1750), as a killed run leaves it."""
    out = tmp_path / "part"
    assert main(["run", str(scene_file), "--engine", "reference", "--out", str(out),
                 "--quiet"]) == 0
    m = manifest(out)
    m.update(completed=False, steps=1750)
    m["runs"] = [{"from_step": 0, "to_step": 1750, "wall_s": 1.0, "ended": "x"}]
    rundir.write_manifest(out, m)
    return out


def test_a_second_run_into_a_used_folder_is_refused(done: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    other = write_scene(tmp_path / "other.toml", tiny_scene(seed=4))
    _refused(capsys, ["run", str(other), "--engine", "reference", "--out", str(done),
                      "--quiet"], done, "holds another run")
    _refused(capsys, ["run", str(other), "--engine", "lammps", "--out", str(done),
                      "--quiet"], done, "holds another run")


def test_force_empties_the_folder_first(done: Path, tmp_path: Path) -> None:
    (done / "summary.json").write_text("{}")  # a result of the first run
    other = write_scene(tmp_path / "other.toml", tiny_scene(steps=500, seed=4))
    assert main(["run", str(other), "--engine", "reference", "--out", str(done), "--quiet",
                 "--force"]) == 0
    assert not (done / "summary.json").exists()
    assert manifest(done)["seed"] == 4
    assert manifest(done)["steps"] == 500


def test_force_never_empties_a_folder_that_is_not_a_run(tmp_path: Path, scene_file: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    _refused(capsys, ["run", str(scene_file), "--engine", "reference", "--out", str(mine),
                      "--force", "--quiet"], mine, "not a drumgen run folder")


def test_resume_with_another_engine_is_refused(partial: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    _refused(capsys, ["run", "--resume", str(partial), "--engine", "lammps", "--quiet"],
             partial, "holds a reference run")


def test_an_edited_scene_is_refused(partial: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (partial / "scene.toml").read_text().replace("mu = 0.5", "mu = 0.4")
    (partial / "scene.toml").write_text(text)
    _refused(capsys, ["run", "--resume", str(partial), "--engine", "reference", "--quiet"],
             partial, "was changed since the run began")


@pytest.mark.parametrize("damage", ["truncated", "garbage", "other_run", "other_dt"])
def test_a_damaged_checkpoint_is_refused(partial: Path, damage: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    import numpy as np

    ck = partial / "checkpoint.npz"
    if damage == "truncated":
        ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 2])
    elif damage == "garbage":
        ck.write_bytes(b"not a checkpoint")
    else:
        with np.load(ck) as data:
            arrays = {k: data[k] for k in data.files}
        if damage == "other_run":
            arrays["run_id"] = np.array("0" * 32)
        else:
            arrays["dt"] = np.array(1e-6)
        np.savez(ck, **arrays)
    _refused(capsys, ["run", "--resume", str(partial), "--engine", "reference", "--quiet"],
             partial, "checkpoint.npz")


def test_a_deleted_dump_is_refused(partial: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (partial / "dump.drum").unlink()
    _refused(capsys, ["run", "--resume", str(partial), "--engine", "reference", "--quiet"],
             partial, "dump.drum is missing")


def test_a_dump_cut_before_the_checkpoint_is_refused(partial: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    from drumgen.dumps import truncate_from

    truncate_from(partial / "dump.drum", 1001)  # the checkpoint is at 4000 (the run's end)
    _refused(capsys, ["run", "--resume", str(partial), "--engine", "reference", "--quiet"],
             partial, "frames are missing")


def test_a_folder_in_use_is_refused(scene_file: Path, tmp_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "busy"
    out.mkdir()
    with hold(out, "test"):  # another process's run, as far as the lock tells
        _refused(capsys, ["run", str(scene_file), "--engine", "reference", "--out", str(out),
                          "--quiet"], out, "in use by another drumgen process")
    assert main(["run", str(scene_file), "--engine", "reference", "--out", str(out),
                 "--quiet"]) == 0


def test_a_refused_run_creates_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    scene = write_scene(tmp_path / "s.toml", tiny_scene())
    out = tmp_path / "new"
    _refused(capsys, ["run", str(scene), "--engine", "reference", "--out", str(out),
                      "--ranks", "2", "--quiet"], out, "--ranks")
    assert not out.exists()
    _refused(capsys, ["run", "--resume", str(out), "--engine", "reference", "--quiet"], out,
             "")
    assert not out.exists()


def test_an_old_manifest_resumes(partial: Path) -> None:
    """A folder written before the lifecycle (no run_id, no run_id in the checkpoint)."""
    import numpy as np

    m = manifest(partial)
    del m["run_id"]
    rundir.write_manifest(partial, m)
    ck = partial / "checkpoint.npz"
    with np.load(ck) as data:
        arrays = {k: data[k] for k in data.files if k != "run_id"}
    np.savez(ck, **arrays)
    assert main(["run", "--resume", str(partial), "--engine", "reference", "--quiet"]) == 0
    assert manifest(partial)["completed"] is True
    assert manifest(partial)["run_id"]


def test_throughput_is_over_the_runs_own_parts() -> None:
    m = {"particles": 10, "steps": 3000, "wall_s": 3.0, "runs": [
        {"from_step": 0, "to_step": 1000, "wall_s": 1.0},
        {"from_step": 500, "to_step": 3000, "wall_s": 2.0}]}
    # 1000 + 2500 steps in 3 s, not 3000 steps over the last part's 2 s
    assert rundir.throughput(m) == pytest.approx(10 * 3500 / 3.0, rel=1e-15)
    assert rundir.throughput({"particles": 10, "steps": 100, "wall_s": 2.0}) == 500.0
    assert rundir.throughput({"particles": 10, "steps": 100, "wall_s": 0.0}) == 0.0


# ---- sweeps -------------------------------------------------------------------------


def _plan(tmp_path: Path, vary: str = "drum.omega=-2,-3") -> Path:
    scene = write_scene(tmp_path / "base.toml", tiny_scene(steps=500))
    out = tmp_path / "sweep"
    sweep_plan.create(scene, [vary], "reference", 1, out)
    return out


def test_a_point_folder_outside_the_sweep_is_refused(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    out = _plan(tmp_path)
    victim = tmp_path / "X"
    victim.mkdir()
    (victim / "keep.txt").write_text("mine")
    good = (out / "sweep.json").read_text()
    plan = json.loads(good)
    plan["points"][0]["dir"] = "../X"
    (out / "sweep.json").write_text(json.dumps(plan))
    _refused(capsys, ["sweep", "--resume", str(out)], tmp_path, "resolves outside")
    assert (victim / "keep.txt").read_text() == "mine"
    for key, bad in (("scene", "/etc/passwd"), ("name", "../p"), ("start", "../../s.dump")):
        plan = json.loads(good)
        plan["points"][1][key] = bad
        (out / "sweep.json").write_text(json.dumps(plan))
        _refused(capsys, ["sweep", "--resume", str(out)], tmp_path, f".{key}")


def test_a_vary_key_that_changes_nothing_is_refused(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    scene = write_scene(tmp_path / "base.toml", tiny_scene(steps=500))
    out = tmp_path / "sweep"
    _refused(capsys, ["sweep", str(scene), "--vary", "settle.duration=0.1,0.2", "--engine",
                      "reference", "--out", str(out)], tmp_path, "changes nothing")
    assert not out.exists()
    # values that give two points one scene (here built directly: the grammar already
    # refuses a value given twice)
    from drumgen.scene import load_scene
    from drumgen.sweep import spec as sweep_spec

    sc = load_scene(scene)
    axes = sweep_spec.parse_vary(["contact.mu=0.4,0.5"])
    with pytest.raises(sweep_spec.VaryError, match="same scene"):
        sweep_spec.check_changes(sc, axes, sweep_spec.points(axes), [sc, sc])


def test_two_sweeps_into_one_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                    ) -> None:
    scene = write_scene(tmp_path / "base.toml", tiny_scene(steps=500))
    out = tmp_path / "sweep"
    out.mkdir()
    with hold(out, "test"):  # another drumgen sweep creating or running it
        _refused(capsys, ["sweep", str(scene), "--vary", "drum.omega=-2,-3", "--engine",
                          "reference", "--out", str(out)], out, "in use")
    assert not (out / "sweep.json").exists()
    sweep_plan.create(scene, ["drum.omega=-2,-3"], "reference", 1, out)
    with hold(out, "test"):
        _refused(capsys, ["sweep", "--resume", str(out)], out, "in use")
    _refused(capsys, ["sweep", str(scene), "--vary", "drum.omega=-4,-5", "--engine",
                      "reference", "--out", str(out)], out, "already holds a sweep")


def test_one_point_twice(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from drumgen.sweep.point import main as point_main

    out = _plan(tmp_path)
    plan = sweep_plan.load(out)
    p = plan.points[0]
    plan.lock_path(p).parent.mkdir(exist_ok=True)
    with hold(out, "test", path=plan.lock_path(p)):
        assert point_main([str(out), "--index", "0", "--no-observe"]) == 2
        assert "being run by another process" in capsys.readouterr().err
        assert not plan.point_dir(p).exists()
    assert point_main([str(out), "--index", "0", "--no-observe"]) == 0


def test_a_killed_sweep_creation_leaves_a_folder_that_creates(tmp_path: Path) -> None:
    scene = write_scene(tmp_path / "base.toml", tiny_scene(steps=500))
    out = tmp_path / "sweep"
    (out / ".building" / "scenes").mkdir(parents=True)  # what a killed creation leaves
    (out / ".drumgen.lock").touch()
    sweep_plan.create(scene, ["drum.omega=-2,-3"], "reference", 1, out)
    assert not (out / ".building").exists()
    assert len(sweep_plan.load(out).points) == 2
    shutil.rmtree(out)


@pytest.mark.liggghts
def test_liggghts_leaves_no_files_in_the_working_directory(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed")
    from drumgen.engines import liggghts

    here = tmp_path / "cwd"
    here.mkdir()
    monkeypatch.chdir(here)
    liggghts.version.cache_clear()
    assert liggghts.version().startswith("LIGGGHTS")
    assert list(here.iterdir()) == []
