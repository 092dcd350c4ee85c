"""Fault injection while settling: ``drumgen run`` of a scene with a ``[settle]`` block is
signalled (SIGKILL, SIGTERM, SIGINT with SIGINT ignored at start as in a background job)
while its start state settles (the drum at rest, before the first step), then resumed.

Settling happens in the locked run folder, whose manifest says ``stage: "settling"`` from the
start, so the folder resumes. Nothing of a stopped settling is kept (the settled state is
written whole or not at all), so the resume settles again from scratch: each settling here
runs with its own empty settle cache, so the resume's settled start is recomputed, not reused.
The resumed run must end as the uninterrupted one:

* reference: bitwise (dump and energy ledger);
* LAMMPS and LIGGGHTS: bitwise too, since the resume starts again at step 0 (no restart file
  exists yet): it is one uninterrupted ``run N`` from the same settled start, the case the
  engines' restart guarantee (test_faults.py) reduces to when the restart's step is 0.

Settling is done by LAMMPS (the default settler) for every engine."""

from __future__ import annotations

import shutil
import signal
from pathlib import Path

import pytest
from helpers.lifecycle import (
    manifest,
    run_cli,
    settling_now,
    signal_to,
    start_cli,
    tiny_scene,
    wait_for,
    write_scene,
)

pytestmark = pytest.mark.lammps

#: Seconds of settling (a few seconds of LAMMPS: long enough to be caught while settling).
SETTLE_S = 1.0
STEPS = 2000
SIGNALS = {"SIGKILL": signal.SIGKILL, "SIGTERM": signal.SIGTERM, "SIGINT": signal.SIGINT}


def _cases(engine: str) -> list:
    out = []
    for sig in SIGNALS:
        cheap = engine == "reference" and sig == "SIGKILL"
        marks = [] if cheap else [pytest.mark.slow]
        out.append(pytest.param(sig, marks=marks, id=sig))
    return out


def _scene(base: Path) -> Path:
    data = tiny_scene(STEPS, dump_every=250, checkpoint_every=500, settle=True,
                      settle_s=SETTLE_S)
    data["outputs"]["columns"] = ["vx", "vy"]
    return write_scene(base / "tiny.toml", data)


@pytest.fixture(scope="module")
def whole(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path]]:
    """Uninterrupted runs (each engine's, made on first use), settled in their own cache."""
    base = tmp_path_factory.mktemp("whole")
    scene = _scene(base)
    made: dict[str, tuple[Path, Path]] = {}

    class Runs(dict):  # type: ignore[type-arg]
        def __missing__(self, engine: str) -> tuple[Path, Path]:
            out = base / engine
            res = run_cli("run", str(scene), "--engine", engine, "--out", str(out), "--quiet",
                          env={"DRUMGEN_CACHE": str(base / f"cache-{engine}")})
            assert res.returncode == 0, res.stderr
            self[engine] = (scene, out)
            return self[engine]

    return Runs(made)


def _fault_while_settling(engine: str, scene: Path, out: Path, sig: str, cache: Path) -> int:
    proc = start_cli("run", str(scene), "--engine", engine, "--out", str(out), "--quiet",
                     ignore_sigint=sig == "SIGINT")
    wait_for(lambda: settling_now(out, cache), proc, "settling", poll=0.01)
    signal_to(proc, SIGNALS[sig])
    proc.communicate(timeout=300)
    return proc.returncode


def _check_and_resume(engine: str, out: Path, sig: str, rc: int, cache: Path) -> dict:
    m = manifest(out)
    # the fault came while settling: no step ran, nothing settled was kept
    assert m["completed"] is False
    assert m["stage"] == "settling"
    assert m["steps"] == 0
    assert not m.get("runs")
    assert not list((cache / "settled").glob("*.dump"))
    assert not (out / "dump.drum").exists()
    if sig == "SIGKILL":
        assert rc == -signal.SIGKILL
    else:
        assert rc == 75
        assert m["interrupted"] == {"signal": sig, "step": 0, "stage": "settling"}
    run_id = m["run_id"]
    res = run_cli("run", "--resume", str(out), "--engine", engine, "--quiet")
    assert res.returncode == 0, res.stderr
    m = manifest(out)
    assert m["completed"] is True
    assert m["stage"] == "run"
    assert m["run_id"] == run_id  # the same run, started again
    assert [(r["from_step"], r["to_step"]) for r in m["runs"]] == [(0, STEPS)]
    return m


@pytest.mark.parametrize("sig", _cases("reference"))
def test_reference_fault_while_settling_then_resume_is_bitwise(
        whole: dict[str, tuple[Path, Path]], sig: str, tmp_path: Path) -> None:
    scene, ref = whole["reference"]
    out, cache = tmp_path / "run", tmp_path / "cache"  # the conftest's cache of this test
    rc = _fault_while_settling("reference", scene, out, sig, cache)
    _check_and_resume("reference", out, sig, rc, cache)
    assert (out / "dump.drum").read_bytes() == (ref / "dump.drum").read_bytes()
    assert (out / "energy.csv").read_text() == (ref / "energy.csv").read_text()


@pytest.mark.parametrize("sig", _cases("lammps"))
def test_lammps_fault_while_settling_then_resume_equals_the_whole_run(
        whole: dict[str, tuple[Path, Path]], sig: str, tmp_path: Path) -> None:
    scene, ref = whole["lammps"]
    out, cache = tmp_path / "run", tmp_path / "cache"
    rc = _fault_while_settling("lammps", scene, out, sig, cache)
    m = _check_and_resume("lammps", out, sig, rc, cache)
    assert "resumed_from" not in m  # no restart file existed: it ran again from step 0
    assert (out / "dump.drum").read_bytes() == (ref / "dump.drum").read_bytes()


@pytest.mark.liggghts
@pytest.mark.parametrize("sig", _cases("liggghts"))
def test_liggghts_fault_while_settling_then_resume_equals_the_whole_run(
        whole: dict[str, tuple[Path, Path]], sig: str, tmp_path: Path) -> None:
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed")
    scene, ref = whole["liggghts"]
    out, cache = tmp_path / "run", tmp_path / "cache"
    rc = _fault_while_settling("liggghts", scene, out, sig, cache)
    m = _check_and_resume("liggghts", out, sig, rc, cache)
    assert "resumed_from" not in m  # no restart file existed: it ran again from step 0
    assert (out / "dump.drum").read_bytes() == (ref / "dump.drum").read_bytes()
