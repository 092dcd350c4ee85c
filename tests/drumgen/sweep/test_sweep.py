"""A reduced sweep end to end with the real LAMMPS: a 60-grain drum, 3 values of Omega, 0.05 s
each, settled once, run 2 at a time through ``drumgen sweep`` (subprocesses), observed and
collected; resume never reruns a finished point, and an interrupted point continues through
the engine's resume. The settle cache is a temporary folder (``DRUMGEN_CACHE``)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drumgen import dumps
from drumgen.cli import main
from drumgen.model.packing import Packing
from drumgen.scene import dump_toml, load_scene
from drumgen.sweep import plan as sweep_plan

pytestmark = pytest.mark.lammps

FROUDE = (1e-3, 3e-3, 1e-2)


def tiny_scene(small_dict: dict, duration: float) -> dict:
    """The small preset with 60 grains in a drum keeping its filling (R = 23.1 mm sqrt(60/200))."""
    data = small_dict
    data["name"] = "tiny"
    data["grains"]["count"] = 60
    data["drum"]["radius"] = round(0.0231 * math.sqrt(60 / 200), 5)
    data["run"]["duration"] = duration
    data["settle"]["duration"] = 0.1
    data["outputs"]["dump_every"] = 2500
    data["outputs"]["observables"] = ["theta", "surface_speed", "surface_profile", "avalanches",
                                      "kinetic_energy"]
    return data


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DRUMGEN_CACHE", str(tmp_path_factory.mktemp("cache")))
        yield


@pytest.fixture(scope="module")
def swept(cache, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    import copy
    import tomllib

    from drumgen.scene.presets import preset_text

    root = tmp_path_factory.mktemp("sweep")
    scene = root / "tiny.toml"
    scene.write_text(dump_toml(tiny_scene(copy.deepcopy(tomllib.loads(preset_text("small"))),
                                          0.05)))
    out = root / "s"
    t0 = time.perf_counter()
    rc = main(["sweep", str(scene), "--vary", "froude=" + ",".join(map(str, FROUDE)),
               "--engine", "lammps", "--jobs", "2", "--out", str(out)])
    return rc, out, time.perf_counter() - t0


def test_reduced_sweep_end_to_end(swept) -> None:  # type: ignore[no-untyped-def]
    rc, out, wall = swept
    assert rc == 0
    plan = sweep_plan.load(out)
    start = Packing.read(out / "start.dump", [])
    assert np.any(start.vx != 0)  # the settled state, not the bare lattice
    for p, fr in zip(plan.points, FROUDE, strict=True):
        d = plan.point_dir(p)
        m = json.loads((d / "manifest.json").read_text())
        assert m["completed"] is True
        assert m["engine"] == "lammps"
        assert m["sweep"]["point"] == p["name"]
        assert m["steps"] == p["steps"] == 25000
        scene = load_scene(d / "scene.toml")
        assert scene.drum.omega == -math.sqrt(fr * 9.81 / scene.drum.radius)
        # every point starts from the one settled packing, bit for bit
        with dumps.read(d / m["dumps"][0]) as traj:
            f0 = traj[0]
            assert f0.step == 0
            order = np.argsort(np.asarray(f0["id"]))
            assert np.array_equal(np.asarray(f0["x"])[order], start.x)
            assert np.array_equal(np.asarray(f0["y"])[order], start.y)
        assert (d / "observables.csv").is_file()
        assert (d / "summary.json").is_file()
    table = pd.read_csv(out / "sweep.csv")
    assert table["point"].tolist() == [p["name"] for p in plan.points]
    assert (table["status"] == "done").all()
    assert table["theta_mean_deg"].notna().all()
    assert (table["theta_ci_low_deg"] <= table["theta_mean_deg"]).all()
    assert (table["theta_mean_deg"] <= table["theta_ci_high_deg"]).all()
    np.testing.assert_allclose(table["froude"], FROUDE, rtol=1e-14)  # float64 round-off
    np.testing.assert_allclose(table["vary_froude"], FROUDE, rtol=0)
    fit = json.loads((out / "fit.json").read_text())
    # points of 0.05 s are too short to call steady: each is flagged and left out of the fit,
    # which is then underdetermined (the table is still written)
    assert not table["stationary"].any()
    assert all(r.startswith("too short to decide") for r in table["stationarity_reason"])
    assert [p["point"] for p in fit["left_out_not_stationary"]] == table["point"].tolist()
    assert fit["status"] == "underdetermined"
    assert fit["n_points"] == 0
    assert fit["m"] is None
    assert (out / "theta_omega.png").stat().st_size > 1000
    print(f"reduced sweep: {wall:.1f} s wall")


def _stamps(out: Path) -> dict[str, tuple[int, str]]:
    plan = sweep_plan.load(out)
    res = {}
    for p in plan.points:
        path = plan.point_dir(p) / "manifest.json"
        res[p["name"]] = (path.stat().st_mtime_ns, json.loads(path.read_text())["started"])
    return res


def test_resume_never_reruns_a_finished_point(swept, capsys) -> None:  # type: ignore[no-untyped-def]
    _rc, out, _wall = swept
    before = _stamps(out)
    logs = {p: p.stat().st_size for p in (out / "logs").glob("*.log")}
    capsys.readouterr()
    rc = main(["sweep", "--resume", str(out), "--jobs", "2"])
    err = capsys.readouterr().err
    assert rc == 0
    assert "3 of 3 points already complete (not rerun)" in err
    assert _stamps(out) == before
    assert {p: p.stat().st_size for p in (out / "logs").glob("*.log")} == logs


def test_collect_cli_forms(swept, capsys) -> None:  # type: ignore[no-untyped-def]
    _rc, out, _wall = swept
    before = (out / "sweep.csv").read_text()
    capsys.readouterr()
    assert main(["sweep", "collect", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "sweep.csv (3 points, 0 stationary ones fitted)" in printed
    assert "not stationary, left out: p00" in printed
    assert (out / "sweep.csv").read_text() == before
    # `drumgen sweep collect DIR`: the folder as a second positional (args.dir) once the CLI
    # has it (until then the parser accepts --out DIR only)
    import argparse

    from drumgen.cli.commands.sweep import run_sweep

    ns = argparse.Namespace(scene="collect", dir=str(out), vary=[], engine="lammps", ranks=1,
                            jobs=1, out=None, resume=None, job=None)
    assert run_sweep(ns) == 0
    assert (out / "sweep.csv").read_text() == before


@pytest.mark.slow
def test_interrupted_point_continues_through_the_engine_resume(cache, small_dict: dict,
                                                               tmp_path: Path) -> None:
    scene = tmp_path / "tiny.toml"
    scene.write_text(dump_toml(tiny_scene(small_dict, 0.3)))
    out = tmp_path / "s"
    plan = sweep_plan.create(scene, ["froude=1e-3,1e-2"], "lammps", 1, out)
    p0 = plan.points[0]
    proc = subprocess.Popen([sys.executable, "-m", "drumgen.sweep.point", str(out), "--index",
                             "0"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)
    # wait until a restart file exists (one is written every dump_every = 2500 steps)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        prog = plan.progress_path(p0)
        if prog.is_file() and int(prog.read_text().split()[0] or 0) >= 3 * 2500:
            break
        assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=60)
    m = json.loads((plan.point_dir(p0) / "manifest.json").read_text())
    assert m["completed"] is False
    assert sweep_plan.point_state(plan, p0) == sweep_plan.PARTIAL
    assert sweep_plan.point_state(plan, plan.points[1]) == sweep_plan.NEW
    # the interrupted run's cost is kept: its wall time, and its steps up to the dump's
    # last complete frame (frames every 2500 steps; the point was at >= 7500 when stopped)
    assert m["wall_s"] > 0
    assert 2 * 2500 <= m["steps"] < p0["steps"]
    wall_interrupted = m["wall_s"]
    started = m["started"]

    assert main(["sweep", "--resume", str(out)]) == 0
    m = json.loads((plan.point_dir(p0) / "manifest.json").read_text())
    assert m["completed"] is True
    assert m["started"] == started  # continued, not restarted
    assert m["wall_s"] > wall_interrupted  # both runs' wall time
    assert len(m["resumed_from"]) == 1
    assert 0 < m["resumed_from"][0] < p0["steps"]
    with dumps.read(plan.point_dir(p0) / m["dumps"][0]) as traj:
        steps = list(traj.steps)
    assert steps == list(range(0, p0["steps"] + 1, 2500))  # no frame lost or repeated
    table = pd.read_csv(out / "sweep.csv")
    assert (table["status"] == "done").all()
