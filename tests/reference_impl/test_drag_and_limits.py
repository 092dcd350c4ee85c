"""Wall drag (a disc held at its centre, spun up by the turning drum) against solve_ivp, and the
critical time steps tested against reality: normal damping diverges just above the predicted
limit and not just below; above the tangential limit the Coulomb cap prevents a blow-up but
leaves a false steady slip, exactly 0 below the limit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from reference_impl.integrators import Gear, VelocityVerlet
from reference_impl.laws import LammpsParams, LiggghtsParams, PaperParams, wall_effective_radius
from reference_impl.simulation import Simulation
from reference_impl.stability import stability_limit
from reference_impl.system import HELD, Particles, System
from reference_impl.walls import SmoothDrum

R_DRUM = 0.08
R = 1e-3
XI = 1e-5  # held overlap with the wall (m)
M = 4 / 3 * math.pi * R**3 * 2500.0
K_INERTIA = 0.4  # sphere inertia, I = 0.4 m R^2
I = K_INERTIA * M * R**2
OMEGA = 0.5  # rad/s
Y, ETA, X_T, MU = 1e4, 1.5e4, 2.0, 0.5


def _wall_params(law):
    if law == "lammps":
        Reff = float(wall_effective_radius("lammps", np.array(R), -2 * R_DRUM))
        return LammpsParams(K=Y / math.sqrt(Reff), eta=ETA, x_t=X_T, mu=MU)
    if law == "paper":
        return PaperParams(Y=Y, gamma_n=ETA, gamma_s=X_T * ETA, mu=MU)
    s = math.sqrt(R * XI)
    return LiggghtsParams(kn=Y / math.sqrt(R), gamman=ETA / s, gammat=X_T * ETA / s, mu=MU)


def _held_disc(law, convention="exact", omega0=0.0):
    x = np.array([[0.0, -(R_DRUM - R + XI)]])  # at the bottom, overlapping the wall by XI
    parts = Particles(
        x=x, radius=R, mass=M, omega=[omega0], motion=[HELD], inertia_factor=K_INERTIA
    )
    drum = SmoothDrum(R_DRUM, OMEGA, convention=convention)
    return System(parts, wall=drum, wall_contact=_wall_params(law), skin=1e-4)


def _arms(law):
    """(velocity arm, torque arm) of the law at the wall."""
    return (R - XI / 2, R - XI / 2) if law == "liggghts" else (R, R)


def _ode(law, t_eval):
    """I ω' = -a_τ F_t, F_t = -sign(v_t) min(γ |v_t|, μ F_n), v_t = Ω R_drum - a_v ω."""
    p = _wall_params(law)
    a_v, a_t = _arms(law)
    if law == "lammps":
        Reff = float(wall_effective_radius("lammps", np.array(R), -2 * R_DRUM))
        Fn, gamma = p.K * math.sqrt(XI * Reff) * XI, p.x_t * p.eta * M
    elif law == "paper":
        Fn, gamma = Y * XI**1.5, p.gamma_s * M
    else:
        s = math.sqrt(R * XI)
        Fn, gamma = p.kn * s * XI, p.gammat * s * M
    v_wall = OMEGA * R_DRUM

    def rhs(t, y):
        v_t = v_wall - a_v * y[0]
        Ft = -math.copysign(min(gamma * abs(v_t), MU * Fn), v_t)
        return [-a_t * Ft / I]

    sol = solve_ivp(
        rhs,
        [0, t_eval[-1]],
        [0.0],
        t_eval=t_eval,
        rtol=1e-12,
        atol=1e-12,
        method="DOP853",
        max_step=1e-6,
    )
    return sol.y[0], gamma, Fn


def _spin_up(law, dt, t_end, convention="exact"):
    system = _held_disc(law, convention)
    sim = Simulation(system, VelocityVerlet(dt))
    n = round(t_end / dt)
    w = np.empty(n)
    sim.run(n, every=1, callback=lambda s: w.__setitem__(s.step - 1, s.state.W[0]))
    return dt * np.arange(1, n + 1), w, sim


