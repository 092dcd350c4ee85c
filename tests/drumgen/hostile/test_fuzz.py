"""Property-based fuzzing (hypothesis, bounded) of the scene validator and the dump reader: any
input either validates (parses), or is refused with one line and exit 2; never another
exception. A validated scene's derived quantities (the dt guard's pair rates, the resource
estimates) are finite or refused in one line too."""

from __future__ import annotations

import contextlib
import math
import tempfile
import warnings
from pathlib import Path
from typing import Any

import pytest
from helpers.cli import DELETE, dump_text, preset_dict, run_cli, set_key, write_scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drumgen import dumps
from drumgen.core.errors import DrumgenError, SceneError
from drumgen.model import effects as physics
from drumgen.model import resources
from drumgen.scene import scene_from_dict

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def _leaves(data: Any, prefix: str = "") -> list[str]:
    out = []
    if isinstance(data, dict):
        for k, v in data.items():
            out += _leaves(v, f"{prefix}.{k}" if prefix else k)
    else:
        out.append(prefix)
    return out


PRESETS = {name: preset_dict(name) for name in ("small", "poeschel1995-clumps")}
KEYS = sorted({k for d in PRESETS.values() for k in _leaves(d)} | {
    "run.steps", "run.skin", "run.checkpoint_every", "settle.dt", "outputs.thermo_every",
    "engines.liggghts.damping_ref_overlap", "grains.thickness", "drum.wall_sphere_radius",
    "drum.wall_sphere_spacing", "grains.explicit", "unknown_key", "drum.extra"})

HOSTILE_FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e-12, 1e308, -1e308, 1e200, 2.0**63]),
    st.floats(min_value=1e-9, max_value=1e9),
)
VALUES = st.one_of(
    HOSTILE_FLOATS,
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.text(max_size=12),
    st.just(DELETE),
    st.lists(st.floats(allow_nan=False), max_size=3),
    st.just([{"x": 0.0, "y": -0.01, "radius": 0.001}]),
    st.just([]),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


@FUZZ
@given(preset=st.sampled_from(sorted(PRESETS)),
       changes=st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=4))
def test_scene_validator_never_crashes(preset: str, changes: list) -> None:
    data = preset_dict(preset)
    _apply(data, changes)
    try:
        scene = scene_from_dict(data, label="fuzz.toml")
    except SceneError as exc:
        _one_line(exc, "fuzz.toml: ")
        return
    # a valid scene: what run and explain derive first is finite, or refused in one line
    try:
        report = physics.critical_time_step(scene)
        est = resources.estimate(scene)
    except DrumgenError as exc:
        _one_line(exc, "")
        return
    assert math.isfinite(report.dt_crit)
    assert report.dt_crit > 0
    assert math.isfinite(est.memory_bytes)
    assert math.isfinite(est.dump_bytes)


def _apply(data: dict, changes: list) -> None:
    for key, value in changes:
        # a change below a key an earlier change made a scalar: the data is hostile anyway
        with contextlib.suppress(TypeError, AttributeError, KeyError, IndexError):
            set_key(data, key, value)


def _one_line(exc: BaseException, prefix: str) -> None:
    msg = str(exc)
    assert "\n" not in msg
    assert msg.startswith(prefix)


@FUZZ
@given(changes=st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=3))
def test_validate_cli_is_exit_0_or_one_line_and_2(changes: list, capsys) -> None:
    data = preset_dict("small")
    for key, value in changes:
        with contextlib.suppress(TypeError, AttributeError, KeyError, IndexError):
            set_key(data, key, value)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.toml"
        try:
            write_scene(path, data)
        except (TypeError, ValueError):
            return  # not representable in TOML (a dict key the writer rejects)
        res = run_cli(["scene", "validate", str(path)], capsys)
    assert res.rc in (0, 2), res.err
    if res.rc == 2:
        assert len(res.err_lines) == 1
        assert res.err.startswith("error: ")


GOOD = dump_text(frames=2, atoms=3).encode()


@FUZZ
@given(edits=st.lists(st.tuples(st.integers(min_value=0, max_value=len(GOOD)),
                                st.integers(min_value=0, max_value=8),
                                st.one_of(st.binary(max_size=6),
                                          st.sampled_from([b"NA", b"nan", b"inf", b"-1",
                                                           str(2**70).encode(), b"\n", b" ",
                                                           b"ITEM: ATOMS", b"1e999", b"x"]))),
                      min_size=1, max_size=4),
       cut=st.one_of(st.none(), st.integers(min_value=0, max_value=len(GOOD))))
def test_dump_reader_never_crashes(edits: list, cut: int | None) -> None:
    data = GOOD
    for pos, length, new in edits:
        data = data[:pos] + new + data[pos + length:]
    if cut is not None:
        data = data[:cut]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.dump"
        path.write_bytes(data)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                traj = dumps.read(path)
                for frame in traj:
                    for name in frame.columns:
                        frame[name]
        except DrumgenError as exc:
            _one_line(exc, str(path))


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_fuzz_base_scenes_are_valid(preset: str) -> None:
    scene_from_dict(preset_dict(preset))
