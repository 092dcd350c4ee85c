"""Synthetic trajectories with known answers for the observables tests.

The helpers are reached through the ``synth`` fixture (this module), so the test files need
no import path tricks. Every configuration is built here from a formula: hexagonal lattices
clipped to a drum segment (mirror-symmetric about the y axis, so their centre of mass lies
exactly on it), rotated by a known angle, with velocities from a known field.
"""

from __future__ import annotations

import math
import sys
from types import ModuleType

import numpy as np
import pytest

from drumgen.dumps import Frame, Trajectory
from drumgen.observables import Context

R_DRUM = 0.04  # m
R_GRAIN = 0.001  # m
DENSITY = 2500.0  # kg/m^3


BASE_COLS = ("id", "type", "radius", "mass", "x", "y", "z")


def sphere_mass(r: np.ndarray) -> np.ndarray:
    return 4.0 / 3.0 * math.pi * r**3 * DENSITY


def box(half: float = R_DRUM) -> np.ndarray:
    return np.array([[-half, half], [-half, half], [-0.001, 0.001]])


def make_frame(
    step: int,
    x: np.ndarray,
    y: np.ndarray,
    r: np.ndarray | float = R_GRAIN,
    *,
    vx: np.ndarray | None = None,
    vy: np.ndarray | None = None,
    omegaz: np.ndarray | None = None,
    mol: np.ndarray | None = None,
    types: np.ndarray | None = None,
    mass: np.ndarray | None = None,
    time: float | None = None,
) -> Frame:
    """A :class:`drumgen.dumps.Frame` with the base columns (+ the optional ones given)."""
    x = np.asarray(x, float)
    n = x.size
    r = np.broadcast_to(np.asarray(r, float), (n,)).copy()
    cols: dict[str, np.ndarray] = {
        "id": np.arange(1, n + 1),
        "type": np.ones(n, dtype=np.int64) if types is None else np.asarray(types),
        "radius": r,
        "mass": sphere_mass(r) if mass is None else np.asarray(mass, float),
        "x": x,
        "y": np.asarray(y, float),
        "z": np.zeros(n),
    }
    if mol is not None:
        cols["mol"] = np.asarray(mol)
    for name, v in (("vx", vx), ("vy", vy), ("omegaz", omegaz)):
        if v is not None:
            cols[name] = np.asarray(v, float)
    return Frame(step, cols, box(), time=time)


def hex_bed(
    top: float,
    r: float = R_GRAIN,
    drum_radius: float = R_DRUM,
    spacing: float | None = None,
    x_offset: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Centres of a hexagonal lattice (spacing 2r unless given) inside the drum (|c| + r ≤
    R_drum) with centres at or below ``top`` (m). Rows are horizontal, the top row is exactly
    at y = ``top``; with ``x_offset`` = 0 the set is mirror-symmetric about x = 0 (an offset
    shifts the lattice sideways before clipping, e.g. off the surface columns' edges)."""
    a = 2.0 * r if spacing is None else spacing
    dy = a * math.sqrt(3.0) / 2.0
    xs, ys = [], []
    k = 0
    while True:
        y = top - k * dy
        if y < -drum_radius:
            break
        shift = 0.0 if k % 2 == 0 else 0.5 * a
        n = int(drum_radius / a) + 2
        row = x_offset + shift + a * np.arange(-n, n + 1)
        row = row[np.hypot(row, y) + r <= drum_radius]
        xs.append(row)
        ys.append(np.full(row.size, y))
        k += 1
    return np.concatenate(xs), np.concatenate(ys)


def rotate(x: np.ndarray, y: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotate points counter-clockwise by ``angle`` (rad) about the origin."""
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


def context(omega: float = 0.5, **kw: object) -> Context:
    base: dict[str, object] = {"drum_radius_m": R_DRUM, "omega_rad_per_s": omega, "dt_s": 1e-5,
                               "inertia_factor": 0.4, "youngs": 3.16e5,
                               "gamma_n_per_s": 1.5e4, "gamma_s_per_s": 3e4, "mu": 0.5}
    base.update(kw)
    return Context(**base)  # type: ignore[arg-type]


def trajectory(frames: list[Frame]) -> Trajectory:
    return Trajectory.from_frames(frames)


@pytest.fixture
def synth() -> ModuleType:
    """This module: the builders above."""
    return sys.modules[__name__]
