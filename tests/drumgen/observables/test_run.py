"""``observe_run`` on a run directory built by hand: the ``small`` preset's scene, a manifest,
and a dump (written by drumgen.dumps) of a bed tilted by a known angle rotating rigidly with
the (clockwise) drum."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drumgen import dumps
from drumgen.core.errors import DrumgenError
from drumgen.observables import NAMES
from drumgen.observables.run import observe_run
from drumgen.scene import load_scene

PRESET = Path(__file__).resolve().parents[3] / "drumgen" / "scene" / "presets" / "small.toml"
TILT = 20.0  # deg
N_FRAMES = 8


def make_run(tmp_path: Path, synth, columns=("vx", "vy", "omegaz"), completed=True) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    (run / "scene.toml").write_text(PRESET.read_text())
    scene = load_scene(run / "scene.toml")
    big_r, omega = scene.drum.radius, scene.drum.omega
    x, y = synth.hex_bed(-0.004, r=0.001, drum_radius=big_r,
                         spacing=0.002 * (1 - 1e-3))
    frames = []
    for k in range(N_FRAMES):
        # clockwise drum: the bed is tilted clockwise by TILT, then turns rigidly with it
        xr, yr = synth.rotate(x, y, -math.radians(TILT))
        cols = {"id": np.arange(1, x.size + 1), "type": np.ones(x.size, dtype=int),
                "radius": np.full(x.size, 0.001), "mass": synth.sphere_mass(np.full(x.size, 0.001)),
                "x": xr, "y": yr, "z": np.zeros(x.size), "vx": -omega * yr, "vy": omega * xr,
                "omegaz": np.full(x.size, omega)}
        keep = {c: v for c, v in cols.items() if c in synth.BASE_COLS or c in columns}
        frames.append(dumps.Frame(5000 * k, keep, synth.box(big_r)))
    dumps.write(run / "dump.lammpstrj", frames)
    manifest = {"engine": "synthetic", "dumps": ["dump.lammpstrj"], "wall_types": [],
                "completed": completed}
    (run / "manifest.json").write_text(json.dumps(manifest))
    return run


def test_scene_observables_by_default(tmp_path, synth):
    run = make_run(tmp_path, synth)
    table, summary = observe_run(run)
    df = pd.read_csv(run / "observables.csv")
    # the small preset asks for theta, surface_speed, kinetic_energy, spacetime, snapshot
    assert list(df.columns) == ["step", "time_s", "theta_deg", "surface_speed_m_per_s",
                                "n_surface_grains", "ke_trans_J", "ke_rot_J"]
    assert len(df) == N_FRAMES
    assert df["step"].tolist() == [5000 * k for k in range(N_FRAMES)]
    np.testing.assert_allclose(df["time_s"], df["step"] * 2e-6, rtol=1e-12)
    # csv written with 10 significant digits: Θ to 1e-8 deg
    np.testing.assert_allclose(df["theta_deg"], TILT, atol=1e-8)
    assert (run / "spacetime.csv").is_file()
    assert (run / "snapshot.csv").is_file()
    for png in ("spacetime.png", "snapshot.png", "series.png"):
        assert (run / png).stat().st_size > 1000
    on_disk = json.loads((run / "summary.json").read_text())
    assert on_disk == summary
    assert summary["observables"] == ["theta", "surface_speed", "kinetic_energy", "spacetime",
                                      "snapshot"]
    assert summary["steady"]["theta_deg"]["mean"] == pytest.approx(TILT, abs=1e-9)
    assert summary["n_frames"] == N_FRAMES
    assert summary["completed"] is True
    # nothing half-written left behind (temporary files start with a dot)
    assert not [p.name for p in run.iterdir() if p.name.startswith(".")]
    assert table.shape[0] == N_FRAMES


def test_all_observables(tmp_path, synth):
    run = make_run(tmp_path, synth)
    _, summary = observe_run(run, all_=True)
    assert summary["observables"] == list(NAMES)
    assert summary["skipped"] == {}
    df = pd.read_csv(run / "observables.csv")
    for col in ("theta_deg", "surface_angle_deg", "surface_s_shape", "coordination_number",
                "sliding_fraction", "normal_force_mean_N", "ke_trans_J"):
        assert col in df.columns
    # flat tilted surface: surface angle = Θ = tilt; a rigid bed never slides
    np.testing.assert_allclose(df["surface_angle_deg"], TILT, atol=1e-6)
    assert (df["sliding_fraction"] == 0).all()
    for name in ("convection.csv", "avalanches.csv", "normal_forces_distribution.csv",
                 "traces.png", "convection.png", "theta_speed.png", "normal_forces.png"):
        assert (run / name).is_file(), name
    assert summary["results"]["avalanches"]["n_events"] == 0


def test_missing_columns(tmp_path, synth):
    run = make_run(tmp_path, synth, columns=("vx", "vy"))
    with pytest.raises(DrumgenError, match=r"sliding_fraction.*omegaz"):
        observe_run(run, names=["sliding_fraction"])
    _, summary = observe_run(run, all_=True)
    assert set(summary["skipped"]) == {"kinetic_energy", "sliding_fraction"}
    assert "omegaz" in summary["skipped"]["sliding_fraction"]


def test_bad_run_directories(tmp_path, synth):
    run = make_run(tmp_path, synth)
    with pytest.raises(DrumgenError, match="'bogus' unknown"):
        observe_run(run, names=["bogus"])
    (run / "manifest.json").write_text(json.dumps({"dumps": ["nope.txt"], "wall_types": []}))
    with pytest.raises(DrumgenError, match=r"nope\.txt"):
        observe_run(run)
    (run / "manifest.json").unlink()
    with pytest.raises(DrumgenError, match=r"manifest\.json"):
        observe_run(run)


def test_theta_against_omega_from_run_directories(tmp_path, synth):
    from drumgen.observables.steady import runs_from_dirs, theta_vs_omega

    dirs = []
    for k, omega in enumerate((-2.0608, -1.0)):
        base = tmp_path / f"p{k}"
        base.mkdir()
        run = make_run(base, synth)
        text = (run / "scene.toml").read_text().replace("omega = -2.0608", f"omega = {omega}")
        (run / "scene.toml").write_text(text)
        observe_run(run, names=["theta"])
        dirs.append(run)
    long = runs_from_dirs(dirs)
    assert set(long["omega_rad_per_s"]) == {-2.0608, -1.0}
    table, fit = theta_vs_omega(long)
    assert table["omega_rad_per_s"].tolist() == [-1.0, -2.0608]  # sorted by |Ω|
    np.testing.assert_allclose(table["theta_mean_deg"], TILT, atol=1e-8)
    assert fit["status"] == "underdetermined"  # two points: the table, no fit
