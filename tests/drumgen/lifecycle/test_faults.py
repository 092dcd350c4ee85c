"""Fault injection: ``drumgen run`` signalled (SIGKILL, SIGTERM, SIGINT with SIGINT ignored
at start as in a background job, SIGHUP) at several points of its run, then resumed. The
resumed run must end as the uninterrupted one:

* reference: bitwise (dump and energy ledger), whatever step it stopped at;
* LAMMPS: equal, bitwise on one rank, to what LAMMPS's own restart gives at the same step: a
  deck that runs ``run K upto`` then ``run N upto`` in one process, K the step of the restart
  file the resume read (the restart file holds the whole state; the second ``run`` repeats
  the setup a resumed deck runs, whose force evaluation sees full-step velocities, so neither
  equals one uninterrupted ``run N``: see test_lammps_run.py). The guarantee is bitwise, so
  the tolerance is zero.

* LIGGGHTS: equal, bitwise on one rank, to LIGGGHTS's own restart at the same step (``run K``
  then ``run N upto`` in one deck, K the step of the sealed restart file the resume read): the
  decks' contact model keeps no history, so the restart file holds the whole state (measured:
  every dump column identical; against one uninterrupted ``run N`` the setup of the second
  ``run`` changes the dashpot forces once, as in LAMMPS). The tolerance is zero. A signal
  ends LIGGGHTS at once (no ``fix halt`` in 3.8.0); the manifest's ``steps`` is then the newest
  sealed restart file's.

The cheap cases (reference, a few signals mid-run) run in the default suite, the rest are
marked slow."""

from __future__ import annotations

import os
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.lifecycle import (
    check_parts,
    dump_frames,
    last_step,
    liggghts_split_templates,
    manifest,
    run_cli,
    sealed_restart_steps,
    signal_to,
    start_cli,
    tiny_scene,
    wait_for,
    write_scene,
)

STEPS = 4000
SIGNALS = {"SIGKILL": signal.SIGKILL, "SIGTERM": signal.SIGTERM, "SIGINT": signal.SIGINT,
           "SIGHUP": signal.SIGHUP}
POINTS = ("mid_run", "after_checkpoint", "final_write")
CHEAP = {("SIGKILL", "mid_run"), ("SIGTERM", "mid_run"), ("SIGINT", "after_checkpoint")}


def _cases(engine: str) -> list:
    out = []
    for sig in SIGNALS:
        for point in POINTS:
            slow = engine != "reference" or (sig, point) not in CHEAP
            marks = [pytest.mark.slow] if slow else []
            if engine != "reference":
                marks.append(pytest.mark.lammps)
            out.append(pytest.param(sig, point, marks=marks, id=f"{sig}-{point}"))
    return out


