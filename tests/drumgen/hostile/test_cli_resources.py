"""Hostile CLI arguments and resource limits: one line, exit 2, nothing written; the step
budget, memory and disk checks refuse with their figures before a run or sweep folder exists,
never refuse a deck for a cluster, and `--allow-long` lifts the budget."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers.cli import DELETE, assert_refused, folder_state, scene_with, write_scene

from drumgen.model import resources

NO_SETTLE = {"settle": DELETE}


def _scene(work: Path, **changes: object) -> str:
    write_scene(work / "s.toml", scene_with({**NO_SETTLE, **changes}))
    return "s.toml"


#: (argv after writing s.toml, text in the message)
ARGS = {
    "unknown-verb": (["frobnicate"], "invalid choice"),
    "no-verb": ([], "required"),
    "ranks-negative": (["run", "s.toml", "--engine", "reference", "--out", "r", "--ranks", "-1"],
                       "--ranks"),
    "ranks-two-reference": (["run", "s.toml", "--engine", "reference", "--out", "r", "--ranks",
                             "2"], "--ranks"),
    "ranks-word": (["run", "s.toml", "--engine", "lammps", "--out", "r", "--ranks", "many"],
                   "--ranks"),
    "engine-bogus": (["run", "s.toml", "--engine", "gromacs", "--out", "r"], "--engine"),
    "engine-ansi": (["run", "s.toml", "--engine", "\x1b[31mred", "--out", "r"], "\\x1b"),
    "preset-bogus": (["scene", "new", "--preset", "huge", "--out", "x.toml"], "--preset"),
    "vary-no-equals": (["sweep", "s.toml", "--vary", "drum.radius", "--out", "sw"],
                       "drum.radius"),
    "vary-word": (["sweep", "s.toml", "--vary", "drum.radius=abc", "--out", "sw"], "abc"),
    "vary-unknown-key": (["sweep", "s.toml", "--vary", "drum.nope=1,2", "--out", "sw"],
                         "drum.nope"),
    "vary-ansi-key": (["sweep", "s.toml", "--vary", "\x1b[2Jdrum=1", "--out", "sw"], "\\x1b"),
    "vary-newline-key": (["sweep", "s.toml", "--vary", "a\nb=1", "--out", "sw"], "a\\nb"),
    "vary-overflow": (["sweep", "s.toml", "--vary", "drum.radius=1e308", "--out", "sw"],
                      "drum.radius"),
    "vary-nan": (["sweep", "s.toml", "--vary", "drum.omega=nan", "--out", "sw"], "drum.omega"),
    "vary-huge-int": (["sweep", "s.toml", "--vary", "grains.count=" + "9" * 400, "--out", "sw"],
                      "grains.count"),
    "vary-froude-huge": (["sweep", "s.toml", "--vary", "froude=1e300", "--out", "sw"],
                         "drum.omega"),
    "sweep-nothing": (["sweep"], "sweep"),
    "sweep-resume-with-vary": (["sweep", "--resume", "sw", "--vary", "drum.omega=1"],
                               "--resume"),
    "run-nothing": (["run", "--engine", "reference"], "SCENE"),
    "observe-names-bogus": (["observe", "r", "--names", "nope"], "r"),
}


@pytest.mark.parametrize("case", list(ARGS))
def test_bad_arguments(case: str, cli, work: Path) -> None:
    _scene(work)
    argv, needle = ARGS[case]
    before = folder_state(work.parent)
    res = cli(*argv)
    assert_refused(res, needle)
    assert "\x1b" not in res.err
    assert folder_state(work.parent) == before


@pytest.mark.parametrize("engine", ["reference", "lammps", "liggghts"])
def test_run_beyond_the_step_budget(engine: str, cli, work: Path) -> None:
    scene = _scene(work, **{"run.duration": 300.0, "run.dt": 1e-6})
    before = folder_state(work.parent)
    res = cli("run", scene, "--engine", engine, "--out", "r")
    assert_refused(res, "s.toml: run.duration", "300000000 steps", "50000000", "--allow-long")
    assert folder_state(work.parent) == before


def test_allow_long_lifts_the_budget(cli, work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(resources, "STEP_BUDGET", 2)
    scene = _scene(work, **{"run.duration": DELETE, "run.steps": 3, "outputs.dump_every": 3,
                            "outputs.observables": []})
    res = cli("run", scene, "--engine", "reference", "--out", "r", "--quiet")
    assert_refused(res, "run.steps", "3 steps", "budget of 2")
    assert not (work / "r").exists()
    res = cli("run", scene, "--engine", "reference", "--out", "r", "--quiet", "--allow-long")
    assert res.rc == 0, res.err
    assert (work / "r" / "manifest.json").is_file()


def test_memory_refused_with_its_figures_but_a_deck_is_not(cli, work: Path,
                                                           monkeypatch) -> None:
    monkeypatch.setattr(resources, "machine_memory", lambda: 10**6)
    scene = _scene(work)
    before = folder_state(work.parent)
    res = cli("run", scene, "--engine", "lammps", "--out", "r")
    assert_refused(res, "grains.count", "memory", "200 particles", "977 kB")
    assert folder_state(work.parent) == before
    res = cli("sweep", scene, "--vary", "drum.omega=-1,-2", "--out", "sw")
    assert_refused(res, "sweep point p00", "memory")
    assert folder_state(work.parent) == before
    res = cli("deck", scene, "--engine", "lammps", "--out", "deck", "--job", "slurm")
    assert res.rc == 0, res.err
    assert (work / "deck" / "job.slurm").is_file()


def test_disk_refused_with_its_figures(cli, work: Path, monkeypatch) -> None:
    monkeypatch.setattr(resources, "free_disk", lambda path: 0)
    scene = _scene(work)
    before = folder_state(work.parent)
    res = cli("run", scene, "--engine", "reference", "--out", "r")
    assert_refused(res, "outputs.dump_every", "frames", "free at r")
    assert folder_state(work.parent) == before


def test_sweep_points_beyond_the_budget_are_refused_first(cli, work: Path) -> None:
    scene = _scene(work, **{"run.duration": 300.0, "run.dt": 1e-6})
    before = folder_state(work.parent)
    res = cli("sweep", scene, "--vary", "drum.omega=-1,-2", "--out", "sw")
    assert_refused(res, "sweep point p00", "run.duration", "--allow-long")
    assert folder_state(work.parent) == before


@pytest.mark.parametrize("preset", ["small", "poeschel1995-spheres", "poeschel1995-clumps"])
@pytest.mark.parametrize("engine", ["reference", "lammps", "liggghts"])
def test_presets_pass_the_resource_checks(preset: str, engine: str, tmp_path: Path) -> None:
    from drumgen.scene import load_scene
    from drumgen.scene.presets import preset_text

    path = tmp_path / "p.toml"
    path.write_text(preset_text(preset))
    est = resources.check(load_scene(path), engine, out=tmp_path)
    assert est.steps <= resources.STEP_BUDGET


def test_validate_and_explain_print_the_estimates(cli, work: Path) -> None:
    scene = _scene(work)
    res = cli("scene", "validate", scene)
    assert res.rc == 0, res.err
    assert "memory about" in res.out
    assert "steps 1524500" in res.out
    res = cli("scene", "explain", scene)
    assert res.rc == 0, res.err
    assert "resources (estimated cost of one run" in res.out
    assert "dumps about" in res.out


def test_estimates_are_finite_or_refused() -> None:
    with pytest.raises(resources.ResourceError, match="not a finite number"):
        resources.Estimate(engine="lammps", particles=1, steps=1, settle_steps=0, frames=1,
                           memory_bytes=float("inf"), dump_bytes=0.0)


@pytest.mark.parametrize("engine", ["reference", "lammps", "liggghts"])
def test_dt_guard_refusal_leaves_no_run_folder(engine: str, cli, work: Path) -> None:
    """The guard refuses before the run directory exists (the reference used to leave --out
    holding only scene.toml, and a rerun into it was then refused)."""
    scene = _scene(work, **{"run.dt": 1e-3})
    before = folder_state(work)
    res = cli("run", scene, "--engine", engine, "--out", "r")
    assert_refused(res, "run.dt", "critical time step")
    assert folder_state(work) == before
