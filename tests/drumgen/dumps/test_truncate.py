"""One truncation routine for every engine's resume: cut before a step, drop a partial frame."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.dumps.truncate import TRUNCATE_BLOCK, truncate_from


def test_truncate_from_cuts_before_the_restart_step(tmp_path: Path) -> None:
    path = tmp_path / "d.dump"
    frames = [dumps.Frame(step=s, columns={"id": np.array([1]), "x": np.array([0.5 * s])},
                          box=np.zeros((3, 2)), time=s * 1e-6) for s in (0, 100, 200, 300)]
    dumps.write(path, frames, columns=["id", "x"])
    with open(path, "a") as f:
        f.write("ITEM: TIMESTEP\n400\nITEM: NUMB")  # a partial frame of a killed run
    truncate_from(path, 200)
    with dumps.read(path) as traj:
        assert list(traj.steps) == [0, 100]


def _truncated_forward(data: bytes, step: int) -> bytes:
    """The cut as first written: the whole dump in memory, its first frame header with
    timestep >= ``step`` found from the start (the reference for the backward scan)."""
    for m in re.finditer(rb"(?m)^(?:ITEM: UNITS\n[^\n]*\n)?(?:ITEM: TIME\n[^\n]*\n)?"
                         rb"ITEM: TIMESTEP\n(\d+)\n", data):
        if int(m.group(1)) >= step:
            return data[:m.start()]
    return data


@pytest.mark.parametrize("block", [1, 7, 64, 4096, TRUNCATE_BLOCK])
def test_truncate_from_reading_backwards_cuts_where_the_whole_file_read_does(
        tmp_path: Path, block: int) -> None:
    """Dumps with and without UNITS/TIME lines before each frame, every restart step (before
    the first frame, on a frame, between frames, after the last) and a partial last frame cut
    anywhere: the backward scan in blocks of ``block`` bytes (1 byte: every header crosses a
    block boundary) leaves exactly the complete frames before the step that the whole-file
    reader finds (without a partial frame: the bytes the forward cut by headers leaves)."""
    rng = np.random.default_rng(7)
    for case in range(12):
        frames = []
        for s in range(0, 1000 * (case + 4), 1000):
            lines = []
            if case % 3 == 1:
                lines += ["ITEM: UNITS", "si"]
            if case % 3 != 0:
                lines += ["ITEM: TIME", f"{s * 2e-6:.6g}"]
            lines += ["ITEM: TIMESTEP", str(s), "ITEM: NUMBER OF ATOMS", "2",
                      "ITEM: BOX BOUNDS ff ff pp", "-1 1", "-1 1", "-0.1 0.1",
                      "ITEM: ATOMS id x"]
            lines += [f"{i} {x:.17g}" for i, x in enumerate(rng.normal(size=2), 1)]
            frames.append(("\n".join(lines) + "\n").encode())
        whole = b"".join(frames[:-1])  # steps 0 ... 1000 (case + 2)
        # a killed run's last frame, written up to any byte of it
        partial = whole + frames[-1][:int(rng.integers(1, len(frames[-1])))]
        for data in (whole, partial):
            for step in (-1, 0, 1, 999, 1000, 1500, 1000 * (case + 2), 1000 * (case + 3),
                         10 ** 6):
                path = tmp_path / "d.dump"
                path.write_bytes(data)
                want = _truncated_by_the_reader(path, step)
                if data is whole:  # no partial frame: the forward cut by headers alone
                    assert want == _truncated_forward(data, step), (case, step)
                truncate_from(path, step, block=block)
                assert path.read_bytes() == want, (case, step)



def _truncated_by_the_reader(path: Path, step: int) -> bytes:
    """The cut as the whole-file reader sees it: the frames with timestep < ``step`` that are
    complete (the scanner's entries), nothing after the last of them."""
    data = path.read_bytes()
    with dumps.read(path, warn=False) as traj:
        kept = [e for e in traj._entries or [] if e.step < step]
    return data[:kept[-1].data_end] if kept else data[:0]


def test_a_partial_last_frame_is_dropped_wherever_it_is_cut(tmp_path: Path) -> None:
    """A killed run's last frame cut at every byte, the restart step after it: the dump keeps
    exactly the complete frames before the step (what the reader's scanner finds)."""
    frames = [dumps.Frame(step=s, columns={"id": np.array([1, 2]),
                                           "x": np.array([0.5 * s, -1.0])},
                          box=np.zeros((3, 2)), time=s * 1e-6) for s in (0, 100, 200)]
    whole_path = tmp_path / "whole.dump"
    dumps.write(whole_path, frames, columns=["id", "x"])
    whole = whole_path.read_bytes()
    last = whole.rfind(b"ITEM: TIME\n")
    for k in range(last + 1, len(whole)):
        for step in (150, 200, 201, 10 ** 6):
            path = tmp_path / "d.dump"
            path.write_bytes(whole[:k])
            want = _truncated_by_the_reader(path, step)
            for block in (5, TRUNCATE_BLOCK):
                path.write_bytes(whole[:k])
                truncate_from(path, step, block=block)
                assert path.read_bytes() == want, (k, step, block)


def test_a_missing_dump_stays_missing(tmp_path: Path) -> None:
    truncate_from(tmp_path / "none.dump", 10)
    assert not (tmp_path / "none.dump").exists()
