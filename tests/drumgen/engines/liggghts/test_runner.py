"""drumgen.engines.liggghts.runner in the real LIGGGHTS-PUBLIC 3.8.0: what a resume refuses
(exit 2, one line, nothing written), a damaged newest restart file passed over, the time-step
check in the manifest, and the processor grid on two ranks. The signal cases (SIGKILL,
SIGTERM, SIGINT, SIGHUP, then resume, bit for bit) are in tests/drumgen/lifecycle/test_faults.py.
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import pytest
from helpers.lifecycle import (
    folder_state,
    interrupted_run,
    manifest,
    run_cli,
    sealed_restart_steps,
    tiny_scene,
    write_scene,
)
from helpers.liggghts_scenes import needs_liggghts, packing_of, scene_of, small_clumps

from drumgen.engines import liggghts
from drumgen.scene import load_scene

pytestmark = needs_liggghts

STEPS = 600000
DUMP_EVERY = 20000
CHECKPOINT_EVERY = 40000


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A LIGGGHTS run of the tiny scene stopped by SIGTERM a third into its steps."""
    base = tmp_path_factory.mktemp("interrupted")
    os.environ.setdefault("DRUMGEN_CACHE", str(base / "cache"))
    data = tiny_scene(STEPS, dump_every=DUMP_EVERY, checkpoint_every=CHECKPOINT_EVERY)
    scene = write_scene(base / "tiny.toml", data)
    out = base / "run"
    res = interrupted_run("liggghts", scene, out, at_sealed=STEPS // 3)
    assert res.returncode == 75, res.stderr
    assert len(sealed_restart_steps(out)) == 2
    return out


def _copy(src: Path, tmp_path: Path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(src, out)
    return out


def _refused(out: Path, engine: str = "liggghts") -> str:
    before = folder_state(out)
    res = run_cli("run", "--resume", str(out), "--engine", engine, "--quiet")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert folder_state(out) == before  # nothing written
    return lines[0]


def test_resume_refuses_another_engines_folder(tmp_path: Path) -> None:
    scene = write_scene(tmp_path / "tiny.toml", tiny_scene(500, dump_every=250,
                                                           checkpoint_every=250))
    out = tmp_path / "ref"
    res = run_cli("run", str(scene), "--engine", "reference", "--out", str(out), "--quiet")
    assert res.returncode == 0, res.stderr
    line = _refused(out)
    assert "holds a reference run, not a liggghts one" in line


def test_resume_refuses_an_edited_scene(interrupted: Path, tmp_path: Path) -> None:
    out = _copy(interrupted, tmp_path)
    copy = out / "scene.toml"
    copy.write_text(copy.read_text().replace("seed = 3", "seed = 4"))
    line = _refused(out)
    assert "scene.toml was changed since the run began" in line


def test_resume_refuses_when_every_restart_file_is_damaged(interrupted: Path,
                                                           tmp_path: Path) -> None:
    out = _copy(interrupted, tmp_path)
    for k in sealed_restart_steps(out):
        path = out / f"restart.{k}.drum"
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0xFF  # one flipped byte: LIGGGHTS itself would read it
        path.write_bytes(bytes(data))
    line = _refused(out)
    assert "no intact restart file" in line
    for k in sealed_restart_steps(out):
        assert f"restart.{k}.drum" in line


def test_resume_passes_over_a_damaged_newest_restart_file(interrupted: Path,
                                                          tmp_path: Path) -> None:
    out = _copy(interrupted, tmp_path)
    older, newest = sealed_restart_steps(out)
    path = out / f"restart.{newest}.drum"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # cut short
    res = run_cli("run", "--resume", str(out), "--engine", "liggghts", "--quiet")
    assert res.returncode == 0, res.stderr
    m = manifest(out)
    assert m["completed"] is True
    assert m["resumed_from"] == [older]
    assert [(r["from_step"], r["to_step"]) for r in m["runs"]] == [(0, newest), (older, STEPS)]
    text = (out / "dump.drum").read_text()
    steps = [int(b.split("\n", 1)[0]) for b in text.split("ITEM: TIMESTEP\n")[1:]]
    assert steps == list(range(0, STEPS + 1, DUMP_EVERY))  # each frame once
    assert m["timestep_check"]["rows"] > 0


def test_manifest_records_the_timestep_check(tmp_path: Path) -> None:
    """dt/t_Rayleigh as LIGGGHTS computes it, t_R = pi r sqrt(rho/G)/(0.1631 nu + 0.8766)
    with G = Y/(2 (1 + nu)) for the smallest grain; LIGGGHTS prints 8 digits, so 1e-7."""
    scene_file = write_scene(tmp_path / "tiny.toml", tiny_scene(4000))
    scene = load_scene(scene_file)
    packing = packing_of(scene)
    m = liggghts.run(scene, tmp_path / "run", progress=False, packing=packing)
    assert m["completed"], m["failure"]
    check = m["timestep_check"]
    nu = check["poisson_ratio"]
    youngs = check["youngs_modulus_pa"][0]
    r = float(packing.radius[packing.grain_mask].min())
    t_r = math.pi * r * math.sqrt(scene.grains.density / (youngs / (2 * (1 + nu)))) / (
        0.1631 * nu + 0.8766)
    assert check["rayleigh_fraction"] == pytest.approx(scene.run.dt / t_r, rel=1e-7)
    assert 0.0 < check["hertz_fraction"] < 1.0
    assert check["rows"] == 4000 // check["every_steps"]


def test_two_ranks_use_x_slabs(tmp_path: Path) -> None:
    scene = scene_of("small", steps=400)
    one = liggghts.render(scene, tmp_path / "one", packing=packing_of(scene),
                          print_fidelity=False)
    assert "processors      * * 1\n" in one.entry.read_text()
    m = liggghts.run(scene, tmp_path / "r2", ranks=2, progress=False,
                     packing=packing_of(scene))
    assert m["completed"], m["failure"]
    assert "processors      2 1 1\n" in (tmp_path / "r2" / "in.drum").read_text()
    out = (tmp_path / "r2" / liggghts.STDOUT_FILE).read_text()
    assert "2 by 1 by 1 MPI processor grid" in out
    assert "on 2 procs" in out


def test_bonded_clumps_run_on_two_ranks(tmp_path: Path) -> None:
    """Ghost atoms out to the longest bond (else "Bond atoms ... missing" at step 0)."""
    scene = small_clumps(steps=400)
    m = liggghts.run(scene, tmp_path / "c2", ranks=2, progress=False, packing=packing_of(scene))
    assert m["completed"], m["failure"]
    deck = (tmp_path / "c2" / "in.drum").read_text()
    assert "communicate     single cutoff " in deck
    one = liggghts.render(scene, tmp_path / "c1", packing=packing_of(scene),
                          print_fidelity=False)
    assert "communicate     single vel yes\n" in one.entry.read_text()


@pytest.mark.slow
def test_a_run_interrupted_on_one_rank_continues_on_two(interrupted: Path,
                                                        tmp_path: Path) -> None:
    """(About 50 s: 400000 steps of 20 grains, slower on two ranks than on one.)"""
    run = _copy(interrupted, tmp_path)
    res = run_cli("run", "--resume", str(run), "--engine", "liggghts", "--ranks", "2",
                  "--quiet")
    assert res.returncode == 0, res.stderr
    assert manifest(run)["completed"] is True
    assert "processors      2 1 1\n" in (run / "in.resume").read_text()