def _wait_point(proc, out: Path, point: str, steps: int) -> None:  # type: ignore[no-untyped-def]
    dump = out / "dump.drum"
    if point == "mid_run":
        wait_for(lambda: last_step(dump) >= steps // 3, proc, "a third of the run")
    elif point == "after_checkpoint":
        names = ("checkpoint.npz", "restart.a.drum")
        wait_for(lambda: any((out / n).exists() for n in names), proc, "the first checkpoint",
                 poll=0.002)
    else:
        wait_for(lambda: last_step(dump) >= steps, proc, "the last frame", poll=0.002)


def _fault(engine: str, scene: Path, out: Path, sig: str, point: str, steps: int) -> int:
    proc = start_cli("run", str(scene), "--engine", engine, "--out", str(out), "--quiet",
                     ignore_sigint=sig == "SIGINT")
    _wait_point(proc, out, point, steps)
    signal_to(proc, SIGNALS[sig])
    proc.communicate(timeout=300)
    return proc.returncode


def _no_engine_left(out: Path) -> None:
    from drumgen.lifecycle.supervise import live_writers

    end = time.monotonic() + 30
    while live_writers(out) and time.monotonic() < end:
        time.sleep(0.1)
    assert live_writers(out) == []


@pytest.fixture(scope="module")
def reference_whole(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("whole")
    os.environ.setdefault("DRUMGEN_CACHE", str(base / "cache"))
    scene = write_scene(base / "tiny.toml", tiny_scene(STEPS))
    out = base / "run"
    assert run_cli("run", str(scene), "--engine", "reference", "--out", str(out),
                   "--quiet").returncode == 0
    return scene, out


@pytest.mark.parametrize(("sig", "point"), _cases("reference"))
def test_reference_fault_then_resume_is_bitwise(reference_whole: tuple[Path, Path], sig: str,
                                                point: str, tmp_path: Path) -> None:
    scene, whole = reference_whole
    out = tmp_path / "run"
    rc = _fault("reference", scene, out, sig, point, STEPS)
    m = manifest(out)
    was_complete = m["completed"]
    if sig == "SIGKILL":
        assert rc == -signal.SIGKILL
    elif m["completed"]:
        assert rc == 0  # the signal came after the last step: the run was written whole
    else:
        assert rc == 75
        assert m["interrupted"]["signal"] == sig
        assert m["interrupted"]["step"] == m["steps"]
    res = run_cli("run", "--resume", str(out), "--engine", "reference", "--quiet")
    assert res.returncode == 0, res.stderr
    assert manifest(out)["completed"] is True
    assert (out / "dump.drum").read_bytes() == (whole / "dump.drum").read_bytes()
    assert (out / "energy.csv").read_text() == (whole / "energy.csv").read_text()
    check_parts(manifest(out), killed=sig == "SIGKILL" and not was_complete)


# ---- LAMMPS -------------------------------------------------------------------------

LSTEPS = 60000


def _split_run(scene_data: dict, k: int, out: Path, tmp: Path) -> Path:
    """LAMMPS's own restart at step k: ``run k upto`` then ``run N upto`` in one deck."""
    ck = scene_data["run"]["checkpoint_every"]
    user = tmp / "tpl" / "lammps"
    user.mkdir(parents=True)
    (user / "in.drum.j2").write_text(
        '{% extends "lammps/base.j2" %}\n{% block run %}\n'
        f"restart {ck} restart.a.drum restart.b.drum\nrun {k} upto\nrun {LSTEPS} upto\n"
        "{% endblock %}\n")
    scene = write_scene(tmp / "split.toml", scene_data)
    res = run_cli("run", str(scene), "--engine", "lammps", "--out", str(out), "--quiet",
                  "--templates", str(user.parent))
    assert res.returncode == 0, res.stderr
    return out


def _frames(path: Path) -> dict[int, dict[str, np.ndarray]]:
    from drumgen import dumps

    with dumps.read(path) as traj:
        return {int(f.step): {c: np.asarray(f[c]).copy() for c in ("x", "y", "vx", "vy")}
                for f in traj}


@pytest.mark.parametrize(("sig", "point"), _cases("lammps"))
def test_lammps_fault_then_resume_equals_its_own_restart(sig: str, point: str,
                                                         tmp_path: Path) -> None:
    data = tiny_scene(LSTEPS, dump_every=2000, checkpoint_every=4000)
    data["outputs"]["columns"] = ["vx", "vy"]
    scene = write_scene(tmp_path / "tiny.toml", data)
    out = tmp_path / "run"
    rc = _fault("lammps", scene, out, sig, point, LSTEPS)
    _no_engine_left(out)
    m = manifest(out)
    was_complete = m["completed"]
    if sig != "SIGKILL" and not m["completed"]:
        assert rc == 75
        assert m["interrupted"]["signal"] == sig
    res = run_cli("run", "--resume", str(out), "--engine", "lammps", "--quiet")
    assert res.returncode == 0, res.stderr
    m = manifest(out)
    assert m["completed"] is True
    check_parts(m, killed=sig == "SIGKILL" and not was_complete)
    got = _frames(out / "dump.drum")
    assert sorted(got) == list(range(0, LSTEPS + 1, 2000))
    k = (m.get("resumed_from") or [LSTEPS])[-1]
    ref = _frames(_split_run(data, k, tmp_path / "split", tmp_path) / "dump.drum")
    for step, cols in ref.items():
        for c, a in cols.items():
            assert np.array_equal(a, got[step][c]), (step, c)


# ---- LIGGGHTS ----------------------------------------------------------------------

GSTEPS = 600000
G_DUMP = 20000
G_CHECKPOINT = 40000


@pytest.mark.liggghts
@pytest.mark.parametrize("sig", [
    "SIGKILL",
    pytest.param("SIGTERM", marks=pytest.mark.slow),
    pytest.param("SIGINT", marks=pytest.mark.slow),
    pytest.param("SIGHUP", marks=pytest.mark.slow),
])
def test_liggghts_fault_then_resume_equals_its_own_restart(sig: str, tmp_path: Path) -> None:
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed")
    data = tiny_scene(GSTEPS, dump_every=G_DUMP, checkpoint_every=G_CHECKPOINT)
    data["outputs"]["columns"] = ["vx", "vy"]
    scene = write_scene(tmp_path / "tiny.toml", data)
    out = tmp_path / "run"
    proc = start_cli("run", str(scene), "--engine", "liggghts", "--out", str(out), "--quiet",
                     ignore_sigint=sig == "SIGINT")
    wait_for(lambda: any(k >= GSTEPS // 3 for k in sealed_restart_steps(out)), proc,
             "a sealed restart file a third into the run")
    signal_to(proc, SIGNALS[sig])
    proc.communicate(timeout=300)
    _no_engine_left(out)
    m = manifest(out)
    assert m["completed"] is False
    if sig == "SIGKILL":
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == 75
        assert m["interrupted"] == {"signal": sig, "step": m["steps"]}
        assert m["steps"] in sealed_restart_steps(out)
        assert [(r["from_step"], r["to_step"]) for r in m["runs"]] == [(0, m["steps"])]
    res = run_cli("run", "--resume", str(out), "--engine", "liggghts", "--quiet")
    assert res.returncode == 0, res.stderr
    m = manifest(out)
    assert m["completed"] is True
    assert m["steps"] == GSTEPS
    k = m["resumed_from"][-1]
    assert k >= GSTEPS // 3
    assert (m["runs"][-1]["from_step"], m["runs"][-1]["to_step"]) == (k, GSTEPS)
    check_parts(m, killed=sig == "SIGKILL")  # both parts, a killed one closed by the resume
    # every frame once, none torn
    text = (out / "dump.drum").read_text()
    assert text.count("ITEM: TIMESTEP\n") == GSTEPS // G_DUMP + 1
    got = dump_frames(out / "dump.drum")
    assert sorted(got) == list(range(0, GSTEPS + 1, G_DUMP))
    split_scene = write_scene(tmp_path / "split.toml", data)
    tpl = liggghts_split_templates(tmp_path / "tpl", k, GSTEPS, G_CHECKPOINT)
    res = run_cli("run", str(split_scene), "--engine", "liggghts", "--out",
                  str(tmp_path / "split"), "--quiet", "--templates", str(tpl))
    assert res.returncode == 0, res.stderr
    ref = dump_frames(tmp_path / "split" / "dump.drum")
    assert sorted(ref) == sorted(got)
    for step, cols in ref.items():
        for c, a in cols.items():
            assert np.array_equal(a, got[step][c]), (step, c)
