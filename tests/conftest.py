"""Shared fixtures: preset scenes as dicts, a writer of scene files.

The tests folder goes on ``sys.path`` so that test modules import the shared builders as
``helpers.<module>`` (``--import-mode=importlib`` adds no folder to ``sys.path`` itself).
"""

from __future__ import annotations

import copy
import sys
import tomllib
from pathlib import Path

import pytest

from drumgen.scene import dump_toml
from drumgen.scene.presets import preset_text

TESTS = Path(__file__).resolve().parent
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))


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
