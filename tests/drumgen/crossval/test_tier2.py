"""Tier 2's machinery without the engines: the high-accuracy ODE against closed forms and an
independent 1D solution, the sample refinements, the parameter set and the tolerance rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.crossval import ode
from drumgen.crossval import tier2 as T
from drumgen.model.packing import make_packing
from drumgen.scene import derived, load_scene
from drumgen.scene.presets import preset_path


@pytest.fixture(scope="module")
def scene():  # type: ignore[no-untyped-def]
    return load_scene(preset_path("small"))


@pytest.fixture(scope="module")
def params(scene):  # type: ignore[no-untyped-def]
    return T.params(scene)


def test_parameter_set_gives_restitution_between_0_2_and_0_9(scene, params) -> None:  # type: ignore[no-untyped-def]
    """The dashpot gives e = 0.6 at the middle speed, and 0.2 < e < 0.9 over the two decades
    of speeds (tier 2's requirement), from the independent 1D ODE."""
    v = params.speeds
    assert v[-1] / v[0] == pytest.approx(100.0)
    es = [T._e_paper(params.youngs, params.gamma_e, params.m_eff, s) for s in v]
    assert es[2] == pytest.approx(T.TARGET_E, abs=1e-6)  # brentq's xtol 1e-6 of the scale
    assert min(es) > 0.2
    assert max(es) < 0.9
    assert all(np.diff(es) > 0)  # Hertz + linear dashpot: e grows with the speed


def test_ode_head_on_matches_the_closed_forms(scene, params) -> None:  # type: ignore[no-untyped-def]
    """The 2D ODE of the reference's force function (paper law, no damping): the pair's
    maximum overlap and contact time equal the Hertz closed forms to 1e-8 (rtol 1e-12 of the
    integration; the peak and the zero located on the dense output)."""
    s = T.headon_scene(scene, params)
    pk = make_packing(s)
    tc = derived.hertz_contact_time(0.5 * pk.mass[0], s.contact.youngs, params.v_typ)
    t = np.linspace(0.0, 1.2 * tc, 4001)
    sol = ode.solve(s, pk, 1.2 * tc, t_eval=t, max_step=tc / 50)
    xi = 2 * params.radius - (sol.x[:, 1, 0] - sol.x[:, 0, 0])
    _tp, peak = T._peak(sol.t, xi)
    end = T._end(sol.t, xi)
    dmax = derived.hertz_delta_max(0.5 * pk.mass[0], s.contact.youngs, params.v_typ)
    assert peak == pytest.approx(dmax, rel=1e-8)
    # linear interpolation of the zero: error ~ xi'' h^2 / 8 with xi'' -> 0 at the end
    assert end == pytest.approx(tc, rel=1e-6)


def test_ode_restitution_matches_the_independent_1d_solution(scene, params) -> None:  # type: ignore[no-untyped-def]
    """e from the 2D ODE of the System (pairs solved separately, stopped at separation) equals
    the 1D relative-coordinate ODE of the paper's law to 1e-7 (the 1D solver's rtol 1e-10)."""
    s = T.restitution_scene(scene, params)
    got = T.measure_ode("restitution", s, make_packing(s))["e"]
    want = [T._e_paper(params.youngs, params.gamma_e, params.m_eff, v) for v in params.speeds]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)


def test_peak_and_end_refinements() -> None:
    """The parabola through three samples recovers a parabola's maximum exactly; the linear
    zero of a straight line is exact."""
    t = np.linspace(0.0, 1.0, 11)
    q = 1.0 - (t - 0.437) ** 2
    tp, qp = T._peak(t, q)
    assert tp == pytest.approx(0.437, abs=1e-12)
    assert qp == pytest.approx(1.0, abs=1e-12)
    lin = 0.63 - t
    assert T._end(t, lin) == pytest.approx(0.63, abs=1e-12)
    assert math.isnan(T._end(t, -np.ones_like(t)))


def test_tolerance_rule_passes_the_step_error_and_fails_a_bias() -> None:
    """With first-order errors q(dt) = q* + c dt the engine (= reference at dt) is at half the
    tolerance 4 |q(dt) - q(dt/2)|; a 1 % bias in the engine fails."""
    truth = {"e": np.array([0.5, 0.6])}
    c, dt = np.array([2.0, 3.0]), 1e-3
    r1 = {"e": truth["e"] + c * dt}
    r2 = {"e": truth["e"] + c * dt / 2}
    ok = T.case_checks("restitution", "lammps", r1, truth, r1, r2)
    e_check = next(k for k in ok if k.name == "restitution: e")
    assert e_check.passed
    assert e_check.margin == pytest.approx(0.5, rel=1e-5)  # the 1e-8 floor: 2e-6 relative
    biased = {"e": r1["e"] * 1.01}
    bad = T.case_checks("restitution", "lammps", biased, truth, r1, r2)
    assert not next(k for k in bad if k.name == "restitution: e").passed
