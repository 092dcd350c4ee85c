"""drumgen.dumps reader: the contract suite over every recorded engine dump and writer output,
what each recorded file must contain, truncation (killed runs) and bad input.

The recorded files are in tests/data/dumps (README.md there says how each was made and which
quirk it exercises); writer outputs are made here, in a temporary folder.
"""

from __future__ import annotations

import gzip
import pickle
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.dumps import DumpFormatError, DumpWriter, Frame, Trajectory

DATA = Path(__file__).resolve().parents[2] / "data" / "dumps"

#: recorded file -> (frames, atoms per frame); the decks dump every 100 steps (README.md)
RECORDED = {
    "lammps_sorted_17g.dump": (6, [6] * 6),
    "lammps_default_time_units.dump": (6, [6] * 6),
    "lammps_2d_no_z.dump": (6, [6] * 6),
    "lammps_custom_gz.lammpstrj.gz": (6, [6] * 6),
    "lammps_delete_insert.dump": (7, [6, 6, 6, 5, 5, 6, 6]),
    "lammps_truncated.dump": (5, [6] * 5),
    "liggghts_discs.dump": (5, [6, 6, 6, 7, 7]),
}


def _writer_frames(n_frames: int = 4, seed: int = 3, changing: bool = False) -> list[Frame]:
    """Synthetic frames with full-precision values, ids shuffled (the writer sorts them)."""
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(n_frames):
        n = 5 + (k % 2 if changing else 0)
        cols = {
            "id": rng.permutation(n) + 1,
            "type": rng.integers(1, 3, n),
            "mol": rng.integers(1, 4, n),
            "radius": rng.uniform(0.9e-3, 1.1e-3, n),
            "mass": rng.uniform(5e-3, 9e-3, n),
            "x": rng.uniform(-0.05, 0.05, n),
            "y": rng.uniform(-0.05, 0.05, n),
            "z": np.zeros(n),
            "vx": rng.normal(0, 0.1, n),
            "omegaz": rng.normal(0, 50, n),
        }
        box = [[-0.05, 0.05], [-0.05, 0.05], [-1e-3, 1e-3]]
        frames.append(Frame(step=100 * k, columns=cols, box=box,
                            time=None if k == 1 else 1e-5 * 100 * k))
    return frames


