"""The runtime watch stops real runs: a scene whose dt is 22 times the critical time step
(allowed with --allow-unstable-dt) blows up in the reference, in LAMMPS and in LIGGGHTS; each
run stops at the watch's first violation with a one-line error and exit code 2, keeps its
complete frames, and writes ``completed: false`` with the message as ``failure``. A clean run
records what the watch checked."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import pytest

from drumgen import dumps
from drumgen.cli import main

#: Steps the unstable scene asks for; the watch stops it within the first few hundred.
N_STEPS = 20000


@pytest.fixture
def unstable_scene(small_dict, write_scene):  # type: ignore[no-untyped-def]
    """30 grains of the `small` preset falling onto the wall with dt = 1e-4 s: normal damping
    on a bed needs dt < ~4e-5 s with velocity Verlet (docs/physics.md), so the bed explodes."""
    d = small_dict
    d.pop("settle")
    d["name"] = "unstable"
    d["grains"]["count"] = 30
    d["run"].pop("duration")
    d["run"].update(steps=N_STEPS, dt=1e-4, checkpoint_every=10 * N_STEPS)
    d["outputs"] = {"dump_every": 50, "columns": ["vx", "vy", "omegaz"]}
    return write_scene(d)


def _run_unstable(engine: str, scene: Path, out: Path, capsys) -> tuple[dict, str, float]:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    code = main(["run", str(scene), "--engine", engine, "--out", str(out), "--quiet",
                 "--allow-unstable-dt"])
    wall = time.perf_counter() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    manifest = json.loads((out / "manifest.json").read_text())
    return manifest, err[-1], wall


def _check_stopped(manifest: dict, last: str, out: Path, latency: int = 100) -> None:
    """``latency``: steps an engine may run past the violation before it is stopped (the
    reference stops at the check itself; a deck engine runs on while the watch reads the dump
    and terminates the process)."""
    failure = manifest["failure"]
    assert manifest["completed"] is False
    assert failure.startswith("watch: step ")
    assert last == f"error: run incomplete: {failure}"
    assert "\n" not in failure
    assert manifest["watch"]["failure"] == failure
    step = int(failure.split()[2].rstrip(":"))
    assert 0 < step < N_STEPS
    assert manifest["steps"] < N_STEPS
    # every frame written before the stop is complete and readable
    with dumps.read(out / manifest["dumps"][0]) as traj:
        assert traj.truncated is None
        steps = list(traj.steps)
    assert steps[0] == 0
    assert step - 50 <= steps[-1] <= step + latency


def test_watch_stops_the_reference(unstable_scene, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "ref"
    manifest, last, _ = _run_unstable("reference", unstable_scene, out, capsys)
    _check_stopped(manifest, last, out)
    assert manifest["watch"]["wall_work"] in ("none", "energy ledger (exact)")


@pytest.mark.lammps
def test_watch_stops_lammps(unstable_scene, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "lmp"
    manifest, last, wall = _run_unstable("lammps", unstable_scene, out, capsys)
    _check_stopped(manifest, last, out, latency=N_STEPS // 4)
    # LAMMPS was stopped, not left to finish: no completion marker, no final loop timing
    log = (out / "log.lammps").read_text()
    assert "DRUMGEN_RUN_COMPLETE" not in log.splitlines()[-1:]
    assert "Loop time" not in log
    assert manifest["watch"]["lost_atoms"].startswith("LAMMPS thermo_modify lost error")
    assert manifest["watch"]["frames_checked"] >= 2
    assert wall < 60  # the full 20000 unstable steps would not end this early (LAMMPS errors)


@pytest.mark.liggghts
def test_watch_stops_liggghts(unstable_scene, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    if shutil.which("liggghts") is None:
        pytest.skip("Debian's liggghts is not installed")
    out = tmp_path / "lig"
    manifest, last, _ = _run_unstable("liggghts", unstable_scene, out, capsys)
    _check_stopped(manifest, last, out, latency=N_STEPS // 4)
    assert "Loop time" not in (out / "liggghts.out").read_text()


def test_clean_run_records_the_watch(small_dict, write_scene, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    d = small_dict
    d.pop("settle")
    d["grains"]["count"] = 30
    d["run"].pop("duration")
    d["run"]["steps"] = 300
    d["outputs"]["dump_every"] = 100
    out = tmp_path / "ok"
    assert main(["run", str(write_scene(d)), "--engine", "reference", "--out", str(out),
                 "--quiet"]) == 0
    watch = json.loads((out / "manifest.json").read_text())["watch"]
    assert watch["failure"] is None
    assert watch["states_checked"] == 1 + 300 // 100  # the start and every 100 steps
    assert watch["checks"] == ["finite", "inside_drum", "overlap", "energy"]
    assert watch["thresholds"]["energy_rel_floor"] == 0.01
    # the tolerance = the floor + velocity Verlet's term at the run's omega dt (guard's omega)
    tol = watch["energy_tolerance"]
    z = tol["omega_dt"]
    assert 0 < z < 2
    assert tol["rel_tol"] == pytest.approx(0.01 + z * z / (8 * (1 - z * z / 4)), rel=1e-12)
