"""drumgen.dumps writer and Frame: exact round trips, the text it writes, streaming (a killed
writer keeps its complete frames), all-or-nothing write(), and LAMMPS reading our dumps."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.dumps import DumpWriter, Frame

BOX = [[-0.05, 0.05], [-0.05, 0.05], [-1e-3, 1e-3]]
LMP = Path(sys.executable).parent / "lmp"


def _hard_doubles(n: int, seed: int = 0) -> np.ndarray:
    """Random bit patterns (every exponent) plus the awkward values: ±0, subnormals, extremes."""
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 2**64, n, dtype=np.uint64, endpoint=False).view(np.float64).copy()
    x[~np.isfinite(x)] = 1.0
    special = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
               -1.7976931348623157e308, 0.1, 1 / 3, 1e-300, 123456789012345678.0]
    x[: len(special)] = special
    return x


@pytest.mark.parametrize("name", ["exact.dump", "exact.dump.gz"])
def test_round_trip_is_bitwise(tmp_path: Path, name: str) -> None:
    n = 400
    cols = {"id": np.arange(1, n + 1), "type": np.full(n, 2), "a": _hard_doubles(n, 1),
            "b": _hard_doubles(n, 2), "c": np.random.default_rng(3).normal(size=n)}
    path = tmp_path / name
    with DumpWriter(path, list(cols)) as w:
        for step in (0, 7):
            w.write_frame(step, [[-1e-300, 1 / 3], [0.1, 0.3], [-5e-324, 0.0]], cols,
                          time=step * 1e-5)
    with dumps.read(path) as traj:
        assert traj.steps.tolist() == [0, 7]
        for frame in traj:
            for c in ("a", "b", "c"):
                # %.17g plus a correctly rounded parser: the same 64 bits back
                assert frame[c].view(np.uint64).tolist() == cols[c].view(np.uint64).tolist()
            assert frame.box.tolist() == [[-1e-300, 1 / 3], [0.1, 0.3], [-5e-324, 0.0]]
        assert traj[1].time == 7 * 1e-5  # the float written, bit for bit
    if name.endswith(".gz"):
        assert path.read_bytes()[:2] == b"\x1f\x8b"


def test_inf_and_nan_round_trip(tmp_path: Path) -> None:
    cols = {"id": [1, 2, 3], "x": [np.inf, -np.inf, np.nan]}
    path = tmp_path / "special.dump"
    dumps.write(path, [Frame(0, cols, BOX)])
    with dumps.read(path) as traj:
        x = traj[0]["x"]
    assert x[0] == np.inf
    assert x[1] == -np.inf
    assert np.isnan(x[2])


def test_written_text(tmp_path: Path) -> None:
    path = tmp_path / "text.dump"
    cols = {"id": [2, 1], "type": [1.0, 3.0], "mol": [5, 4], "radius": [0.001, 0.1],
            "x": [-0.0, 1 / 3]}
    with DumpWriter(path, ["id", "type", "mol", "radius", "x"], units="si",
                    boundary="ff ff pp") as w:
        w.write_frame(10, BOX, cols, time=1e-4)
        w.write_frame(20, BOX, cols)
    text = path.read_text()
    lines = text.splitlines()
    assert lines[:14] == [
        "ITEM: UNITS", "si", "ITEM: TIME", "0.0001", "ITEM: TIMESTEP", "10",
        "ITEM: NUMBER OF ATOMS", "2", "ITEM: BOX BOUNDS ff ff pp", "-0.050000000000000003 "
        "0.050000000000000003", "-0.050000000000000003 0.050000000000000003",
        "-0.001 0.001", "ITEM: ATOMS id type mol radius x",
        "1 3 4 0.10000000000000001 0.33333333333333331",  # sorted by id; ints as integers
    ]
    assert lines[14] == "2 1 5 0.001 -0"
    assert lines[15] == "ITEM: TIMESTEP"  # second frame: no units again, no time given
    assert text.count("ITEM: UNITS") == 1


def test_writer_input_errors(tmp_path: Path) -> None:
    path = tmp_path / "e.dump"
    with DumpWriter(path, ["id", "x"]) as w:
        with pytest.raises(ValueError, match=r"columns \['x'\] missing"):
            w.write_frame(0, BOX, {"id": [1]})
        with pytest.raises(ValueError, match=r"column 'x' has shape \(1,\) \(expected \(2,\)"):
            w.write_frame(0, BOX, {"id": [1, 2], "x": [0.5]})
        with pytest.raises(ValueError, match="column 'id' has non-integer values"):
            w.write_frame(0, BOX, {"id": [1.5], "x": [0.5]})
        with pytest.raises(ValueError, match=r"box has shape \(2, 2\)"):
            w.write_frame(0, [[0, 1], [0, 1]], {"id": [1], "x": [0.5]})
        w.write_frame(0, BOX, {"id": [1], "x": [0.5], "extra": [9]})  # extra keys ignored
    with pytest.raises(ValueError, match="closed DumpWriter"):
        w.write_frame(1, BOX, {"id": [1], "x": [0.5]})
    w.close()  # idempotent
    with pytest.raises(ValueError, match="repeated column names"):
        DumpWriter(tmp_path / "f.dump", ["id", "id"])
    with pytest.raises(ValueError, match="has spaces"):
        DumpWriter(tmp_path / "g.dump", ["id", "x y"])
    with dumps.read(path) as traj:
        assert traj.columns == ("id", "x")


def test_frame_constructor() -> None:
    f = Frame(5, {"id": np.array([3, 1, 2]), "mol": [1.0, 1.0, 2.0], "x": [0.3, 0.1, 0.2]}, BOX)
    assert f["id"].tolist() == [1, 2, 3]
    assert f["x"].tolist() == [0.1, 0.2, 0.3]  # sorted with the ids
    assert f["mol"].dtype == np.int64
    assert f.natoms == 3
    assert f.columns == ("id", "mol", "x")
    assert f.time is None
    assert f.boundary == "ff ff pp"
    with pytest.raises(ValueError, match="atom id 2 appears twice"):
        Frame(0, {"id": [2, 2], "x": [0, 1]}, BOX)
    with pytest.raises(ValueError, match="columns differ in shape"):
        Frame(0, {"id": [1, 2], "x": [0.0]}, BOX)
    with pytest.raises(ValueError, match="non-integer values"):
        Frame(0, {"type": [1.5]}, BOX)
    with pytest.raises(ValueError, match="boundary"):
        Frame(0, {"x": [0.0]}, BOX, boundary="ff ff")


def test_frame_copies_its_input() -> None:
    x = np.array([0.1, 0.2])
    f = Frame(0, {"id": [1, 2], "x": x}, BOX)
    x[0] = 99.0
    assert f["x"][0] == 0.1


def test_from_frames_and_write(tmp_path: Path) -> None:
    frames = [Frame(10 * k, {"id": [1, 2], "x": [k, -k]}, BOX, time=0.5 * k) for k in range(3)]
    traj = dumps.Trajectory.from_frames(frames)
    assert len(traj) == 3
    assert traj.steps.tolist() == [0, 10, 20]
    assert traj[-1] is frames[-1]
    assert traj.frame_at_step(10) is frames[1]
    assert traj.path is None
    traj.close()
    path = tmp_path / "from_frames.dump"
    dumps.write(path, traj)
    with dumps.read(path) as back:
        assert back.steps.tolist() == [0, 10, 20]
        assert back[2]["x"].tolist() == [2.0, -2.0]
        assert back[2].time == 1.0
    with pytest.raises(TypeError):
        dumps.Trajectory.from_frames([1, 2])  # type: ignore[list-item]


def test_write_is_all_or_nothing(tmp_path: Path) -> None:
    path = tmp_path / "keep.dump"
    path.write_text("old content\n")
    good = Frame(0, {"id": [1], "x": [0.5]}, BOX)
    bad = Frame(1, {"id": [1]}, BOX)  # lacks x
    with pytest.raises(ValueError, match=r"columns \['x'\] missing"):
        dumps.write(path, [good, bad])
    assert path.read_text() == "old content\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.dump"]  # no temporary left
    dumps.write(path, [good])
    with dumps.read(path) as traj:
        assert len(traj) == 1


def test_streaming_frames_are_readable_before_close(tmp_path: Path) -> None:
    for name in ("stream.dump", "stream.dump.gz"):
        path = tmp_path / name
        w = DumpWriter(path, ["id", "x"])
        for k in range(3):
            w.write_frame(k, BOX, {"id": [1, 2], "x": [0.1 * k, 0.2]})
            with dumps.read(path, warn=False) as traj:  # another reader, writer still open
                assert len(traj) == k + 1
                assert traj[-1]["x"].tolist() == [0.1 * k, 0.2]
        w.close()


_KILLED_WRITER = """
import os, signal, sys
import numpy as np
from drumgen.dumps import DumpWriter
w = DumpWriter(sys.argv[1], ["id", "x", "y"])
n = 2000
for k in range(4):
    w.write_frame(k * 10, [[-1, 1], [-1, 1], [-1, 1]],
                  {"id": np.arange(1, n + 1), "x": np.full(n, k / 3), "y": np.full(n, 0.25)})
