"""Fixtures of the hostile-input suite: the CLI in-process, an isolated cache, a counter of the
cases tried and handled."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # tests/: the helpers package

from helpers.cli import Result, run_cli


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Settled states and crash reports go to a folder of the test's own."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("DRUMGEN_CACHE", str(cache))
    return cache


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]):
    """``cli(*argv) -> Result``: drumgen in this process."""

    def _run(*argv: object) -> Result:
        return run_cli([str(a) for a in argv], capsys)

    return _run


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty working folder (the current directory of the command)."""
    d = tmp_path / "work"
    d.mkdir()
    monkeypatch.chdir(d)
    return d
