"""The runtime watch's energy budget and tolerance (hard cases).

Budget: E_kin(0) + the initial elastic energy (contacts, contacts inside a deformable clump,
clump springs ½ α (r − C)²) + potential energy released + wall work. A clump started with a
stretched (or compressed) spring turns that energy into motion and must not be stopped; the same
grain at an unstable dt gains energy and must be.

Tolerance: the floor + the integrator's bounded energy error at the run's dt,
(ω dt)² / (8 (1 − (ω dt)²/4)) for velocity Verlet (half the range of the true energy on a linear
mode, whose shadow energy Verlet conserves), ω the dt guard's stiffest mode. A Hertz collision
at ω dt = 1.3 (stable, but its kinetic energy after the contact differs from before by up to
~2 %) is not stopped; a grain resting on the wall at ω dt = 2.5 (unstable) is.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import clumps as cs

from drumgen import dumps
from drumgen.core.errors import DrumgenError
from drumgen.engines import reference as ref
from drumgen.engines import watch as w
from drumgen.model import effects as physics
from drumgen.model.packing import Packing, make_packing
from drumgen.scene import scene_from_dict

Y = 316227.76601683796


# --------------------------------------------------------------------------- the formula


@pytest.mark.parametrize("z", [0.3, 1.3, 1.9])
def test_verlet_term_is_half_the_energy_range_of_a_linear_mode(z: float) -> None:
    """Velocity Verlet on x'' = −ω² x: the true energy ½ v² + ½ ω² x² runs between H̃ and
    H̃ / (1 − z²/4); half that range over H̃ is the watch's integrator term."""
    omega, dt = 1.0, z
    x, v = 1.0, 0.0
    a = -omega**2 * x
    e = np.empty(20000)
    for k in range(e.size):
        v += 0.5 * dt * a
        x += dt * v
        a = -omega**2 * x
        v += 0.5 * dt * a
        e[k] = 0.5 * v * v + 0.5 * omega**2 * x * x
    shadow = 0.5 * v * v + 0.5 * omega**2 * x * x * (1.0 - 0.25 * z * z)
    half_range = 0.5 * (e.max() - e.min()) / shadow
    # 2e4 steps of an irrational phase rotation leave gaps of δθ ~ a few × 2π/2e4 ~ 1e-3 rad
    # between sampled phases; the sampled extremes of E = A + B cos 2θ miss the true ones by
    # ~ (2 δθ)²/2 ~ 2e-6 relative
    assert half_range == pytest.approx(w.integrator_energy_error("verlet", z, 2.0), rel=1e-5)
    assert e.min() == pytest.approx(shadow, rel=1e-5)


def test_integrator_term_limits() -> None:
    # (ω dt)²/8 to leading order: the factor 1/(1 − z²/4) is 1.0025 at z = 0.1
    assert w.integrator_energy_error("verlet", 0.1, 2.0) == pytest.approx(0.01 / 8, rel=3e-3)
    assert w.integrator_energy_error("gear6", 0.3, 0.313) == pytest.approx(0.09 / 8, rel=1e-15)
    # at and beyond the stability interval the error is unbounded: no allowance
    assert w.integrator_energy_error("verlet", 2.0, 2.0) == 0.0
    assert w.integrator_energy_error("verlet", 2.5, 2.0) == 0.0
    assert w.integrator_energy_error("gear6", 0.32, 0.313) == 0.0
    assert w.integrator_energy_error("verlet", math.nan, 2.0) == 0.0


# --------------------------------------------------------------------------- clump springs


def _moved_corner(scene, delta: float) -> Packing:  # type: ignore[no-untyped-def]
    """The scene's clump with corner 0 moved by ``delta`` (m) away from the middle sphere
    (towards it for delta < 0): the rest shape (rebuilt on the middle sphere at the corners'
    mean orientation) is unchanged, so spoke 0 is stretched by delta and edges 0-1, 3-0 by
    √((L + δ/√2)² + δ²/2) − L."""
    pk = make_packing(scene)
    x, y = pk.x.copy(), pk.y.copy()
    dx, dy = x[0] - x[4], y[0] - y[4]
    d = math.hypot(dx, dy)
    x[0] += delta * dx / d
    y[0] += delta * dy / d
    return pk.with_state(x, y, pk.vx.copy(), pk.vy.copy(), pk.omegaz.copy())


def _closed_form(scene, delta: float) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """(springs, contacts) energy (J) of :func:`_moved_corner`: ½ α [δ² + 2 (edge − L)²]; the
    corner-middle contact (touching at rest: r + r_m = L/√2) overlaps by −δ when compressed,
    ½ Y δ² (the clumps' linear law)."""
    L = cs.SIDE
    edge = math.sqrt((L + delta / math.sqrt(2)) ** 2 + delta**2 / 2)
    assert scene.bonds is not None
    springs = 0.5 * scene.bonds.alpha * (delta**2 + 2 * (edge - L) ** 2)
    contacts = 0.5 * scene.contact.youngs * delta**2 if delta < 0 else 0.0
    return springs, contacts


