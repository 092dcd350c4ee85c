"""Golden LAMMPS decks: every case of ``GOLDEN_CASES`` (the presets; smooth/rough wall × radius
levels × friction × floor on `small`; single effects) is rendered from the generated packing and
diffed against the committed files in ``tests/data/golden/lammps/<case>/`` (``in.drum``,
``contact.in``, ``bonds.in`` for clumps; the settling deck ``in.settle`` and the Slurm script for
`small`). Data files are not golden (they are the packing; ``test_lammps_run`` checks that LAMMPS
reads them bitwise).

Regenerate after an intended change, then review the diff::

    .venv/bin/python -m drumgen.engines.lammps --regen-golden
    # same as: DRUMGEN_REGEN_GOLDEN=1 .venv/bin/pytest tests/drumgen/engines/test_lammps_golden.py
"""

from __future__ import annotations

import difflib
import os
import sys
from pathlib import Path

import pytest

from drumgen.engines import lammps
from drumgen.engines.lammps.deck import render_deck

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_lammps_support import GOLDEN, GOLDEN_CASES, golden_scene, packing_of, scene_of

REGEN = os.environ.get("DRUMGEN_REGEN_GOLDEN") == "1"
COMPARED = ("in.drum", "contact.in", "bonds.in", "in.settle", "job.slurm")


def _check(case: str, out: Path) -> None:
    got_names = sorted(n for n in COMPARED if (out / n).exists())
    target = GOLDEN / case
    if REGEN:
        target.mkdir(parents=True, exist_ok=True)
        for old in target.iterdir():
            old.unlink()
        for name in got_names:
            (target / name).write_text((out / name).read_text())
    assert target.is_dir(), f"no golden files for {case}: run python -m drumgen.engines.lammps " \
                            "--regen-golden"
    want_names = sorted(p.name for p in target.iterdir())
    assert want_names == got_names, f"{case}: golden files differ in name"
    for name in want_names:
        want = (target / name).read_text()
        got = (out / name).read_text()
        diff = "\n".join(difflib.unified_diff(want.splitlines(), got.splitlines(),
                                              f"golden/{case}/{name}", f"rendered/{name}",
                                              lineterm="", n=1))
        assert got == want, f"{case}/{name} differs from the golden file:\n{diff[:4000]}"


@pytest.mark.parametrize("case", sorted(GOLDEN_CASES))
def test_golden_deck(case: str, tmp_path: Path) -> None:
    scene = golden_scene(case)
    lammps.render(scene, tmp_path / case, packing=packing_of(scene), echo=False)
    _check(case, tmp_path / case)


def test_golden_settle_deck(tmp_path: Path) -> None:
    scene = scene_of("small", settle=True)
    render_deck(scene, tmp_path / "settle", packing_of(scene), phase="settle")
    _check("settle_small", tmp_path / "settle")


def test_golden_slurm_job(tmp_path: Path) -> None:
    scene = scene_of("small")
    path = lammps.write_job(scene, None, tmp_path / "job", "slurm", 4, packing=packing_of(scene))
    assert path.name == "job.slurm"
    assert os.access(path, os.X_OK)
    _check("slurm_small_4ranks", tmp_path / "job")


def test_hostile_output_path_gives_the_same_deck(tmp_path: Path) -> None:
    """The output folder never reaches a deck (LAMMPS runs with it as cwd): a path with spaces,
    quotes, ``$``, ``;``, ``&`` and ``#`` renders byte-identical files."""
    out = tmp_path / "my runs; rm -rf $HOME & 'x' #1 \"q\"" / "deck dir"
    scene = golden_scene("preset_small")
    lammps.render(scene, out, scene_path=tmp_path / "a scene; $x.toml", packing=packing_of(scene),
                  echo=False)
    _check("preset_small", out)
