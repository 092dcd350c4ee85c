"""The manifest's parts of a run (:mod:`drumgen.engines.rundir`): opened when a part starts,
brought up to date at checkpoints, closed when it ends, and a killed part closed by the next
resume from the step it continues from and the folder's file times."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from drumgen.engines import rundir


def _manifest() -> dict:
    return {k: 0 for k in rundir.REQUIRED_KEYS} | {"particles": 10, "runs": [], "wall_s": 0.0,
                                                    "completed": False, "dumps": []}


def test_a_killed_part_is_closed_by_the_resume(tmp_path: Path) -> None:
    m = _manifest()
    rundir.open_part(tmp_path, m, from_step=0)
    part = m["runs"][0]
    assert part["ended"] is None
    assert part["completed"] is False
    assert rundir.read_manifest(tmp_path)["runs"] == m["runs"]  # recorded at once
    rundir.progress_part(tmp_path, m, step=1000, wall_s=2.0)
    assert rundir.read_manifest(tmp_path)["runs"][0]["to_step"] == 1000
    # killed after the checkpoint at 1000, last write in the folder 7 s after the start
    t0 = part["started_unix"]
    (tmp_path / "dump.drum").write_text("frames")
    for p in tmp_path.iterdir():
        os.utime(p, (t0 + 7.0, t0 + 7.0))
    (tmp_path / ".drumgen.lock").touch()  # the resume's own lock: not the part's write
    m = rundir.read_manifest(tmp_path)
    rundir.open_part(tmp_path, m, from_step=1000)
    killed, resumed = m["runs"]
    assert killed["killed"] is True
    assert killed["completed"] is False
    assert killed["to_step"] == 1000
    assert killed["wall_s"] == pytest.approx(7.0, abs=1e-6)
    assert killed["ended"] is not None
    assert resumed["from_step"] == 1000
    assert resumed["ended"] is None
    m["steps"] = 3000
    rundir.record_run(m, from_step=1000, wall_s=4.0)
    assert m["runs"][1]["completed"] is True
    assert m["runs"][1]["to_step"] == 3000
    assert len(m["runs"]) == 2
    assert m["wall_s"] == killed["wall_s"] + 4.0
    # the throughput over both parts: 3000 steps kept in 11 s
    assert rundir.throughput(m) == pytest.approx(10 * 3000 / 11.0, rel=1e-6)


def test_a_part_killed_before_its_first_checkpoint_counts_its_time(tmp_path: Path) -> None:
    m = _manifest()
    rundir.open_part(tmp_path, m, from_step=0)
    t0 = m["runs"][0]["started_unix"]
    os.utime(tmp_path / "manifest.json", (t0 + 3.0, t0 + 3.0))
    m = rundir.read_manifest(tmp_path)
    rundir.open_part(tmp_path, m, from_step=0)  # started again from 0
    assert (m["runs"][0]["from_step"], m["runs"][0]["to_step"]) == (0, 0)
    assert m["runs"][0]["wall_s"] == pytest.approx(3.0, abs=1e-6)
    assert m["wall_s"] == m["runs"][0]["wall_s"]


def test_parts_of_older_manifests_are_closed_already() -> None:
    m2 = {"steps": 20, "runs": [{"from_step": 0, "to_step": 10, "wall_s": 1.0, "ended": "x"}]}
    rundir.record_run(m2, from_step=10, wall_s=1.0)  # no open part: a new entry
    assert [(r["from_step"], r["to_step"]) for r in m2["runs"]] == [(0, 10), (10, 20)]
