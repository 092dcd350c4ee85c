"""Throughput of the reference engine on a settled-like bed in the drum.

:func:`throughput` (particle-steps per second) runs the spheres model of the paper (mapped to the
``lammps`` law, as in docs/engines.md: K = Y/sqrt(R_eff) of the mean radius, eta = gamma_N,
x_t = gamma_S/gamma_N, mu; gravity; smooth drum turning at ``omega``) on a bed made once by
:func:`settled_bed` (a triangular lattice in the lower part of the drum, settled under gravity by
the reference itself) and cached as ``.npz`` in ``cache_dir``.

Parameters (the paper's, in SI): Y = 1e4 N/m^1.5, gamma_N = 1.5e4 1/s, gamma_S = 3e4 1/s,
mu = 0.5, R = 1 mm with a 10 % Gaussian spread (clipped at 3 sigma), rho = 2500 kg/m^3, sphere
mass and inertia (0.4 m R^2), drum radius 80 mm × sqrt(N/2400) (the paper's 2400 grains in a drum
of diameter 160 R), skin 2e-4 m (LAMMPS ``neighbor 2e-4 bin``).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from .integrators import make_integrator
from .laws import LammpsParams, effective_radius, wall_effective_radius
from .simulation import Simulation
from .system import Particles, System
from .walls import SmoothDrum

Y = 1e4
GAMMA_N = 1.5e4
GAMMA_S = 3e4
MU = 0.5
R_MEAN = 1e-3
SPREAD = 0.1
RHO = 2500.0
G = 9.81
SKIN = 2e-4


def drum_radius(n: int) -> float:
    """80 R̄ × sqrt(n / 2400) (m)."""
    return 80.0 * R_MEAN * float(np.sqrt(n / 2400.0))


def radii(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = R_MEAN * (1.0 + SPREAD * rng.standard_normal(n))
    return np.clip(r, R_MEAN * (1 - 3 * SPREAD), R_MEAN * (1 + 3 * SPREAD))


def lattice(n: int, radius: np.ndarray, R_drum: float) -> np.ndarray:
    """The n lowest sites of a triangular lattice (spacing 2 R_max) inside the drum."""
    a = 2.0 * float(radius.max()) * 1.001
    rows = int(2 * R_drum / (a * np.sqrt(3) / 2)) + 2
    cols = int(2 * R_drum / a) + 2
    iy, ix = np.mgrid[0:rows, 0:cols]
    x = -R_drum + a * (ix + 0.5 * (iy % 2))
    y = -R_drum + a * np.sqrt(3) / 2 * iy
    x, y = x.ravel(), y.ravel()
    inside = np.hypot(x, y) < R_drum - a
    x, y = x[inside], y[inside]
    if x.size < n:
        raise ValueError(f"n = {n}: the lattice holds only {x.size} grains in this drum")
    order = np.lexsort((x, y))[:n]
    return np.column_stack([x[order], y[order]])


def paper_system(
    x: np.ndarray,
    radius: np.ndarray,
    *,
    omega: float = 0.0,
    friction: bool = True,
    track_energy: bool = False,
    v: np.ndarray | None = None,
    w: np.ndarray | None = None,
) -> System:
    """The paper's spheres model in the ``lammps`` law (see the module docstring)."""
    n = radius.size
    mass = 4.0 / 3.0 * np.pi * radius**3 * RHO
    R_drum = drum_radius(n)
    Reff = float(effective_radius(R_MEAN, R_MEAN))
    Reff_w = float(wall_effective_radius("lammps", np.array(R_MEAN), -2.0 * R_drum))
    x_t = GAMMA_S / GAMMA_N if friction else 0.0
    mu = MU if friction else 0.0
    pair = LammpsParams(K=Y / np.sqrt(Reff), eta=GAMMA_N, x_t=x_t, mu=mu)
    wallp = LammpsParams(K=Y / np.sqrt(Reff_w), eta=GAMMA_N, x_t=x_t, mu=mu)
    parts = Particles(x=x, radius=radius, mass=mass, v=v, omega=w, inertia_factor=0.4)
    return System(
        parts,
        contact=pair,
        wall=SmoothDrum(R_drum, omega=omega, convention="exact"),
        wall_contact=wallp,
        gravity=(0.0, -G),
        skin=SKIN,
        track_energy=track_energy,
    )


def _cache_dir(cache_dir: str | os.PathLike | None) -> Path:
    if cache_dir is None:
        cache_dir = os.environ.get(
            "REFERENCE_IMPL_CACHE", Path.home() / ".cache" / "reference_impl"
        )
    p = Path(cache_dir)
    p.mkdir(parents=True, exist_ok=True)
    return p


def settled_bed(
    n: int,
    *,
    seed: int = 0,
    settle_time: float = 0.16,
    dt: float = 4e-6,
    cache_dir: str | os.PathLike | None = None,
) -> dict[str, np.ndarray]:
    """x (n, 2), v, omega, radius of a bed settled for ``settle_time`` s (cached as .npz).

    From the lattice (spacing 2 R_max, no contacts) the grains fall and compact; after 0.16 s
    (4e4 steps of 4e-6 s) a 2400-grain bed has ~2 contacts per grain and a kinetic energy of
    ~1e-8 J per grain (measured), which is what the throughput depends on.
    """
    path = _cache_dir(cache_dir) / f"bed_n{n}_seed{seed}_t{settle_time:g}_dt{dt:g}.npz"
    if path.exists():
        with np.load(path) as d:
            return {k: d[k] for k in d.files}
    r = radii(n, seed)
    x = lattice(n, r, drum_radius(n))
    system = paper_system(x, r)
    sim = Simulation(system, make_integrator("verlet", dt))
    sim.run(round(settle_time / dt))
    st = sim.state
    out = {"x": st.x.copy(), "v": st.v.copy(), "omega": st.W.copy(), "radius": r}
    np.savez(path, **out)
    return out


def throughput(
    n: int,
    steps: int,
    method: str = "verlet",
    *,
    dt: float | None = None,
    omega: float = 0.1,
    friction: bool = True,
    warmup: int = 20,
    cache_dir: str | os.PathLike | None = None,
    **integrator_options: Any,
) -> float:
    """Particle-steps per second of ``method`` on the settled bed of ``n`` grains.

    ``dt`` defaults to 2e-6 s (Verlet) or 5e-7 s (Gear; its damping limit is ~12× smaller).
    ``friction=False`` drops the tangential force (and so ω): the frictionless cost.
    """
    bed = settled_bed(n, cache_dir=cache_dir)
    if dt is None:
        dt = 2e-6 if method == "verlet" else 5e-7
    w = bed["omega"] if friction else None
    system = paper_system(bed["x"], bed["radius"], omega=omega, friction=friction, v=bed["v"], w=w)
    sim = Simulation(system, make_integrator(method, dt, **integrator_options))
    sim.run(warmup)
    t0 = time.perf_counter()
    sim.run(steps)
    elapsed = time.perf_counter() - t0
    return n * steps / elapsed


def main() -> None:  # pragma: no cover - manual benchmark
    for n in (2000, 2400, 10000, 20000):
        for method, fr in (("verlet", True), ("verlet", False), ("gear-6", True)):
            rate = throughput(n, 500, method, friction=fr)
            print(f"n={n:6d} {method:8s} friction={fr!s:5s} {rate:.3e} particle-steps/s")


if __name__ == "__main__":  # pragma: no cover
    main()
