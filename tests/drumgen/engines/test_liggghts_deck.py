"""LIGGGHTS decks without running LIGGGHTS: only what the scene calls for, the blocks a user
template can override, the job script, the one-line errors of the runner's preconditions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers.liggghts_scenes import (
    explicit_scene,
    packing_of,
    scene_of,
    small_clumps,
    with_clump_model,
)

from drumgen.core.errors import DrumgenError, EngineError
from drumgen.engines import liggghts


def _deck(scene, tmp_path: Path, name: str = "deck") -> str:  # type: ignore[no-untyped-def]
    deck = liggghts.render(scene, tmp_path / name, packing=packing_of(scene),
                           print_fidelity=False)
    return deck.entry.read_text()


def _commands(text: str) -> list[str]:
    """Input lines without comments, whitespace collapsed."""
    return [" ".join(ln.split()) for ln in text.splitlines()
            if ln.strip() and not ln.lstrip().startswith("#")]


def _fix_styles(text: str) -> list[str]:
    return [c.split()[3] for c in _commands(text) if c.startswith("fix ")]


def test_paper_scene_has_every_block(tmp_path: Path) -> None:
    text = _deck(scene_of("small"), tmp_path)
    cmds = _commands(text)
    assert "pair_style gran model hertz/stiffness tangential no_history" in cmds
    assert _fix_styles(text) == ["property/global"] * 5 + ["wall/gran", "gravity", "nve/sphere",
                                 "property/global", "property/global",
                                 "check/timestep/gran"]
    assert "dimension 3" in cmds  # sphere mass rule: the 3D slab
    assert cmds[-1] == 'print "DRUMGEN_RUN_COMPLETE"'
    assert any(c.startswith("run 300") for c in cmds)
    assert "limitForce" not in text  # the paper's floor is "none"


def test_only_what_the_scene_calls_for(tmp_path: Path) -> None:
    """No gravity fix at g = 0, no rotational integrator and zero tangential coefficients
    without friction, no wall fix without a wall, no shear on a drum at rest."""
    scene = scene_of("small", gravity=0.0, contact__mu=0.0, drum__wall_contact__mu=0.0,
                     drum__omega=0.0)
    text = _deck(scene, tmp_path)
    styles = _fix_styles(text)
    assert "gravity" not in styles
    assert "nve/sphere" not in styles
    assert "nve" in styles
    assert not any("shear" in c for c in _commands(text))
    props = liggghts.deck_context(scene, packing_of(scene))[0]["contact"]["properties"]
    by_name = {p["name"]: np.array(p["rows"]) for p in props}
    assert np.all(by_name["coefficientFriction"] == 0.0)
    assert np.all(by_name["gammat"] == 0.0)
    assert np.all(by_name["kt"] == 0.0)

    data = scene_of("small").model_dump(mode="json")
    data["drum"] = {"radius": data["drum"]["radius"], "wall": "none"}
    data["gravity"] = 0.0
    from drumgen.scene import scene_from_dict

    no_wall = scene_from_dict(data)
    text = _deck(no_wall, tmp_path, "nowall")
    assert "wall/gran" not in _fix_styles(text)
    assert "peratomtypepair 1 &" in text  # one type, no wall type


def test_floor_zero_limits_pair_and_wall(tmp_path: Path) -> None:
    text = _deck(scene_of("small", contact__normal_force_floor="zero"), tmp_path)
    limited = [c for c in _commands(text) if "limitForce on" in c]
    assert len(limited) == 2
    assert limited[0].startswith("pair_style")
    assert limited[1].startswith("fix drum all wall/gran")
    # keywords after the model/tangential pairs (LIGGGHTS: "wrong keyword order" otherwise)
    assert limited[1].endswith("limitForce on")


def test_mesh_deck_writes_stl_and_curvature(tmp_path: Path) -> None:
    scene = scene_of("small", engines__liggghts__wall_style="mesh")
    deck = liggghts.render(scene, tmp_path / "m", packing=packing_of(scene), print_fidelity=False)
    text = deck.entry.read_text()
    assert (tmp_path / "m" / "drum.stl").exists()
    assert "drum.stl" in deck.data
    line = next(c for c in _commands(text) if c.startswith("fix drum_mesh"))
    spec = deck.extra["side"]["mesh"]
    # above the angle between neighbouring segments (else edges are counted twice)
    assert float(line.split("curvature")[1].split()[0]) > 360.0 / spec.segments
    assert "surface_ang_vel origin 0 0 0 axis 0 0 1 omega -2.0608" in line
    # the polygon's vertices lie inside the box (LIGGGHTS: mesh elements must not leave it)
    box = deck.extra["side"]["layout"].box
    assert box[0, 1] > spec.vertex_radius
    assert box[2, 1] >= liggghts.MESH_MIN_HALF_Z


def test_rough_wall_is_a_moving_ring(tmp_path: Path) -> None:
    scene = scene_of("small", drum__wall="rough", drum__wall_sphere_radius=0.0005)
    text = _deck(scene, tmp_path)
    cmds = _commands(text)
    assert "group ring type 2" in cmds
    move = next(c for c in cmds if c.startswith("fix drum ring move rotate"))
    # clockwise drum (omega < 0): axis -z, period 2 pi/|omega|
    assert move.split()[5:11] == ["0", "0", "0", "0", "0", "-1"]
    assert float(move.split()[11]) == pytest.approx(2 * np.pi / 2.0608, rel=1e-15)
    assert "exclude type 2 2" in text
    assert "wall/gran" not in _fix_styles(text)


def test_radius_levels_are_types(tmp_path: Path) -> None:
    scene = scene_of("small", contact__radius_levels=6)
    text = _deck(scene, tmp_path)
    assert "group grains type 1 2 3 4 5 6" in _commands(text)
    assert "peratomtypepair 7 &" in text


def test_clump_variants(tmp_path: Path) -> None:
    bonds = _deck(small_clumps(), tmp_path, "b")
    cmds = _commands(bonds)
    assert "atom_style hybrid granular molecular" in cmds
    assert "bond_style harmonic" in cmds
    assert "include bonds.in" in cmds
    assert cmds.index("bond_style harmonic") < cmds.index("read_data particles.data")
    # the paper keeps contacts inside a grain: no exclusion of same-molecule pairs
    assert not any("exclude molecule" in c for c in cmds)
    assert "pair_style gran model hooke/stiffness tangential no_history" in cmds
    assert "mol" in next(c for c in cmds if c.startswith("dump ")).split()
    rigid = _deck(with_clump_model(small_clumps(), "rigid"), tmp_path, "r")
    assert "fix integrate grains rigid molecule" in _commands(rigid)
    assert "exclude molecule all" in rigid
    assert "bond_style" not in rigid


def test_dump_columns_and_full_precision_format(tmp_path: Path) -> None:
    scene = explicit_scene()
    text = _deck(scene, tmp_path)
    dump = next(c for c in _commands(text) if c.startswith("dump "))
    cols = dump.split()[6:]
    assert cols[:7] == ["id", "type", "radius", "mass", "x", "y", "z"]
    assert {"fx", "fy", "tqz"} <= set(cols)
    fmt = next(c for c in _commands(text) if c.startswith("dump_modify"))
    spec = fmt.split('"')[1].split()
    assert len(spec) == len(cols)
    assert spec[:2] == ["%d", "%d"]
    assert set(spec[2:]) == {"%.16e"}


def test_frozen_grains_are_not_integrated(tmp_path: Path) -> None:
    text = _deck(explicit_scene(), tmp_path)
    cmds = _commands(text)
    assert "group frozen id 3" in cmds
    assert "fix integrate mobile nve/sphere" in cmds


def test_fidelity_json_and_table(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 caplog: pytest.LogCaptureFixture) -> None:
    """The table goes to the log (INFO), never to stdout: the library does not print."""
    caplog.set_level("INFO", logger="drumgen")
    scene = scene_of("small")
    liggghts.render(scene, tmp_path / "f", packing=packing_of(scene))
    assert capsys.readouterr().out == ""
    table = caplog.text
    data = json.loads((tmp_path / "f" / "fidelity.json").read_text())
    terms = {t["term"]: t for t in data["terms"]}
    assert terms["wall_velocity"]["verdict"] == "approximate"
    assert terms["mass_inertia"]["verdict"] == "exact"
    for name in terms:
        assert name in table


def test_missing_user_template_folder(tmp_path: Path) -> None:
    scene = scene_of("small")
    with pytest.raises(DrumgenError, match="--templates"):
        liggghts.render(scene, tmp_path / "u", packing=packing_of(scene),
                        templates=tmp_path / "nonexistent", print_fidelity=False)


def test_user_template_extends_builtin(tmp_path: Path) -> None:
    user = tmp_path / "mine"
    (user / "liggghts").mkdir(parents=True)
    (user / "liggghts" / "in.drum.j2").write_text(
        '{% extends "liggghts/base.j2" %}\n{% block gravity %}{{ super() }}'
        "fix extra grains viscous 1e-06\n{% endblock %}\n")
    scene = scene_of("small")
    deck = liggghts.render(scene, tmp_path / "u", packing=packing_of(scene), templates=user,
                           print_fidelity=False)
    cmds = _commands(deck.entry.read_text())
    assert cmds.index("fix extra grains viscous 1e-06") == cmds.index(
        "fix gravity grains gravity 9.8100000000000005 vector 0 -1 0") + 1


def test_job_script(tmp_path: Path) -> None:
    scene = scene_of("small")
    path = liggghts.write_job(scene, None, tmp_path / "job", scheduler="slurm", ranks=4)
    text = path.read_text()
    assert "#SBATCH --ntasks=4" in text
    assert "mpirun.openmpi -np 4 liggghts -in in.drum" in text
    assert (tmp_path / "job" / "in.drum").exists()
    with pytest.raises(DrumgenError, match="--job"):
        liggghts.write_job(scene, None, tmp_path / "job2", scheduler="pbs", ranks=1)


def test_missing_binary_is_one_line(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(EngineError) as info:
        liggghts.binary()
    msg = str(info.value)
    assert "\n" not in msg
    assert "apt-get install -y liggghts" in msg
    with pytest.raises(EngineError, match="apt-get install -y liggghts"):
        liggghts.run(scene_of("small"), tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()  # nothing was written before the check


def test_bad_ranks_and_resume_without_a_run(tmp_path: Path) -> None:
    with pytest.raises(DrumgenError, match="--ranks"):
        liggghts.launcher(0)
    with pytest.raises(DrumgenError, match=r"--resume: .* no manifest\.json"):
        liggghts.run(scene_of("small"), tmp_path / "r", resume=True, progress=False)
    assert not (tmp_path / "r").exists()
