"""``drumgen sweep carry``: a sweep interrupted in one place continues in another from the
carried folder alone (no dumps), with the real LAMMPS: the interrupted point resumes from its
restart file, its final observation joins the carried segment, and no frame is lost or counted
twice. The settle cache is a temporary folder (``DRUMGEN_CACHE``)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from drumgen import dumps
from drumgen.cli import main
from drumgen.observables.segments import segment_dirs
from drumgen.scene import dump_toml
from drumgen.sweep import plan as sweep_plan
from drumgen.sweep.carry import DONE_FILES, FIGURES, carry

from .test_sweep import tiny_scene

pytestmark = pytest.mark.lammps

DUMP_EVERY = 2500  # tiny_scene's


@pytest.fixture(scope="module")
def _cache(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DRUMGEN_CACHE", str(tmp_path_factory.mktemp("cache")))
        yield


def _interrupt_after(plan: sweep_plan.Plan, index: int, steps: int) -> None:
    """Run point ``index`` as ``drumgen sweep`` does and Ctrl-C it after ``steps`` steps.
    It starts with SIGINT ignored, as a background job of a script does (``cmd &``): the
    point must still stop cleanly (drumgen.core.signals)."""
    p = plan.points[index]
    proc = subprocess.Popen([sys.executable, "-m", "drumgen.sweep.point", str(plan.dir),
                             "--index", str(index)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        prog = plan.progress_path(p)
        if prog.is_file() and int(prog.read_text().split()[0] or 0) >= steps:
            break
        assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=60)


@pytest.mark.usefixtures("_cache")
def test_a_carried_sweep_continues_elsewhere(small_dict: dict, tmp_path: Path) -> None:
    scene = tmp_path / "tiny.toml"
    # 200 000 steps (a few s): an interrupt sent at step 10 000 lands long before the end even
    # on an idle machine (at 0.12 s = 60 000 steps the point could finish first)
    scene.write_text(dump_toml(tiny_scene(small_dict, 0.4)))
    work = tmp_path / "session1"
    plan = sweep_plan.create(scene, ["froude=1e-3,1e-2"], "lammps", 1, work)
    p0, p1 = plan.points
    (work / sweep_plan.LOGS).mkdir(exist_ok=True)
    assert subprocess.run([sys.executable, "-m", "drumgen.sweep.point", str(work), "--index",
                           "1"], capture_output=True, check=False).returncode == 0
    _interrupt_after(plan, 0, 4 * DUMP_EVERY)
    assert sweep_plan.point_state(plan, p0) == sweep_plan.PARTIAL
    assert sweep_plan.point_state(plan, p1) == sweep_plan.DONE
    # the interrupted run keeps its cost (wall time; steps to the dump's last complete frame,
    # at least the frame before the 4 * DUMP_EVERY the progress file had shown)
    m0 = json.loads((plan.point_dir(p0) / "manifest.json").read_text())
    assert m0["wall_s"] > 0
    assert 3 * DUMP_EVERY <= m0["steps"] < p0["steps"]

    dest = tmp_path / "carried"
    rep = carry(work, dest)
    # reading the restart files' steps leaves the run's own log as it was
    assert "read_data" in (plan.point_dir(p0) / "log.lammps").read_text()
    assert rep["points"][p0["name"]]["state"] == "partial"
    assert len(rep["segments_recorded"]) == 1
    d0, d1 = dest / p0["dir"], dest / p1["dir"]
    kept = sorted(f.name for f in d0.iterdir() if f.is_file())
    # the newest restart file only: the one the interrupt's clean stop wrote
    assert kept == ["manifest.json", "restart.stop.drum", "scene.toml"]
    (seg,) = segment_dirs(d0)
    for f in DONE_FILES:
        assert (d1 / f).is_file(), f
    assert (dest / "figures" / "high_theta_speed.png").is_file()  # p1 is the highest |Omega|
    # no dump travels
    assert not [f for f in dest.rglob("*") if "dump" in f.name and f.name != "start.dump"]
    table = pd.read_csv(dest / "sweep.csv")
    assert list(table["status"]) == ["incomplete", "done"]
    carried_rows = pd.read_csv(seg / "theta.rows.csv.gz")

    # elsewhere: only the carried folder exists
    shutil.rmtree(work)
    work2 = tmp_path / "elsewhere"
    shutil.copytree(dest, work2)
    for f in FIGURES:  # a restored point may lack its figures; the next carry keeps them
        (work2 / p1["dir"] / f).unlink(missing_ok=True)
    assert main(["sweep", "--resume", str(work2)]) == 0
    m = json.loads((work2 / p0["dir"] / "manifest.json").read_text())
    assert m["completed"] is True
    assert len(m["resumed_from"]) == 1
    assert m["wall_s"] > m0["wall_s"]  # both runs' wall time, carried in the manifest
    obs = pd.read_csv(work2 / p0["dir"] / "observables.csv")
    # every frame of the point exactly once: the carried ones, then the resumed run's
    assert list(obs["step"]) == list(range(0, p0["steps"] + 1, DUMP_EVERY))
    n = len(carried_rows)
    assert n >= 4
    # the carried frames are kept as recorded (observables.csv has 10 significant digits)
    pd.testing.assert_series_equal(obs["theta_deg"].iloc[:n], carried_rows["theta_deg"],
                                   rtol=1e-9, check_names=False)
    summary = json.loads((work2 / p0["dir"] / "summary.json").read_text())
    assert [s["segment"] for s in summary["segments"]] == [seg.name]
    # the restart came before the interruption: the new dump's frames up to the last carried
    # step were skipped, the carried ones kept
    with dumps.read(work2 / p0["dir"] / m["dumps"][0]) as traj:
        new_steps = list(traj.steps)
    assert new_steps[0] == m["resumed_from"][0]
    last = int(carried_rows["step"].iloc[-1])
    assert summary["frames_skipped_as_recorded"] == sum(s <= last for s in new_steps)

    rep = carry(work2, dest)
    assert {v["state"] for v in rep["points"].values()} == {"done"}
    assert (dest / "figures" / "low_theta_speed.png").is_file()
    assert (dest / "figures" / "high_theta_speed.png").is_file()  # kept from the first carry
    assert not (dest / p0["dir"] / "segments").exists()
    assert list(pd.read_csv(dest / "sweep.csv")["status"]) == ["done", "done"]


@pytest.mark.usefixtures("_cache")
def test_a_carried_sweep_carried_again_resumes_in_the_same_folder(small_dict: dict,
                                                                  tmp_path: Path) -> None:
    """A carried sweep run part by part (run, interrupt, carry, resume in the same folder): the
    second resume finds a dump that starts at the first resume's restart, not at step 0. The
    watch's energy budget must start at this resume's restart state (it once started at the
    packing, without the wall's work since: a bound below zero stopped the point), and the
    frames before it are not read again."""
    scene = tmp_path / "tiny.toml"
    scene.write_text(dump_toml(tiny_scene(small_dict, 0.4)))  # 200 000 steps: a few s
    work = tmp_path / "session1"
    plan = sweep_plan.create(scene, ["froude=1e-2"], "lammps", 1, work)
    (p0,) = plan.points
    (work / sweep_plan.LOGS).mkdir(exist_ok=True)
    _interrupt_after(plan, 0, 4 * DUMP_EVERY)
    dest = tmp_path / "carried"
    carry(work, dest)

    work2 = tmp_path / "session2"
    shutil.copytree(dest, work2)
    plan2 = sweep_plan.load(work2)
    _interrupt_after(plan2, 0, 40 * DUMP_EVERY)
    m1 = json.loads((work2 / p0["dir"] / "manifest.json").read_text())
    assert m1["completed"] is False
    first_resume = m1["resumed_from"][0]
    with dumps.read(work2 / p0["dir"] / m1["dumps"][0]) as traj:
        assert next(iter(traj.steps)) == first_resume  # the dump starts at that restart
    rep = carry(work2, dest)
    assert len(rep["segments_recorded"]) == 1
    # the same folder again, its dump from the first resume on
    assert main(["sweep", "--resume", str(work2)]) == 0
    m = json.loads((work2 / p0["dir"] / "manifest.json").read_text())
    assert m["completed"] is True, m.get("failure")
    assert len(m["resumed_from"]) == 2
    assert m["watch"]["energy_checked"] is True
    second_resume = m["resumed_from"][1]
    assert second_resume > first_resume
    assert m["watch"]["energy_budget_from_step"] == second_resume
    # only this run's frames were checked: from its restart step to the end, one per DUMP_EVERY
    assert m["watch"]["frames_checked"] == (p0["steps"] - second_resume) // DUMP_EVERY + 1
    obs = pd.read_csv(work2 / p0["dir"] / "observables.csv")
    # every frame once: two carried segments, then this resume's new frames
    assert list(obs["step"]) == list(range(0, p0["steps"] + 1, DUMP_EVERY))
    summary = json.loads((work2 / p0["dir"] / "summary.json").read_text())
    assert len(summary["segments"]) == 2