def test_wall_drag_follows_the_ode_through_both_branches():
    t_end = 1.5e-3
    errs = []
    for dt in (1e-6, 5e-7, 2.5e-7):
        t, w, sim = _spin_up("lammps", dt, t_end)
        assert np.all(sim.state.X[:, 0] == [0.0, -(R_DRUM - R + XI)])  # the centre is held
        w_ode, gamma, Fn = _ode("lammps", t)
        errs.append(np.abs(w - w_ode).max())
    # both branches are crossed: at t = 0 the cap binds (γ |v_t| ≫ μ F_n), at the end it does not
    assert gamma * OMEGA * R_DRUM > 10 * MU * Fn
    assert abs(w_ode[-1] - OMEGA * R_DRUM / R) < 1e-6 * w_ode[-1]
    # Verlet in LAMMPS's order is first order with a velocity-dependent torque: halving dt
    # halves the error (ratio 2; accept 1.6-2.6)
    r = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((r > 1.6) & (r < 2.6))
    assert errs[-1] < 1e-3 * OMEGA * R_DRUM / R


@pytest.mark.parametrize(
    ("law", "convention"),
    [
        ("lammps", "exact"),
        ("lammps", "lammps"),
        ("paper", "exact"),
        ("liggghts", "exact"),
        ("lammps", "liggghts_primitive"),
    ],
)
def test_final_spin_is_wall_speed_over_arm(law, convention):
    """ω_∞ = v_wall / a_v to 1e-6: v_wall = Ω R_drum at the contact point (Ω times the centre
    distance for the LIGGGHTS primitive), a_v = R (R - ξ/2 for liggghts)."""
    _, w, _ = _spin_up(law, 5e-7, 2.5e-3, convention)
    a_v, _ = _arms(law)
    v_wall = OMEGA * (R_DRUM - R + XI if convention == "liggghts_primitive" else R_DRUM)
    assert w[-1] == pytest.approx(v_wall / a_v, rel=1e-6)


# ------------------------------------------------------------------ time-step limits


def _viscous_rate():
    """Relaxation rate of the held disc's slip in the viscous branch: γ a_v a_τ / I."""
    return X_T * ETA * M * R * R / I


@pytest.mark.parametrize(("factor", "slips"), [(0.98, False), (1.02, True)])
def test_false_steady_slip_above_the_tangential_limit(factor, slips):
    """Held disc on the turning drum, Verlet at 0.98 and 1.02 × the predicted limit
    dt = 2.0 / (γ m R^2 / I): the spin never blows up (Coulomb cap), but above the limit the
    slip v_t does not vanish."""
    dt = factor * stability_limit("verlet", "damping") / _viscous_rate()
    system = _held_disc("lammps", omega0=OMEGA * R_DRUM / R * 0.999)
    sim = Simulation(system, VelocityVerlet(dt))
    sim.run(4000)
    slips_now = []

    def record(s):
        st = s.state
        slips_now.append(OMEGA * R_DRUM - R * st.W[0])

    sim.run(200, every=1, callback=record)
    slip = np.abs(np.array(slips_now))
    v_wall = OMEGA * R_DRUM
    assert np.all(np.isfinite(slip))  # bounded by the cap
    assert slip.max() < 1e-2 * v_wall
    if slips:
        assert slip.mean() > 1e-8 * v_wall
    else:
        assert slip.max() <= 1e-14 * v_wall  # 0 to a few ulps of the wall speed


def _pure_dashpot_pair(method, factor):
    """Two discs pressed together by a pure dashpot (Y = 0): relative motion decays at rate η;
    run at factor × the predicted limit z_damping / η. Returns (initial, largest) speeds."""
    eta = 1.5e4
    dt = factor * stability_limit(method, "damping") / eta
    x = np.array([[-R + 5e-5, 0.0], [R - 5e-5, 0.0]])  # overlap 1e-4 m
    v0 = 1e-3
    v = np.array([[v0 / 2, 0.0], [-v0 / 2, 0.0]])
    p = PaperParams(Y=0.0, gamma_n=eta, gamma_s=0.0, mu=0.0)
    system = System(Particles(x=x, radius=R, mass=M, v=v), contact=p, skin=1e-4)
    integ = VelocityVerlet(dt) if method == "verlet" else Gear(dt, int(method[-1]))
    sim = Simulation(system, integ)
    speeds = []
    sim.run(1500, every=1, callback=lambda s: speeds.append(abs(s.state.V[0, 1] - s.state.V[0, 0])))
    return v0, np.array(speeds)


@pytest.mark.parametrize("method", ["verlet", "gear-4", "gear-6"])
def test_normal_damping_diverges_just_above_the_predicted_limit(method):
    v0, below = _pure_dashpot_pair(method, 0.98)
    assert below.max() <= 1.01 * v0  # decays
    assert below[-1] < 1e-3 * v0
    v0, above = _pure_dashpot_pair(method, 1.02)
    assert above.max() > 100 * v0  # amplified (until the discs fly apart)
