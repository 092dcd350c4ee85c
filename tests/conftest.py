"""Shared fixtures: preset scenes as dicts, a writer of scene files."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest

from drumgen.scene import dump_toml
from drumgen.scene.presets import preset_text


@pytest.fixture
def small_dict() -> dict:
    """The `small` preset as a dict (a fresh copy per test)."""
    return copy.deepcopy(tomllib.loads(preset_text("small")))


@pytest.fixture
def write_scene(tmp_path: Path):
    """Write a scene dict to a TOML file and return its path."""

    def _write(data: dict, name: str = "scene.toml") -> Path:
        path = tmp_path / name
        path.write_text(dump_toml(data))
        return path

    return _write
