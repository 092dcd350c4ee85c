"""``drumgen sweep status``: states, steps and the remaining cost from the points' manifests,
progress files and locks (nothing run: the manifests are written by the test)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from drumgen.cli import main
from drumgen.model.packing import make_packing
from drumgen.sweep import plan as sweep_plan
from drumgen.sweep.point import point_lock
from drumgen.sweep.status import finish_time, run_log, status


@pytest.fixture
def plan(write_scene, small_dict: dict, tmp_path: Path) -> sweep_plan.Plan:
    scene = write_scene(small_dict)
    return sweep_plan.create(scene, ["froude=1e-3,4e-3,1e-2"], "lammps", 1, tmp_path / "sw",
                             start_state=make_packing)


def _manifest(plan: sweep_plan.Plan, k: int, steps: int, wall: float, done: bool,
              failure: str | None = None, runs: list[dict] | None = None) -> None:
    d = plan.point_dir(plan.points[k])
    d.mkdir(parents=True, exist_ok=True)
    m = {"completed": done, "steps": steps, "wall_s": wall, "failure": failure}
    if runs is not None:
        m["runs"] = runs
    (d / "manifest.json").write_text(json.dumps(m))


def test_states_steps_and_time_left(plan: sweep_plan.Plan) -> None:
    p0, p1, p2 = plan.points
    n, s0, s1, s2 = int(p0["particles"]), int(p0["steps"]), int(p1["steps"]), int(p2["steps"])
    _manifest(plan, 0, s0, 10.0, done=True)
    _manifest(plan, 1, s1 // 2, 5.0, done=False)
    st = status(plan.dir, jobs=2)
    assert [q["state"] for q in st["points"]] == ["done", "partial", "new"]
    assert [q["steps"] for q in st["points"]] == [s0, s1 // 2, 0]
    rate = n * (s0 + s1 // 2) / 15.0  # particle-steps run / wall seconds of the points run
    assert st["rate_particle_steps_per_s_per_point"] == pytest.approx(rate, rel=1e-15)
    left = n * (s1 - s1 // 2 + s2)
    assert st["remaining_particle_steps"] == left
    d1, d2 = n * (s1 - s1 // 2) / rate, n * s2 / rate  # seconds left of each point
    # two slots: the two points left run side by side (float64 round-off of a few divisions)
    assert st["remaining_hours"] == pytest.approx(max(d1, d2) / 3600, rel=1e-14)
    assert st["jobs"] == 2
    # one slot: one after the other
    assert status(plan.dir, jobs=1)["remaining_hours"] == pytest.approx((d1 + d2) / 3600,
                                                                         rel=1e-14)
    assert status(plan.dir)["jobs"] == 1  # none running: at least one slot

    # a point whose lock is held is running; its progress file counts, its manifest's wall
    # time (this run's not known yet) does not change the rate
    plan.progress_path(p1).write_text(f"{s1 - 10} {s1}\n")
    with point_lock(plan, p1):
        st = status(plan.dir, jobs=2)
        assert status(plan.dir)["jobs"] == 1  # default: as many slots as points running
    assert st["points"][1]["state"] == "running"
    assert st["points"][1]["steps"] == s1 - 10
    assert st["rate_particle_steps_per_s_per_point"] == pytest.approx(rate, rel=1e-15)
    assert status(plan.dir)["points"][1]["state"] == "partial"  # lock released


def test_time_left_at_the_latest_runs_rate(plan: sweep_plan.Plan, capsys) -> None:  # type: ignore[no-untyped-def]
    """The rate of each point's latest run (its manifest's last ``runs`` entry) gives a second
    time left; manifests without ``runs`` (written before they were recorded) give none."""
    p0, p1, p2 = plan.points
    n, s0, s1, s2 = int(p0["particles"]), int(p0["steps"]), int(p1["steps"]), int(p2["steps"])
    h = min(s0, s1) // 4  # steps of each run recorded below (both points plan 4 * h or more)
    _manifest(plan, 0, 4 * h, 12.0, done=False)  # no runs recorded: not in the latest rate
    assert status(plan.dir)["rate_latest_particle_steps_per_s_per_point"] is None
    _manifest(plan, 1, 2 * h, 9.0, done=False, runs=[
        {"from_step": 0, "to_step": h, "wall_s": 6.0},  # a slower run, then a faster
        {"from_step": h, "to_step": 2 * h, "wall_s": 3.0}])
    st = status(plan.dir, jobs=1)
    latest = n * h / 3.0
    assert st["rate_latest_particle_steps_per_s_per_point"] == pytest.approx(latest, rel=1e-15)
    assert st["rate_particle_steps_per_s_per_point"] == pytest.approx(n * 6 * h / 21.0,
                                                                      rel=1e-15)
    left = n * ((s0 - 4 * h) + (s1 - 2 * h) + s2)  # one slot: the three points one by one
    # float64 round-off of a few divisions and a sum
    assert st["remaining_hours_latest"] == pytest.approx(left / latest / 3600, rel=1e-14)
    assert main(["sweep", "status", str(plan.dir)]) == 0
    assert f"each point's latest run: {latest:.3g} particle-steps/s" in capsys.readouterr().out


def test_cli_prints_a_table_or_json(plan: sweep_plan.Plan, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["sweep", "status", str(plan.dir)]) == 0
    out = capsys.readouterr().out
    assert "0 of 3 points done" in out
    assert "no point has run yet" in out
    assert main(["sweep", "status", str(plan.dir), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["counts"] == {"done": 0, "running": 0, "partial": 0, "new": 3}
    assert data["remaining_hours"] is None
    assert main(["sweep", "--resume", str(plan.dir), "--json"]) == 2
    assert "--json: only with" in capsys.readouterr().err


def test_finish_time_is_list_scheduling() -> None:
    # each duration takes the slot that frees first, in order; exact in float64 (small integers)
    assert finish_time([], 2) == 0.0
    assert finish_time([3.0, 1.0, 1.0, 1.0], 2) == 3.0  # the long one alone, the rest beside it
    assert finish_time([1.0, 1.0, 1.0], 2) == 2.0
    assert finish_time([1.0, 1.0, 1.0], 1) == 3.0
    assert finish_time([5.0], 4) == 5.0  # one point is not divided among idle slots


def test_a_point_stopped_on_a_failure_is_named(plan: sweep_plan.Plan, capsys) -> None:  # type: ignore[no-untyped-def]
    """Interrupted and failed points are both partial (resumable); the failed ones are listed
    with their failure, the interrupted ones are not."""
    s1 = int(plan.points[1]["steps"])
    _manifest(plan, 0, 100, 1.0, done=False,
              failure="interrupted (continue with drumgen run --resume)")
    _manifest(plan, 1, s1 // 2, 5.0, done=False, failure="watch: step 50: grain 3: outside")
    st = status(plan.dir)
    assert [q["state"] for q in st["points"]] == ["partial", "partial", "new"]
    assert st["stopped"] == {plan.points[1]["name"]: "watch: step 50: grain 3: outside"}
    assert main(["sweep", "status", str(plan.dir)]) == 0
    out = capsys.readouterr().out
    assert (f"{plan.points[1]['name']} stopped on a failure, not an interruption: "
            "watch: step 50: grain 3: outside") in out
    assert "stopped on a failure" not in out.replace(plan.points[1]["name"] + " stopped", "")


def test_run_log_lists_every_recorded_run(plan: sweep_plan.Plan, capsys) -> None:  # type: ignore[no-untyped-def]
    """``--runs``: one row per manifest ``runs`` entry, ordered by when it ended; a manifest
    without ``runs`` adds none, a run of no measured wall time has no rate."""
    n = int(plan.points[0]["particles"])
    _manifest(plan, 0, 100, 12.0, done=False)  # no runs recorded
    _manifest(plan, 1, 300, 9.0, done=False, runs=[
        {"from_step": 0, "to_step": 200, "wall_s": 8.0, "ended": "2026-12-23T10:00:00+00:00"},
        {"from_step": 200, "to_step": 300, "wall_s": 0.0, "ended": "2026-12-23T12:00:00+00:00"}])
    _manifest(plan, 2, 50, 2.0, done=False, runs=[
        {"from_step": 0, "to_step": 50, "wall_s": 2.0, "ended": "2026-12-23T11:00:00+00:00"}])
    rows = run_log(plan.dir)
    names = [p["name"] for p in plan.points]
    assert [(q["point"], q["from_step"], q["to_step"]) for q in rows] == [
        (names[1], 0, 200), (names[2], 0, 50), (names[1], 200, 300)]
    assert rows[0]["steps_per_s"] == 25.0  # 200 / 8, exact in float64
    assert rows[0]["particle_steps_per_s"] == 25.0 * n
    assert rows[2]["steps_per_s"] is None
    assert rows[2]["particle_steps_per_s"] is None
    assert main(["sweep", "status", str(plan.dir), "--runs"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4
    assert out[1].startswith("2026-12-23T10:00:00+00:00")
    assert out[1].split()[-1] == "25"
    assert out[3].split()[-1] == "-"
    assert main(["sweep", "status", str(plan.dir), "--runs", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == rows
    assert main(["sweep", "--resume", str(plan.dir), "--runs"]) == 2
    assert "--runs: only with" in capsys.readouterr().err


def test_run_log_of_a_sweep_that_has_not_run(plan: sweep_plan.Plan, capsys) -> None:  # type: ignore[no-untyped-def]
    assert run_log(plan.dir) == []
    assert main(["sweep", "status", str(plan.dir), "--runs"]) == 0
    assert "no point's manifest records its runs yet" in capsys.readouterr().out
