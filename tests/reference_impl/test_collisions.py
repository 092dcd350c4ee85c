"""Two-disc head-on collisions through the full engine (System + Simulation).

Hertz without damping: δ_max = (5 m_eff v^2 / (4K))^{2/5}, t_c = c δ_max / v with
c = 2 sqrt(pi) Γ(7/5) / Γ(9/10) (exact, via math.gamma), measured from the dense output (zeros of
ξ and of dξ/dt inside a step, by the cubic Hermite interpolant), and the convergence order on x
after the contact. With damping: the restitution e(v) against solve_ivp (rtol 1e-12) of the same
ODE with the normal force floored at zero; the paper's parameters: the grains never separate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from reference_impl.integrators import Gear, VelocityVerlet, hermite_coefficients
from reference_impl.laws import PaperParams
from reference_impl.simulation import Simulation
from reference_impl.system import Particles, System

C_HERTZ = 2 * math.sqrt(math.pi) * math.gamma(7 / 5) / math.gamma(9 / 10)
R = 1e-3
RHO = 2500.0
M = 4 / 3 * math.pi * R**3 * RHO  # sphere mass (the paper's reading, docs/physics.md)
M_EFF = M / 2
Y = 1e4  # N/m^1.5, the paper's Y read in SI


def hertz_closed_form(v: float, K: float = Y) -> tuple[float, float]:
    delta = (5 * M_EFF * v**2 / (4 * K)) ** 0.4
    return delta, C_HERTZ * delta / v


def _collide(params, v, dt, t_end, integrator="verlet", gap=1e-5):
    """Run two discs approaching at relative speed v; record s = x2 - x1 and ds/dt each step."""
    x = np.array([[-(R + gap / 2), 0.0], [R + gap / 2, 0.0]])
    vel = np.array([[v / 2, 0.0], [-v / 2, 0.0]])
    system = System(Particles(x=x, radius=[R, R], mass=[M, M], v=vel), contact=params, skin=2e-4)
    integ = VelocityVerlet(dt) if integrator == "verlet" else Gear(dt, 6, c0=3 / 20)
    sim = Simulation(system, integ)
    n = math.ceil(t_end / dt)
    s = np.empty(n + 1)
    vs = np.empty(n + 1)
    s[0], vs[0] = 2 * (R + gap / 2), -v

    def record(sim):
        k = sim.step
        s[k] = sim.state.X[0, 1] - sim.state.X[0, 0]
        vs[k] = sim.state.V[0, 1] - sim.state.V[0, 0]

    sim.run(n, every=1, callback=record)
    return s, vs, n * dt, sim


def _crossings(s, vs, dt, level):
    """Times where s(t) = level, from the cubic Hermite interpolant of each step."""
    out = []
    for k in np.flatnonzero(np.sign(s[:-1] - level) != np.sign(s[1:] - level)):
        c = hermite_coefficients(s[k] - level, vs[k], s[k + 1] - level, vs[k + 1], dt)
        roots = [
            r.real for r in np.roots(c) if abs(r.imag) < 1e-12 and -1e-12 <= r.real <= 1 + 1e-12
        ]
        out.append((k + min(roots, key=lambda r: abs(r - 0.5))) * dt)
    return out


def _min_s(s, vs, dt):
    """Smallest s along the interpolant: zero of ds/dt in the step where ds/dt changes sign."""
    k = int(np.flatnonzero((vs[:-1] < 0) & (vs[1:] >= 0))[0])
    c = hermite_coefficients(s[k], vs[k], s[k + 1], vs[k + 1], dt)
    d = np.polyder(c)
    roots = [r.real for r in np.roots(d) if abs(r.imag) < 1e-12 and 0 <= r.real <= 1]
    th = min(roots, key=lambda r: abs(r - 0.5))
    return float(np.polyval(c, th))


V_IMPACT = 0.1  # m/s
ELASTIC = PaperParams(Y=Y, gamma_n=0.0, gamma_s=0.0, mu=0.0)


def test_hertz_contact_time_and_compression_from_dense_output():
    delta, t_c = hertz_closed_form(V_IMPACT)
    errs = []
    for k in (200.3, 1013.7):  # dt = t_c / k, not commensurate with t_c
        dt = t_c / k
        gap = 1e-5
        s, vs, _, sim = _collide(ELASTIC, V_IMPACT, dt, gap / V_IMPACT + 1.5 * t_c, gap=gap)
        assert sim.system.effects == ["pair:paper"]  # no damping, no friction, no rotation
        assert sim.state.W is None
        t0, t1 = _crossings(s, vs, dt, 2 * R)
        d = 2 * R - _min_s(s, vs, dt)
        errs.append((abs(d / delta - 1), abs((t1 - t0) / t_c - 1)))
    # Verlet's O(dt^2) error: at dt = t_c/1000 measured 4e-7 (δ) and 5e-7 (t_c); bound 3e-6. A
    # rounded constant (2.943 instead of 2.9432750...) would show as 9e-5 and fail.
    assert errs[1][0] < 3e-6
    assert errs[1][1] < 3e-6
    # and the error shrinks as dt^2: 5× smaller dt, ≥ 15× smaller error (25× expected)
    assert errs[0][0] / errs[1][0] > 15
    assert errs[0][1] / errs[1][1] > 15


def _x_error(integrator, k, t_c):
    """Error of x2 at t_end (≥ 2 t_c after the contact), RMS over four sub-step phases of the
    contact onset: the ξ^{3/2} onset makes a single run's error constant depend on where in a
    step the contact starts, which scatters a fit (single phases gave 1.7-2.1 for Verlet)."""
    dt = t_c / k
    errs = []
    for phase in (0.0, 0.25, 0.5, 0.75):
        gap = (20 + phase) * dt * V_IMPACT
        t_end = gap / V_IMPACT + 3.2 * t_c
        s, _vs, t_n, _ = _collide(ELASTIC, V_IMPACT, dt, t_end, integrator=integrator, gap=gap)
        # exact: after the contact the discs recede at V_IMPACT; the contact started at gap/V
        s_exact = 2 * R + V_IMPACT * (t_n - gap / V_IMPACT - t_c)
        errs.append((s[-1] - s_exact) / 2)  # x2 = s/2 (the centre of mass is at rest)
    return float(np.sqrt(np.mean(np.square(errs))))


KS = (40.7, 77.3, 151.9, 297.1, 583.3, 1009.9)  # t_c / dt: six values, not commensurate


def test_hertz_impact_verlet_convergence_order():
    _, t_c = hertz_closed_form(V_IMPACT)
    errs = [_x_error("verlet", k, t_c) for k in KS]
    order = np.polyfit(np.log(1.0 / np.array(KS)), np.log(errs), 1)[0]
    assert order == pytest.approx(2.0, abs=0.3)  # Verlet 2 ± 0.3 (measured 2.03)


def test_hertz_impact_gear_order_is_reported(record_property):
    """Gear-6 on a contact: the ξ^{3/2} onset caps the order (docs/physics.md: 2.2-2.7; measured
    here 2.56); reported, not asserted, beyond convergence."""
    _, t_c = hertz_closed_form(V_IMPACT)
    errs = [_x_error("gear", k, t_c) for k in KS]
    order = float(np.polyfit(np.log(1.0 / np.array(KS)), np.log(errs), 1)[0])
    record_property("gear6_contact_order", order)
    verlet = _x_error("verlet", KS[3], t_c)
    print(
        f"Gear-6 order on the Hertz impact: {order:.2f}; error ratio Verlet/Gear at "
        f"t_c/{KS[3]}: {verlet / errs[3]:.0f}"
    )
    assert np.all(np.isfinite(errs))  # it converges
    assert errs[-1] < 1e-2 * errs[0]


# ------------------------------------------------------------------ restitution

GAMMA_TEST = 1.5e3  # 1/s: e between 0.35 and 0.65 for 0.01-1 m/s (declared test parameters)
DAMPED = PaperParams(Y=Y, gamma_n=GAMMA_TEST, gamma_s=0.0, mu=0.0, floor="zero")


def restitution_ode(v, Y_=Y, gamma=GAMMA_TEST):
    """e from m_eff ξ'' = -max(Y ξ^{3/2} + γ m_eff ξ', 0), ξ(0) = 0, ξ'(0) = v: the contact ends
    when the floored force reaches 0 (afterwards the discs recede freely)."""

    def rhs(t, y):
        return [y[1], -(Y_ / M_EFF) * max(y[0], 0.0) ** 1.5 - gamma * y[1]]

    def force(t, y):
        return Y_ * max(y[0], 0.0) ** 1.5 + gamma * M_EFF * y[1]

    force.terminal = True
    force.direction = -1
    _, t_c = hertz_closed_form(v, Y_)
    sol = solve_ivp(
        rhs, [0, 20 * t_c], [0.0, v], events=force, rtol=1e-12, atol=1e-22, method="DOP853"
    )
    return -sol.y_events[0][0][1] / v


def _restitution(v, dt):
    _, t_c = hertz_closed_form(v)
    gap = 0.3 * v * t_c
    s, vs, _, _ = _collide(DAMPED, v, dt, gap / v + 3 * t_c, gap=gap)
    assert s[-1] > 2 * R  # separated
    return vs[-1] / v


@pytest.mark.parametrize("v", [0.01, 0.1, 1.0])
def test_restitution_against_solve_ivp(v):
    e_ode = restitution_ode(v)
    assert 0.2 < e_ode < 0.9  # the declared parameter set is in the intended range
    _, t_c = hertz_closed_form(v)
    e1 = _restitution(v, t_c / 400.3)
    e2 = _restitution(v, t_c / 800.6)
    # Verlet with a dashpot is first order (docs/physics.md): the error halves with dt, so
    # |e(dt/2) - e_ode| ≈ |e(dt) - e(dt/2)|; allow twice that a-posteriori estimate
    est = abs(e1 - e2)
    assert abs(e2 - e_ode) <= 2 * est + 1e-12
    assert abs(e1 - e_ode) > abs(e2 - e_ode)  # it converges towards the ODE
    assert abs(e2 - e_ode) < 1e-3  # and close: measured 1.1e-4 - 1.6e-4 at t_c/800


def test_paper_parameters_never_separate():
    """Y = 1e4 N/m^1.5, γ_N = 1.5e4 1/s, no floor: overdamped, the ODE's ξ stays > 0 (it decays
    towards 0 without crossing), and so do the reference's."""
    params = PaperParams(Y=Y, gamma_n=1.5e4, gamma_s=0.0, mu=0.0)
    v = 0.1
    _, t_c = hertz_closed_form(v)
    t_end = 40 * t_c

    def rhs(t, y):
        return [y[1], -(Y / M_EFF) * abs(y[0]) ** 1.5 * np.sign(y[0]) - 1.5e4 * y[1]]

    sol = solve_ivp(
        rhs, [0, t_end], [0.0, v], rtol=1e-12, atol=1e-22, dense_output=True, method="DOP853"
    )
    tt = np.linspace(t_end * 1e-3, t_end, 2000)
    assert np.all(sol.sol(tt)[0] > 0)
    gap = 1e-6
    s, vs, _, _ = _collide(params, v, t_c / 300.7, gap / v + t_end, gap=gap)
    k0 = int(np.argmax(s < 2 * R))
    assert np.all(s[k0 + 1 :] < 2 * R)  # in contact for the rest of the run
    assert abs(vs[-1]) < 1e-3 * v  # the relative motion has died out
