"""Fixtures of the run-lifecycle tests: a private settle cache, a tiny scene file."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers.lifecycle import tiny_scene, write_scene


@pytest.fixture(autouse=True)
def _cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DRUMGEN_CACHE", str(tmp_path / "cache"))


@pytest.fixture
def scene_file(tmp_path: Path) -> Path:
    """A tiny scene (4000 steps, checkpoints every 500, frames every 250)."""
    return write_scene(tmp_path / "tiny.toml", tiny_scene())
