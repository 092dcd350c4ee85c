"""Every engine's dump opens in the tools a user reaches for: MDAnalysis's own ``LAMMPSDUMP``
reader and OVITO (the pip package), run here on short real runs of the reference, LAMMPS and
LIGGGHTS (200 steps of the `small` preset, one frame every 100 steps, from its generated
packing). The frame's time: drumgen's dumps carry no ``ITEM: TIME`` (MDAnalysis fails on it),
the manifest says ``frame_time = "step * dt_s"``, and each reader gets the time from the step.

Tolerances: MDAnalysis stores positions as float32 (24-bit significand), so positions agree to
2**-24 of the box size after undoing its shift by the box origin (as in
test_dumps_mdanalysis.py); OVITO keeps float64 positions, compared to 4 ulp (its text parser
is not promised to round correctly), its float32 Radius to one float32 ulp (2**-23)."""

from __future__ import annotations

import json
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.dumps.frame_time import FRAME_TIME_RULE, manifest_dt
from drumgen.engines import get_engine, rundir

sys.path.insert(0, str(Path(__file__).resolve().parent / "engines"))
from helpers.lammps_scenes import scene_of

mda = pytest.importorskip("MDAnalysis")
ovito_io = pytest.importorskip("ovito.io")

F32 = 2.0**-24
STEPS, EVERY = 200, 100

ENGINES = [
    pytest.param("reference", id="reference"),
    pytest.param("lammps", marks=pytest.mark.lammps, id="lammps"),
    pytest.param("liggghts", marks=pytest.mark.liggghts, id="liggghts"),
]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return {}


