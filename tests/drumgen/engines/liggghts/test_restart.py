"""drumgen.engines.liggghts.restart, .log and .deck without the binary: sealing restart files,
choosing the one a resume reads, the checks before a resume, the time-step check's columns
and materials."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import pytest
from helpers.liggghts_scenes import packing_of, scene_of

from drumgen.engines.liggghts import contact as catalogue
from drumgen.engines.liggghts import restart
from drumgen.engines.liggghts.deck import CHECK_POISSON, check_materials, deck_context
from drumgen.engines.liggghts.log import parse_text
from drumgen.lifecycle.folder import Refused


def _write(folder: Path, step: int, body: bytes = b"") -> Path:
    p = folder / f"restart.{step}.drum"
    p.write_bytes(body or f"state at {step}".encode())
    return p


def test_seal_writes_sha256_only_for_files_a_thermo_row_has_passed(tmp_path: Path) -> None:
    a = _write(tmp_path, 100)
    b = _write(tmp_path, 200)
    assert restart.seal(tmp_path, 150) == [100]
    seal_a = a.with_name(a.name + ".sha256")
    assert seal_a.read_text() == f"{hashlib.sha256(a.read_bytes()).hexdigest()}  {a.name}\n"
    assert not b.with_name(b.name + ".sha256").exists()  # LIGGGHTS may still be writing it
    assert restart.seal(tmp_path, 200) == [100, 200]


def test_seal_keeps_the_newest_two_and_drops_torn_older_files(tmp_path: Path) -> None:
    for k in (100, 200, 300):
        _write(tmp_path, k)
    torn = _write(tmp_path, 50)
    torn.with_name(torn.name + ".sha256").unlink(missing_ok=True)
    restart.seal(tmp_path, 300)
    assert sorted(restart.restart_files(tmp_path)) == [200, 300]
    assert sorted(p.name for p in tmp_path.glob("*.sha256")) == [
        "restart.200.drum.sha256", "restart.300.drum.sha256"]


def test_latest_passes_over_a_damaged_or_unsealed_newest(tmp_path: Path) -> None:
    _write(tmp_path, 100)
    newest = _write(tmp_path, 200)
    restart.seal(tmp_path, 200)
    _write(tmp_path, 300)  # unsealed: the process ended while writing it
    assert restart.latest_restart(tmp_path) == ("restart.200.drum", 200)
    newest.write_bytes(b"state at 20")  # cut short after it was sealed
    assert restart.latest_restart(tmp_path) == ("restart.100.drum", 100)
    assert restart.latest_restart(tmp_path, at_most=50) is None


def test_clear_after_keeps_sealed_files_up_to_the_step(tmp_path: Path) -> None:
    for k in (100, 200):
        _write(tmp_path, k)
    restart.seal(tmp_path, 200)
    _write(tmp_path, 300)
    restart.clear(tmp_path, after=100)
    assert sorted(restart.restart_files(tmp_path)) == [100]
    assert [p.name for p in tmp_path.glob("*.sha256")] == ["restart.100.drum.sha256"]
    restart.clear(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_check_restart(tmp_path: Path) -> None:
    scene = scene_of("small", steps=1000)
    assert restart.check_restart(tmp_path, {"steps": 0}, scene) is False  # nothing yet
    _write(tmp_path, 200)  # written, never sealed: start again
    assert restart.check_restart(tmp_path, {"steps": 0}, scene) is False
    with pytest.raises(Refused, match="no sealed restart file"):
        restart.check_restart(tmp_path, {"steps": 400}, scene)
    restart.seal(tmp_path, 200)
    assert restart.check_restart(tmp_path, {"steps": 0, "dumps": []}, scene) is True
    (tmp_path / "restart.200.drum").write_bytes(b"damaged")
    with pytest.raises(Refused, match=r"no intact restart file \(restart\.200\.drum"):
        restart.check_restart(tmp_path, {"steps": 0}, scene)


def test_check_columns_are_read_from_the_thermo_rows() -> None:
    """The header cuts ``dtcheck[1]`` and ``dtcheck[2]`` to ``dtcheck[``; the setup row is 0
    (real LIGGGHTS 3.8.0 output)."""
    text = """    Step    Atoms       ke_grain            CPU       dtcheck[       dtcheck[ \n\
       0       20              0              0              0              0 \n\
     200       20  1.5871093e-09    0.000175032    0.035897544   0.0040976977 \n\
     400       20   6.348437e-09    0.000463492    0.035897544   0.0047070187 \n\
Loop time of 0.1 on 1 procs for 400 steps with 20 atoms
"""
    log = parse_text(text)
    assert log.step == 400
    assert log.check_rows == 2
    assert log.rayleigh_fraction == 0.035897544
    assert log.hertz_fraction == 0.0047070187


@pytest.mark.parametrize("model", ["hertz", "hooke"])
def test_check_materials_give_the_decks_stiffness(model: str) -> None:
    """LIGGGHTS's Hertz law 4/3 Y* sqrt(R* xi) xi with Y* = Y/(2 (1 - nu^2)), R* = r/2 equals
    the deck's normal force for two grains of a type (hooke: at xi_ref)."""
    scene = scene_of("small", contact__radius_levels=3, engines__liggghts__normal_model=model)
    packing = packing_of(scene)
    coeffs = catalogue.coefficients(scene, packing)
    youngs = check_materials(coeffs)
    assert len(youngs) == coeffs["n_types"]
    xi = coeffs["xi_ref"]
    for t, r in enumerate(coeffs["type_radii"]):
        y_star = youngs[t] / (2.0 * (1.0 - CHECK_POISSON**2))
        r_star = r / 2.0
        hertz = 4.0 / 3.0 * y_star * math.sqrt(r_star * xi) * xi
        kn = coeffs["properties"]["kn"][t][t]
        deck = kn * math.sqrt(r_star * xi) * xi if model == "hertz" else kn * xi
        assert hertz == pytest.approx(deck, rel=1e-12)
    ctx, _side = deck_context(scene, packing)
    assert ctx["check"]["youngs"] == youngs
