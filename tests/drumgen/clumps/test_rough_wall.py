"""A frictionless grain on the rough wall is dragged along; on a smooth wall it is not.

One clump settles (LAMMPS, drum at rest, 0.2 s) into the bottom of a drum of radius 6 mm whose
wall is a ring of spheres of the corner radius (the preset's ring), then the drum turns at
Ω = 1 rad/s for 0.02 s. The contacts are 10× more damped than the preset's (γ_N = 1.5e5/s) so
that the settled grain does not rock: with the preset's damping a frictionless grain keeps
bouncing and rocking in the drum's bottom for many periods, and its angle is noise.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import clumps as cs

from drumgen import dumps
from drumgen.model.packing import Packing

pytestmark = pytest.mark.lammps

OMEGA = 1.0
STEPS = 10_000
DT = 2e-6
GAMMA = 1.5e5


def _scene(body: str, wall: str, omega: float, steps: int):  # type: ignore[no-untyped-def]
    drum = {"radius": 0.006, "wall": wall, "omega": omega,
            "wall_contact": {"youngs": 1e4, "gamma_n": GAMMA}}
    if wall == "rough":
        drum.update(wall_sphere_radius=0.00075, wall_sphere_spacing=0.00075)
    return cs.one_grain(body=body, dt=DT, steps=steps, dump_every=1000, gravity=9.81,
                        drum=drum, grain={"x": 0.0, "y": -0.0028}, columns=("vx", "vy"),
                        gamma_n=GAMMA)


def _settled(body: str, wall: str, tmp: Path) -> Packing:
    from drumgen.engines import lammps

    scene = _scene(body, wall, 0.0, 100_000)
    pk = cs.rest_packing(scene)
    m = lammps.run(scene, tmp / "settle", packing=pk, progress=False)
    assert m["completed"], m["failure"]
    with dumps.read(tmp / "settle" / m["dumps"][0]) as traj:
        f = traj[len(traj) - 1]
    g = pk.grain_mask
    return pk.with_state(np.where(g, f["x"], pk.x), np.where(g, f["y"], pk.y),
                         np.where(g, f["vx"], pk.vx), np.where(g, f["vy"], pk.vy), pk.omegaz)


def _orbit(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time s, angle of the grain's centre of mass about the axis rad, its orbital rate
    rad/s) per frame."""
    t, phi, rate = [], [], []
    with dumps.read(path) as traj:
        for k in range(len(traj)):
            f = traj[k]
            g = np.asarray(f["mol"]) > 0
            m = np.asarray(f["mass"])[g]
            x, y = (float(np.dot(m, np.asarray(f[c])[g]) / m.sum()) for c in ("x", "y"))
            vx, vy = (float(np.dot(m, np.asarray(f[c])[g]) / m.sum()) for c in ("vx", "vy"))
            t.append(f.step * DT)
            phi.append(math.atan2(x, -y))
            rate.append((x * vy - y * vx) / (x * x + y * y))
    return np.array(t), np.array(phi), np.array(rate)


def _run(engine: str, scene, start: Packing, out: Path):  # type: ignore[no-untyped-def]
    from drumgen.engines import lammps, reference

    if engine == "reference":
        m = reference.run(scene, out, packing=start, progress=False)
    else:
        m = lammps.run(scene, out, packing=start, progress=False)
    assert m["completed"], m["failure"]
    return _orbit(out / m["dumps"][0])


@pytest.mark.parametrize("body", ["springs", "rigid"])
def test_grain_on_the_rough_wall_turns_with_it(body: str, tmp_path: Path) -> None:
    """Over 0.02 s the grain's angle about the axis advances by Ω t to within 2 % (measured:
    0.997-0.998; the rest is the start-up as the ring's pockets take the grain along), and by
    Ω t to within 2 % over the second half, in the reference and in LAMMPS alike. (The grain
    rocks in its pocket as it is picked up: its orbital rate oscillates about Ω by up to ±60 %
    at first, less damped for the rigid grain, which has no springs.)"""
    start = _settled(body, "rough", tmp_path)
    scene = _scene(body, "rough", OMEGA, STEPS)
    for engine in ("reference", "lammps"):
        t, phi, rate = _run(engine, scene, start, tmp_path / engine)
        advance = (phi[-1] - phi[0]) / (OMEGA * (t[-1] - t[0]))
        half = len(t) // 2
        late = (phi[-1] - phi[half]) / (OMEGA * (t[-1] - t[half]))
        print(f"{engine} {body}: angle advanced {advance:.4f} x Omega t ({late:.4f} over the "
              f"second half); orbital rate per frame / Omega: {np.round(rate / OMEGA, 3)}")
        assert abs(rate[0]) < 0.01 * OMEGA  # settled: at rest when the drum starts
        assert 0.98 <= advance <= 1.01
        assert 0.98 <= late <= 1.02


def test_smooth_frictionless_wall_does_not_drag(tmp_path: Path) -> None:
    """The smooth wall pushes only along its normal (no tangential force at all with the
    clumps' law): the grain (which rocks on the smooth wall: nothing damps a frictionless
    grain's sliding) moves the same whether the drum turns or not, to round-off (the wall
    velocity Ω ẑ × x is normal to the wall's normal up to a few ulp)."""
    start = _settled("springs", "smooth", tmp_path)
    t, phi, _ = _run("reference", _scene("springs", "smooth", OMEGA, STEPS), start,
                     tmp_path / "turning")
    _, phi0, _ = _run("reference", _scene("springs", "smooth", 0.0, STEPS), start,
                      tmp_path / "still")
    print(f"smooth wall: largest angle difference turning vs still "
          f"{np.abs(phi - phi0).max():.3g} rad (the wall turned {OMEGA * t[-1]:.3g} rad)")
    assert np.abs(phi - phi0).max() <= 1e-9 * OMEGA * t[-1]