os.kill(os.getpid(), signal.SIGKILL)  # no close, no atexit: a killed run
"""


@pytest.mark.parametrize("name", ["killed.dump", "killed.dump.gz"])
def test_killed_writer_keeps_complete_frames(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    proc = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(path)],
                          capture_output=True, check=False)
    assert proc.returncode == -9, proc.stderr
    with dumps.read(path, warn=False) as traj:
        assert traj.steps.tolist() == [0, 10, 20, 30]
        assert traj[-1]["x"][0] == 1.0
        # plain: ends after a whole frame; gzip: no end-of-stream marker (noted as cut)
        assert (traj.truncated is None) == (not name.endswith(".gz"))


@pytest.mark.lammps
@pytest.mark.skipif(not LMP.exists(), reason="LAMMPS (pip) not installed")
def test_lammps_reads_our_dump_exactly(tmp_path: Path) -> None:
    """LAMMPS's read_dump takes our file, and its own %.17g dump of what it read gives back
    our values bit for bit."""
    n = 7
    rng = np.random.default_rng(5)
    cols = {"id": rng.permutation(n) + 1, "type": np.ones(n, dtype=int),
            "x": rng.uniform(-0.009, 0.009, n), "y": rng.uniform(-0.009, 0.009, n),
            "z": np.zeros(n), "vx": rng.normal(0, 0.1, n), "vy": rng.normal(0, 0.1, n),
            "vz": np.zeros(n)}
    box = [[-0.01, 0.01], [-0.01, 0.01], [-0.0005, 0.0005]]
    ours = tmp_path / "ours.dump"  # read back x y vx vy: LAMMPS refuses z data in 2D
    dumps.write(ours, [Frame(100, cols, box)])
    deck = tmp_path / "in.read_dump"
    deck.write_text(
        "units si\ndimension 2\nboundary f f p\natom_style sphere\natom_modify map array\n"
        "region box block -0.01 0.01 -0.01 0.01 -0.0005 0.0005\ncreate_box 1 box\n"
        "read_dump ours.dump 100 x y vx vy box yes add keep\n"
        "write_dump all custom back.dump id type x y z vx vy vz modify sort id "
        "format float %.17g\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("OMP")}
    proc = subprocess.run([str(LMP), "-in", deck.name, "-log", "none"], cwd=tmp_path,
                          capture_output=True, text=True, env=env, check=False, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:]
    with dumps.read(ours) as a, dumps.read(tmp_path / "back.dump") as b:
        assert b[0].step == 100
        for c in ("id", "x", "y", "vx", "vy"):
            np.testing.assert_array_equal(b[0][c], a[0][c])  # bitwise: strtod is exact
        np.testing.assert_array_equal(b[0].box, a[0].box)

