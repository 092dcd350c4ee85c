"""The sweep folder (plan, scenes, shared start), its Slurm array job, and one point run
in-process by the reference engine. The start state is the generated packing (no settling,
nothing in the user's cache)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers.cli import assert_refused, folder_state, run_cli
from helpers.lifecycle import tiny_scene
from helpers.lifecycle import write_scene as write_tiny

from drumgen.core.errors import DrumgenError
from drumgen.core.templating import DeckValueError, builtin_template_dir
from drumgen.lifecycle.lock import hold
from drumgen.model.packing import Packing, make_packing
from drumgen.scene import load_scene
from drumgen.sweep import plan as sweep_plan
from drumgen.sweep import slurm as sweep_slurm

FROUDE = "froude=1e-4,2.5e-4,6.3e-4,1.6e-3,4e-3,1e-2"


@pytest.fixture
def plan(write_scene, small_dict: dict, tmp_path: Path) -> sweep_plan.Plan:
    scene = write_scene(small_dict)
    return sweep_plan.create(scene, [FROUDE], "lammps", 2, tmp_path / "sweep",
                             start_state=make_packing)


def test_plan_has_every_point_with_its_validated_scene_and_one_shared_start(
        plan: sweep_plan.Plan, small_dict: dict) -> None:
    data = json.loads((plan.dir / "sweep.json").read_text())
    assert data["kind"] == "drumgen-sweep"
    assert data["engine"] == "lammps"
    assert data["ranks"] == 2
    assert len(data["points"]) == 6
    start = Packing.read(plan.dir / "start.dump", [])
    base = load_scene(plan.dir / "base.toml")
    ref = make_packing(base)
    assert np.array_equal(start.x, ref.x)
    assert np.array_equal(start.y, ref.y)
    for k, p in enumerate(data["points"]):
        assert p["index"] == k
        assert p["start"] == "start.dump"  # Omega does not change the packing
        scene = load_scene(plan.dir / p["scene"])
        assert scene.sha256() == p["sha256"]
        assert scene.drum.omega == p["omega_rad_per_s"] < 0
        assert p["froude"] == pytest.approx(p["values"]["froude"], rel=1e-14)
        assert p["particles"] == ref.n
        assert p["steps"] == scene.run.n_steps
        # everything but Omega is the base scene's
        assert scene.model_copy(update={"drum": base.drum}) == base
        assert sweep_plan.point_state(plan, p) == sweep_plan.NEW


def test_existing_sweep_folder_is_refused(plan: sweep_plan.Plan, write_scene,
                                          small_dict: dict) -> None:
    with pytest.raises(DrumgenError, match=r"already holds a sweep.*--resume"):
        sweep_plan.create(write_scene(small_dict), [FROUDE], "lammps", 1, plan.dir,
                          start_state=make_packing)


def test_reference_engine_is_serial(write_scene, small_dict: dict, tmp_path: Path) -> None:
    with pytest.raises(DrumgenError, match="reference engine is serial"):
        sweep_plan.create(write_scene(small_dict), [FROUDE], "reference", 2, tmp_path / "s",
                          start_state=make_packing)
    assert not (tmp_path / "s").exists()


def test_array_job_has_one_task_per_point(plan: sweep_plan.Plan) -> None:
    path = sweep_slurm.write_array_job(plan)
    text = path.read_text()
    assert path.name == "sweep_array.slurm"
    assert path.stat().st_mode & 0o100
    assert "#SBATCH --array=0-5\n" in text
    assert "#SBATCH --ntasks=2\n" in text
    minutes = sweep_slurm.time_limit_minutes(plan)
    assert f"#SBATCH --time={minutes}\n" in text
    # the largest point (lowest Omega, longest run) at the assumed LAMMPS rate, x1.5
    worst = max(p["particles"] * p["steps"] for p in plan.points)
    assert minutes == max(10, int(np.ceil(1.5 * worst / (2.0e6 * 2) / 60.0)))
    for k, p in enumerate(plan.points):
        assert f"#   {k}: {p['name']}\n" in text
    assert '-m drumgen.sweep.point . --index "${SLURM_ARRAY_TASK_ID' in text
    assert "-m drumgen.cli sweep collect --out ." in text
    # every #SBATCH line comes before the first command
    lines = text.splitlines()
    first_cmd = next(i for i, line in enumerate(lines) if line and not line.startswith("#"))
    assert all(i < first_cmd for i, line in enumerate(lines) if line.startswith("#SBATCH"))
    if shutil.which("bash"):
        res = subprocess.run(["bash", "-n", str(path)], capture_output=True, text=True,
                             check=False)
        assert res.returncode == 0, res.stderr


def test_every_template_value_passes_num_or_word() -> None:
    text = (builtin_template_dir() / sweep_slurm.TEMPLATE).read_text()
    exprs = re.findall(r"\{\{(.*?)\}\}", text)
    assert exprs
    for e in exprs:
        assert re.search(r"\|\s*(num|word)\s*$", e), e


def test_a_tampered_plan_cannot_inject_into_the_script(plan: sweep_plan.Plan) -> None:
    data = dict(plan.data)
    data["points"] = [dict(p) for p in plan.points]
    data["points"][1]["name"] = "x\nrm -rf ~"
    with pytest.raises(DeckValueError, match="only letters, digits"):
        sweep_slurm.render_array_job(sweep_plan.Plan(plan.dir, data))


def test_collect_before_any_run_writes_the_table_and_an_underdetermined_fit(
        plan: sweep_plan.Plan) -> None:
    from drumgen.sweep.collect import collect

    table, fit = collect(plan.dir)
    assert table["point"].tolist() == [p["name"] for p in plan.points]
    assert (table["status"] == "pending").all()
    assert table["theta_mean_deg"].isna().all()
    assert fit["status"] == "underdetermined"
    assert fit["points_used"] == []
    saved = json.loads((plan.dir / "fit.json").read_text())
    assert saved["status"] == "underdetermined"
    assert saved["theta_c_deg"] is None  # NaN is written as null
    assert (plan.dir / "sweep.csv").is_file()


def test_cli_job_slurm_plans_and_runs_nothing(write_scene, small_dict: dict, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from drumgen.cli import main

    small_dict.pop("settle")  # start = the generated packing: no engine runs in this test
    out = tmp_path / "sweep"
    rc = main(["sweep", str(write_scene(small_dict)), "--vary", "froude=1e-3,1e-2",
               "--vary", "contact.mu=0.3,0.5", "--engine", "lammps", "--ranks", "4",
               "--job", "slurm", "--out", str(out)])
    assert rc == 0
    assert "sbatch --parsable sweep_array.slurm" in capsys.readouterr().out
    text = (out / "sweep_array.slurm").read_text()
    assert "#SBATCH --array=0-3\n" in text  # 2 x 2 points
    assert "#SBATCH --ntasks=4\n" in text
    assert not list((out / "points").iterdir())


def test_reference_point_runs_from_the_plan_start_and_is_not_rerun(
        write_scene, small_dict: dict, tmp_path: Path) -> None:
    import math

    from drumgen.sweep.collect import collect
    from drumgen.sweep.point import run_point

    small_dict.pop("settle")
    small_dict["grains"]["count"] = 30
    small_dict["drum"]["radius"] = round(0.0231 * math.sqrt(30 / 200), 5)
    small_dict["run"]["duration"] = 0.002  # 1000 steps
    small_dict["outputs"]["dump_every"] = 250
    small_dict["outputs"]["observables"] = ["theta", "surface_speed"]
    plan = sweep_plan.create(write_scene(small_dict), ["froude=1e-3,1e-2"], "reference", 1,
                             tmp_path / "s", start_state=make_packing)
    m = run_point(plan.dir, 1, progress_file=False)
    assert m["completed"] is True
    assert m["engine"] == "reference"
    assert m["sweep"]["values"] == {"froude": 1e-2}
    d = plan.point_dir(plan.points[1])
    from drumgen import dumps

    start = Packing.read(plan.dir / "start.dump", [])
    with dumps.read(d / m["dumps"][0]) as traj:
        f0 = traj[0]
        order = np.argsort(np.asarray(f0["id"]))
        assert np.array_equal(np.asarray(f0["x"])[order], start.x)
    stamp = (d / "manifest.json").stat().st_mtime_ns
    again = run_point(plan.dir, 1, progress_file=False)
    assert again["started"] == m["started"]
    assert (d / "manifest.json").stat().st_mtime_ns == stamp
    table, fit = collect(plan.dir)
    assert table["status"].tolist() == ["pending", "done"]
    assert np.isfinite(table["theta_mean_deg"].iloc[1])
    assert fit["status"] == "underdetermined"


def test_a_point_being_run_is_not_run_twice(plan: sweep_plan.Plan) -> None:
    """While one process holds a point's lock (it runs the point), a second runner of it (a
    ``--resume`` beside a running sweep) stops with one line and touches nothing; so does a
    carry, which would record a segment of a dump still being written."""
    from drumgen.sweep.carry import carry
    from drumgen.sweep.point import point_lock, run_point

    p = plan.points[0]
    with point_lock(plan, p):
        with pytest.raises(DrumgenError, match=f"point {p['name']}: being run by another"):
            run_point(plan.dir, 0)
        assert not plan.point_dir(p).exists()
        plan.point_dir(p).mkdir(parents=True)
        (plan.point_dir(p) / "manifest.json").write_text('{"completed": false, "dumps": []}')
        with pytest.raises(DrumgenError, match="being run by another"):
            carry(plan.dir, plan.dir.parent / "carried")
    assert not (plan.dir.parent / "carried").exists()


def test_resume_takes_the_furthest_along_points_first(plan: sweep_plan.Plan) -> None:
    """Interrupted points run before new ones, the largest fraction done first; complete
    points are not in the order at all; new points keep the plan's order."""
    pts = plan.points

    def manifest(k: int, fraction: float, completed: bool = False) -> None:
        d = plan.point_dir(pts[k])
        d.mkdir(parents=True)
        steps = round(fraction * int(pts[k]["steps"]))
        (d / "manifest.json").write_text(json.dumps({"completed": completed, "steps": steps}))

    manifest(1, 1.0, completed=True)
    manifest(3, 0.05)
    manifest(5, 0.35)
    order = [p["index"] for p in sweep_plan.run_order(plan)]
    assert order == [5, 3, 0, 2, 4]


