"""Hostile `sweep.json`: malformed plans are one line naming the key, exit 2, in `status`,
`--resume` and `collect`, and nothing is written or run."""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import pytest
from helpers.cli import assert_refused, folder_state

SHA = "0" * 64
PLAN = {
    "kind": "drumgen-sweep", "format": 1, "base_scene": "base.toml", "base_sha256": SHA,
    "scene_name": "small", "engine": "reference", "ranks": 1, "vary": ["drum.omega=-1,-2"],
    "axes": [], "created": "2026-01-01T00:00:00+00:00",
    "points": [{
        "index": 0, "name": "p00_omega-1", "values": {"drum.omega": -1.0},
        "scene": "scenes/p00_omega-1.toml", "dir": "points/p00_omega-1", "start": "start.dump",
        "wall_types": [], "particles": 200, "steps": 1000, "dt_s": 2e-6,
        "omega_rad_per_s": -1.0, "froude": 0.0023, "sha256": SHA,
    }],
}


def _plan(**changes: object) -> dict:
    plan = copy.deepcopy(PLAN)
    for key, value in changes.items():
        node = plan
        parts = key.split("__")
        for part in parts[:-1]:
            node = node[int(part)] if isinstance(node, list) else node[part]
        last = parts[-1]
        if value is _DEL:
            del node[last]
        else:
            node[last] = value
    return plan


_DEL = object()

#: malformed plans: (sweep.json text, text in the message)
PLANS = {
    "steps-abc": (_plan(points__0__steps="abc"), "points[0].steps"),
    "steps-zero": (_plan(points__0__steps=0), "points[0].steps"),
    "steps-float": (_plan(points__0__steps=1.5), "points[0].steps"),
    "points-dict": (_plan(points={"a": 1}), "points"),
    "points-empty": (_plan(points=[]), "points"),
    "points-missing": (_plan(points=_DEL), "points"),
    "points-of-strings": (_plan(points=["p00"]), "points[0]"),
    "point-name-path": (_plan(points__0__name="../../etc"), "points[0].name"),
    "point-dir-absolute": (_plan(points__0__dir="/etc"), "points[0].dir"),
    "point-dir-up": (_plan(points__0__dir="../elsewhere"), "points[0].dir"),
    "point-scene-up": (_plan(points__0__scene="../../x.toml"), "points[0].scene"),
    "point-dt-negative": (_plan(points__0__dt_s=-1.0), "points[0].dt_s"),
    "point-index-negative": (_plan(points__0__index=-1), "points[0].index"),
    "point-values-list": (_plan(points__0__values=[1, 2]), "points[0].values"),
    "point-sha-bad": (_plan(points__0__sha256="xyz"), "points[0].sha256"),
    "point-froude-nan": (_plan(points__0__froude=float("nan")), "points[0].froude"),
    "point-duplicate": (_plan(points=[PLAN["points"][0], PLAN["points"][0]]), "appears twice"),
    "ranks-zero": (_plan(ranks=0), "ranks"),
    "ranks-string": (_plan(ranks="1"), "ranks"),
    "engine-missing": (_plan(engine=_DEL), "engine"),
    "kind-wrong": (_plan(kind="other"), "not a drumgen sweep plan"),
    "format-2": (_plan(format=2), "format"),
    "not-an-object": ([1, 2, 3], "not a drumgen sweep plan"),
}

RAW = {
    "garbage": ("{not json", "unreadable"),
    "nested": ("[" * 100_000 + "]" * 100_000, "unreadable"),
    "empty": ("", "unreadable"),
}

VERBS = {
    "status": lambda d: ["sweep", "status", d],
    "status-json": lambda d: ["sweep", "status", d, "--json"],
    "resume": lambda d: ["sweep", "--resume", d],
    "collect": lambda d: ["sweep", "collect", d],
}


def _folder(tmp_path: Path, text: str) -> Path:
    d = tmp_path / "sw"
    (d / "points").mkdir(parents=True)
    (d / "sweep.json").write_text(text)
    return d


@pytest.mark.parametrize("verb", list(VERBS))
@pytest.mark.parametrize("case", list(PLANS))
def test_malformed_plan_is_refused(case: str, verb: str, cli, tmp_path: Path) -> None:
    plan, needle = PLANS[case]
    d = _folder(tmp_path, json.dumps(plan))
    before = folder_state(tmp_path)
    res = cli(*VERBS[verb](d))
    assert_refused(res, "sweep.json", needle)
    assert folder_state(tmp_path) == before


@pytest.mark.parametrize("case", list(RAW))
def test_unreadable_plan_is_refused(case: str, cli, tmp_path: Path) -> None:
    text, needle = RAW[case]
    d = _folder(tmp_path, text)
    res = cli("sweep", "status", d)
    assert_refused(res, "sweep.json", needle)


@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_plan_that_is_not_a_file(kind: str, cli, tmp_path: Path) -> None:
    d = tmp_path / "sw"
    d.mkdir()
    if kind == "fifo":
        os.mkfifo(d / "sweep.json")
    else:
        (d / "sweep.json").mkdir()
    res = cli("sweep", "status", d)
    assert_refused(res, "sweep.json")


def test_a_good_plan_passes_the_schema(cli, tmp_path: Path) -> None:
    d = _folder(tmp_path, json.dumps(PLAN))
    res = cli("sweep", "status", d, "--json")
    assert res.rc == 0, res.err
    assert "p00_omega-1" in res.out


def test_committed_plans_pass_the_schema() -> None:
    from drumgen.sweep import plan as sweep_plan

    root = Path(__file__).resolve().parents[3] / "validation"
    plans = sorted(root.rglob("sweep.json"))
    assert plans
    for path in plans:
        sweep_plan.load(path.parent)
