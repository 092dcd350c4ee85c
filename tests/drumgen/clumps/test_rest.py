"""A grain at rest stays at rest to round-off, in every engine and variant that can express it:
reference (springs, rigid), LAMMPS (bpm/spring, rigid/small), LIGGGHTS (harmonic bonds, rigid).

At rest shape the springs are at their rest length computed the way each engine measures the
length (no force at all) and the corner-middle contacts at zero overlap, up to the rounding of
r + r_m − |x_c − x_m|: a few ulp of L. Bound on the drift after t = n dt: a force of at most
Y × 8 ulp(L) on the lightest sphere, Δx ≤ ½ (F/m) t², Δv ≤ (F/m) t, plus 8 ulp of the position
itself (a rigid body's spheres are recomputed from its centre and orientation every step).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import clumps as cs

from drumgen import dumps
from drumgen.model.packing import Packing

STEPS = 200
DT = 1e-6


def _scene(body: str):  # type: ignore[no-untyped-def]
    return cs.one_grain(body=body, dt=DT, steps=STEPS, dump_every=STEPS,
                        columns=("vx", "vy", "fx", "fy"))


def _bounds(scene, pk: Packing) -> tuple[np.ndarray, float]:  # type: ignore[no-untyped-def]
    ulp_l = math.ulp(cs.SIDE)
    f = scene.contact.youngs * 8.0 * ulp_l
    t = STEPS * DT
    a = f / float(pk.mass.min())
    dx = 0.5 * a * t * t + 8.0 * np.array([math.ulp(abs(v)) for v in np.concatenate(
        [pk.x, pk.y])])
    return dx, a * t + 8.0 * math.ulp(1e-30)


def _check(pk: Packing, frame: dumps.Frame, scene) -> None:  # type: ignore[no-untyped-def]
    dx_bound, dv_bound = _bounds(scene, pk)
    n = pk.n
    dx = np.concatenate([np.abs(np.asarray(frame["x"]) - pk.x),
                         np.abs(np.asarray(frame["y"]) - pk.y)])
    print(f"largest drift {dx.max():.3g} m (bound {dx_bound.max():.3g}), speed "
          f"{max(np.abs(frame['vx']).max(), np.abs(frame['vy']).max()):.3g} m/s "
          f"(bound {dv_bound:.3g})")
    assert np.all(dx <= dx_bound), dx
    assert np.all(np.abs(np.asarray(frame["vx"])) <= dv_bound)
    assert np.all(np.abs(np.asarray(frame["vy"])) <= dv_bound)
    assert n == 5


def _last_frame(path: Path) -> dumps.Frame:
    with dumps.read(path) as traj:
        return traj[len(traj) - 1]


@pytest.mark.parametrize("body", ["springs", "rigid"])
def test_reference_grain_at_rest(body: str, tmp_path: Path) -> None:
    from drumgen.engines import reference

    scene = _scene(body)
    pk = cs.rest_packing(scene)
    m = reference.run(scene, tmp_path / "r", packing=pk, progress=False)
    assert m["completed"], m["failure"]
    last = _last_frame(tmp_path / "r" / m["dumps"][0])
    assert last.step == STEPS
    _check(pk, last, scene)
    if body == "springs":
        # the springs at their rest length exert exactly nothing; what is left is at most
        # the contacts' ulp-level overlap
        assert np.abs(np.asarray(last["fx"])).max() <= scene.contact.youngs * 8 * math.ulp(
            cs.SIDE)


@pytest.mark.lammps
@pytest.mark.parametrize("body", ["springs", "rigid"])
def test_lammps_grain_at_rest(body: str, tmp_path: Path) -> None:
    from drumgen.engines import lammps

    scene = _scene(body)
    pk = cs.rest_packing(scene)
    m = lammps.run(scene, tmp_path / "l", packing=pk, progress=False)
    assert m["completed"], m["failure"]
    assert m["warnings"] == []
    _check(pk, _last_frame(tmp_path / "l" / m["dumps"][0]), scene)


@pytest.mark.liggghts
@pytest.mark.parametrize("body", ["springs", "rigid"])
def test_liggghts_grain_at_rest(body: str, tmp_path: Path) -> None:
    """LIGGGHTS: ``clump_body = "rigid"`` maps to ``fix rigid molecule``; springs to the
    scene's ``clump_model`` (harmonic bonds)."""
    import shutil

    if shutil.which("liggghts") is None:
        pytest.skip("Debian's liggghts is not installed")
    from drumgen.engines import liggghts
    from drumgen.model import clumps as liggghts_clumps

    scene = _scene(body)
    assert liggghts_clumps.clump_model(scene) == ("rigid" if body == "rigid" else "bonds")
    pk = cs.rest_packing(scene)
    m = liggghts.run(scene, tmp_path / "g", progress=False, packing=pk)
    assert m["completed"], m["failure"]
    assert m["warnings"] == []
    _check(pk, _last_frame(tmp_path / "g" / m["dumps"][0]), scene)