# ---- drumgen sweep ... --force --------------------------------------------------------

def _sweep_cli(scene: Path, vary: str, out: Path, *extra: str) -> list[str]:
    return ["sweep", str(scene), "--vary", vary, "--engine", "reference", "--out", str(out),
            *extra]


def test_force_empties_a_sweep_folder_and_runs_the_new_sweep(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = write_tiny(tmp_path / "base.toml", tiny_scene(steps=500))
    out = tmp_path / "sweep"
    old = sweep_plan.create(scene, ["drum.omega=-2,-3"], "reference", 1, out,
                            start_state=make_packing)
    (out / "notes.txt").write_text("of the old sweep")
    before = folder_state(out)
    # without --force: refused, nothing written
    res = run_cli(_sweep_cli(scene, "drum.omega=-4,-5", out), capsys)
    assert_refused(res, "already holds a sweep", "--force")
    assert folder_state(out) == before
    # a held lock refuses even with --force: the sweep's own, a point's runner, a point's run
    held = [(out, None), (out, old.lock_path(old.points[0]))]
    run_dir = old.point_dir(old.points[1])
    run_dir.mkdir(parents=True)
    held.append((run_dir, None))
    for folder, path in held:
        with hold(folder, "test", path=path):
            res = run_cli(_sweep_cli(scene, "drum.omega=-4,-5", out, "--force"), capsys)
        assert_refused(res, "in use by another drumgen process")
        assert (out / "notes.txt").exists()
        assert sweep_plan.load(out).points == old.points
    (run_dir / ".drumgen.lock").unlink()  # what the test made to hold them
    run_dir.rmdir()
    (out / sweep_plan.LOGS / f"{old.points[0]['name']}.lock").unlink()
    assert folder_state(out) == before
    # --force with --resume makes no sense
    res = run_cli(["sweep", "--resume", str(out), "--force"], capsys)
    assert_refused(res, "--force", "--resume")
    assert folder_state(out) == before
    # --force: emptied, then the new sweep runs
    res = run_cli(_sweep_cli(scene, "drum.omega=-4,-5", out, "--force"), capsys)
    assert res.rc == 0, res.err
    assert not (out / "notes.txt").exists()
    new = sweep_plan.load(out)
    assert [p["values"] for p in new.points] == [{"drum.omega": -4.0}, {"drum.omega": -5.0}]
    assert all(sweep_plan.point_state(new, p) == sweep_plan.DONE for p in new.points)
    assert sorted(p.name for p in (out / sweep_plan.POINTS).iterdir()) == sorted(
        p["name"] for p in new.points)


def test_force_never_empties_a_folder_that_is_not_a_sweep(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = write_tiny(tmp_path / "base.toml", tiny_scene(steps=500))
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    before = folder_state(mine)
    res = run_cli(_sweep_cli(scene, "drum.omega=-4,-5", mine, "--force"), capsys)
    assert_refused(res, "not an empty folder")
    assert folder_state(mine) == before