@pytest.mark.parametrize("delta", [0.05 * cs.SIDE, -0.02 * cs.SIDE])
def test_initial_elastic_energy_of_a_deformed_clump(delta: float) -> None:
    """Springs and the contact inside the grain against the closed form and against the
    reference's own energy ledger at step 0 (an independent sum over its bonds and contacts)."""
    from reference_impl.simulation import Simulation

    scene = cs.one_grain(dt=1e-7)
    st = _moved_corner(scene, delta)
    springs, contacts = _closed_form(scene, delta)
    e = w.initial_elastic_energy(scene, st)
    # float64: the edge length differences lose ~ulp(L)/(edge - L) ~ 1e-13 relative
    assert e["springs"] == pytest.approx(springs, rel=1e-9)
    assert e["contacts"] == pytest.approx(contacts, rel=1e-9, abs=1e-30)
    sim = Simulation(ref.build_system(scene, st, track_energy=True), ref.build_integrator(scene))
    # the same sums in another order: float64 round-off
    assert e["total"] == pytest.approx(sim.energy()["elastic_J"], rel=1e-12)


def test_springs_at_rest_in_the_start_state() -> None:
    """Rest lengths from the start state itself (LIGGGHTS's harmonic bonds): the deformed grain
    stores nothing in its springs; unknown choices are refused."""
    scene = cs.one_grain(dt=1e-7)
    st = _moved_corner(scene, 0.05 * cs.SIDE)
    watch = w.Watch(scene, st, spring_rest="start")
    assert watch.eel0_springs == 0.0  # r - C computed by the same operations: exactly 0
    with pytest.raises(DrumgenError, match="spring rest lengths 'x'"):
        w.clump_springs(scene, st, rest="x")


def test_rigid_clump_has_no_springs() -> None:
    scene = cs.one_grain(body="rigid", dt=1e-7)
    assert w.clump_springs(scene, make_packing(scene)) is None


def _ke_series(path: Path) -> np.ndarray:
    with dumps.read(path) as traj:
        return np.array([0.5 * float(np.sum(np.asarray(f["mass"]) * (
            np.asarray(f["vx"]) ** 2 + np.asarray(f["vy"]) ** 2))) for f in traj])


def _undamped_clump(dt: float, steps: int):  # type: ignore[no-untyped-def]
    return cs.one_grain(dt=dt, steps=steps, dump_every=10, gamma_sp=0.0, gamma_n=0.0,
                        columns=("vx", "vy"))


def test_stretched_clump_is_not_stopped(tmp_path: Path) -> None:
    """An undamped grain started with a spoke stretched by 5 % of L oscillates: its kinetic
    energy reaches most of the initial spring energy (so a budget without the springs would stop
    it at once) and stays within the budget."""
    probe = _undamped_clump(1e-7, 10)
    st = _moved_corner(probe, 0.05 * cs.SIDE)
    dt_crit = physics.critical_time_step(probe, st).dt_crit
    scene = _undamped_clump(0.5 * dt_crit, 3000)
    man = ref.run(scene, tmp_path / "r", packing=st, progress=False)
    assert man["completed"] is True, man.get("failure")
    budget = man["watch"]["energy_budget_J"]
    springs, _ = _closed_form(scene, 0.05 * cs.SIDE)
    assert budget["elastic0_springs"] == pytest.approx(springs, rel=1e-9)  # as above
    ke = _ke_series(tmp_path / "r" / "dump.drum")
    rel_tol = man["watch"]["energy_tolerance"]["rel_tol"]
    print(f"max KE / E_el(0) = {ke.max() / budget['elastic0']:.4f} (limit 1 + {rel_tol:.3g})")
    assert ke.max() > 0.5 * budget["elastic0"]
    assert ke.max() <= (1.0 + rel_tol) * budget["elastic0"] + budget["abs_tol"]


