"""Integrators: convergence orders on smooth ODEs, stability intervals from their own steps,
and dense output.

Orders are measured as the least-squares slope of log(max error over ten sample times) against
log(dt) on six step sizes in the asymptotic range (errors 1e-6 .. 1e-13, above round-off);
"exact start": Gear's Nordsieck vector is filled with the exact derivatives.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference_impl.integrators import Gear, VelocityVerlet, hermite
from reference_impl.stability import spectral_radius, stability_limit
from reference_impl.state import State

T_END = 2 * math.pi * 1.37  # not a multiple of the period
N_SAMPLES = 10


class Oscillator:
    """x'' = -x (harmonic) or x'' = -x - x^3 (anharmonic), m = 1, x(0) = 1, v(0) = 0."""

    n = 1
    rotation = False
    inverse_mass = np.ones(1)
    inverse_inertia = None
    constrained = np.zeros(0, dtype=np.int64)

    def __init__(self, anharmonic: bool) -> None:
        self.anharmonic = anharmonic

    def compute_forces(self, st, dt, setup=False):
        x = st.X[0, 0]
        st.F.fill(0.0)
        st.F[0, 0] = -x - x**3 if self.anharmonic else -x

    def prescribe(self, st):
        pass

    def verlet_factors(self, dt):
        return np.full(1, 0.5 * dt), None

    def derivatives(self):
        """x'', x''', x'''', x''''' at t = 0 (x = 1, v = 0)."""
        d = [-2.0, 0.0, 8.0, 0.0] if self.anharmonic else [-1.0, 0.0, 1.0, 0.0]
        return [np.array([[v], [0.0]]) for v in d]


def _trajectory(integ, anharmonic, per_sample):
    system = Oscillator(anharmonic)
    st = State.create(np.array([[1.0, 0.0]]))
    if isinstance(integ, Gear):
        integ.init(system, st, derivatives=system.derivatives())
    else:
        integ.init(system, st)
    out = []
    for _ in range(N_SAMPLES):
        for _ in range(per_sample):
            integ.step(system, st)
        out.append(st.X[0, 0])
    return np.array(out)


def _reference(anharmonic):
    t = T_END / N_SAMPLES * np.arange(1, N_SAMPLES + 1)
    if not anharmonic:
        return np.cos(t)
    # Gear-6 (c0 = 3/20, order ~6) at 25× the finest step of the fits: error < 1e-16
    return _trajectory(Gear(T_END / N_SAMPLES / 4000, 6, c0=3 / 20), True, 4000)


def _order(make, anharmonic, pers):
    ref = _reference(anharmonic)
    pers = np.asarray(pers)
    errs = [
        np.abs(_trajectory(make(T_END / N_SAMPLES / p), anharmonic, int(p)) - ref).max()
        for p in pers
    ]
    return float(np.polyfit(np.log(1.0 / pers), np.log(errs), 1)[0]), errs


GEAR_SETS = [
    ("gear-4", 4, lambda dt: Gear(dt, 4)),
    ("gear-5", 5, lambda dt: Gear(dt, 5)),
    ("gear-6 c0=3/16", 6, lambda dt: Gear(dt, 6)),
    ("gear-6 c0=3/20", 6, lambda dt: Gear(dt, 6, c0=3 / 20)),
]


@pytest.mark.parametrize("anharmonic", [False, True], ids=["harmonic", "anharmonic"])
@pytest.mark.parametrize(("label", "q", "make"), GEAR_SETS, ids=[g[0] for g in GEAR_SETS])
def test_gear_global_order(label, q, make, anharmonic, record_property):
    """Measured order >= q - 1.3 (measured here: 4.0, 5.0, 4.9-5.1, 5.8-6.3)."""
    order, _errs = _order(make, anharmonic, [28, 40, 56, 80, 113, 160])
    record_property("order", order)
    print(f"{label} {'anharmonic' if anharmonic else 'harmonic'}: order {order:.2f}")
    assert order >= q - 1.3


@pytest.mark.parametrize("anharmonic", [False, True], ids=["harmonic", "anharmonic"])
def test_verlet_is_second_order(anharmonic):
    order, _ = _order(VelocityVerlet, anharmonic, [10, 14, 20, 28, 40, 56, 80])
    assert order == pytest.approx(2.0, abs=0.3)  # Verlet 2 ± 0.3


class SpinDown:
    """A disc with a viscous torque τ = -c I ω (ω' = -c ω), for the rotation part of Gear."""

    n = 1
    rotation = True
    inverse_mass = np.zeros(1)
    inverse_inertia = np.ones(1)
    constrained = np.zeros(0, dtype=np.int64)

    def compute_forces(self, st, dt, setup=False):
        st.F.fill(0.0)
        st.T[0] = -st.W[0]

    def prescribe(self, st):
        pass

    def verlet_factors(self, dt):
        return np.zeros(1), np.full(1, 0.5 * dt)


@pytest.mark.parametrize(("form", "q_rot"), [("phi", 4), ("omega", 4), ("omega", 5)])
def test_gear_rotation_forms_converge(form, q_rot, record_property):
    """ω(t) = e^{-t}; both forms converge (orders reported; a velocity-dependent right-hand side
    caps the φ form's order, the first-order ω form keeps ~q_rot)."""
    errs = []
    steps = np.array([20, 40, 80, 160])
    for n in steps:
        dt = 2.0 / n
        system = SpinDown()
        st = State.create(np.zeros((1, 2)), omega=np.ones(1), rotation=True)
        g = Gear(dt, 6, q_rot=q_rot, rotation_form=form)
        # exact start: derivatives of ω = e^{-t} are ±1
        rd = [np.full(1, (-1.0) ** k) for k in range(1, 6)]
        g.init(system, st, rot_derivatives=rd)
        for _ in range(n):
            g.step(system, st)
        errs.append(abs(st.W[0] - math.exp(-2.0)))
    order = float(np.polyfit(np.log(1.0 / steps), np.log(errs), 1)[0])
    record_property("order", order)
    print(f"rotation {form} q_rot={q_rot}: order {order:.2f}")
    assert order >= 1.8  # at least second order in every form (measured 3.0, 4.0, 5.0)


# ------------------------------------------------------------------ stability


@pytest.mark.parametrize(
    ("method", "opts", "kind", "expected", "tol"),
    [
        # the table of docs/physics.md (3 digits quoted there; the computation is to 1e-12)
        ("verlet", {}, "damping", 2.0, 1e-9),
        ("verlet", {}, "spring", 2.0, 1e-9),
        ("gear-4", {}, "damping", 0.545, 1e-3),
        ("gear-4", {}, "spring", 1.41, 5e-3),
        ("gear-5", {}, "damping", 0.300, 1e-3),
        ("gear-6", {}, "damping", 0.164, 1e-3),
    ],
)
def test_stability_limits_match_the_docs_table(method, opts, kind, expected, tol):
    assert stability_limit(method, kind, **opts) == pytest.approx(expected, abs=tol)


def test_gear6_spring_limit_lies_in_the_quoted_range():
    """The Gear-6 spring limit is sometimes quoted as 0.25 (c0 = 3/16) - 0.33 (c0 = 3/20). From
    the step code: with c0 = 3/16 the spectral radius stays <= 1 up to 0.313; with c0 = 3/20 it
    exceeds 1 slightly at every ω dt (growth 1e-6 per step at 0.25), and a 1e-6-per-step
    criterion gives 0.248 - so both values lie in the quoted range, with the attribution
    reversed (docs/physics.md gives the step code's figures)."""
    strict = stability_limit("gear-6", "spring")
    assert 0.25 <= strict <= 0.33
    assert strict == pytest.approx(0.313, abs=1e-3)
    assert stability_limit("gear-6", "spring", c0=3 / 20) < 0.15  # no strict interval
    assert stability_limit("gear-6", "spring", c0=3 / 20, tol=1e-6) == pytest.approx(
        0.248, abs=2e-3
    )


def test_spectral_radius_brackets_the_limit():
    for method in ("verlet", "gear-4", "gear-6"):
        z = stability_limit(method, "damping")
        assert spectral_radius(method, "damping", 0.999 * z) <= 1.0 + 1e-9
        assert spectral_radius(method, "damping", 1.001 * z) > 1.0 + 1e-9


def test_tangential_mode_of_mixed_gear():
    """Gear-6 translation with Gear-4 rotation relax one sliding contact stably up to
    λ_t dt = 0.31 (between Gear-6's 0.164 and Gear-4's 0.545); Verlet: 2.0."""
    assert stability_limit("verlet", "tangential") == pytest.approx(2.0, abs=1e-9)
    z = stability_limit("gear-6", "tangential", q_rot=4)
    assert 0.164 < z < 0.545


# ------------------------------------------------------------------ dense output


def test_hermite_dense_output_is_fourth_order():
    errs = []
    for h in (0.1, 0.05, 0.025):
        s = np.linspace(0, 1, 11)
        x, _v = hermite(np.cos(0.3), -np.sin(0.3), np.cos(0.3 + h), -np.sin(0.3 + h), h, s)
        errs.append(np.abs(x - np.cos(0.3 + s * h)).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(ratios > 14.0)  # O(h^4): ratio 16 per halving (15 % slack)


def test_gear_nordsieck_dense_output_matches_the_step():
    system = Oscillator(False)
    st = State.create(np.array([[1.0, 0.0]]))
    g = Gear(0.01, 6)
    g.init(system, st, derivatives=system.derivatives())
    g.step(system, st)
    x_pred, v_pred = g.nordsieck(st, 1.0)
    g.step(system, st)
    # the predictor (Taylor polynomial) differs from the corrected value by c0 Δ ~ dt^6
    assert abs(x_pred[0, 0] - st.X[0, 0]) < 1e-10
    assert abs(v_pred[0, 0] - st.V[0, 0]) < 1e-8
