"""Energy conservation: 50 discs bouncing in a static drum under gravity, elastic Hertz contacts
(no damping, no friction), dt = t_c / 50 at the largest impact speed.

Verlet: |ΔE|/E <= 1e-3 over 1e5 steps, and no secular growth (the largest |ΔE| in the second half
at most twice that of the first). Gear-6's drift is reported per dt (Gear is not symplectic).
Also the energy ledger: with damping and friction, kinetic + potential energy lost equals the
dissipation booked by the laws plus the wall's work (to the integrator's accuracy).
"""

from __future__ import annotations

import math

import numpy as np

from reference_impl.integrators import Gear, VelocityVerlet
from reference_impl.laws import PaperParams
from reference_impl.simulation import Simulation
from reference_impl.system import Particles, System
from reference_impl.walls import SmoothDrum

R_DRUM = 0.02
R = 1e-3
RHO = 2500.0
M = 4 / 3 * math.pi * R**3 * RHO
Y = 1e4
G = 9.81
C_HERTZ = 2 * math.sqrt(math.pi) * math.gamma(7 / 5) / math.gamma(9 / 10)


def _discs(n=50, seed=0):
    """n non-overlapping discs at random in the drum, at rest."""
    rng = np.random.default_rng(seed)
    pts: list[np.ndarray] = []
    while len(pts) < n:
        p = rng.uniform(-R_DRUM, R_DRUM, 2)
        if np.hypot(*p) > R_DRUM - 1.2 * R:
            continue
        if all(np.hypot(*(p - q)) > 2.2 * R for q in pts):
            pts.append(p)
    return np.array(pts)


def _dt():
    """t_c / 50 for the hardest impact: a pair meeting at twice the speed of a fall across the
    drum (m_eff = m/2), which is shorter than a wall impact at that speed (m_eff = m)."""
    v = 2 * math.sqrt(2 * G * 2 * R_DRUM)
    m_eff = M / 2
    delta = (5 * m_eff * v**2 / (4 * Y)) ** 0.4
    return C_HERTZ * delta / v / 50


def _system(damped=False):
    if damped:
        p = PaperParams(Y=Y, gamma_n=1.5e3, gamma_s=3e3, mu=0.3)
    else:
        p = PaperParams(Y=Y, gamma_n=0.0, gamma_s=0.0, mu=0.0)
    parts = Particles(x=_discs(), radius=R, mass=M, inertia_factor=0.5)
    return System(
        parts,
        contact=p,
        wall=SmoothDrum(R_DRUM, omega=0.5 if damped else 0.0),
        wall_contact=p,
        gravity=(0.0, -G),
        skin=2e-4,
        track_energy=damped,
    )


def _energy(sim):
    ke, kr = sim.system.kinetic_energy(sim.state)
    pe = sim.system.potential_energy(sim.state)
    return ke + kr + pe["elastic"] + pe["gravity"]


def _drift(sim, steps, every):
    e = []
    sim.run(steps, every=every, callback=lambda s: e.append(_energy(s)))
    return np.array(e)


def test_verlet_conserves_energy_over_1e5_steps():
    system = _system()
    assert system.effects == ["pair:paper", "gravity", "wall:paper(exact)"]
    sim = Simulation(system, VelocityVerlet(_dt()))
    e0 = _energy(sim)
    # E measured from the lowest reachable height (the bottom of the drum) so that E > 0
    e_ref = e0 - float(np.sum(system.mass)) * G * (-(R_DRUM - R))
    assert e_ref > 0.5 * float(np.sum(system.mass)) * G * R_DRUM  # a sensible reference
    e = _drift(sim, 100_000, 100)
    de = np.abs(e - e0)
    assert de.max() / e_ref <= 1e-3  # the reference's energy-drift bound
    half = de.size // 2
    assert de[half:].max() <= 2 * de[:half].max()  # no secular growth
    ke, _ = system.kinetic_energy(sim.state)
    assert ke > 0.05 * e_ref  # still a bouncing gas: energy was not lost somewhere


def test_gear_energy_drift_is_reported(record_property):
    """Gear-6 (c0 = 3/16) on the same system for 2e4 steps at two step sizes; reported."""
    out = {}
    for div in (1, 2):
        system = _system()
        sim = Simulation(system, Gear(_dt() / div, 6))
        e0 = _energy(sim)
        e_ref = e0 - float(np.sum(system.mass)) * G * (-(R_DRUM - R))
        assert e_ref > 0
        e = _drift(sim, 20_000 * div, 1000 * div)
        out[div] = float(np.abs(e - e0).max() / e_ref)
        record_property(f"gear6_drift_dt_tc_over_{50 * div}", out[div])
    print(f"Gear-6 |ΔE|/E over 2e4 t_c/50-steps: {out[1]:.2e} (t_c/50), {out[2]:.2e} (t_c/100)")
    assert out[2] < out[1]  # smaller steps drift less


def test_energy_ledger_balances_with_damping_friction_and_a_turning_wall():
    """ΔE_mech = W_wall - D, to the integrator's O(dt) accuracy: the residual shrinks with dt."""
    residuals = []
    for div in (1, 2):
        system = _system(damped=True)
        sim = Simulation(system, VelocityVerlet(_dt() / div))
        sim.run(8000 * div)
        en = sim.energy()
        d = en["dissipated_normal_J"] + en["dissipated_tangential_J"] + en["dissipated_sliding_J"]
        assert en["dissipated_normal_J"] > 0
        assert en["dissipated_sliding_J"] > 0
        assert en["dissipated_tangential_J"] > 0
        assert en["wall_work_J"] != 0.0
        residuals.append(abs(en["balance_residual_J"]) / d)
    assert residuals[0] < 0.05  # measured 0.85 % of the dissipated energy at t_c/50
    assert residuals[1] < 0.75 * residuals[0]  # shrinking with dt (first order: ratio ~0.5)
