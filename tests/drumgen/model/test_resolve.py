"""The resolved model: one reading of a scene for every consumer."""

from __future__ import annotations

import dataclasses
import math

import pytest

from drumgen.model import effects as physics
from drumgen.model.outputs import dump_columns
from drumgen.model.packing import make_packing
from drumgen.model.resolve import SKIN_FRACTION, drum_rotation, omega_from_period, resolve
from drumgen.scene import scene_from_dict


def test_drum_rotation_period_round_trip() -> None:
    rot = drum_rotation(-0.7)
    assert rot is not None
    assert rot.period == 2.0 * math.pi / 0.7
    assert rot.omega_from_period == math.copysign(2.0 * math.pi / rot.period, -0.7)
    assert drum_rotation(0.0) is None
    assert omega_from_period(0.0) == 0.0


def test_model_of_the_small_preset(small_dict: dict) -> None:
    small_dict.pop("settle", None)
    scene = scene_from_dict(small_dict)
    model = resolve(scene)
    assert model.effects.names() == physics.active_effects(scene).names()
    assert model.skin == (scene.run.skin if scene.run.skin is not None
                          else SKIN_FRACTION * scene.grains.mean_radius())
    assert list(model.dump_columns) == dump_columns(scene)
    assert model.settling is None
    assert model.types.grain_types >= 1
    if scene.drum.wall == "none":
        assert model.types.wall_type is None
    else:
        assert model.types.wall_type == model.types.grain_types + 1
    if model.has("drum_rotation"):
        assert model.rotation is not None
        assert model.rotation.omega == scene.drum.omega
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.skin = 1.0  # type: ignore[misc]


def test_guard_verdict_matches_the_guard(small_dict: dict) -> None:
    small_dict.pop("settle", None)
    scene = scene_from_dict(small_dict)
    packing = make_packing(scene)
    model = resolve(scene, packing)
    report, warning = model.check_time_step(allow_unstable=True)
    ref_report, ref_warning = physics.check_time_step(scene, packing, allow_unstable=True)
    assert report.dt_crit == ref_report.dt_crit
    assert warning == ref_warning
    assert model.time_step is report  # computed once


def test_settling_stage(small_dict: dict) -> None:
    small_dict["settle"] = {"duration": 0.01, "dt": 1e-5}
    scene = scene_from_dict(small_dict)
    stage = resolve(scene).settling
    assert stage is not None
    assert stage.dt == 1e-5
    assert stage.steps == round(0.01 / 1e-5)
    assert stage.scene.drum.omega == 0.0
