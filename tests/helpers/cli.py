"""Builders of the hostile-input tests and others: scene dicts and files, dumps, run folders, the
CLI in-process, and the state of a folder (to check that a refused command wrote nothing)."""

from __future__ import annotations

import copy
import json
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drumgen.scene import dump_toml
from drumgen.scene.presets import preset_text


def preset_dict(name: str = "small") -> dict[str, Any]:
    """A preset scene as a fresh dict."""
    return copy.deepcopy(tomllib.loads(preset_text(name)))


_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def set_key(data: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """Set the dotted ``key`` (``grains.explicit[0].x``) to ``value`` in place, creating tables
    on the way; ``value`` = :data:`DELETE` removes the key. Returns ``data``."""
    parts = [m.group(1) if m.group(1) is not None else int(m.group(2))
             for m in _PART.finditer(key)]
    node: Any = data
    for part in parts[:-1]:
        node = node[part] if isinstance(part, int) else node.setdefault(part, {})
    last = parts[-1]
    if value is DELETE:
        node.pop(last, None)
    else:
        node[last] = value
    return data


DELETE = object()


def scene_with(changes: dict[str, Any], preset: str = "small") -> dict[str, Any]:
    """The preset with ``changes`` (dotted keys) applied."""
    data = preset_dict(preset)
    for key, value in changes.items():
        set_key(data, key, value)
    return data


def write_scene(path: Path, data: dict[str, Any]) -> Path:
    """Write a scene dict as TOML (drumgen's writer: NaN and inf as TOML's nan and inf)."""
    path.write_text(dump_toml(data))
    return path


def folder_state(root: Path) -> list[tuple[str, int, int]]:
    """Every path under ``root`` with its size and (files) modification time: equal before and
    after a command that must write nothing (a folder's own time changes when a staging folder
    came and went inside it: its contents are what counts)."""
    out = []
    for p in sorted(Path(root).rglob("*")):
        try:
            st = p.lstat()
        except OSError:
            continue
        is_file = p.is_file() and not p.is_symlink()
        out.append((str(p.relative_to(root)), st.st_size if is_file else -1,
                    st.st_mtime_ns if is_file else 0))
    return out


@dataclass
class Result:
    """What a CLI call returned and printed."""

    rc: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return self.err.splitlines()


def run_cli(argv: list[str], capsys: Any) -> Result:
    """``drumgen ARGV`` in this process (SystemExit turned into its code)."""
    from drumgen.cli import main

    capsys.readouterr()
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = int(exc.code) if isinstance(exc.code, int) else 2
    cap = capsys.readouterr()
    return Result(rc, cap.out, cap.err)


def assert_refused(res: Result, *needles: str, code: int = 2) -> None:
    """Exit ``code``, exactly one line on stderr (``error: ...``) holding every needle, and
    nothing on stdout."""
    assert res.rc == code, (res.rc, res.err, res.out)
    assert len(res.err_lines) == 1, res.err
    line = res.err_lines[0]
    assert line.startswith("error: "), line
    for needle in needles:
        assert needle in line, (needle, line)
    assert res.out == "", res.out


DUMP_COLUMNS = ("id", "type", "radius", "mass", "x", "y", "z")


def dump_text(frames: int = 2, atoms: int = 3, step_every: int = 100) -> str:
    """A small valid dump (text), ``frames`` frames of ``atoms`` spheres in a 0.01 m drum."""
    out = []
    for f in range(frames):
        out += ["ITEM: TIMESTEP", str(f * step_every), "ITEM: NUMBER OF ATOMS", str(atoms),
                "ITEM: BOX BOUNDS ff ff pp", "-0.01 0.01", "-0.01 0.01", "-0.004 0.004",
                "ITEM: ATOMS " + " ".join(DUMP_COLUMNS)]
        for a in range(atoms):
            x = -0.006 + 0.004 * a
            out.append(f"{a + 1} 1 0.001 1.047e-05 {x:.6g} {-0.008 + 1e-5 * f:.6g} 0")
    return "\n".join(out) + "\n"


def run_folder(root: Path, dump: str, *, scene: dict[str, Any] | None = None) -> Path:
    """A run directory with a scene, a manifest and one dump (for ``drumgen observe``)."""
    root.mkdir(parents=True, exist_ok=True)
    data = scene or scene_with({"drum.radius": 0.01, "grains.count": 3,
                                "outputs.observables": ["theta"]})
    write_scene(root / "scene.toml", data)
    (root / "dump.drum").write_text(dump)
    (root / "manifest.json").write_text(json.dumps({
        "engine": "reference", "completed": True, "dumps": ["dump.drum"], "wall_types": [],
        "steps": 100, "particles": 3}))
    return root
