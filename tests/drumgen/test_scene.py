"""The scene schema: presets validate; every bad input is one line naming the field, exit 2."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from drumgen.cli import main
from drumgen.core.errors import SceneError
from drumgen.scene import Scene, load_scene
from drumgen.scene.presets import NAMES, preset_path


@pytest.mark.parametrize("name", NAMES)
def test_presets_validate(name: str) -> None:
    scene = load_scene(str(preset_path(name)))
    assert isinstance(scene, Scene)
    assert scene.name == name


def _set(d: dict, path: str, value) -> None:  # type: ignore[no-untyped-def]
    keys = path.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = value


def _del(d: dict, path: str) -> None:
    keys = path.split(".")
    for k in keys[:-1]:
        d = d[k]
    del d[keys[-1]]


# (description, mutation, field expected in the message)
BAD_CASES = [
    ("missing dt", lambda d: _del(d, "run.dt"), "run.dt"),
    ("dt zero", lambda d: _set(d, "run.dt", 0.0), "run.dt"),
    ("dt negative", lambda d: _set(d, "run.dt", -1e-6), "run.dt"),
    ("dt as string", lambda d: _set(d, "run.dt", "1e-6"), "run.dt"),
    ("dt nan", lambda d: _set(d, "run.dt", math.nan), "run.dt"),
    ("dt inf", lambda d: _set(d, "run.dt", math.inf), "run.dt"),
    ("unknown top key", lambda d: _set(d, "gravitty", 9.81), "gravitty"),
    ("unknown drum key", lambda d: _set(d, "drum.radious", 0.02), "drum.radious"),
    ("unknown contact key", lambda d: _set(d, "contact.gama_n", 1.0), "contact.gama_n"),
    ("negative drum radius", lambda d: _set(d, "drum.radius", -0.02), "drum.radius"),
    ("zero drum radius", lambda d: _set(d, "drum.radius", 0.0), "drum.radius"),
    ("negative grain radius", lambda d: _set(d, "grains.radius_mean", -1e-3), "grains.radius_mean"),
    ("sd >= mean", lambda d: _set(d, "grains.radius_sd", 1e-3), "grains.radius_sd"),
    ("truncation reaches zero", lambda d: (_set(d, "grains.radius_sd", 6e-4),
                                           _set(d, "grains.radius_truncate_sd", 2.0)),
     "grains.radius_truncate_sd"),
    ("too many grains", lambda d: _set(d, "grains.count", 2000), "grains.count"),
    ("count zero", lambda d: _set(d, "grains.count", 0), "grains.count"),
    ("count float", lambda d: _set(d, "grains.count", 200.0), "grains.count"),
    ("unknown model", lambda d: _set(d, "grains.model", "cubes"), "grains.model"),
    ("unknown law", lambda d: _set(d, "contact.law", "hooke"), "contact.law"),
    ("unknown integrator", lambda d: _set(d, "run.integrator", "rk4"), "run.integrator"),
    ("gear values 3", lambda d: (_set(d, "run.integrator", "gear"),
                                 _set(d, "run.gear_values", 3)), "run.gear_values"),
    ("unknown wall", lambda d: _set(d, "drum.wall", "bumpy"), "drum.wall"),
    ("name with newline", lambda d: _set(d, "name", "a\nrun 0"), "name"),
    ("name with quote", lambda d: _set(d, "name", 'a"b'), "name"),
    ("name with dollar", lambda d: _set(d, "name", "a$b"), "name"),
    ("name with ampersand", lambda d: _set(d, "name", "a&b"), "name"),
    ("name with semicolon", lambda d: _set(d, "name", "a;b"), "name"),
    ("name too long", lambda d: _set(d, "name", "a" * 65), "name"),
    ("missing name", lambda d: _del(d, "name"), "name"),
    ("seed string", lambda d: _set(d, "seed", "1"), "seed"),
    ("negative mu", lambda d: _set(d, "contact.mu", -0.5), "contact.mu"),
    ("floor unknown", lambda d: _set(d, "contact.normal_force_floor", "clamp"),
     "contact.normal_force_floor"),
    ("both duration and steps", lambda d: _set(d, "run.steps", 10), "run.duration"),
    ("disc without thickness", lambda d: _set(d, "grains.shape_2d", "disc"), "grains.thickness"),
    ("rough wall without sphere radius", lambda d: _set(d, "drum.wall", "rough"),
     "drum.wall_sphere_radius"),
    ("missing wall contact", lambda d: _del(d, "drum.wall_contact"), "drum.wall_contact"),
    ("unknown observable", lambda d: _set(d, "outputs.observables", ["theta", "vorticity"]),
     "outputs.observables[1]"),
    ("unknown dump column", lambda d: _set(d, "outputs.columns", ["vx", "x; run 0"]),
     "outputs.columns[1]"),
    ("dump_every zero", lambda d: _set(d, "outputs.dump_every", 0), "outputs.dump_every"),
    ("negative gravity", lambda d: _set(d, "gravity", -9.81), "gravity"),
    ("bonds for spheres", lambda d: _set(d, "bonds", {"alpha": 1e4}), "bonds"),
    ("too soft for the bed", lambda d: _set(d, "contact.youngs", 1.0), "contact.youngs"),
    ("explicit grain outside the drum",
     lambda d: (_del(d, "grains.count"),
                _set(d, "grains.explicit", [{"x": 0.0, "y": -0.0228, "radius": 1e-3}])),
     "grains.explicit[0]"),
    ("explicit grains overlapping",
     lambda d: (_del(d, "grains.count"),
                _set(d, "grains.explicit", [{"x": 0.0, "y": 0.0, "radius": 1e-3},
                                            {"x": 0.0015, "y": 0.0, "radius": 1e-3}])),
     "grains.explicit[1]"),
    ("effects switch not bool", lambda d: _set(d, "effects.friction", "no"), "effects.friction"),
    ("wrong type for table", lambda d: _set(d, "drum", 3), "drum"),
    ("gravity without a wall", lambda d: (_set(d, "drum.wall", "none"),
                                          _del(d, "drum.wall_contact")), "gravity"),
]


@pytest.mark.parametrize(("desc", "mutate", "field"), BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_scene_one_line_exit_2(desc, mutate, field, small_dict, write_scene, capsys):  # type: ignore[no-untyped-def]
    mutate(small_dict)
    path = write_scene(small_dict)
    code = main(["scene", "validate", str(path)])
    err = capsys.readouterr().err
    assert code == 2, desc
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {path}: "), lines[0]
    named = lines[0][len(f"error: {path}: "):].split(": ")[0]
    assert named == field, f"{desc}: {lines[0]}"
    assert "(" in lines[0], "the message says what is allowed"


def test_bad_case_count_is_at_least_30() -> None:
    assert len(BAD_CASES) >= 30


@pytest.mark.parametrize(
    ("content", "what"),
    [(b"this is = = not toml", "not valid TOML"), (b"\xff\xfe\x00garbage", "not UTF-8"),
     (b"", "missing")],
)
def test_unreadable_files(tmp_path: Path, capsys, content: bytes, what: str) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    assert main(["scene", "validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert what in err[0], err


def test_missing_file(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["scene", "validate", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "cannot read" in err[0]


def test_no_traceback_in_a_real_process(small_dict, write_scene) -> None:  # type: ignore[no-untyped-def]
    small_dict["run"]["dt"] = -1.0
    path = write_scene(small_dict)
    proc = subprocess.run([sys.executable, "-m", "drumgen.cli", "scene", "validate", str(path)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1
    assert "run.dt" in proc.stderr


def test_scene_error_type(small_dict) -> None:  # type: ignore[no-untyped-def]
    from drumgen.scene import scene_from_dict

    small_dict["drum"]["radius"] = -1.0
    with pytest.raises(SceneError) as info:
        scene_from_dict(small_dict, label="x.toml")
    assert info.value.field == "drum.radius"


def test_round_trip_to_toml(tmp_path: Path) -> None:
    scene = load_scene(str(preset_path("poeschel1995-clumps")))
    path = tmp_path / "again.toml"
    path.write_text(scene.to_toml())
    again = load_scene(path)
    assert again == scene
    assert again.sha256() == scene.sha256()


def test_explicit_grains_with_no_wall(small_dict, write_scene) -> None:  # type: ignore[no-untyped-def]
    del small_dict["grains"]["count"]
    small_dict["drum"] = {"radius": 0.05, "wall": "none"}
    small_dict["grains"]["explicit"] = [
        {"x": 0.0, "y": 0.0, "radius": 1e-3, "vx": 0.1},
        {"x": 0.01, "y": 0.0, "radius": 1e-3, "fixed": True},
    ]
    small_dict["gravity"] = 0.0
    scene = load_scene(write_scene(small_dict))
    assert scene.grains.n_grains() == 2
    assert scene.grains.explicit is not None
    assert scene.grains.explicit[1].fixed