def test_energy_injecting_clump_is_stopped(tmp_path: Path) -> None:
    """The damped grain with the stretched spoke at 1.2 × its dt_crit (velocity Verlet unstable
    on the stiff, damped springs, physics._clump_rates): checked at every step, the watch stops it
    on the energy check before any value turns non-finite; the engine run stops too."""
    from reference_impl.simulation import Simulation

    probe = cs.one_grain(dt=1e-7)
    st = _moved_corner(probe, 0.05 * cs.SIDE)
    dt = 1.2 * physics.critical_time_step(probe, st).dt_crit
    scene = cs.one_grain(dt=dt, steps=200, dump_every=10, columns=("vx", "vy"))
    watch = w.Watch(scene, st)
    assert watch.integrator_error == 0.0  # beyond the interval: the floor only
    sim = Simulation(ref.build_system(scene, st, track_energy=False), ref.build_integrator(scene))
    msg = None
    with np.errstate(all="ignore"):
        while msg is None and sim.step < 200:
            sim.run(1)
            msg = watch.check(sim.step, w.sim_arrays(sim, st))
    assert msg is not None
    print(msg)
    assert "kinetic energy" in msg, msg
    assert "work bound" in msg
    with np.errstate(all="ignore"):
        man = ref.run(scene, tmp_path / "r", packing=st, progress=False, allow_unstable_dt=True)
    assert man["completed"] is False
    assert man["failure"].startswith("watch: step ")


# --------------------------------------------------------------------------- large steps


def _head_on(dt: float, steps: int = 100):  # type: ignore[no-untyped-def]
    """Case 1's pair (R = 1 mm, 2.2 m/s, undamped Hertz: δ_max = 0.1 R)."""
    return scene_from_dict({
        "name": "head-on", "seed": 1, "gravity": 0.0, "drum": {"radius": 0.01, "wall": "none"},
        "grains": {"model": "spheres", "density": 2500.0, "shape_2d": "sphere", "explicit": [
            {"x": -0.00101, "y": 0.0, "vx": 1.1, "radius": 0.001},
            {"x": 0.00101, "y": 0.0, "vx": -1.1, "radius": 0.001}]},
        "contact": {"law": "paper", "youngs": Y},
        "run": {"dt": dt, "steps": steps, "integrator": "verlet"},
        "outputs": {"dump_every": steps, "columns": ["vx", "vy"]},
    })


def _omega_guard(scene, packing) -> float:  # type: ignore[no-untyped-def]
    return max(lim.rate for lim in physics.critical_time_step(scene, packing).limits
               if lim.kind == "spring")


def test_stable_large_step_collision_is_not_stopped(tmp_path: Path) -> None:
    """ω dt = 1.3 (ω: the guard's stiffest mode; stable): over 12 contact phases the kinetic
    energy after the contact differs from before by up to ~2 % — above the old fixed 1 % — but
    within the integrator's term; no run is stopped."""
    probe = _head_on(1e-7)
    pk = make_packing(probe)
    dt = 1.3 / _omega_guard(probe, pk)
    scene = _head_on(dt)
    ke0 = 0.5 * float(np.sum(pk.mass * pk.vx**2))
    gains = []
    for k, u in enumerate(np.linspace(0.0, 1.0, 12, endpoint=False)):
        off = u * 1.1 * dt  # the first contact step falls at another phase of the overlap
        st = pk.with_state(pk.x + np.array([-off, off]), pk.y.copy(), pk.vx.copy(),
                           pk.vy.copy(), pk.omegaz.copy())
        man = ref.run(scene, tmp_path / f"r{k}", packing=st, progress=False)
        assert man["completed"] is True, man.get("failure")
        gains.append(_ke_series(tmp_path / f"r{k}" / "dump.drum")[-1] / ke0 - 1.0)
    tol = man["watch"]["energy_tolerance"]
    assert tol["omega_dt"] == pytest.approx(1.3, rel=1e-12)
    print(f"KE_after/KE_before - 1 over phases: {min(gains):.4f} .. {max(gains):.4f}; "
          f"integrator term {tol['integrator_term']:.4f}")
    assert max(gains) > w.ENERGY_REL_FLOOR
    assert max(gains) <= tol["integrator_term"]


def test_gear_collision_gain_is_below_its_term(tmp_path: Path) -> None:
    """Gear (6 values) on the same pair at 0.3 / ω, ω of the pair itself at δ_max (above the
    guard's limit for Gear, which takes ω from the packing: forced): over 8 contact phases
    the kinetic energy after the contact differs from before by less than (ω dt)²/8 with that
    ω, the term the watch would apply."""
    from drumgen.scene import derived

    probe = _head_on(1e-7)
    pk = make_packing(probe)
    m_eff = 0.5 * float(pk.mass[0])
    xi = derived.hertz_delta_max(m_eff, Y, 2.2)
    omega = math.sqrt(1.5 * Y * math.sqrt(xi) / m_eff)
    dt = 0.3 / omega
    scene = _head_on(dt, 200)
    scene = scene.model_copy(update={"run": scene.run.model_copy(update={"integrator": "gear"})})
    ke0 = 0.5 * float(np.sum(pk.mass * pk.vx**2))
    gains = []
    for k, u in enumerate(np.linspace(0.0, 1.0, 8, endpoint=False)):
        off = u * 1.1 * dt
        st = pk.with_state(pk.x + np.array([-off, off]), pk.y.copy(), pk.vx.copy(),
                           pk.vy.copy(), pk.omegaz.copy())
        man = ref.run(scene, tmp_path / f"g{k}", packing=st, progress=False,
                      allow_unstable_dt=True)
        assert man["completed"] is True, man.get("failure")
        gains.append(_ke_series(tmp_path / f"g{k}" / "dump.drum")[-1] / ke0 - 1.0)
    term = w.integrator_energy_error("gear6", 0.3, physics.stability_interval("gear6", "spring"))
    print(f"Gear: KE_after/KE_before - 1 over phases {min(gains):.2e} .. {max(gains):.2e}; "
          f"(omega dt)^2/8 = {term:.3g}")
    assert max(np.abs(gains)) < term


