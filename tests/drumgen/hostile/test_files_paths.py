"""Hostile files and paths: FIFOs, devices, folders, huge and pathological TOML, control
characters, the wrong kind of --out, unwritable places, OS errors and internal errors. Each is
one line on stderr with the documented exit code, and nothing is written."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest
from helpers.cli import DELETE, assert_refused, folder_state, scene_with, write_scene

from drumgen import cli as cli_mod
from drumgen.cli.commands import scene as scene_command
from drumgen.scene.presets import preset_text

_PRESET = preset_text("small")


def _fifo(work: Path) -> str:
    os.mkfifo(work / "fifo.toml")
    return "fifo.toml"


def _text(name: str, text: str | bytes):
    def make(work: Path) -> str:
        p = work / name
        p.write_bytes(text if isinstance(text, bytes) else text.encode())
        return name
    return make


def _folder(work: Path) -> str:
    (work / "adir").mkdir()
    return "adir"


#: scene inputs that `scene validate` must refuse: (make(work) -> path, text in the message)
SCENE_FILES = {
    "fifo": (_fifo, "not a regular file"),
    "dev-zero": (lambda w: "/dev/zero", "not a regular file"),
    "dev-null": (lambda w: "/dev/null", "not a regular file"),
    "folder": (_folder, "is a folder"),
    "missing": (lambda w: "missing.toml", "cannot read"),
    "empty": (_text("empty.toml", ""), "name: missing"),
    "binary": (_text("bin.toml", b"\xff\xfe\x00\x01garbage"), "not UTF-8"),
    "not-toml": (_text("x.toml", "this is = = not toml"), "not valid TOML"),
    "dotted-key-20000": (_text("dk.toml", "a" + ".a" * 20000 + " = 1\n"), "dotted key"),
    "dotted-key-quoted": (_text("dq.toml", '"a".' * 100 + "b = 1\n"), "dotted key"),
    "table-header-dotted": (_text("th.toml", "[" + "a." * 200 + "b]\nx = 1\n"), "dotted key"),
    "nested-arrays": (_text("na.toml", "x = " + "[" * 100_000 + "]" * 100_000 + "\n"),
                      "nested too deeply"),
    "nested-inline-tables": (_text("nt.toml", "x = " + "{a = " * 5000 + "1" + "}" * 5000),
                             "hostile"),
    "ansi-in-key": (_text("ansi.toml", '"\\u001b[31mred" = 1\n' + _PRESET), "\\x1b[31mred"),
    "newline-in-key": (_text("nl.toml", '"bad\\nkey" = 1\n' + _PRESET), "bad\\nkey"),
    "ansi-raw": (_text("raw.toml", 'name = "\x1b[31m"\n'), "\\x1b"),
    "long-key": (_text("lk.toml", "k" * 20000 + " = 1\n" + _PRESET), "unknown key"),
    "huge-int": (_text("hi.toml", _PRESET.replace("seed = 1\n", "seed = " + "9" * 4000 + "\n")),
                 "seed: input should be less than"),
    "bom": (_text("bom.toml", "\ufeffname = 'x'\n"), "not valid TOML"),
    "nul": (_text("nul.toml", "name = 'x'\x00\n"), "not valid TOML"),
}


@pytest.mark.parametrize("case", list(SCENE_FILES))
def test_scene_file_refused(case: str, cli, work: Path) -> None:
    make, needle = SCENE_FILES[case]
    path = make(work)
    before = folder_state(work.parent)
    res = cli("scene", "validate", path)
    if needle == "hostile":  # whatever the parser says, it is one line naming the file
        needle = path
    assert_refused(res, path.split("/")[-1] + ":" if not path.startswith("/") else path, needle)
    assert "\x1b" not in res.err
    assert len(res.err) < 2100
    assert folder_state(work.parent) == before


def test_scene_file_over_the_size_limit(cli, work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from drumgen.scene import loading

    monkeypatch.setattr(loading, "MAX_SCENE_BYTES", 1000)
    (work / "big.toml").write_text("# padding\n" * 200)
    res = cli("scene", "validate", "big.toml")
    assert_refused(res, "big.toml", "bytes", "1000")


def test_dotted_key_is_refused_fast(cli, work: Path) -> None:
    import time

    (work / "dk.toml").write_text("a" + ".a" * 20000 + " = 1\n")
    t0 = time.perf_counter()
    res = cli("scene", "validate", "dk.toml")
    assert time.perf_counter() - t0 < 5.0
    assert_refused(res, "dk.toml", "line 1")


def _scene(work: Path) -> str:
    write_scene(work / "s.toml", scene_with({"settle": DELETE}))
    return "s.toml"


def _file(work: Path, name: str = "afile") -> str:
    (work / name).write_text("x")
    return name


def _foreign(work: Path) -> str:
    (work / "d").mkdir()
    (work / "d" / "mine.txt").write_text("x")
    return "d"


#: wrong kinds of output paths: (argv builder(work, scene) -> argv, text in the message)
OUT_PATHS = {
    "run-out-file": (lambda w, s: ["run", s, "--engine", "reference", "--out", _file(w)],
                     "is a file"),
    "run-out-under-file": (lambda w, s: ["run", s, "--engine", "reference", "--out",
                                         _file(w) + "/sub"], "is a file"),
    "run-lammps-out-file": (lambda w, s: ["run", s, "--engine", "lammps", "--out", _file(w)],
                            "is a file"),
    "run-resume-file": (lambda w, s: ["run", "--engine", "reference", "--resume", _file(w)],
                        "is a file"),
    "run-resume-missing": (lambda w, s: ["run", "--engine", "reference", "--resume", "nope"],
                           "nope"),
    "run-no-out": (lambda w, s: ["run", s, "--engine", "reference"], "--out"),
    "run-not-a-run-dir": (lambda w, s: ["run", s, "--engine", "reference", "--out",
                                        _foreign(w)], "not a drumgen run"),
    "deck-out-file": (lambda w, s: ["deck", s, "--engine", "lammps", "--out", _file(w)],
                      "is a file"),
    "deck-out-under-file": (lambda w, s: ["deck", s, "--engine", "liggghts", "--out",
                                          _file(w) + "/d"], "is a file"),
    "deck-ranks-0": (lambda w, s: ["deck", s, "--engine", "lammps", "--out", "d", "--ranks",
                                   "0"], "--ranks"),
    "scene-new-out-dir": (lambda w, s: ["scene", "new", "--preset", "small", "--out",
                                        _folder(w)], "is a folder"),
    "scene-new-out-slash": (lambda w, s: ["scene", "new", "--preset", "small", "--out",
                                          "new/"], "is a folder"),
    "scene-new-under-file": (lambda w, s: ["scene", "new", "--preset", "small", "--out",
                                           _file(w) + "/x.toml"], "is a file"),
    "scene-new-dev-full": (lambda w, s: ["scene", "new", "--preset", "small", "--out",
                                         "/dev/full"], "not a regular file"),
    "scene-new-proc": (lambda w, s: ["scene", "new", "--preset", "small", "--out",
                                     "/proc/drumgen-x.toml"], "/proc"),
    "observe-missing": (lambda w, s: ["observe", "nope"], "nope"),
    "observe-file": (lambda w, s: ["observe", _file(w)], "afile"),
    "sweep-out-file": (lambda w, s: ["sweep", s, "--vary", "drum.omega=-1,-2", "--out",
                                     _file(w)], "afile"),
    "sweep-collect-missing": (lambda w, s: ["sweep", "collect", "nope"], "nope"),
    "sweep-status-missing": (lambda w, s: ["sweep", "status", "nope"], "nope"),
    "explain-packing-missing": (lambda w, s: ["scene", "explain", s, "--packing", "nope.dump"],
                                "nope.dump"),
    "explain-packing-dev-zero": (lambda w, s: ["scene", "explain", s, "--packing",
                                               "/dev/zero"], "not a regular file"),
    "validate-missing": (lambda w, s: ["scene", "validate", "nope.toml"], "nope.toml"),
}


@pytest.mark.parametrize("case", list(OUT_PATHS))
def test_output_path_refused(case: str, cli, work: Path) -> None:
    scene = _scene(work)
    argv = OUT_PATHS[case][0](work, scene)
    before = folder_state(work.parent)
    res = cli(*argv)
    assert_refused(res, OUT_PATHS[case][1])
    assert folder_state(work.parent) == before


def test_an_os_error_is_one_line_naming_the_path(cli, work: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """A full disk while writing: the path and the reason, exit 2, no traceback."""
    def full(path: Path, text: str) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(scene_command, "write_text", full)
    res = cli("scene", "new", "--preset", "small", "--out", "s.toml")
    assert_refused(res, "s.toml", "No space left on device")
    assert not (work / "s.toml").exists()


def test_an_os_error_without_a_path_names_the_output(cli, work: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(path: Path, text: str) -> None:
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(scene_command, "write_text", broken)
    res = cli("scene", "new", "--preset", "small", "--out", "s.toml")
    assert_refused(res, "s.toml", "Read-only file system")


def test_an_internal_error_is_one_line_with_its_own_code(cli, work: Path, tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    def bug(args: object) -> int:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(scene_command, "validate", bug)
    res = cli("scene", "validate", _scene(work))
    assert_refused(res, "internal error", "ZeroDivisionError", "traceback is in",
                   code=cli_mod.EXIT_INTERNAL)
    crash = res.err.split("traceback is in ")[1].split(" (exit")[0]
    assert "ZeroDivisionError" in Path(crash).read_text()
    assert str(tmp_path / "cache") in crash


def test_debug_prints_the_traceback(cli, work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def bug(args: object) -> int:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(scene_command, "validate", bug)
    with pytest.raises(ZeroDivisionError):
        cli("--debug", "scene", "validate", _scene(work))


def test_a_recursion_error_is_an_internal_error_not_3000_lines(cli, work: Path,
                                                               monkeypatch) -> None:
    def deep(args: object) -> int:
        return deep(args)

    monkeypatch.setattr(scene_command, "validate", deep)
    res = cli("scene", "validate", _scene(work))
    assert_refused(res, "RecursionError", code=cli_mod.EXIT_INTERNAL)


def test_a_refused_deck_leaves_an_existing_folder_as_it_was(cli, work: Path) -> None:
    (work / "deck").mkdir()
    (work / "deck" / "keep.txt").write_text("mine")
    write_scene(work / "bad.toml", scene_with({"settle": DELETE, "contact.youngs": 1e308}))
    before = folder_state(work.parent)
    res = cli("deck", "bad.toml", "--engine", "lammps", "--out", "deck")
    assert_refused(res, "bad.toml", "contact.youngs")
    assert folder_state(work.parent) == before


def test_a_deck_failing_while_rendering_leaves_nothing(cli, work: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """A failure half-way through the deck (after some files are written): --out is not
    created, no staging folder is left, nothing was printed but the error."""
    from drumgen.core.errors import DrumgenError
    from drumgen.engines.lammps import deck as lammps_deck

    real = lammps_deck.write_json

    def fail(path: Path, data: object) -> None:
        raise DrumgenError("deck value inf: not finite (contact.youngs)")

    monkeypatch.setattr(lammps_deck, "write_json", fail)
    scene = _scene(work)
    before = folder_state(work.parent)
    res = cli("deck", scene, "--engine", "lammps", "--out", "deck/sub")
    assert_refused(res, "contact.youngs")
    assert folder_state(work.parent) == before
    monkeypatch.setattr(lammps_deck, "write_json", real)
    res = cli("deck", scene, "--engine", "lammps", "--out", "deck/sub")
    assert res.rc == 0, res.err
    assert (work / "deck" / "sub" / "in.drum").is_file()
    assert "wrote deck/sub/in.drum" in res.out
    assert not [p for p in work.rglob(".drumgen-stage-*")]
