"""Observing a run in segments (drumgen.observables.segments): a run whose first frames were
recorded as a segment and whose dump then holds only the later frames (a run resumed
elsewhere, repeating a few steps after its restart) gives the same observables as one pass
over all the frames, for every observable that carries its rows."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drumgen import dumps
from drumgen.core.errors import DrumgenError
from drumgen.observables import REGISTRY
from drumgen.observables.run import observe_run, record_segment
from drumgen.observables.segments import segment_dirs
from drumgen.scene import load_scene

PRESET = Path(__file__).resolve().parents[3] / "drumgen" / "scene" / "presets" / "small.toml"
N_FRAMES = 24
SPLIT = 10  # frames 0..9 recorded in the segment
REPEAT = 3  # the resumed dump starts 3 frames before the split (a restart before the stop)
NAMES = ["theta", "surface_speed", "surface_profile", "spacetime", "snapshot", "traces",
         "convection", "avalanches", "kinetic_energy"]


def _frames(synth, scene, seed: int) -> list[dumps.Frame]:  # type: ignore[no-untyped-def]
    """A bed tilted by Θ(t) = 20° + 6° sin(t) with noisy velocities (surface speeds and
    avalanches that change from frame to frame)."""
    rng = np.random.default_rng(seed)
    big_r, omega = scene.drum.radius, scene.drum.omega
    x, y = synth.hex_bed(-0.004, r=0.001, drum_radius=big_r, spacing=0.002 * (1 - 1e-3))
    out = []
    for k in range(N_FRAMES):
        tilt = math.radians(20.0 + 6.0 * math.sin(0.7 * k))
        xr, yr = synth.rotate(x, y, -tilt)
        burst = 0.05 if k % 7 == 3 else 0.002
        cols = {"id": np.arange(1, x.size + 1), "type": np.ones(x.size, dtype=int),
                "radius": np.full(x.size, 0.001),
                "mass": synth.sphere_mass(np.full(x.size, 0.001)),
                "x": xr, "y": yr, "z": np.zeros(x.size),
                "vx": -omega * yr + burst * rng.standard_normal(x.size),
                "vy": omega * xr + burst * rng.standard_normal(x.size),
                "omegaz": np.full(x.size, omega) + rng.standard_normal(x.size)}
        out.append(dumps.Frame(5000 * k, cols, synth.box(big_r)))
    return out


def _run_dir(path: Path, frames: list[dumps.Frame]) -> Path:
    path.mkdir()
    text = PRESET.read_text().replace("observables = [", f"observables = {json.dumps(NAMES)} #[")
    (path / "scene.toml").write_text(text)
    dumps.write(path / "dump.lammpstrj", frames)
    (path / "manifest.json").write_text(json.dumps(
        {"engine": "synthetic", "dumps": ["dump.lammpstrj"], "wall_types": [],
         "completed": True}))
    return path


@pytest.fixture
def runs(tmp_path: Path, synth):  # type: ignore[no-untyped-def]
    scene = load_scene(PRESET)
    frames = _frames(synth, scene, seed=7)
    whole = _run_dir(tmp_path / "whole", frames)
    split = _run_dir(tmp_path / "split", frames[:SPLIT])
    seg = record_segment(split)
    assert seg is not None
    # the resumed run: its dump repeats frames SPLIT-REPEAT .. SPLIT-1 with other values
    # (the steps after the restart run again, not bitwise), then the later frames
    redo = _frames(synth, scene, seed=99)[SPLIT - REPEAT:SPLIT]
    dumps.write(split / "dump.lammpstrj", [*redo, *frames[SPLIT:]])
    return whole, split, seg


def test_every_observable_declares_how_it_carries() -> None:
    assert {cls.name: cls.carry for cls in REGISTRY.values()
            if cls.carry not in ("rows", "windows", "last")} == {}


def test_segments_give_the_one_pass_result(runs) -> None:  # type: ignore[no-untyped-def]
    whole, split, seg = runs
    assert seg.name == f"{0:012d}-{5000 * (SPLIT - 1):012d}"
    table_w, sum_w = observe_run(whole)
    table_s, sum_s = observe_run(split)
    # the frames differ from each other (Θ swings by ±6°, the surface moves): a real test
    assert table_w["theta_deg"].max() - table_w["theta_deg"].min() > 6.0
    assert pd.read_csv(whole / "spacetime.csv")["step"].nunique() == N_FRAMES
    # the same doubles: rows are written with 17 significant digits and read back exactly
    pd.testing.assert_frame_equal(table_s, table_w, check_exact=True)
    assert sum_s["steady"] == sum_w["steady"]
    for name in ("theta", "surface_speed", "surface_profile", "spacetime", "avalanches",
                 "kinetic_energy"):
        assert sum_s["results"][name] == sum_w["results"][name], name
    for f in ("avalanches.csv", "spacetime.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(split / f), pd.read_csv(whole / f),
                                      check_exact=True)
    assert sum_s["results"]["snapshot"] == sum_w["results"]["snapshot"]  # the last frame
    assert sum_s["segments"] == [{"segment": seg.name, "steps": [0, 5000 * (SPLIT - 1)],
                                  "frames": SPLIT}]
    assert sum_s["frames_skipped_as_recorded"] == REPEAT
    assert sum_w["segments"] == []
    assert sum_w["frames_skipped_as_recorded"] == 0
    assert sum_s["n_frames"] == N_FRAMES


def test_convection_appends_each_segments_windows(runs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    _whole, split, seg = runs
    observe_run(split)
    got = pd.read_csv(split / "convection.csv")
    first = pd.read_csv(seg / "convection.windows.csv")
    # the later part alone: a run directory holding only the dump's new frames
    later = tmp_path / "later"
    shutil.copytree(split, later)
    shutil.rmtree(later / "segments")
    frames = list(dumps.read(later / "dump.lammpstrj"))[REPEAT:]
    dumps.write(later / "dump.lammpstrj", frames)
    observe_run(later)
    second = pd.read_csv(later / "convection.csv")
    want = pd.concat([first, second], ignore_index=True)
    want["window"] = np.arange(len(want))
    pd.testing.assert_frame_equal(got, want, check_dtype=False)
    assert got["step_start"].iloc[0] == 0
    assert got["step_end"].iloc[-1] == 5000 * (N_FRAMES - 1)


def test_a_second_record_takes_only_new_frames(runs) -> None:  # type: ignore[no-untyped-def]
    _whole, split, seg = runs
    second = record_segment(split)
    assert second is not None
    assert [p.name for p in segment_dirs(split)] == [seg.name, second.name]
    assert second.name == f"{5000 * SPLIT:012d}-{5000 * (N_FRAMES - 1):012d}"
    assert record_segment(split) is None  # nothing after the last recorded step
    # the dumps can go now: the segments alone observe the run (no frame left in the dump
    # after them), with the same per-frame table
    table, summary = observe_run(split)
    assert len(table) == N_FRAMES
    assert summary["frames_skipped_as_recorded"] == N_FRAMES - SPLIT + REPEAT


def test_a_segment_without_an_observable_is_refused(runs) -> None:  # type: ignore[no-untyped-def]
    _whole, split, seg = runs
    (seg / "theta.rows.csv.gz").unlink()
    with pytest.raises(DrumgenError, match="observable 'theta' not recorded"):
        observe_run(split)