def _resting(dt: float, steps: int):  # type: ignore[no-untyped-def]
    """One sphere (R = 1 mm) resting on the bottom of a smooth drum at rest, undamped and
    frictionless, at its static overlap ξ_s = (m g / Y)^{2/3}, nudged at 1 mm/s."""
    r, rd = 1e-3, 0.01
    m = 2500.0 * 4.0 / 3.0 * math.pi * r**3
    xi = (m * 9.81 / Y) ** (2.0 / 3.0)
    return scene_from_dict({
        "name": "resting", "seed": 1, "gravity": 9.81,
        "drum": {"radius": rd, "wall": "smooth", "omega": 0.0,
                 "wall_contact": {"youngs": Y, "gamma_n": 0.0, "gamma_s": 0.0, "mu": 0.0}},
        "grains": {"model": "spheres", "density": 2500.0, "shape_2d": "sphere",
                   "allow_initial_overlap": True,
                   "explicit": [{"x": 0.0, "y": -(rd - r + xi), "vy": 1e-3, "radius": r}]},
        "contact": {"law": "paper", "youngs": Y},
        "run": {"dt": dt, "steps": steps, "integrator": "verlet"},
        "outputs": {"dump_every": steps, "columns": ["vx", "vy"]},
    }), math.sqrt(1.5 * Y * math.sqrt(xi) / m)


def test_unstable_step_is_stopped(tmp_path: Path) -> None:
    """The resting grain at dt = 2.5 / ω (ω of its own wall contact, beyond Verlet's 2/ω; the
    guard's ω is larger still, so no integrator allowance) gains energy and is stopped by the
    energy check at the first check; at ω_guard dt = 1.3 it runs to the end."""
    probe, omega = _resting(1e-7, 10)
    pk = make_packing(probe)
    stable, _ = _resting(1.3 / _omega_guard(probe, pk), 2000)
    man = ref.run(stable, tmp_path / "ok", packing=pk, progress=False)
    assert man["completed"] is True, man.get("failure")
    unstable, _ = _resting(2.5 / omega, 2000)
    man = ref.run(unstable, tmp_path / "bad", packing=pk, progress=False, allow_unstable_dt=True)
    assert man["watch"]["energy_tolerance"]["rel_tol"] == w.ENERGY_REL_FLOOR
    assert man["completed"] is False
    assert man["failure"].startswith(f"watch: step {w.WATCH_EVERY}: grain 1: kinetic energy")


@pytest.mark.lammps
def test_stretched_clump_is_not_stopped_in_lammps(tmp_path: Path) -> None:
    """The same grain in LAMMPS (bpm/spring bonds with rest lengths from the rest shape): the
    watch, reading LAMMPS's dump, counts the same spring energy and does not stop the run;
    the kinetic energy of the dumped frames stays within the budget."""
    from drumgen.engines import lammps

    probe = _undamped_clump(1e-7, 10)
    st = _moved_corner(probe, 0.05 * cs.SIDE)
    dt_crit = physics.critical_time_step(probe, st).dt_crit
    scene = _undamped_clump(0.5 * dt_crit, 3000)
    man = lammps.run(scene, tmp_path / "l", packing=st, progress=False)
    assert man["completed"] is True, man.get("failure")
    budget = man["watch"]["energy_budget_J"]
    springs, _ = _closed_form(scene, 0.05 * cs.SIDE)
    assert budget["elastic0_springs"] == pytest.approx(springs, rel=1e-9)  # as above
    assert man["watch"]["frames_checked"] == 3000 // 10 + 1
    ke = _ke_series(tmp_path / "l" / "dump.drum")
    rel_tol = man["watch"]["energy_tolerance"]["rel_tol"]
    print(f"LAMMPS: max KE / E_el(0) = {ke.max() / budget['elastic0']:.4f}")
    assert ke.max() > 0.5 * budget["elastic0"]
    assert ke.max() <= (1.0 + rel_tol) * budget["elastic0"] + budget["abs_tol"]
