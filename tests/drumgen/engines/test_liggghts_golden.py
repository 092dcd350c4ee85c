"""Golden LIGGGHTS decks: each case of ``GOLDEN_CASES`` is rendered and diffed against the
committed files in ``tests/data/golden/liggghts/<case>/`` (``in.drum``; also ``bonds.in`` for
bonded clumps and ``particles.data`` for the tiny explicit scene).

Regenerate after an intended change (then review the diff):

    DRUMGEN_REGEN_GOLDEN=1 .venv/bin/pytest tests/drumgen/engines/test_liggghts_golden.py
    # or: .venv/bin/python tests/drumgen/engines/test_liggghts_golden.py --regen
"""

from __future__ import annotations

import difflib
import os
import sys
from pathlib import Path

import pytest
from helpers.liggghts_scenes import GOLDEN_CASES, packing_of

from drumgen.engines import liggghts

GOLDEN = Path(__file__).resolve().parents[2] / "data" / "golden" / "liggghts"
REGEN = os.environ.get("DRUMGEN_REGEN_GOLDEN") == "1"

#: Files compared per case (when the render produced them).
COMPARED = ("in.drum", "bonds.in")
SMALL_DATA_CASES = ("explicit_three",)


def _render(case: str, out: Path) -> Path:
    scene = GOLDEN_CASES[case]()
    liggghts.render(scene, out, packing=packing_of(scene), print_fidelity=False)
    return out


def _files(case: str, out: Path) -> list[str]:
    names = [n for n in COMPARED if (out / n).exists()]
    if case in SMALL_DATA_CASES:
        names.append(liggghts.DATA_FILE)
    return names


def regenerate(tmp: Path) -> None:
    for case in GOLDEN_CASES:
        out = _render(case, tmp / case)
        target = GOLDEN / case
        target.mkdir(parents=True, exist_ok=True)
        for old in target.iterdir():
            old.unlink()
        for name in _files(case, out):
            (target / name).write_text((out / name).read_text())


@pytest.mark.parametrize("case", sorted(GOLDEN_CASES))
def test_golden_deck(case: str, tmp_path: Path) -> None:
    out = _render(case, tmp_path / case)
    if REGEN:
        target = GOLDEN / case
        target.mkdir(parents=True, exist_ok=True)
        for name in _files(case, out):
            (target / name).write_text((out / name).read_text())
    expected = sorted(p.name for p in (GOLDEN / case).iterdir())
    assert expected == sorted(_files(case, out)), f"{case}: golden files differ in name"
    for name in expected:
        want = (GOLDEN / case / name).read_text()
        got = (out / name).read_text()
        diff = "\n".join(difflib.unified_diff(want.splitlines(), got.splitlines(),
                                              f"golden/{case}/{name}", f"rendered/{name}",
                                              lineterm="", n=1))
        assert got == want, f"{case}/{name} differs from the golden file:\n{diff[:4000]}"


def test_hostile_output_path_gives_the_same_deck(tmp_path: Path) -> None:
    """The output folder never reaches the deck: a path with spaces, quotes, ``$``, ``;``, ``&``
    and ``#`` renders byte-identical files (LIGGGHTS runs with the folder as cwd)."""
    hostile = tmp_path / "my runs; rm -rf $HOME & 'x' #1 \"q\""
    case = "spheres_primitive_hertz"
    _render(case, hostile)
    for name in ("in.drum",):
        assert (hostile / name).read_text() == (GOLDEN / case / name).read_text()


if __name__ == "__main__":
    import tempfile

    if "--regen" not in sys.argv:
        raise SystemExit("usage: python test_liggghts_golden.py --regen")
    with tempfile.TemporaryDirectory() as tmp:
        regenerate(Path(tmp))
    print(f"regenerated {len(GOLDEN_CASES)} cases in {GOLDEN}")
