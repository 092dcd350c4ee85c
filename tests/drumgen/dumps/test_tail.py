"""The dump tail: complete frames once, through the reader's own parser."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.dumps import DumpFormatError, DumpWriter
from drumgen.dumps.tail import DumpTail


def _write(path: Path, steps, n=2, append=False) -> None:  # type: ignore[no-untyped-def]
    cols = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "omegaz"]
    with DumpWriter(path, cols, append=append) as dw:
        for s in steps:
            arrays = {c: np.zeros(n) for c in cols}
            arrays["id"] = np.arange(1, n + 1)
            arrays["type"] = np.ones(n, int)
            arrays["x"] = np.array([float(s), -1.0])
            dw.write_frame(s, np.zeros((3, 2)), arrays, time=s * 1e-6)


def test_dump_tail_returns_complete_frames_once(tmp_path: Path) -> None:
    path = tmp_path / "dump.drum"
    tail = DumpTail(path)
    assert tail.new_frames() == []
    _write(path, [0, 10])
    got = tail.new_frames()
    assert [g[0] for g in got] == [0, 10]
    assert got[1][1] == pytest.approx(1e-5)
    np.testing.assert_array_equal(got[1][2]["x"], [10.0, -1.0])
    assert tail.new_frames() == []
    # a frame written in two pieces is returned only once it is complete
    _write(tmp_path / "one.drum", [20])
    blob = (tmp_path / "one.drum").read_bytes()
    with open(path, "ab") as fh:
        fh.write(blob[:-5])
    assert tail.new_frames() == []
    with open(path, "ab") as fh:
        fh.write(blob[-5:])
    assert [g[0] for g in tail.new_frames()] == [20]



def test_the_tail_gives_the_values_the_reader_gives(tmp_path: Path) -> None:
    """Trailing spaces (as LIGGGHTS writes them) and 17-digit floats: one parser for both, so
    the tail's columns equal dumps.read's exactly (deterministic: the same bytes, the same
    correctly rounded conversion)."""
    rng = np.random.default_rng(7)
    path = tmp_path / "dump.drum"
    cols = ["id", "type", "radius", "x", "y", "vx", "vy"]
    with DumpWriter(path, cols) as dw:
        for step in (0, 10, 20):
            arrays = {c: rng.normal(size=5) for c in cols}
            arrays["id"] = np.arange(1, 6)
            arrays["type"] = np.ones(5, int)
            dw.write_frame(step, np.zeros((3, 2)), arrays, time=step * 1e-6)
    path.write_text(path.read_text().replace("\n", " \n"))  # trailing spaces everywhere
    frames = DumpTail(path).new_frames()
    traj = dumps.read(path)
    assert [f[0] for f in frames] == [fr.step for fr in traj]
    for (_step, _t, cols), frame in zip(frames, traj, strict=True):
        for name, values in cols.items():
            np.testing.assert_array_equal(values, frame[name])
        assert cols["id"].dtype == np.int64


def test_a_malformed_atom_line_names_its_line(tmp_path: Path) -> None:
    path = tmp_path / "dump.drum"
    _write(path, [0])
    lines = path.read_text().splitlines(keepends=True)
    lines[-1] = "2 1 0 0 -1 0 0 0 x 0\n"  # not a number in vy
    path.write_text("".join(lines))
    with pytest.raises(DumpFormatError) as info:
        DumpTail(path).new_frames()
    assert info.value.line == len(lines)
    assert "'vy'" in str(info.value)
