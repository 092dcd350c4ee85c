"""drumgen.dumps and MDAnalysis 2.x: a Trajectory as a Universe and a Universe (MDAnalysis's own
LAMMPSDUMP reader) as a Trajectory.

MDAnalysis stores positions, velocities and forces as float32 and shifts positions so that the
box starts at 0. float32 has a 24-bit significand: rounding |x - xlo| <= L costs at most
2**-24 L ≈ 6e-8 L, so positions are compared at 1e-7 of the box size after undoing the shift;
velocities at 2**-24 of their largest magnitude (plus one float32 ulp at zero). Columns that
stay float64 (ts.data) are compared bit for bit.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.dumps import Frame, Trajectory

mda = pytest.importorskip("MDAnalysis")

DATA = Path(__file__).resolve().parents[2] / "data" / "dumps"
POS_TOL = 1e-7  # of the box size: float32 rounding is 2**-24 ≈ 6e-8 of it
F32 = 2.0**-24  # float32 relative rounding


def _mda_dump(path: Path, **kw: object) -> object:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no dt information", mass guessing
        return mda.Universe(str(path), format="LAMMPSDUMP", **kw)


def _assert_positions(pos_shifted: np.ndarray, frame: Frame) -> None:
    box = frame.box
    lengths = box[:, 1] - box[:, 0]
    for d, c in enumerate(("x", "y", "z")):
        expected = frame[c] if c in frame else np.zeros(frame.natoms)
        got = np.asarray(pos_shifted[:, d], dtype=np.float64) + box[d, 0]
        np.testing.assert_allclose(got, expected, rtol=0, atol=POS_TOL * lengths[d])


@pytest.mark.parametrize("name", ["lammps_sorted_17g.dump", "lammps_default_time_units.dump",
                                  "lammps_custom_gz.lammpstrj.gz", "liggghts_discs.dump"])
def test_to_universe(name: str) -> None:
    with dumps.read(DATA / name) as full:
        traj = full[:3] if name.startswith("liggghts") else full  # constant atom count
        u = traj.to_universe()
        assert len(u.trajectory) == len(traj)
        assert u.atoms.n_atoms == traj[0].natoms
        np.testing.assert_array_equal(u.atoms.ids, traj[0]["id"])
        assert u.atoms.types.tolist() == [str(t) for t in traj[0]["type"]]
        np.testing.assert_array_equal(u.atoms.radii, traj[0]["radius"])
        for k, ts in enumerate(u.trajectory):
            frame = traj[k]
            assert ts.data["step"] == frame.step
            np.testing.assert_array_equal(ts.data["box"], frame.box)
            np.testing.assert_array_equal(ts.data["origin"], frame.box[:, 0])
            _assert_positions(ts.positions, frame)
            np.testing.assert_allclose(ts.dimensions[:3], frame.box[:, 1] - frame.box[:, 0],
                                       rtol=F32)
            v = np.abs(frame["vx"]).max()
            np.testing.assert_allclose(ts.velocities[:, 0], frame["vx"], rtol=0,
                                       atol=F32 * v + 1e-45)
            np.testing.assert_array_equal(ts.data["radius"], frame["radius"])  # float64 kept
            if frame.time is not None:
                assert ts.data["dump_time"] == frame.time
        # random access through MDAnalysis
        ts = u.trajectory[len(traj) - 1]
        _assert_positions(ts.positions, traj[-1])


def test_to_universe_2d_without_z() -> None:
    with dumps.read(DATA / "lammps_2d_no_z.dump") as traj:
        u = traj.to_universe()
        ts = u.trajectory[2]
        _assert_positions(ts.positions, traj[2])  # z taken as 0, shifted like x and y
        np.testing.assert_array_equal(ts.data["omegaz"], traj[2]["omegaz"])


def test_to_universe_needs_a_constant_atom_count() -> None:
    with dumps.read(DATA / "lammps_delete_insert.dump") as traj:
        with pytest.raises(ValueError, match="atom count changes"):
            traj.to_universe()
        u = traj[:3].to_universe()  # the frames before the deletion
        assert len(u.trajectory) == 3


def test_to_universe_rejects_changed_ids() -> None:
    frames = [Frame(0, {"id": [1, 2], "x": [0.0, 0.1]}, [[0, 1]] * 3),
              Frame(1, {"id": [1, 3], "x": [0.0, 0.1]}, [[0, 1]] * 3)]
    u = Trajectory.from_frames(frames).to_universe()
    with pytest.raises(ValueError, match="other atom ids than frame 0"):
        u.trajectory[1]


@pytest.mark.parametrize("name", ["lammps_sorted_17g.dump", "lammps_custom_gz.lammpstrj.gz"])
def test_from_mdanalysis_lammpsdump(name: str) -> None:
    """MDAnalysis's reader -> Trajectory: the shift undone from the file's own box. (MDAnalysis
    2.11 cannot read lammps_default_time_units.dump: it assumes a 9-line header, so the TIME
    and UNITS sections break it, and it rejects the 2D and changing-count dumps.)"""
    u = _mda_dump(DATA / name, additional_columns=["radius"])
    traj = Trajectory.from_universe(u)
    with dumps.read(DATA / name) as ours:
        assert len(traj) == len(ours)
        np.testing.assert_array_equal(traj.steps, ours.steps)
        for a, b in zip(traj, ours, strict=True):
            np.testing.assert_array_equal(a["id"], b["id"])
            np.testing.assert_array_equal(a["type"], b["type"])
            np.testing.assert_array_equal(a.box, b.box)  # read from the file: exact
            lengths = b.box[:, 1] - b.box[:, 0]
            for d, c in enumerate(("x", "y", "z")):
                np.testing.assert_allclose(a[c], b[c], rtol=0, atol=POS_TOL * lengths[d])
            np.testing.assert_array_equal(a["radius"], b["radius"])  # additional column: f64
            assert {"vx", "vy", "vz"} <= set(a.columns)


def test_from_universe_without_undoing_the_shift_is_off_by_the_box_origin() -> None:
    """The check above can fail: with origin 0 the positions are off by -xlo."""
    u = _mda_dump(DATA / "lammps_sorted_17g.dump")
    traj = Trajectory.from_universe(u, origin=[0.0, 0.0, 0.0])
    with dumps.read(DATA / "lammps_sorted_17g.dump") as ours:
        diff = traj[0]["x"] - ours[0]["x"]
        np.testing.assert_allclose(diff, -ours[0].box[0, 0], rtol=1e-6)


def test_round_trip_through_a_universe() -> None:
    with dumps.read(DATA / "lammps_sorted_17g.dump") as ours:
        back = Trajectory.from_universe(ours.to_universe())
        assert len(back) == len(ours)
        for a, b in zip(back, ours, strict=True):
            assert a.step == b.step
            np.testing.assert_array_equal(a.box, b.box)
            lengths = b.box[:, 1] - b.box[:, 0]
            for d, c in enumerate(("x", "y", "z")):
                np.testing.assert_allclose(a[c], b[c], rtol=0, atol=POS_TOL * lengths[d])
            for c in ("radius", "mass", "omegaz", "tqz", "type"):
                np.testing.assert_array_equal(a[c], b[c])  # through ts.data, untouched


@pytest.mark.filterwarnings("ignore:Reader has no dt information")  # MDAnalysis's own reader
def test_mdanalysis_reads_our_writer(tmp_path: Path) -> None:
    rng = np.random.default_rng(9)
    n = 30
    frames = [Frame(10 * k, {"id": rng.permutation(n) + 1, "type": np.ones(n, dtype=int),
                             "x": rng.uniform(-0.05, 0.05, n), "y": rng.uniform(-0.05, 0.05, n),
                             "z": np.zeros(n), "vx": rng.normal(size=n), "vy": rng.normal(size=n),
                             "vz": np.zeros(n)},
                  [[-0.05, 0.05], [-0.05, 0.05], [-1e-3, 1e-3]]) for k in range(3)]
    path = tmp_path / "ours.dump"
    dumps.write(path, frames)
    u = _mda_dump(path)
    for ts, frame in zip(u.trajectory, frames, strict=True):
        _assert_positions(ts.positions, frame)


def test_explicit_origin_for_other_readers() -> None:
    with dumps.read(DATA / "lammps_sorted_17g.dump") as ours:
        u = ours.to_universe()
        shifted = Trajectory.from_universe(u, origin=[1.0, 2.0, 3.0])
        np.testing.assert_allclose(shifted[0]["y"], ours[0]["y"] - ours[0].box[1, 0] + 2.0,
                                   rtol=0, atol=POS_TOL * 0.02)  # box 0.02 m tall


@pytest.mark.filterwarnings("error")  # no "no dt information" warnings from our reader
@pytest.mark.parametrize("name", ["lammps_default_time_units.dump", "lammps_sorted_17g.dump"])
def test_mdanalysis_analysis_over_to_universe(name: str) -> None:
    """An MDAnalysis analysis runs over the Universe: per-frame positions, the radius as a
    topology attribute, and ts.time from the dump (its time in s, else the step)."""
    from MDAnalysis.analysis.base import AnalysisFromFunction

    with dumps.read(DATA / name) as traj:
        u = traj.to_universe()
        mean_y = AnalysisFromFunction(lambda ag: ag.positions[:, 1].mean(), u.atoms).run()
        area = AnalysisFromFunction(lambda ag: np.pi * np.sum(ag.radii**2), u.atoms).run()
        for k, frame in enumerate(traj):
            ylo, yhi = frame.box[1]
            expected = np.mean(frame["y"] - ylo)
            assert abs(mean_y.results.timeseries[k] - expected) <= POS_TOL * (yhi - ylo)
            assert area.results.timeseries[k] == pytest.approx(np.pi * np.sum(frame["radius"]**2),
                                                               rel=1e-15)  # float64 round-off
        expected_times = traj.times if not np.isnan(traj.times).any() else traj.steps
        np.testing.assert_array_equal(mean_y.times, expected_times)
