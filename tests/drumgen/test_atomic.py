"""Outputs are written to a temporary path and moved into place: nothing half-written."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from drumgen.core.atomic import atomic_dir, atomic_path, write_text


def _write_then_fail(target: Path, text: str, *, folder: bool = False) -> None:
    if folder:
        with atomic_dir(target) as tmp:
            (tmp / "in.drum").write_text(text)
            raise RuntimeError("boom")
    with atomic_path(target) as tmp:
        tmp.write_text(text)
        raise RuntimeError("boom")


def test_failure_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError):
        _write_then_fail(target, "half")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_failure_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    write_text(target, "old")
    with pytest.raises(RuntimeError):
        _write_then_fail(target, "new")
    assert target.read_text() == "old"


def test_mode_is_that_of_an_ordinary_file(tmp_path: Path) -> None:
    write_text(tmp_path / "a.txt", "x")
    (tmp_path / "b.txt").write_text("x")
    mode = stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode)
    assert mode == stat.S_IMODE(os.stat(tmp_path / "b.txt").st_mode)


def test_atomic_dir_replaces_whole(tmp_path: Path) -> None:
    target = tmp_path / "deck"
    with atomic_dir(target) as tmp:
        (tmp / "in.drum").write_text("one")
    with pytest.raises(RuntimeError):
        _write_then_fail(target, "two", folder=True)
    assert (target / "in.drum").read_text() == "one"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deck"]
