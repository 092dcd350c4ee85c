"""The ``--vary`` grammar, the points it spans and their scenes (pure; no engine), and bad
``--vary`` input through the CLI: one-line errors, exit 2, nothing written."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from helpers.cli import assert_refused, folder_state, preset_dict, run_cli, set_key
from helpers.lifecycle import tiny_scene, write_scene

from drumgen.cli import main
from drumgen.scene import scene_from_dict
from drumgen.scene.derived import froude
from drumgen.sweep import spec as sweep_spec
from drumgen.sweep.spec import VaryError


def test_one_axis_and_zipped_axes_span_the_cartesian_product() -> None:
    axes = sweep_spec.parse_vary(["froude+revolutions=1e-4:1,1e-2:3", "contact.mu=0.3,0.5,0.7"])
    assert axes[0].keys == ("froude", "revolutions")
    assert axes[0].values == ((1e-4, 1.0), (1e-2, 3.0))
    pts = sweep_spec.points(axes)
    assert len(pts) == 6
    assert [p.index for p in pts] == list(range(6))
    # the first axis varies slowest
    assert [p.values["froude"] for p in pts] == [1e-4] * 3 + [1e-2] * 3
    assert [p.values["contact.mu"] for p in pts] == [0.3, 0.5, 0.7] * 2
    assert pts[0].name == "p00_froude0.0001_revolutions1_mu0.3"
    assert len({p.name for p in pts}) == 6
    for p in pts:
        assert all(c.isalnum() or c in "_.-" for c in p.name)


def test_integer_fields_take_integers() -> None:
    (ax,) = sweep_spec.parse_vary(["grains.count=100,200"])
    assert ax.values == ((100,), (200,))
    assert all(isinstance(v[0], int) for v in ax.values)
    with pytest.raises(VaryError, match=r"'1\.5' for grains.count is not an integer"):
        sweep_spec.parse_vary(["grains.count=100,1.5"])


@pytest.mark.parametrize(("spec", "pattern"), [
    ("drum.omgea=1,2", r"unknown scene key 'drum.omgea' \(allowed under drum: radius, omega"),
    ("omega=1,2", r"unknown scene key 'omega' \(allowed: name, seed.*froude, revolutions"),
    ("drum.wall=1,2", r"'drum.wall' is not a numeric field"),
    ("drum=1", r"'drum' is a table"),
    ("drum.omega=fast,1", r"value 'fast' for drum.omega is not a number"),
    ("drum.omega=1,nan", r"value 'nan' for drum.omega is not finite"),
    ("drum.omega", r"expected KEY=V1,V2"),
    ("drum.omega=", r"empty value"),
    ("drum.omega=1,,2", r"empty value"),
    ("drum.omega=1,1", r"a value appears twice"),
    ("froude+revolutions=1e-3:1,1e-2", r"'1e-2' has 1 value\(s\) for 2 key\(s\)"),
    ("froude+froude=1:2", r"a key appears twice"),
])
def test_bad_vary_is_one_line_naming_key_or_value(spec: str, pattern: str) -> None:
    with pytest.raises(VaryError, match=pattern) as info:
        sweep_spec.parse_vary([spec])
    assert "\n" not in str(info.value)


def test_conflicting_axes() -> None:
    with pytest.raises(VaryError, match=r"froude and drum\.omega both set Omega"):
        sweep_spec.parse_vary(["froude=1e-3,1e-2", "drum.omega=1,2"])
    with pytest.raises(VaryError, match="already varied"):
        sweep_spec.parse_vary(["contact.mu=0.1,0.2", "contact.mu+froude=0.3:1e-3"])
    with pytest.raises(VaryError, match="missing"):
        sweep_spec.parse_vary([])


def test_froude_keeps_the_sense_of_rotation_and_revolutions_set_the_duration(
        small_dict: dict) -> None:
    assert small_dict["drum"]["omega"] < 0  # the paper's clockwise drum
    pts = sweep_spec.points(sweep_spec.parse_vary(["froude+revolutions=1e-3:2,1e-2:0.5"]))
    for p in pts:
        data, scene = sweep_spec.point_scene(small_dict, p, label="x")
        assert scene.drum.omega < 0
        # Fr = Omega^2 R / g recovered to float64 round-off (a square root and a square)
        assert froude(scene) == pytest.approx(p.values["froude"], rel=1e-14)
        turns = abs(scene.drum.omega) * scene.run.duration / (2 * math.pi)
        assert turns == pytest.approx(p.values["revolutions"], rel=1e-14)
        assert "steps" not in data["run"]
    # the base dict is not modified
    assert small_dict["drum"]["omega"] == -2.0608


def test_an_invalid_point_names_the_point_and_the_field(small_dict: dict) -> None:
    (p,) = sweep_spec.points(sweep_spec.parse_vary(["contact.youngs=1.0"]))
    with pytest.raises(VaryError, match=r"point p00_youngs1 \(contact.youngs=1.0\): "
                                        r"contact.youngs: .*too soft"):
        sweep_spec.point_scene(small_dict, p, label="x")


def test_points_that_change_the_packing_settle_their_own_start() -> None:
    own = sweep_spec.points(sweep_spec.parse_vary(["grains.count=10,20"]))
    shared = sweep_spec.points(sweep_spec.parse_vary(["froude=1e-3,1e-2", "contact.mu=0.1,0.2"]))
    assert all(sweep_spec.needs_own_start(p) for p in own)
    assert not any(sweep_spec.needs_own_start(p) for p in shared)
    assert sweep_spec.needs_own_start(
        sweep_spec.points(sweep_spec.parse_vary(["drum.radius=0.03,0.04"]))[0])


@pytest.mark.parametrize("spec", ["drum.omgea=1,2", "drum.omega=fast", "contact.youngs=1.0"])
def test_cli_bad_vary_exits_2_with_one_line_and_writes_nothing(
        spec: str, write_scene, small_dict: dict, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    scene = write_scene(small_dict)
    out = tmp_path / "sweep"
    rc = main(["sweep", str(scene), "--vary", spec, "--engine", "lammps", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: --vary")
    assert err.count("\n") == 1
    assert not out.exists()


# ---- parameters of a switched-off effect ----------------------------------------------

def _tiny(**changes: object) -> dict:
    data = tiny_scene(steps=500)
    for key, value in changes.items():
        set_key(data, key, value)
    return data


def _rigid_clumps(**changes: object) -> dict:
    data = preset_dict("poeschel1995-clumps")
    set_key(data, "grains.clump_body", "rigid")
    for key, value in changes.items():
        set_key(data, key, value)
    return data


SWITCHED_OFF = [
    pytest.param(_tiny(**{"contact.gamma_s": 0.0}), "contact.mu=0.3,0.6",
                 "contact.gamma_s = 0", "contact.gamma_s > 0", id="mu-without-shear-dashpot"),
    pytest.param(_tiny(**{"contact.mu": 0.0}), "contact.gamma_s=1e4,2e4",
                 "contact.mu = 0", "contact.mu > 0", id="gamma_s-without-friction"),
    pytest.param(_tiny(**{"effects.damping": False}), "contact.gamma_n=1e4,2e4",
                 "effects.damping = false", "effects.damping = true", id="damping-off"),
    pytest.param(_tiny(**{"effects.friction": False}), "drum.wall_contact.mu=0.2,0.4",
                 "effects.friction = false", "effects.friction = true", id="wall-friction-off"),
    pytest.param(_tiny(**{"drum.wall": "none", "gravity": 0.0}), "drum.wall_contact.youngs=1e5,2e5",
                 "drum.wall = 'none'", "drum.wall = 'smooth' or 'rough'", id="no-wall"),
    pytest.param(_tiny(**{"drum.wall": "none", "gravity": 0.0}), "drum.omega=-1,-3",
                 "no wall to turn", "drum.wall", id="omega-without-wall"),
    pytest.param(_tiny(**{"contact.gamma_n": 0.0}), "drum.wall_contact.gamma_n=1e3,2e3",
                 "contact.gamma_n = 0", "contact.gamma_n > 0", id="wall-dashpot-without-dashpot"),
    pytest.param(_rigid_clumps(), "bonds.alpha=1e4,2e4", "grains.clump_body = 'rigid'",
                 "grains.clump_body = 'springs'", id="springs-of-rigid-clumps"),
    pytest.param(_rigid_clumps(), "contact.mu=0.2,0.4", "contact.law = 'linear'",
                 "contact.law = 'paper'", id="mu-of-the-linear-law"),
]


@pytest.mark.parametrize(("scene", "spec", "why", "switch"), SWITCHED_OFF)
def test_a_parameter_of_a_switched_off_effect_is_refused(
        scene: dict, spec: str, why: str, switch: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scene(tmp_path / "base.toml", scene)
    out = tmp_path / "sweep"
    before = folder_state(tmp_path)
    res = run_cli(["sweep", str(path), "--vary", spec, "--engine", "reference", "--out", out],
                  capsys)
    key = spec.split("=", 1)[0]
    assert_refused(res, f"'{key}'", "changes nothing simulated", why, switch)
    assert folder_state(tmp_path) == before
    assert not out.exists()


def test_bonds_of_spheres_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    """Spheres have no springs: the point's scene itself is refused, naming what would
    allow them."""
    path = write_scene(tmp_path / "base.toml", _tiny())
    res = run_cli(["sweep", str(path), "--vary", "bonds.alpha=1e4,2e4", "--engine",
                   "reference", "--out", tmp_path / "sweep"], capsys)
    assert_refused(res, "bonds.alpha", "only allowed with grains.model = 'clumps'")
    assert not (tmp_path / "sweep").exists()


@pytest.mark.parametrize(("scene", "spec"), [
    pytest.param(_tiny(), "contact.mu=0.3,0.6", id="mu"),
    pytest.param(_tiny(), "drum.wall_contact.mu=0.2,0.4", id="wall-mu"),
    pytest.param(_tiny(**{"contact.gamma_n": 0.0}), "contact.gamma_n=0,1e4",
                 id="a-value-that-switches-damping-on"),
    pytest.param(_tiny(**{"contact.mu": 0.0}), "contact.mu+contact.gamma_s=0.3:1e4,0.5:2e4",
                 id="friction-switched-on-by-the-axis"),
    pytest.param(_tiny(**{"effects.gravity": False}), "froude+gravity=1e-3:9.81,1e-3:5",
                 id="g-through-froude"),
    pytest.param(_rigid_clumps(), "drum.omega=-1,-2", id="omega-of-rigid-clumps"),
    pytest.param(preset_dict("poeschel1995-clumps"), "bonds.alpha=1e4,2e4",
                 id="springs-of-deformable-clumps"),
])
def test_parameters_of_active_effects_pass(scene: dict, spec: str) -> None:
    sc = scene_from_dict(scene)
    axes = sweep_spec.parse_vary([spec])
    pts = sweep_spec.points(axes)
    scenes = [sweep_spec.point_scene(scene, p, label=p.name)[1] for p in pts]
    sweep_spec.check_changes(sc, axes, pts, scenes)
