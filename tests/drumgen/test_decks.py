"""``drumgen deck``: the settling deck beside the main deck, the two commands to run them by hand,
what it says about settling (through logging, also without a terminal), and ``--no-settle``
running nothing. The settling is shortened (``settle.duration`` 0.01 s, 5000 steps) so the real
LAMMPS settles in seconds."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from drumgen.engines import decks, lammps
from drumgen.model.packing import Packing, make_packing
from drumgen.scene import dump_toml, scene_from_dict
from drumgen.scene.presets import preset_text


def _scene_file(tmp_path: Path) -> Path:
    data = tomllib.loads(preset_text("small"))
    data["settle"] = {"duration": 0.01}
    data["run"].pop("duration", None)
    data["run"]["steps"] = 1000
    path = tmp_path / "s.toml"
    path.write_text(dump_toml(data))
    return path


def _scene(path: Path):  # type: ignore[no-untyped-def]
    return scene_from_dict(tomllib.loads(path.read_text()))


@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_no_settle_runs_nothing_and_writes_both_decks(
        engine: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setenv("DRUMGEN_CACHE", str(tmp_path / "cache"))

    def no_run(*a, **k):  # type: ignore[no-untyped-def]
        raise AssertionError("--no-settle ran an engine")

    monkeypatch.setattr(lammps, "execute", no_run)
    monkeypatch.setattr(lammps, "settle", no_run)
    caplog.set_level("INFO", logger="drumgen")
    path = _scene_file(tmp_path)
    scene = _scene(path)
    out = tmp_path / "deck"
    got = decks.write_decks(scene, engine, out, scene_path=path, settle=False)
    assert got.entry == out / "in.drum"
    assert got.settle_entry == out / "settle" / "in.settle"
    assert got.entry.exists()
    assert got.settle_entry.exists()
    assert got.start == "packing"
    assert "no settled state" in caplog.text
    assert len(got.commands) == 2
    assert got.commands[0].startswith(f"cd {out / 'settle'} && lmp -in in.settle")
    main = "lmp -in in.drum" if engine == "lammps" else "liggghts -in in.drum"
    assert got.commands[1].startswith(f"cd {out} && {main}")
    assert "the generated packing" in got.commands[1]
    # the settling deck is LAMMPS's: drum at rest, writes the settled state
    text = got.settle_entry.read_text()
    assert "settled.dump" in text
    assert "DRUMGEN_RUN_COMPLETE" in text


@pytest.mark.lammps
def test_deck_settles_says_so_and_the_settling_deck_reproduces_the_start(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run as a user would, stderr a pipe: the log says it settles and how long it took; the
    settling deck run by hand (lmp -in in.settle) writes the state the main deck's data file
    holds, bit for bit (same deck, same LAMMPS, one rank)."""
    path = _scene_file(tmp_path)
    out = tmp_path / "deck"
    monkeypatch.setenv("DRUMGEN_CACHE", str(tmp_path / "cache"))
    env = dict(os.environ)
    res = subprocess.run([sys.executable, "-m", "drumgen.cli", "deck", str(path), "--engine",
                          "lammps", "--out", str(out)], capture_output=True, text=True,
                         env=env, timeout=900, check=False)
    assert res.returncode == 0, res.stderr
    assert "settling small with lammps" in res.stderr
    assert "(5000 steps of 2e-06 s" in res.stderr
    assert "settled small in " in res.stderr
    assert "run by hand:" in res.stdout
    assert f"cd {out / 'settle'} && lmp -in in.settle" in res.stdout
    assert f"cd {out} && lmp -in in.drum" in res.stdout
    assert "the settled state (settled now)" in res.stdout
    # a second time: reused, said so
    res2 = subprocess.run([sys.executable, "-m", "drumgen.cli", "deck", str(path), "--engine",
                           "lammps", "--out", str(tmp_path / "deck2")], capture_output=True,
                          text=True, env=env, timeout=900, check=False)
    assert res2.returncode == 0, res2.stderr
    assert "computed earlier, reused" in res2.stderr
    assert "settling small" not in res2.stderr

    # by hand: the settling deck
    lmp = lammps.lmp_path()
    by_hand = subprocess.run([str(lmp), "-in", "in.settle", "-log", "none"],
                             cwd=out / "settle", capture_output=True, text=True,
                             env=lammps._env(), timeout=900, check=False)
    assert by_hand.returncode == 0, by_hand.stdout[-2000:]
    scene = _scene(path)
    pk = make_packing(scene)
    settled = Packing.read(out / "settle" / "settled.dump", list(pk.wall_types))
    from drumgen.engines.settle import cached_settled

    start = Packing.read(cached_settled(scene), list(pk.wall_types))  # what data.drum holds
    g = pk.grain_mask
    np.testing.assert_array_equal(settled.x[g], start.x[g])
    np.testing.assert_array_equal(settled.y[g], start.y[g])
    assert not np.array_equal(start.y[g], pk.y[g])  # it did settle