def _run(engine: str, runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    if engine not in runs:
        if engine == "liggghts" and shutil.which("liggghts") is None:
            pytest.skip("Debian's liggghts is not installed")
        scene = scene_of("small", STEPS, outputs__dump_every=EVERY)
        out = tmp_path_factory.mktemp(engine) / "run"
        get_engine(engine).run(scene, out, progress=False)
        runs[engine] = out
    return runs[engine]


@pytest.mark.parametrize("engine", ENGINES)
def test_dump_opens_in_mdanalysis_ovito_and_ours_with_the_frame_time(
        engine: str, runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> None:
    out = _run(engine, runs, tmp_path_factory)
    manifest = json.loads((out / rundir.MANIFEST).read_text())
    assert manifest["frame_time"] == FRAME_TIME_RULE
    dt = manifest["dt_s"]
    dump = out / manifest["dumps"][0]
    assert b"ITEM: TIME\n" not in dump.read_bytes()
    steps = list(range(0, STEPS + 1, EVERY))

    with dumps.read(dump) as ours:
        assert list(ours.steps) == steps
        np.testing.assert_array_equal(ours.times, np.array(steps) * dt)  # same product
        frames = list(ours)
    assert [f.time for f in frames] == [s * dt for s in steps]

    # MDAnalysis's own reader; dt= is the time per step in its LAMMPSDUMP reader. A 2D dump
    # has no vz, so MDAnalysis reads no velocities: additional_columns gives vx, vy (float64).
    extra = ["vx", "vy", "radius", "omegaz"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # mass guessing from types
        u = mda.Universe(str(dump), format="LAMMPSDUMP", dt=dt, additional_columns=extra)
    assert len(u.trajectory) == len(frames)
    assert u.atoms.n_atoms == frames[0].natoms
    for ts, f in zip(u.trajectory, frames, strict=True):
        assert ts.data["step"] == f.step
        assert ts.time == f.time
        np.testing.assert_array_equal(u.atoms.ids, f["id"])
        lengths = f.box[:, 1] - f.box[:, 0]
        for d, c in enumerate("xyz"):
            got = np.asarray(ts.positions[:, d], dtype=np.float64) + f.box[d, 0]
            np.testing.assert_allclose(got, f[c], rtol=0, atol=F32 * lengths[d])
        for c in extra:
            np.testing.assert_array_equal(ts.data[c], f[c])  # float64, parsed from %.17g

    # OVITO
    pipeline = ovito_io.import_file(str(dump))
    assert pipeline.source.num_frames == len(frames)
    for k, f in enumerate(frames):
        data = pipeline.compute(k)
        assert data.attributes["Timestep"] == f.step
        assert data.attributes["Timestep"] * dt == f.time
        ids = np.asarray(data.particles.identifiers)
        order = np.argsort(ids)
        np.testing.assert_array_equal(ids[order], f["id"])
        pos = np.asarray(data.particles.positions)[order]
        for d, c in enumerate("xyz"):
            np.testing.assert_allclose(pos[:, d], f[c], rtol=4 * np.finfo(float).eps, atol=0)
        # OVITO stores Radius as float32 (within one float32 ulp, 2**-23, of the value)
        np.testing.assert_allclose(np.asarray(data.particles["Radius"])[order], f["radius"],
                                   rtol=2 * F32)


@pytest.mark.parametrize("engine", ENGINES)
def test_to_universe_gives_the_frame_interval_as_dt(
        engine: str, runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> None:
    """Trajectory.to_universe(): ts.time in s and trajectory.dt the time between frames,
    without MDAnalysis's "no dt information" warning."""
    out = _run(engine, runs, tmp_path_factory)
    manifest = json.loads((out / rundir.MANIFEST).read_text())
    with dumps.read(out / manifest["dumps"][0]) as traj:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            u = traj.to_universe()
            assert u.trajectory.dt == pytest.approx(EVERY * manifest["dt_s"], rel=1e-12)
        assert [ts.time for ts in u.trajectory] == list(traj.times)


def _dump(path: Path) -> Path:
    frame = dumps.Frame(300, {"id": [1, 2], "x": [0.0, 0.1]}, [[-1, 1]] * 3)
    dumps.write(path, [frame])
    return path


def test_frame_time_from_the_manifest_only_when_it_says_so(tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    dump = _dump(tmp_path / "run" / "dump.drum")
    with dumps.read(dump) as traj:
        assert np.isnan(traj.times).all()  # no manifest: no time
    with dumps.read(dump, dt=1e-3) as traj:
        assert traj[0].time == 300 * 1e-3
    manifest = tmp_path / "run" / "manifest.json"
    base = {"dt_s": 2e-6, "dumps": ["dump.drum"]}
    for bad in ({**base}, {**base, "frame_time": "something else"},
                {**base, "frame_time": FRAME_TIME_RULE, "dumps": ["other.drum"]},
                {**base, "frame_time": FRAME_TIME_RULE, "dt_s": "2e-6"},
                {**base, "frame_time": FRAME_TIME_RULE, "dt_s": 0}):
        manifest.write_text(json.dumps(bad))
        assert manifest_dt(dump) is None, bad
        with dumps.read(dump) as traj:
            assert traj[0].time is None
    manifest.write_text("{not json")
    assert manifest_dt(dump) is None
    manifest.write_text(json.dumps({**base, "frame_time": FRAME_TIME_RULE}))
    assert manifest_dt(dump) == 2e-6
    with dumps.read(dump) as traj:
        assert traj[0].time == 300 * 2e-6
        assert traj.times[0] == 300 * 2e-6


def test_a_dump_time_item_wins_over_the_manifest(tmp_path: Path) -> None:
    """Older run folders whose dumps carry ITEM: TIME keep their times."""
    (tmp_path / "run").mkdir()
    frame = dumps.Frame(10, {"id": [1], "x": [0.0]}, [[-1, 1]] * 3, time=0.5)
    dumps.write(tmp_path / "run" / "dump.drum", [frame])
    (tmp_path / "run" / "manifest.json").write_text(json.dumps(
        {"dt_s": 1.0, "dumps": ["dump.drum"], "frame_time": FRAME_TIME_RULE}))
    with dumps.read(tmp_path / "run" / "dump.drum") as traj:
        assert traj[0].time == 0.5
