"""Hostile dumps: non-numeric tokens, absurd header numbers, non-finite boxes, damaged lines;
the reader refuses each with the file and line, and `drumgen observe` prints that one line with
exit 2 and writes nothing; a NaN position is named by frame and atom."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import pytest
from helpers.cli import assert_refused, dump_text, folder_state, run_folder

from drumgen import dumps

GOOD = dump_text()
LINES = GOOD.splitlines()
# line numbers (1-based) in the two-frame, three-atom dump of helpers.dump_text
STEP, NATOMS, BOX_X, ATOMS, FIRST_ATOM = 2, 4, 6, 9, 10


def _with_line(n: int, text: str) -> str:
    lines = list(LINES)
    lines[n - 1] = text
    return "\n".join(lines) + "\n"


def _token(n: int, k: int, token: str) -> str:
    fields = LINES[n - 1].split()
    fields[k] = token
    return _with_line(n, " ".join(fields))


#: damaged dumps: (text, line of the message, text in the message)
DAMAGED = {
    "token-NA": (_token(FIRST_ATOM, 4, "NA"), FIRST_ATOM, "'NA'"),
    "token-null": (_token(FIRST_ATOM + 1, 5, "null"), FIRST_ATOM + 1, "null"),
    "token-N/A": (_token(FIRST_ATOM, 2, "N/A"), FIRST_ATOM, "N/A"),
    "token-empty-quotes": (_token(FIRST_ATOM, 4, '""'), FIRST_ATOM, "not a number"),
    "token-underscore": (_token(FIRST_ATOM, 4, "1_0"), FIRST_ATOM, "1_0"),
    "token-hex": (_token(FIRST_ATOM, 4, "0x10"), FIRST_ATOM, "0x10"),
    "token-word": (_token(FIRST_ATOM + 2, 3, "heavy"), FIRST_ATOM + 2, "heavy"),
    "token-comma": (_token(FIRST_ATOM, 4, "1,5"), FIRST_ATOM, "1,5"),
    "id-fraction": (_token(FIRST_ATOM, 0, "1.5"), FIRST_ATOM, "not an integer"),
    "id-huge": (_token(FIRST_ATOM, 0, "1e30"), FIRST_ATOM, "not an integer"),
    "id-duplicate": (_token(FIRST_ATOM + 1, 0, "1"), FIRST_ATOM + 1, "appears again"),
    "fields-short": (_with_line(FIRST_ATOM, "1 1 0.001"), FIRST_ATOM, "3 fields"),
    "fields-long": (_with_line(FIRST_ATOM, LINES[FIRST_ATOM - 1] + " 7"), FIRST_ATOM,
                    "8 fields"),
    "timestep-2^70": (_with_line(STEP, str(2**70)), STEP, "absurdly large"),
    "timestep-negative": (_with_line(STEP, "-5"), STEP, "timestep"),
    "timestep-word": (_with_line(STEP, "abc"), STEP, "timestep"),
    "timestep-float": (_with_line(STEP, "1.5"), STEP, "timestep"),
    "timestep-underscore": (_with_line(STEP, "1_000"), STEP, "timestep"),
    "natoms-2^70": (_with_line(NATOMS, str(2**70)), NATOMS, "absurdly large"),
    "natoms-huge": (_with_line(NATOMS, str(10**10)), NATOMS, "absurdly large"),
    "natoms-negative": (_with_line(NATOMS, "-3"), NATOMS, "atom count"),
    "box-nan": (_with_line(BOX_X, "nan 0.01"), BOX_X, "not finite"),
    "box-inf": (_with_line(BOX_X, "-0.01 inf"), BOX_X, "not finite"),
    "box-huge": (_with_line(BOX_X, "-1e999 0.01"), BOX_X, "not finite"),
    "box-inverted": (_with_line(BOX_X, "0.01 -0.01"), BOX_X, "lo above hi"),
    "box-one-value": (_with_line(BOX_X, "0.01"), BOX_X, "1 values"),
    "box-word": (_with_line(BOX_X, "low high"), BOX_X, "box bound"),
    "atoms-no-columns": (_with_line(ATOMS, "ITEM: ATOMS"), ATOMS, "no column names"),
    "atoms-repeated": (_with_line(ATOMS, "ITEM: ATOMS id id type radius mass x y"), ATOMS,
                       "repeated"),
    "header-unknown": (_with_line(3, "ITEM: NUMBER OF GRAINS"), 3, "unknown header item"),
    "first-line": ("hello\n" + GOOD, 1, "not a LAMMPS text dump"),
    "binary": ("\x00\x01\x02ITEM\n" + GOOD, 1, "not a LAMMPS text dump"),
    "time-nan": ("ITEM: TIME\nnan\n" + GOOD, 2, "not finite"),
    "time-word": ("ITEM: TIME\nsoon\n" + GOOD, 2, "time"),
}


def _read_all(path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        traj = dumps.read(path)
        for frame in traj:
            frame["x"]


@pytest.mark.parametrize("case", list(DAMAGED))
def test_reader_refuses_with_the_line(case: str, tmp_path: Path) -> None:
    text, line, needle = DAMAGED[case]
    path = tmp_path / "dump.drum"
    path.write_text(text)
    with pytest.raises(dumps.DumpFormatError) as info:
        _read_all(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}:{line}:"), msg
    assert needle in msg, msg


@pytest.mark.parametrize("case", ["token-NA", "timestep-2^70", "natoms-2^70", "box-nan",
                                  "id-duplicate", "token-underscore"])
def test_observe_refuses_a_damaged_dump(case: str, cli, tmp_path: Path) -> None:
    text, line, needle = DAMAGED[case]
    run = run_folder(tmp_path / "run", text)
    before = folder_state(tmp_path)
    res = cli("observe", run)
    assert_refused(res, f"dump.drum:{line}:", needle)
    assert folder_state(tmp_path) == before


@pytest.mark.parametrize(("column", "value"), [("x", "nan"), ("y", "-nan"), ("x", "inf"),
                                               ("y", "-inf")])
def test_observe_names_the_frame_and_atom_of_a_nan(column: str, value: str, cli,
                                                   tmp_path: Path) -> None:
    """A run that blew up in its second frame: a literal nan is a number the dump may hold,
    but observables of it would be NaN or empty; observe names where it is."""
    k = {"x": 4, "y": 5}[column]
    text = _token(FIRST_ATOM + 3 + 9 + 1, k, value)  # frame 1, atom 2
    run = run_folder(tmp_path / "run", text)
    before = folder_state(tmp_path)
    res = cli("observe", run)
    assert_refused(res, "frame 1 (step 100)", "atom id 2", f"has {column} = ")
    assert folder_state(tmp_path) == before


def test_reader_refuses_a_fifo_without_blocking(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "fifo.dump")
    with pytest.raises(dumps.DumpFormatError, match="not a regular file"):
        dumps.read(tmp_path / "fifo.dump")


def test_a_good_dump_still_reads(tmp_path: Path) -> None:
    path = tmp_path / "dump.drum"
    path.write_text(GOOD)
    traj = dumps.read(path)
    assert len(traj) == 2
    assert traj[1]["x"].tolist() == [-0.006, -0.002, 0.002]


def test_a_literal_nan_is_read_as_nan(tmp_path: Path) -> None:
    path = tmp_path / "dump.drum"
    path.write_text(_token(FIRST_ATOM, 4, "nan"))
    assert str(dumps.read(path)[0]["x"][0]) == "nan"
