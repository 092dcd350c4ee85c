"""One clump on its own: its vibration frequencies and damping rates from a small perturbation
against the eigen-analysis of its springs (reference and LAMMPS), and the breathing mode, whose
compression half feels the four corner-middle contacts (Y and γ_N m_eff added along the spokes).

Measurement: the grain starts at its rest shape with random sphere velocities without
rigid-body motion (displacements of about 1e-7 L follow); the state (x − x_rest, dt v,
dt² f/M) is projected on the left eigenvectors of one velocity-Verlet step's map
(:func:`helpers.clumps.discrete_modes`); each projection is a pure exponential μ^n of its
mode, and the fit of log|z| and of its phase gives s = σ + iω (damping rate, angular
frequency). The continuous eigen-analysis of M ẍ + C ẋ + K x = 0 differs from the step's own
eigenvalues by the integrator's error at this dt (first order: the dashpots see the half-step
velocity), which the tests print and bound.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import clumps as cs

from drumgen.engines import reference

DT = 5e-8
#: Record every this many steps (the phase advances ≤ 0.04 rad between records).
EVERY = 10
#: Run length: the slowest deformation mode (σ = 4.6e3/s) decays to 6 % of its amplitude.
DURATION = 6e-4
#: Fit each mode while it is above this fraction of its initial modal amplitude.
WINDOW = 1e-2
#: Springs only: Y = 1e-12 N/m makes the corner-middle contacts exert < 1e-20 N at the test's
#: overlaps (3e-9 m), 1e-16 of the spring forces: below round-off.
NO_CONTACT = {"youngs": 1e-12, "gamma_n": 0.0}
#: |s_measured − s_step| / |s|: the fast modes (decayed to 1e-2 while the slow ones persist)
#: see the slow modes' second-order geometric terms (∝ amplitude / L = 1e-7) and round-off
#: (positions of 1e-3 m carry 2e-19 m, 1e-11 of the 3e-11 m displacements): measured ≤ 8.4e-5
#: at this amplitude, 10× more at 1e-6 L (the nonlinearity) and ≤ 2.4e-5 at 1e-8 L (round-off);
#: the slow modes agree to ≤ 1e-7.
TOL_STEP = 2e-4


def _reference_states(scene, packing, dt: float, steps: int, every: int):  # type: ignore[no-untyped-def]
    from reference_impl.integrators import VelocityVerlet
    from reference_impl.simulation import Simulation

    sim = Simulation(reference.build_system(scene, packing, track_energy=False),
                     VelocityVerlet(dt))
    t, x, v, f = [], [], [], []

    def grab(s) -> None:  # type: ignore[no-untyped-def]
        st = s.state
        t.append(st.t)
        x.append(st.x.ravel().copy())
        v.append(st.v.ravel().copy())
        f.append(st.f.ravel().copy())

    sim.run(steps, every=every, callback=grab)
    return np.array(t), np.array(x), np.array(v), np.array(f)


def _lammps_states(scene, packing, tmp: Path):  # type: ignore[no-untyped-def]
    from drumgen.crossval.runs import frames
    from drumgen.engines import lammps

    m = lammps.run(scene, tmp, packing=packing, progress=False)
    assert m["completed"], m["failure"]
    fr = frames(tmp, m, columns=("x", "y", "vx", "vy", "fx", "fy"))
    keep = fr.step > 0

    def xy(a: str, b: str) -> np.ndarray:
        return np.stack([fr[a][keep], fr[b][keep]], axis=2).reshape(int(keep.sum()), -1)

    return (fr.step[keep] * scene.run.dt, xy("x", "y"), xy("vx", "vy"), xy("fx", "fy"))


def _measure(scene, engine: str, tmp: Path | None = None):  # type: ignore[no-untyped-def]
    """(continuous s, step's s, measured s) per deformation mode of the scene's grain."""
    pk = cs.rest_packing(scene)
    M, K, C = cs.grain_matrices(scene, pk)
    s_c = cs.continuous_modes(M, K, C)
    s_d, _right, left = cs.discrete_modes(M, K, C, DT)
    modes = cs.deformation_modes(s_d)
    assert modes.size >= 7  # 7 deformation modes (an overdamped pair counts twice)
    # a kick of 1e-7 L ω_A1 m/s: displacements of about 1e-7 L
    start = cs.perturbed(pk, cs.initial_state(pk, 1e-7 * cs.SIDE * 8e4))
    x_rest = np.column_stack([pk.x, pk.y]).ravel()
    if engine == "reference":
        t, x, v, f = _reference_states(scene, start, DT, round(DURATION / DT), EVERY)
    else:
        assert tmp is not None
        t, x, v, f = _lammps_states(scene, start, tmp)
    y = cs.scaled_state(x - x_rest, v, f, M, DT)
    out = []
    for k in modes:
        z = cs.modal_series(y, left, k)
        win = np.abs(z) > WINDOW * np.abs(z[0])
        assert win.sum() > 50
        s_m = cs.fit_rates(t[win], z[win])
        out.append((s_c[np.argmin(np.abs(s_c - s_d[k]))], s_d[k], s_m))
    return out


def _report(rows, label: str) -> None:  # type: ignore[no-untyped-def]
    for s_c, s_d, s_m in rows:
        print(f"{label}: eigen-analysis sigma = {-s_c.real:.6g}/s omega = {s_c.imag:.6g} rad/s; "
              f"measured sigma = {-s_m.real:.6g} omega = {s_m.imag:.6g}; "
              f"|meas - step|/|s| = {abs(s_m - s_d) / abs(s_d):.2e}, "
              f"|step - eigen|/|s| = {abs(s_d - s_c) / abs(s_c):.2e}")


def _check(rows) -> None:  # type: ignore[no-untyped-def]
    for s_c, s_d, s_m in rows:
        assert abs(s_m - s_d) <= TOL_STEP * abs(s_d), (s_c, s_d, s_m)
        # The step's own deviation from the continuum is first order in |s| dt (≤ 4.1e-3
        # here): measured 0.14-0.55 |s| dt for underdamped modes, 1.8 |s| dt for the "middle"
        # grain's mode with damping ratio 0.96; 3 |s| dt bounds them. At a double root (its
        # nearly critically damped pair, |Im s| < 5 % |s|) eigenvalues move as the square
        # root of a perturbation (there: 6.9e-2): only reported.
        if abs(s_c.imag) >= 0.05 * abs(s_c):
            assert abs(s_d - s_c) <= 3.0 * abs(s_c) * DT * abs(s_c), (s_c, s_d)


@pytest.mark.parametrize("spoke", ["corner", "middle"])
def test_reference_modes_match_the_eigen_analysis(spoke: str) -> None:
    """The 7 deformation modes of the springs (corner: proportional damping, σ = γ_b ω²/(2α)
    per mode; middle: non-proportional, an overdamped pair) in the reference engine."""
    scene = cs.one_grain(spoke=spoke, dt=DT, **NO_CONTACT)
    rows = _measure(scene, "reference")
    _report(rows, f"reference, spoke mass {spoke}")
    _check(rows)
    if spoke == "corner":
        # proportional damping: every mode has σ/ω² = γ_b/(2α) exactly in the continuum
        ratio = [(-s_c.real) / abs(s_c) ** 2 for s_c, _, _ in rows]
        assert np.allclose(ratio, 3e4 * cs.rest_packing(scene).mass[0] / 2.0 / (2 * 1e4),
                           rtol=1e-9)


@pytest.mark.lammps
def test_lammps_modes_match_the_eigen_analysis(tmp_path: Path) -> None:
    """The same grain in LAMMPS (bpm/spring bonds, its own deck and runner)."""
    steps = round(DURATION / DT)
    scene = cs.one_grain(dt=DT, steps=steps, dump_every=EVERY, **NO_CONTACT)
    rows = _measure(scene, "lammps", tmp_path / "modes")
    _report(rows, "LAMMPS, spoke mass corner")
    _check(rows)


# --------------------------------------------------------------------------- breathing mode


def _breathing(scene):  # type: ignore[no-untyped-def]
    """The rest packing with every corner moving radially outwards at 1e-6 L ω m/s (the
    breathing mode A1, the only deformation mode of its symmetry: the motion stays in it)."""
    pk = cs.rest_packing(scene)
    x = np.column_stack([pk.x, pk.y])
    d = x[:4] - x[4]
    d /= np.linalg.norm(d, axis=1)[:, None]
    vel = np.vstack([1e-6 * cs.SIDE * 8e4 * d, [[0.0, 0.0]]]).ravel()
    return pk, cs.perturbed(pk, np.concatenate([np.zeros(10), vel]))


def _half_cycles(t: np.ndarray, x: np.ndarray, v: np.ndarray) -> list[tuple[str, float, float]]:
    """(phase, duration s, |u̇_end / u̇_start|) of each half cycle between zero crossings of the
    mean spoke extension u; u̇ the mean radial velocity of the corners."""
    xy = x.reshape(len(t), 5, 2)
    vv = v.reshape(len(t), 5, 2)
    d = xy[:, :4] - xy[:, 4:5]
    r = np.linalg.norm(d, axis=2)
    u = r.mean(axis=1) - cs.SIDE / math.sqrt(2.0)
    ud = (np.sum((vv[:, :4] - vv[:, 4:5]) * d, axis=2) / r).mean(axis=1)
    k = np.flatnonzero(np.sign(u[1:]) != np.sign(u[:-1]))
    w = u[k] / (u[k] - u[k + 1])
    tz = t[k] + w * (t[k + 1] - t[k])
    vz = ud[k] + w * (ud[k + 1] - ud[k])
    out = []
    for a in range(len(k) - 1):
        phase = "compression" if vz[a] < 0 else "extension"
        out.append((phase, tz[a + 1] - tz[a], abs(vz[a + 1] / vz[a])))
    return out


def _predicted(scene, packing, phase: str) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """(π/ω_d, e^{−σ π/ω_d}) of the breathing mode in one phase: a corner moving radially by u
    stretches both its edges by √2 u and its spoke by u, so k = 3α, c = 2 γ_e + γ_s (radial
    components); in compression the contact adds Y and γ_N m_eff (the middle sphere stays at
    rest by symmetry)."""
    m_c, m_m = packing.mass[0], packing.mass[4]
    b = scene.bonds
    gam = b.gamma_sp * m_c / 2.0
    k, c = 3.0 * b.alpha, 3.0 * gam
    if phase == "compression":
        k += scene.contact.youngs
        c += scene.contact.gamma_n * m_c * m_m / (m_c + m_m)
    sigma = c / (2.0 * m_c)
    wd = math.sqrt(k / m_c - sigma**2)
    return math.pi / wd, math.exp(-sigma * math.pi / wd)


#: Half-period and per-half-cycle decay against the piecewise-linear prediction: velocity
#: Verlet's first-order error at dt = 5e-8 s (the A1 mode's step eigenvalue is 5.9e-4 off the
#: continuum's) plus the switch of the law inside a step (dt / half period ≤ 1.5e-3).
TOL_BREATHING = 3e-3


#: Samples of the breathing runs: every 5 steps, 140 per half period; the zero crossings are
#: interpolated linearly, exact up to the curvature u'' = −2σ u̇ there: ≤ 1e-5 of a half period.
BREATH_EVERY = 5


def _check_breathing(scene, packing, cycles) -> None:  # type: ignore[no-untyped-def]
    phases = {p for p, _, _ in cycles}
    assert phases == {"compression", "extension"}
    assert len(cycles) >= 4
    te, _ = _predicted(scene, packing, "extension")
    tc, _ = _predicted(scene, packing, "compression")
    assert tc < 0.9 * te  # the contacts make the compression half 13 % shorter
    for phase, dur, decay in cycles:
        t_p, d_p = _predicted(scene, packing, phase)
        print(f"{phase}: half period {dur:.6g} s (predicted {t_p:.6g}), decay {decay:.6g} "
              f"(predicted {d_p:.6g})")
        assert abs(dur / t_p - 1.0) <= TOL_BREATHING
        assert abs(math.log(decay) / math.log(d_p) - 1.0) <= TOL_BREATHING


def test_breathing_mode_feels_the_corner_middle_contacts() -> None:
    """Reference: the compression half cycles run with k = 3α + Y, the extension ones with
    3α (the contacts between one grain's spheres are in the force loop)."""
    scene = cs.one_grain(dt=DT)
    pk, start = _breathing(scene)
    t, x, v, _ = _reference_states(scene, start, DT, 5000, BREATH_EVERY)
    _check_breathing(scene, pk, _half_cycles(t, x, v))


@pytest.mark.lammps
def test_breathing_mode_in_lammps(tmp_path: Path) -> None:
    """LAMMPS: special_bonds lj/coul 1 1 1 keeps the corner-middle contacts."""
    scene = cs.one_grain(dt=DT, steps=5000, dump_every=BREATH_EVERY)
    pk, start = _breathing(scene)
    t, x, v, _ = _lammps_states(scene, start, tmp_path / "breathing")
    _check_breathing(scene, pk, _half_cycles(t, x, v))