@pytest.fixture(scope="module")
def writer_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Dumps written by drumgen.dumps itself: plain, gzip, and a changing atom count."""
    d = tmp_path_factory.mktemp("writer")
    out = {
        "writer_plain.dump": d / "writer_plain.dump",
        "writer_gzip.dump.gz": d / "writer_gzip.dump.gz",
        "writer_changing.dump": d / "writer_changing.dump",
    }
    dumps.write(out["writer_plain.dump"], _writer_frames())
    dumps.write(out["writer_gzip.dump.gz"], _writer_frames())
    dumps.write(out["writer_changing.dump"], _writer_frames(changing=True))
    return out


ALL_FILES = [*RECORDED, "writer_plain.dump", "writer_gzip.dump.gz", "writer_changing.dump"]


@pytest.fixture(params=ALL_FILES)
def dump_path(request: pytest.FixtureRequest, writer_files: dict[str, Path]) -> Path:
    name = request.param
    return writer_files[name] if name in writer_files else DATA / name


def _read(path: Path) -> Trajectory:
    return dumps.read(path, warn=False)


def _same_frame(a: Frame, b: Frame) -> None:
    assert a.step == b.step
    assert a.columns == b.columns
    assert a.time == b.time
    np.testing.assert_array_equal(a.box, b.box)
    for c in a.columns:
        np.testing.assert_array_equal(a[c], b[c])  # bitwise: same bytes parsed the same way


# ------------------------------------------------------------------------------------------
# The contract suite
# ------------------------------------------------------------------------------------------


def test_first_and_last_frame(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        assert len(traj) >= 2
        first, last = traj[0], traj[-1]
        assert first.step == traj.steps[0]
        assert last.step == traj.steps[-1]
        _same_frame(last, traj[len(traj) - 1])


def test_jump_to_a_frame_matches_iteration(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        in_order = list(traj)
        for k in (len(traj) - 1, 0, len(traj) // 2, -2):  # backwards and forwards jumps
            _same_frame(traj[k], in_order[k])


def test_iteration_gives_every_frame(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        steps = [f.step for f in traj]
        assert len(steps) == len(traj)
        np.testing.assert_array_equal(steps, traj.steps)
        assert traj.steps.dtype == np.int64


def test_columns(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        assert traj.columns == traj[0].columns
        for k, frame in enumerate(traj):
            assert frame.natoms == traj.natoms[k]
            for c in frame.columns:
                assert c in frame
                assert frame[c].shape == (frame.natoms,)
                assert frame.get(c) is frame[c]
            assert "no_such_column" not in frame
            assert frame.get("no_such_column", 42) == 42
            with pytest.raises(KeyError, match="no_such_column"):
                frame["no_such_column"]


def test_reopen(dump_path: Path) -> None:
    traj = _read(dump_path)
    before = traj[-1]
    traj.close()
    _same_frame(traj[-1], before)  # a closed trajectory reopens the file on access
    traj.close()
    with _read(dump_path) as again:
        assert len(again) == len(traj)
        for a, b in zip(again, traj, strict=True):
            _same_frame(a, b)


def test_double_close_and_context_manager(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        traj[0]
    traj.close()
    traj.close()


def test_steps_increase(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        assert np.all(np.diff(traj.steps) > 0)


def test_ids_sorted_and_unique(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        for frame in traj:
            assert np.all(np.diff(frame["id"]) > 0)


def test_dtypes(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        for frame in traj:
            for c in frame.columns:
                expected = np.int64 if c in dumps.INT_COLUMNS else np.float64
                assert frame[c].dtype == expected, c
            assert frame.box.dtype == np.float64


def test_box_and_boundary(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        for frame in traj:
            assert frame.box.shape == (3, 2)
            assert np.all(frame.box[:, 0] < frame.box[:, 1])
            assert frame.boundary == "ff ff pp"


def test_frame_at_step(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        for k, step in enumerate(traj.steps):
            _same_frame(traj.frame_at_step(int(step)), traj[k])
        with pytest.raises(KeyError, match="no frame at step"):
            traj.frame_at_step(int(traj.steps[-1]) + 1)


def test_index_out_of_range(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        n = len(traj)
        _same_frame(traj[-n], traj[0])
        with pytest.raises(IndexError):
            traj[n]
        with pytest.raises(IndexError):
            traj[-n - 1]


def test_arrays_are_read_only(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        frame = traj[0]
        with pytest.raises(ValueError, match="read-only"):
            frame["x"][0] = 1.0


def test_as_dataframe(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        frame = traj[-1]
        df = frame.as_dataframe()
        assert tuple(df.columns) == frame.columns
        assert len(df) == frame.natoms
        for c in frame.columns:
            np.testing.assert_array_equal(df[c].to_numpy(), frame[c])


def test_slice_and_pickle(dump_path: Path) -> None:
    with _read(dump_path) as traj:
        part = traj[1:3]
        np.testing.assert_array_equal(part.steps, traj.steps[1:3])
        _same_frame(part[0], traj[1])
        clone = pickle.loads(pickle.dumps(traj))  # e.g. for worker processes
        _same_frame(clone[-1], traj[-1])
        clone.close()
        part.close()


# ------------------------------------------------------------------------------------------
# What the recorded files hold (see tests/data/dumps/README.md)
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(RECORDED))
def test_recorded_frame_and_atom_counts(name: str) -> None:
    n_frames, natoms = RECORDED[name]
    with _read(DATA / name) as traj:
        assert len(traj) == n_frames
        assert traj.natoms.tolist() == natoms
        np.testing.assert_array_equal(traj.steps, 100 * np.arange(n_frames))


def test_recorded_files_are_small() -> None:
    for name in RECORDED:
        assert (DATA / name).stat().st_size < 50_000, name


def test_default_format_unsorted_dump_matches_the_exact_one() -> None:
    """The default-format dump of the same run lists atoms out of id order and prints 6
    significant digits: after sorting it must agree with the %.17g dump to that precision."""
    raw = (DATA / "lammps_default_time_units.dump").read_text().splitlines()
    first_ids = [int(line.split()[0]) for line in raw[13:19]]  # after 13 header lines
    assert first_ids != sorted(first_ids)  # the file really is unsorted
    with _read(DATA / "lammps_default_time_units.dump") as rough, \
            _read(DATA / "lammps_sorted_17g.dump") as exact:
        for a, b in zip(rough, exact, strict=True):
            np.testing.assert_array_equal(a["id"], b["id"])
            np.testing.assert_array_equal(a["type"], b["type"])
            for c in ("radius", "x", "y", "z", "vx", "vy"):
                # %g rounds to 6 significant digits: |error| <= 0.5e-5 of the value
                np.testing.assert_allclose(a[c], b[c], rtol=5e-6, atol=0)


def test_time_and_units_sections() -> None:
    with _read(DATA / "lammps_default_time_units.dump") as traj:
        assert traj.units == "si"
        times = np.array([f.time for f in traj])
        # LAMMPS prints time = step * dt (dt = 1e-5 s) with 16 significant digits
        np.testing.assert_allclose(times, traj.steps * 1e-5, rtol=1e-15, atol=0)
        np.testing.assert_array_equal(traj.times, times)
    with _read(DATA / "lammps_sorted_17g.dump") as traj:
        assert traj.units is None
        assert traj[0].time is None
        assert np.isnan(traj.times).all()


@pytest.mark.parametrize("name", ["lammps_2d_no_z.dump", "lammps_custom_gz.lammpstrj.gz",
                                  "lammps_truncated.dump"])
def test_same_run_dumps_agree_bitwise(name: str) -> None:
    """The 2D, gzip and truncated dumps come from the run of the %.17g dump: the columns they
    share must be bit for bit the same."""
    with _read(DATA / name) as other, _read(DATA / "lammps_sorted_17g.dump") as exact:
        for a, b in zip(other, exact, strict=False):  # truncated: one frame fewer
            assert a.step == b.step
            for c in a.columns:
                np.testing.assert_array_equal(a[c], b[c])


def test_2d_dump_has_no_z() -> None:
    with _read(DATA / "lammps_2d_no_z.dump") as traj:
        assert "z" not in traj.columns
        assert {"x", "y", "vx", "vy", "omegaz"} <= set(traj.columns)


def test_gzip_detected_by_content() -> None:
    assert (DATA / "lammps_custom_gz.lammpstrj.gz").read_bytes()[:2] == b"\x1f\x8b"


def test_changed_atom_count_ids() -> None:
    with _read(DATA / "lammps_delete_insert.dump") as traj:
        ids = [f["id"].tolist() for f in traj]
    assert ids[:3] == [[1, 2, 3, 4, 5, 6]] * 3
    assert ids[3:5] == [[1, 2, 4, 5, 6]] * 2  # atom 3 deleted after step 200
    assert ids[5:] == [[1, 2, 4, 5, 6, 7]] * 2  # atom 7 created after step 400


def test_liggghts_quirks() -> None:
    raw = (DATA / "liggghts_discs.dump").read_bytes()
    assert b"tqz \n" in raw  # header line with a trailing space
    assert re.search(rb"e[+-]\d\d \n", raw)  # atom lines with a trailing space
    with _read(DATA / "liggghts_discs.dump") as traj:
        assert traj.natoms.tolist() == [6, 6, 6, 7, 7]
        frame = traj[-1]
        # LIGGGHTS granular 'set density' in 2D gives m = rho pi r^2 (docs/engines.md); printed
        # with 17 digits, computed here in float64: a few ulp apart
        np.testing.assert_allclose(frame["mass"], 2500 * np.pi * frame["radius"] ** 2,
                                   rtol=1e-15)
        assert frame["id"].tolist() == [1, 2, 3, 4, 5, 6, 7]


def test_lammps_disc_mass_rule() -> None:
    with _read(DATA / "lammps_sorted_17g.dump") as traj:
        frame = traj[0]
        # set density/disc gives m = rho pi r^2 (docs/engines.md); float64 round-off apart
        np.testing.assert_allclose(frame["mass"], 2500 * np.pi * frame["radius"] ** 2,
                                   rtol=1e-15)
        assert np.any(frame["tqz"] == 0)  # at rest at step 0 ...
        assert np.any(traj[-1]["tqz"] != 0)  # ... torques from contacts later


# ------------------------------------------------------------------------------------------
# Laziness
# ------------------------------------------------------------------------------------------


def test_frames_are_parsed_only_when_asked(tmp_path: Path) -> None:
    """A bad value in frame 0 does not stop read() or access to the frames after it: read()
    scans headers only, and traj[k] parses frame k alone."""
    text = (DATA / "lammps_sorted_17g.dump").read_text()
    lines = text.splitlines(keepends=True)
    lines[9] = lines[9].replace("0.001", "oops", 1)  # first atom line of frame 0
    bad = tmp_path / "bad_first_frame.dump"
    bad.write_text("".join(lines))
    with _read(bad) as traj, _read(DATA / "lammps_sorted_17g.dump") as good:
        assert len(traj) == 6
        _same_frame(traj[-1], good[-1])
        _same_frame(traj[3], good[3])
        with pytest.raises(DumpFormatError, match=r"bad_first_frame\.dump:10: column 'radius'"):
            traj[0]


# ------------------------------------------------------------------------------------------
# Truncated files (killed runs)
# ------------------------------------------------------------------------------------------


def test_recorded_truncated_file_warns() -> None:
    with pytest.warns(UserWarning, match=r"lammps_truncated\.dump: frame 5 \(step 500\) has 5 "
                                         r"of 6 atom lines; kept the 5 complete frames"):
        traj = dumps.read(DATA / "lammps_truncated.dump")
    assert len(traj) == 5
    assert traj.truncated is not None
    traj.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dumps.read(DATA / "lammps_truncated.dump", warn=False).close()
        dumps.read(DATA / "lammps_sorted_17g.dump").close()  # complete: no warning


def test_every_cut_of_a_dump(tmp_path: Path) -> None:
    """Cut a 3-frame dump after every byte: exactly the frames that end before the cut are
    kept; any cut that is not at a frame boundary warns."""
    full = tmp_path / "full.dump"
    frames = _writer_frames(3)
    ends = []
    with DumpWriter(full, frames[0].columns) as w:
        for f in frames:
            w.write_frame(f.step, f.box, {c: f[c] for c in f.columns}, time=f.time)
            ends.append(full.stat().st_size)
    data = full.read_bytes()
    cut_file = tmp_path / "cut.dump"
    for cut in range(len(data) + 1):
        cut_file.write_bytes(data[:cut])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            traj = dumps.read(cut_file)
        kept = sum(end <= cut for end in ends)
        assert len(traj) == kept, cut
        at_boundary = cut in ends
        assert (traj.truncated is None) == (at_boundary or cut == 0), cut
        assert (len(caught) == 0) == at_boundary, (cut, [str(w.message) for w in caught])
        if kept:
            _same_frame(traj[-1], frames[kept - 1])
        traj.close()


def test_cut_gzip_dump(tmp_path: Path) -> None:
    """A gzip dump written frame by frame (sync flush) and cut anywhere keeps the frames whose
    compressed data is complete."""
    full = tmp_path / "full.dump.gz"
    frames = _writer_frames(3)
    ends = []
    with DumpWriter(full, frames[0].columns) as w:
        for f in frames:
            w.write_frame(f.step, f.box, {c: f[c] for c in f.columns}, time=f.time)
            ends.append(full.stat().st_size)
    data = full.read_bytes()
    cut_file = tmp_path / "cut.dump.gz"
    for cut in [*ends[:-1], *range(20, len(data), 37)]:
        cut_file.write_bytes(data[:cut])
        traj = dumps.read(cut_file, warn=False)
        kept = sum(end <= cut for end in ends)
        assert len(traj) == kept, cut
        assert traj.truncated is not None  # no end-of-stream marker before the full length
        for k in range(kept):
            _same_frame(traj[k], frames[k])
        traj.close()


def test_cut_inside_header_warns(tmp_path: Path) -> None:
    text = (DATA / "lammps_sorted_17g.dump").read_text()
    cut = text.index("ITEM: BOX BOUNDS", text.index("ITEM: TIMESTEP\n100"))
    p = tmp_path / "cut_header.dump"
    p.write_text(text[:cut])
    with pytest.warns(UserWarning, match="inside the header of frame 1"):
        traj = dumps.read(p)
    assert len(traj) == 1
    traj.close()


def test_empty_file_warns(tmp_path: Path) -> None:
    p = tmp_path / "empty.dump"
    p.write_bytes(b"")
    with pytest.warns(UserWarning, match="no frames"):
        traj = dumps.read(p)
    assert len(traj) == 0
    assert traj.columns == ()
    with pytest.raises(IndexError):
        traj[0]


# ------------------------------------------------------------------------------------------
# Bad input: one-line errors naming file and line
# ------------------------------------------------------------------------------------------

HEADER = (
    "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff pp\n"
    "-1 1\n-1 1\n-1 1\nITEM: ATOMS id type x y z\n"
)
GOOD_ATOMS = "1 1 0.1 0.2 0\n2 1 0.3 0.4 0\n"


def _bad(tmp_path: Path, text: str | bytes, name: str = "bad.dump") -> Path:
    p = tmp_path / name
    if isinstance(text, str):
        p.write_text(text)
    else:
        p.write_bytes(text)
    return p


def _read_all(path: Path) -> None:
    with dumps.read(path, warn=False) as traj:
        for _ in traj:
            pass


def _error(path: Path, access: bool = False) -> DumpFormatError:
    with pytest.raises(DumpFormatError) as info:
        _read_all(path) if access else dumps.read(path, warn=False)
    err = info.value
    assert "\n" not in str(err)  # one line
    assert str(err).startswith(f"{path}:{err.line}: ")
    assert str(err).endswith(")")  # "(what was expected)"
    assert isinstance(err, ValueError)
    return err


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("LAMMPS data file via write_data\n\n6 atoms\n", 1, "not a LAMMPS text dump"),
        ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n2\n", 3, "NUMBER OF ENTRIES"),
        ("ITEM: FOO\n0\n", 1, "unknown header item 'ITEM: FOO'"),
        ("ITEM: TIMESTEP\nabc\n", 2, "timestep 'abc' is not a number"),
        ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\ntwo\n", 4, "atom count 'two'"),
        (HEADER.replace("BOX BOUNDS ff ff pp", "BOX BOUNDS xy xz yz ff ff pp"), 5,
         "not an orthogonal box"),
        (HEADER.replace("-1 1\n-1 1\n-1 1\n", "-1 1\n-1 1 0\n-1 1\n"), 7, "have 3 values"),
        (HEADER.replace("ITEM: ATOMS id type x y z", "ITEM: ATOMS id id x y z"), 9,
         "repeated column names"),
        (HEADER.replace("ITEM: ATOMS id type x y z", "ITEM: ATOMS"), 9, "no column names"),
        (HEADER + GOOD_ATOMS + "1 1 0.5 0.6 0\n", 10, "has 3 atom lines"),
    ],
)
def test_bad_headers(tmp_path: Path, text: str, line: int, words: str) -> None:
    err = _error(_bad(tmp_path, text))
    assert err.line == line
    assert words in str(err)


@pytest.mark.parametrize(
    ("atoms", "line", "words"),
    [
        ("1 1 0.1 abc 0\n2 1 0.3 0.4 0\n", 10, "column 'y': 'abc' is not a number"),
        ("1 1 0.1 0.2 0\n2 1 0.3 0.4x 0\n", 11, "column 'y': '0.4x' is not a number"),
        ("1 1 0.1 0.2 0\n2 1 0.3 0.4\n", 11, "atom line has 4 fields"),
        ("1 1 0.1 0.2 0 7\n2 1 0.3 0.4 0\n", 10, "atom line has 6 fields"),
        ("1 1 0.1 0.2 0\n2.5 1 0.3 0.4 0\n", 11, "column 'id': 2.5 is not an integer"),
        ("2 1 0.1 0.2 0\n2 1 0.3 0.4 0\n", 11, "atom id 2 appears again (first at line 10)"),
        ("1 1 0.1 0.2 0\n\n", 11, "atom line has 0 fields"),
    ],
)
def test_bad_atom_lines(tmp_path: Path, atoms: str, line: int, words: str) -> None:
    err = _error(_bad(tmp_path, HEADER + atoms + HEADER.replace("TIMESTEP\n0", "TIMESTEP\n1")
                      + GOOD_ATOMS), access=True)
    assert err.line == line
    assert words in str(err)


def test_bad_line_in_a_later_frame(tmp_path: Path) -> None:
    second = HEADER.replace("TIMESTEP\n0", "TIMESTEP\n5") + "1 1 0.1 0.2 0\n2 1 nope 0.4 0\n"
    err = _error(_bad(tmp_path, HEADER + GOOD_ATOMS + second), access=True)
    assert err.line == 22  # frame 0: lines 1-11; frame 1: header 12-20, atoms 21-22
    assert "column 'x': 'nope'" in str(err)


def test_frame_with_missing_atom_lines_in_the_middle(tmp_path: Path) -> None:
    text = HEADER + "1 1 0.1 0.2 0\n" + HEADER.replace("TIMESTEP\n0", "TIMESTEP\n5") + GOOD_ATOMS
    p = _bad(tmp_path, text)
    traj = dumps.read(p, warn=False)
    assert len(traj) == 2
    traj[1]
    with pytest.raises(DumpFormatError, match=r"bad\.dump:10: the frame at step 0 has 1 atom "
                                              r"lines \(expected 2"):
        traj[0]


def test_nan_values_are_not_errors(tmp_path: Path) -> None:
    atoms = "1 1 nan 0.2 0\n2 1 0.3 -nan inf\n"
    with dumps.read(_bad(tmp_path, HEADER + atoms), warn=False) as traj:
        f = traj[0]
        assert np.isnan(f["x"][0])
        assert np.isnan(f["y"][1])
        assert np.isinf(f["z"][1])
        assert f["y"][0] == 0.2


def test_padded_columns_are_read(tmp_path: Path) -> None:
    """A user format with padding (several spaces between fields) takes the slower path."""
    atoms = "  1  1   0.1   0.2 0\n  2  1   0.3   0.4 0\n"
    with dumps.read(_bad(tmp_path, HEADER + atoms), warn=False) as traj:
        np.testing.assert_array_equal(traj[0]["y"], [0.2, 0.4])


def test_binary_and_corrupt_gzip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    junk = bytes(rng.integers(0, 256, 5000, dtype=np.uint8))
    err = _error(_bad(tmp_path, b"\x00\x01" + junk, "binary.dcd"))
    assert err.line == 1
    assert "not a LAMMPS text dump" in str(err)
    corrupt = gzip.compress(HEADER.encode())[:10] + junk
    err = _error(_bad(tmp_path, corrupt, "corrupt.dump.gz"))
    assert "gzip" in str(err)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        dumps.read(tmp_path / "nope.dump")


def test_non_increasing_steps_warn(tmp_path: Path) -> None:
    text = HEADER + GOOD_ATOMS + HEADER + GOOD_ATOMS  # two frames at step 0
    with pytest.warns(UserWarning, match="timesteps are not increasing"):
        traj = dumps.read(_bad(tmp_path, text))
    assert traj.frame_at_step(0).step == 0
    traj.close()


def test_fast_and_fallback_parsers_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    """The direct pandas C reader and read_csv give the same bits."""
    with _read(DATA / "liggghts_discs.dump") as traj:
        fast = [traj[k] for k in range(len(traj))]
    monkeypatch.setattr(dumps.parse, "_TextReader", None)
    with _read(DATA / "liggghts_discs.dump") as traj:
        for k, f in enumerate(fast):
            _same_frame(traj[k], f)
