"""Preset scenes (TOML files with their unit reading in comments)."""

from __future__ import annotations

from importlib import resources

from drumgen.core.errors import DrumgenError

NAMES = ("small", "poeschel1995-spheres", "poeschel1995-clumps")


def preset_text(name: str) -> str:
    """The TOML text of preset ``name`` (comments included)."""
    if name not in NAMES:
        raise DrumgenError(f"--preset: unknown preset {name!r} (allowed: {', '.join(NAMES)})")
    return resources.files(__package__).joinpath(f"{name}.toml").read_text()


def preset_path(name: str):  # type: ignore[no-untyped-def]
    """A filesystem path of the preset file (for loading with :func:`drumgen.scene.load_scene`)."""
    if name not in NAMES:
        raise DrumgenError(f"--preset: unknown preset {name!r} (allowed: {', '.join(NAMES)})")
    return resources.files(__package__).joinpath(f"{name}.toml")
