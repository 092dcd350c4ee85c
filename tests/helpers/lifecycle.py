"""Builders for the run-lifecycle tests: a tiny scene, ``drumgen`` as a subprocess, and a
fault injector that signals it at a chosen point of its run."""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drumgen.scene import dump_toml

#: Seconds a fault test waits for a run to reach its fault point.
WAIT_S = 300.0


def tiny_scene(steps: int = 4000, *, count: int = 20, dump_every: int = 250,
               checkpoint_every: int = 500, settle: bool = False, seed: int = 3,
               settle_s: float = 0.05) -> dict:
    """20 spheres in a small turning drum with the paper's law: fast enough for the default
    suite with the reference engine (~0.5 ms a step here). ``settle``: a settling stage of
    ``settle_s`` seconds (its kinetic-energy stop never reached)."""
    contact = {"youngs": 316227.76601683796, "gamma_n": 15000.0, "gamma_s": 30000.0,
               "mu": 0.5}
    data: dict[str, Any] = {
        "name": "tiny", "seed": seed, "gravity": 9.81,
        "drum": {"radius": 0.008, "omega": -2.0, "wall": "smooth", "wall_contact": contact},
        "grains": {"model": "spheres", "count": count, "radius_mean": 0.001,
                   "radius_sd": 0.0001, "radius_truncate_sd": 2.0, "density": 2500.0,
                   "shape_2d": "sphere"},
        "contact": {"law": "paper", **contact, "normal_force_floor": "none"},
        "run": {"dt": 2e-6, "steps": steps, "checkpoint_every": checkpoint_every,
                "integrator": "verlet"},
        "outputs": {"dump_every": dump_every, "observables": ["theta"]},
    }
    if settle:
        data["settle"] = {"duration": settle_s, "ke_per_grain": 1e-30}
    return data


def write_scene(path: Path, data: dict) -> Path:
    path.write_text(dump_toml(data))
    return path


def drumgen_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "drumgen.cli", *args]


def run_cli(*args: str, timeout: float = WAIT_S, env: dict[str, str] | None = None
            ) -> subprocess.CompletedProcess[str]:
    """``drumgen ARGS`` in a subprocess (its own process: signals and locks are real);
    ``env``: variables set for it on top of this process's."""
    return subprocess.run(drumgen_cmd(*args), capture_output=True, text=True, timeout=timeout,
                          check=False, env={**os.environ, **(env or {})})


def start_cli(*args: str, ignore_sigint: bool = False) -> subprocess.Popen[str]:
    """Start ``drumgen ARGS`` with setsid (as a batch job or ``cmd &`` would be);
    ``ignore_sigint``: with SIGINT ignored, as a background job of a script starts."""
    pre = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore_sigint else None
    return subprocess.Popen(drumgen_cmd(*args), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=pre)


def wait_for(cond: Callable[[], bool], proc: subprocess.Popen[str], what: str,
             timeout: float = WAIT_S, poll: float = 0.02) -> None:
    """Wait until ``cond()``; fail if ``proc`` ends first."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        if proc.poll() is not None:
            _out, err = proc.communicate()
            raise AssertionError(f"drumgen ended before {what} (rc {proc.returncode}): {err}")
        time.sleep(poll)
    raise AssertionError(f"timed out waiting for {what}")


def last_step(dump: Path) -> int:
    """The step of the last frame header of a dump (-1: none yet)."""
    from drumgen.lifecycle.folder import last_frame_step

    if not dump.is_file():
        return -1
    got = last_frame_step(dump)
    return -1 if got is None else got


def settling_now(out: Path, cache: Path) -> bool:
    """Whether the run in ``out`` is settling now: its manifest says so and a settling deck
    in the settle cache ``cache`` has begun its steps (LAMMPS printed its thermo header)."""
    try:
        if json.loads((out / "manifest.json").read_text()).get("stage") != "settling":
            return False
    except (OSError, ValueError):
        return False
    for log in (cache / "settled").glob(".settle-*/log.lammps"):
        try:
            if "Step" in log.read_text(errors="replace"):
                return True
        except OSError:
            continue
    return False


def manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())


def signal_to(proc: subprocess.Popen[str], sig: int) -> None:
    """Signal drumgen only (not its engine's group): the lifecycle must pass it on."""
    os.kill(proc.pid, sig)


def check_parts(m: dict, *, killed: bool) -> None:
    """The manifest of a resumed, complete run records every part: each closed, the parts
    contiguous from 0 to the end, ``wall_s`` their sum and the throughput over them; a
    ``killed`` first part closed by the resume (to the step it continued from, with its
    time)."""
    runs = m["runs"]
    assert runs[0]["from_step"] == 0
    assert runs[-1]["to_step"] == m["steps"]
    assert all(r["ended"] is not None for r in runs), runs
    for a, b in itertools.pairwise(runs):
        assert a["to_step"] == b["from_step"], runs
    if killed:
        first = runs[0]
        assert first["killed"] is True
        assert first["completed"] is False
        assert first["wall_s"] > 0
        assert len(runs) == 2
    assert runs[-1]["completed"] is True
    assert m["wall_s"] == sum(r["wall_s"] for r in runs)
    steps = sum(r["to_step"] - r["from_step"] for r in runs)
    assert m["particle_steps_per_s"] == m["particles"] * steps / m["wall_s"]
def sealed_restart_steps(out: Path) -> list[int]:
    """Steps of the LIGGGHTS restart files of ``out`` that carry a seal (``.sha256``)."""
    steps = []
    for p in out.glob("restart.*.drum.sha256"):
        part = p.name.split(".")[1]
        if part.isdigit():
            steps.append(int(part))
    return sorted(steps)


def liggghts_split_templates(folder: Path, k: int, steps: int, checkpoint_every: int) -> Path:
    """A user template folder whose LIGGGHTS deck is LIGGGHTS's own restart at step ``k``:
    ``run k`` then ``run steps upto`` in one process (what a resume from step ``k`` must
    equal)."""
    user = folder / "liggghts"
    user.mkdir(parents=True, exist_ok=True)
    (user / "in.drum.j2").write_text(
        '{% extends "liggghts/base.j2" %}\n{% block run %}\n'
        f"restart {checkpoint_every} restart.*.drum\nrun {k}\nrun {steps} upto\n"
        "{% endblock %}\n")
    return folder


def dump_frames(path: Path, columns: tuple[str, ...] = ("x", "y", "vx", "vy")
                ) -> dict[int, dict[str, Any]]:
    """Every frame of a dump by step: the given columns as arrays."""
    import numpy as np

    from drumgen import dumps

    with dumps.read(path) as traj:
        return {int(f.step): {c: np.asarray(f[c]).copy() for c in columns} for f in traj}


def interrupted_run(engine: str, scene: Path, out: Path, *, at_sealed: int,
                    sig: int = signal.SIGTERM) -> subprocess.CompletedProcess[str]:
    """``drumgen run SCENE --engine ENGINE --out OUT`` signalled once a LIGGGHTS restart file
    at step ``at_sealed`` or later is sealed; returns the ended process's output."""
    proc = start_cli("run", str(scene), "--engine", engine, "--out", str(out), "--quiet")
    wait_for(lambda: any(k >= at_sealed for k in sealed_restart_steps(out)), proc,
             f"a sealed restart file at step {at_sealed} or later")
    signal_to(proc, sig)
    stdout, stderr = proc.communicate(timeout=WAIT_S)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def folder_state(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file of a folder (relative name) with its size and mtime in ns: equal before and
    after means nothing was written."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}
