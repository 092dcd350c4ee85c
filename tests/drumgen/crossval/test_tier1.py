"""Tier 1 of the harness on the hand-made contacts (pairs and smooth-wall contacts in both
Coulomb branches), with the real engines: the correct deck passes the 8 eps bound and covers
every designed category; a deck with Y off by 1e-9 (relative) is reported failed."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from drumgen.crossval import tier1
from drumgen.crossval.checks import FAILED, PASSED
from drumgen.crossval.runs import baseline_scene, engine_scene
from drumgen.model.packing import make_packing
from drumgen.scene import load_scene
from drumgen.scene.presets import preset_path

needs_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None,
                                    reason="Debian's liggghts is not installed")


def _case(engine: str):  # type: ignore[no-untyped-def]
    base = baseline_scene(engine_scene(load_scene(preset_path("small")), engine), engine)
    hm, expected = tier1.handmade_scene(base, engine)
    return hm, make_packing(hm), expected


@pytest.mark.parametrize("engine", [pytest.param("lammps", marks=pytest.mark.lammps),
                                    pytest.param("liggghts", marks=[pytest.mark.liggghts,
                                                                    needs_liggghts])])
def test_handmade_contacts_pass_and_cover_both_branches(engine: str, tmp_path: Path) -> None:
    hm, pk, expected = _case(engine)
    assert expected == {"pairs": 8, "wall": 8, "sliding": 8, "viscous": 8}
    res = tier1.force_comparison(engine, hm, pk, tmp_path, label="hand-made contacts",
                                 expected=expected)
    checks = tier1.checks_of(res)
    assert [c.status for c in checks] == [PASSED, PASSED, PASSED], [c.line() for c in checks]
    # each grain has one contact: only the per-term rounding remains (measured <= 2.1 eps)
    assert res.check.worst_force <= tier1.BOUND_FACTOR


@pytest.mark.parametrize("engine", [pytest.param("lammps", marks=pytest.mark.lammps),
                                    pytest.param("liggghts", marks=[pytest.mark.liggghts,
                                                                    needs_liggghts])])
def test_a_wrong_youngs_modulus_is_reported_failed(engine: str, tmp_path: Path) -> None:
    """The engine's deck gets Y (1 + 1e-9), the reference keeps Y: forces differ by ~1e-9
    relative, about 1e6 times the bound of 8 eps."""
    hm, pk, expected = _case(engine)
    wc = hm.drum.wall_contact
    wrong = hm.model_copy(update={
        "contact": hm.contact.model_copy(update={"youngs": hm.contact.youngs * (1 + 1e-9)}),
        "drum": hm.drum.model_copy(update={"wall_contact": wc.model_copy(
            update={"youngs": wc.youngs * (1 + 1e-9)})})})
    res = tier1.force_comparison(engine, hm, pk, tmp_path, label="hand-made contacts",
                                 wrong=wrong, expected=expected)
    forces = tier1.checks_of(res)[0]
    assert forces.status == FAILED
    assert forces.value > 1e4 * tier1.BOUND_FACTOR
