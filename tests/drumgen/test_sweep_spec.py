"""The ``--vary`` grammar, the points it spans and their scenes (pure; no engine), and bad
``--vary`` input through the CLI: one-line errors, exit 2, nothing written."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from drumgen.cli import main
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
