"""Tier 4's statistics: Welch's test on block means, the power check, and the statuses it
gives (drumgen.crossval.tier4.evaluate), on synthetic observable series."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from drumgen.crossval import tier4


def _write(d: Path, rng: np.random.Generator, theta: float, speed: float, ke: float,
           noise: float = 1.0) -> Path:
    """An observed run directory: 400 frames, independent Gaussian noise (sd: 1 deg, 5 mm/s,
    5 % of ke; times ``noise``) around the given means."""
    d.mkdir(parents=True)
    n = 400
    t = np.linspace(0.0, 4.0, n)
    pd.DataFrame({
        "step": np.arange(n) * 2000, "time_s": t,
        "theta_deg": theta + noise * rng.normal(0.0, 1.0, n),
        "surface_speed_m_per_s": speed + noise * rng.normal(0.0, 0.005, n),
        "ke_trans_J": 0.9 * ke + noise * rng.normal(0.0, 0.05 * ke, n),
        "ke_rot_J": np.full(n, 0.1 * ke),
    }).to_csv(d / "observables.csv", index=False)
    return d


def _runs(tmp: Path, engine: tuple[float, float, float], power: tuple[float, float, float],
          noise_power: float = 1.0) -> dict[str, Path]:
    rng = np.random.default_rng(3)
    names = tier4.run_names("lammps")
    return {names["reference"]: _write(tmp / "ref", rng, 30.0, 0.08, 2e-6),
            names["engine"]: _write(tmp / "eng", rng, *engine),
            names["power"]: _write(tmp / "pow", rng, *power, noise=noise_power)}


def _status(checks: list) -> dict[str, str]:  # type: ignore[type-arg]
    return {c.name: c.status for c in checks}


def test_consistent_engine_and_distinguishable_power_run_pass(tmp_path: Path) -> None:
    """Same means (the noise is the only difference) and a mu/2 run shifted by ~10 standard
    errors: every observable passes."""
    dirs = _runs(tmp_path, (30.0, 0.08, 2e-6), (24.0, 0.055, 1.4e-6))
    checks, data = tier4.evaluate(["reference", "lammps"], dirs, {})
    assert _status(checks) == {"mean Theta": "passed", "mean surface speed": "passed",
                               "kinetic energy": "passed"}
    assert data.alpha == pytest.approx(0.05 / 3)  # Bonferroni over 3 checks
    for c in checks:
        assert c.value <= c.tolerance < c.details["power"]["t"]


def test_a_power_run_the_test_cannot_tell_apart_is_underpowered(tmp_path: Path) -> None:
    """mu/2 run with the reference's means: the test cannot flag it, so the check is
    underpowered (not passed) although the engine agrees."""
    dirs = _runs(tmp_path, (30.0, 0.08, 2e-6), (30.0, 0.08, 2e-6))
    checks, _ = tier4.evaluate(["reference", "lammps"], dirs, {})
    assert set(_status(checks).values()) == {"underpowered"}
    assert not any(c.passed for c in checks)


def test_an_inconsistent_engine_fails(tmp_path: Path) -> None:
    """An engine whose Theta is 5 deg off (~25 standard errors of the difference) fails."""
    dirs = _runs(tmp_path, (35.0, 0.08, 2e-6), (24.0, 0.055, 1.4e-6))
    checks, _ = tier4.evaluate(["reference", "lammps"], dirs, {})
    st = _status(checks)
    assert st["mean Theta"] == "failed"
    assert st["mean surface speed"] == "passed"


def test_a_failed_run_fails_its_checks(tmp_path: Path) -> None:
    dirs = _runs(tmp_path, (30.0, 0.08, 2e-6), (24.0, 0.055, 1.4e-6))
    name = tier4.run_names("lammps")["engine"]
    checks, _ = tier4.evaluate(["reference", "lammps"], dirs, {name: "LAMMPS ERROR: boom"})
    assert {c.status for c in checks} == {"failed"}
    assert "boom" in checks[0].details["error"]


def test_welch_matches_scipy() -> None:
    """welch() on two block-average results gives scipy's Welch t statistic and dof on the
    block means (the same formula)."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(1.0, 1.0, 8), rng.normal(0.0, 2.0, 8)

    def summary(x: np.ndarray) -> dict[str, float]:
        return {"mean": float(x.mean()), "se": float(x.std(ddof=1) / math.sqrt(x.size)),
                "n_blocks": x.size}

    w = tier4.welch(summary(a), summary(b), 0.05)
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert w["t"] == pytest.approx(abs(ref.statistic), rel=1e-12)  # float64 round-off
    assert w["nu"] == pytest.approx(ref.df, rel=1e-12)
    assert w["t_crit"] == pytest.approx(stats.t.ppf(0.975, ref.df), rel=1e-12)


def test_mu_halved_and_gear_refused() -> None:
    from drumgen.core.errors import DrumgenError
    from drumgen.scene import load_scene
    from drumgen.scene.presets import preset_path

    scene = load_scene(preset_path("small"))
    half = tier4.mu_halved(scene)
    assert half.contact.mu == scene.contact.mu / 2
    assert half.drum.wall_contact.mu == scene.drum.wall_contact.mu / 2
    names = [n for n, _e, _s in tier4.jobs(scene, ["reference", "lammps", "liggghts"])]
    assert names[:2] == ["reference-lammps-law", "reference-liggghts-law"]  # longest first
    assert len(names) == 6
    gear = scene.model_copy(update={"run": scene.run.model_copy(update={"integrator": "gear"})})
    with pytest.raises(DrumgenError, match="Gear-6"):
        tier4.jobs(gear, ["lammps"])


def test_tier4_liggghts_runs_write_no_restart_before_their_end() -> None:
    """LIGGGHTS rebuilds its neighbour lists at every restart step (two extra builds in
    15 000 steps of the small scene changed its dump), so tier 4's LIGGGHTS runs, which are
    never resumed, write no restart file within the run; the other runs are as the scene says."""
    from drumgen.crossval import tier4
    from drumgen.scene import load_scene

    scene = load_scene(Path(__file__).resolve().parents[3] / "validation" / "ci" / "small.toml")
    for name, engine, s in tier4.jobs(scene, ["reference", "lammps", "liggghts"]):
        if engine == "liggghts":
            assert s.run.checkpoint_every > s.run.n_steps, name
        else:
            assert s.run.checkpoint_every == scene.run.checkpoint_every, name
