"""The generated decks in the real LIGGGHTS-PUBLIC 3.8.0 (skipped, with the reason shown, only
when Debian's ``liggghts`` is not installed)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers.liggghts_scenes import (
    compressed_packing,
    explicit_scene,
    needs_liggghts,
    packing_of,
    scene_of,
    small_clumps,
    with_clump_model,
)

from drumgen import dumps
from drumgen.core.errors import EngineError
from drumgen.engines import liggghts, rundir

pytestmark = needs_liggghts

EPS = np.finfo(float).eps


def _frames(path: Path) -> list[dumps.Frame]:
    with dumps.read(path) as traj:
        return [traj[k] for k in range(len(traj))]


# --------------------------------------------------------------------------- presets


PRESET_CASES = {
    "small": lambda: scene_of("small"),
    "poeschel1995-spheres": lambda: scene_of("poeschel1995-spheres"),
    "poeschel1995-clumps": lambda: scene_of("poeschel1995-clumps"),
    "poeschel1995-clumps-rigid": lambda: with_clump_model(scene_of("poeschel1995-clumps"),
                                                          "rigid"),
    "small-mesh-hooke-floor": lambda: scene_of(
        "small", engines__liggghts__wall_style="mesh", engines__liggghts__normal_model="hooke",
        contact__normal_force_floor="zero"),
    "small-disc-rough-levels": lambda: scene_of(
        "small", grains__shape_2d="disc", grains__thickness=0.002, drum__wall="rough",
        drum__wall_sphere_radius=0.0005, contact__radius_levels=4),
    # fix rigid warns in 2D: rigid clumps always run as the 3D slab
    "clumps-rigid-disc": lambda: with_clump_model(
        small_clumps(grains__shape_2d="disc", grains__thickness=0.003), "rigid"),
}


@pytest.mark.parametrize("case", sorted(PRESET_CASES))
def test_preset_deck_runs_clean(case: str, tmp_path: Path) -> None:
    """300 steps in the real engine: no ERROR, no WARNING, the marker, a full manifest, a dump
    whose masses are the scene's."""
    scene = PRESET_CASES[case]()
    packing = packing_of(scene)
    out = tmp_path / "run dir"  # a space in the path
    manifest = liggghts.run(scene, out, progress=False, packing=packing)
    assert manifest["completed"], manifest["failure"]
    assert manifest["warnings"] == []
    assert manifest["steps"] == scene.run.n_steps
    assert manifest["deck"] == "in.drum"
    assert manifest["particles"] == packing.n
    for key in rundir.REQUIRED_KEYS:
        assert key in manifest
    assert json.loads((out / "manifest.json").read_text())["completed"] is True
    frame = _frames(out / manifest["dumps"][0])[0]
    g = packing.grain_mask
    np.testing.assert_array_equal(frame["id"], packing.id)
    # masses through the density column: m/V*V is m to 2 ulp
    np.testing.assert_allclose(frame["mass"][g], packing.mass[g], rtol=2 * EPS, atol=0)
    assert np.all(frame["z"] == 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["small", "poeschel1995-spheres", "poeschel1995-clumps"])
def test_preset_from_the_settled_state(name: str, tmp_path: Path) -> None:
    """The preset itself (settled by LAMMPS, cached; minutes the first time) for 300 steps."""
    from drumgen.engines.settle import start_state
    from drumgen.scene import load_scene, scene_from_dict
    from drumgen.scene.presets import preset_path

    scene = load_scene(preset_path(name))
    packing = start_state(scene)
    data = scene.model_dump(mode="json", exclude_none=True)
    data["run"].pop("duration", None)
    data["run"]["steps"] = 300
    short = scene_from_dict(data)
    manifest = liggghts.run(short, tmp_path / "p", progress=False, packing=packing)
    assert manifest["completed"], manifest["failure"]
    assert manifest["warnings"] == []


def test_two_ranks(tmp_path: Path) -> None:
    scene = scene_of("small", steps=400)
    manifest = liggghts.run(scene, tmp_path / "r2", ranks=2, progress=False,
                            packing=packing_of(scene))
    assert manifest["completed"], manifest["failure"]
    assert manifest["ranks"] == 2
    assert "on 2 procs" in (tmp_path / "r2" / liggghts.STDOUT_FILE).read_text()


# --------------------------------------------------------------------------- masses, inertia


def _spin_scene(shape: str):  # type: ignore[no-untyped-def]
    """Two touching grains sliding past each other: one step gives both a torque."""
    from drumgen.scene import scene_from_dict

    data = {
        "name": f"inertia-{shape}", "seed": 1, "gravity": 0.0,
        "drum": {"radius": 0.02, "wall": "none"},
        "grains": {"model": "spheres", "density": 2500.0, "shape_2d": shape,
                   "allow_initial_overlap": True,
                   "explicit": [{"x": 0.0, "y": 0.0, "vx": 0.01, "radius": 0.001},
                                {"x": 0.0, "y": 0.00198, "vx": -0.01, "radius": 0.0011}]},
        "contact": {"law": "liggghts", "youngs": 3e5, "gamma_n": 1.5e4, "gamma_s": 3e4,
                    "mu": 0.5},
        "run": {"dt": 1e-6, "steps": 1},
        "outputs": {"dump_every": 1, "columns": ["omegaz", "tqz"]},
    }
    if shape == "disc":
        data["grains"]["thickness"] = 0.002
    return scene_from_dict(data)


@pytest.mark.parametrize("shape", ["sphere", "disc"])
def test_moment_of_inertia_from_one_step(shape: str, tmp_path: Path) -> None:
    """Velocity Verlet: omega_1 = omega_0 + dt (tau_0 + tau_1)/(2 I), so I = dt (tau_0 + tau_1)
    / (2 (omega_1 - omega_0)); omega_0 = 0 keeps the difference exact. Expected k m r^2 with
    k = 0.4 (sphere rule: the 3D slab) or 0.5 (disc rule: 2D)."""
    from drumgen.scene import derived

    scene = _spin_scene(shape)
    packing = packing_of(scene)
    deck = liggghts.render(scene, tmp_path, packing=packing, print_fidelity=False)
    ex = liggghts.execute(tmp_path)
    assert liggghts.failure_message(ex, deck) is None
    f0, f1 = _frames(tmp_path / liggghts.DUMP_FILE)[:2]
    assert np.all(f0["tqz"] != 0.0)
    inertia = scene.run.dt * (f0["tqz"] + f1["tqz"]) / (2.0 * (f1["omegaz"] - f0["omegaz"]))
    expected = derived.inertia_factor(scene) * packing.mass * packing.radius**2
    # a handful of roundings (the kick, the sum, the quotient): 1e-12 leaves 4 orders of margin
    np.testing.assert_allclose(inertia, expected, rtol=1e-12, atol=0)
    np.testing.assert_allclose(f0["mass"], packing.mass, rtol=2 * EPS, atol=0)


# --------------------------------------------------------------------------- forces (tier 1)


def _force_scene():  # type: ignore[no-untyped-def]
    """A small drum on the `liggghts` law (the reference runs the same law), primitive wall
    turning clockwise, radius levels (so per-type coefficients are exact), low friction so both
    Coulomb branches are populated by velocities of 1e-3 to 1e-1 m/s."""
    from drumgen.scene import scene_from_dict

    return scene_from_dict({
        "name": "forces", "seed": 3, "gravity": 9.81,
        "drum": {"radius": 0.01, "omega": -1.7, "wall": "smooth",
                 "wall_contact": {"youngs": 2e5, "gamma_n": 1e4, "gamma_s": 2e4, "mu": 0.1}},
        "grains": {"model": "spheres", "count": 40, "radius_mean": 0.001, "radius_sd": 0.0001,
                   "density": 2500.0},
        "contact": {"law": "liggghts", "youngs": 3.16e5, "gamma_n": 1.5e4, "gamma_s": 3e4,
                    "mu": 0.1, "radius_levels": 4},
        "engines": {"liggghts": {"damping_ref_overlap": 2e-5}},
        "run": {"dt": 1e-6, "steps": 1},
    })


def test_forces_agree_with_the_reference_liggghts_law(tmp_path: Path) -> None:
    """Tier 1 with the harness's function and bound (drumgen.crossval.forces.compare: per grain
    |dF| <= 8 eps sum|F_term|; the net force of a bed grain cancels, so a bound relative to it
    would mean nothing; torques alike): LIGGGHTS run 0 against the reference's `liggghts` law
    with the deck's coefficients, primitive wall, on a packing with grain-grain and wall
    contacts and the harness's seeded random v and omega; both Coulomb branches >= 20 %."""
    from drumgen.crossval.liggghts_forces import liggghts_tier1

    scene = _force_scene()
    check = liggghts_tier1(scene, compressed_packing(scene), tmp_path, seed=5)
    assert check.contacts >= 50
    assert check.wall_contacts >= 3
    assert check.branches_ok, check.summary()
    assert check.passed, check.summary()


def test_forces_on_the_settled_small_bed(tmp_path: Path) -> None:
    """Tier 1 on the shared settled state of the `small` preset (LAMMPS settles it; cached),
    read as the `liggghts` law (the very same deck as the paper scene's)."""
    from drumgen.crossval.liggghts_forces import liggghts_tier1
    from drumgen.engines.settle import start_state
    from drumgen.scene import load_scene
    from drumgen.scene.presets import preset_path

    scene = load_scene(preset_path("small"))
    check = liggghts_tier1(scene, start_state(scene), tmp_path, seed=1)
    assert check.contacts >= 300
    assert check.branches_ok, check.summary()
    assert check.passed, check.summary()


def test_the_bound_catches_a_wrong_coefficient(tmp_path: Path) -> None:
    """The comparison can fail: the reference with gamma_s off by 1e-9 relative is rejected."""
    from drumgen.crossval import liggghts_forces as lx
    from drumgen.crossval.forces import compare, random_state

    scene = lx.engine_law_scene(_force_scene())
    packing = compressed_packing(scene)
    state = random_state(packing, 5, contact_speed=lx.transition_speed(scene, packing))
    engine = lx.liggghts_forces(scene, state, tmp_path)
    wrong = scene.model_copy(update={"contact": scene.contact.model_copy(
        update={"gamma_s": scene.contact.gamma_s * (1 + 1e-9)})})
    assert compare(lx.liggghts_reference_forces(scene, state), state, engine).passed
    check = compare(lx.liggghts_reference_forces(wrong, state), state, engine)
    assert not check.passed



# --------------------------------------------------------------------------- walls


def _one_grain(wall_style: str, wall: str = "smooth"):  # type: ignore[no-untyped-def]
    """One grain resting on the bottom of a drum turning counter-clockwise."""
    from drumgen.scene import scene_from_dict

    data = {
        "name": "drag", "seed": 1, "gravity": 9.81,
        "drum": {"radius": 0.02, "omega": 2.0, "wall": wall,
                 "wall_contact": {"youngs": 3e5, "gamma_n": 1.5e4, "gamma_s": 3e4, "mu": 0.5}},
        "grains": {"model": "spheres", "density": 2500.0, "allow_initial_overlap": True,
                   "explicit": [{"x": 0.0, "y": -0.01899, "radius": 0.001}]},
        "contact": {"law": "paper", "youngs": 3e5, "gamma_n": 1.5e4, "gamma_s": 3e4, "mu": 0.5},
        "engines": {"liggghts": {"wall_style": wall_style}},
        "run": {"dt": 2e-6, "steps": 2000},
        "outputs": {"dump_every": 2000, "columns": ["vx", "vy", "omegaz"]},
    }
    if wall == "rough":
        data["drum"]["wall_sphere_radius"] = 0.0005
    return scene_from_dict(data)


@pytest.mark.parametrize(("style", "wall"), [("primitive", "smooth"), ("mesh", "smooth"),
                                             ("primitive", "rough")])
def test_wall_drags_a_grain_counter_clockwise(style: str, wall: str, tmp_path: Path) -> None:
    """Omega > 0 is counter-clockwise: at the drum's bottom the wall moves towards +x, and so
    must the grain (the sign convention of the primitive wall's shear value)."""
    scene = _one_grain(style, wall)
    packing = packing_of(scene)
    manifest = liggghts.run(scene, tmp_path / "d", progress=False, packing=packing)
    assert manifest["completed"], manifest["failure"]
    last = _frames(tmp_path / "d" / liggghts.DUMP_FILE)[-1]
    g = last["type"] == 1
    assert last["vx"][g][0] > 0.0
    # after 4 ms it has not overtaken the wall (speed Omega R = 0.04 m/s)
    assert last["vx"][g][0] < scene.drum.omega * scene.drum.radius


def test_mesh_wall_force_is_the_polygon_hertz_force(tmp_path: Path) -> None:
    """Grains across one segment of the mesh (at the vertex, 10 %, 50 %, 90 % of it) feel
    exactly one Hertz force Y_w xi^1.5 from the polygon (the curvature setting: with LIGGGHTS's
    default a grain near an edge felt up to twice that)."""
    from drumgen.engines.liggghts import contact as cat
    from drumgen.engines.liggghts import mesh as liggghts_mesh
    from drumgen.scene import scene_from_dict

    big_r, r = 0.02, 0.001
    data = {
        "name": "meshforce", "seed": 1, "gravity": 0.0,
        "drum": {"radius": big_r, "omega": 0.0, "wall": "smooth",
                 "wall_contact": {"youngs": 3e5}},
        "grains": {"model": "spheres", "density": 2500.0, "allow_initial_overlap": True,
                   "explicit": [{"x": 0.0, "y": 0.0, "radius": r}]},
        "contact": {"law": "paper", "youngs": 3e5},
        "engines": {"liggghts": {"wall_style": "mesh", "damping_ref_overlap": 2e-5}},
        "run": {"dt": 1e-6, "steps": 1},
        "outputs": {"dump_every": 1, "columns": ["fx", "fy"]},
    }
    probe = scene_from_dict(data)
    spec = liggghts_mesh.mesh_spec(probe, cat.median_overlap(probe, packing_of(probe)),
                                   packing_of(probe))
    n = spec.segments
    fractions = (0.0, 0.1, 0.5, 0.9)
    grains = []
    for k, frac in enumerate(fractions):
        seg = k * (n // len(fractions))
        ang = 2 * math.pi * (seg + frac) / n
        dist = big_r - r + 2e-5
        grains.append({"x": dist * math.cos(ang), "y": dist * math.sin(ang), "radius": r})
    data["grains"]["explicit"] = grains
    scene = scene_from_dict(data)
    packing = packing_of(scene)
    deck = liggghts.render(scene, tmp_path, packing=packing, steps=0, dump_every=1,
                           print_fidelity=False)
    ex = liggghts.execute(tmp_path)
    assert liggghts.failure_message(ex, deck) is None
    assert deck.extra["side"]["mesh"].segments == n
    frame = _frames(tmp_path / liggghts.DUMP_FILE)[0]
    rv = spec.vertex_radius
    for k, frac in enumerate(fractions):
        seg = k * (n // len(fractions))
        a0, a1 = 2 * math.pi * seg / n, 2 * math.pi * (seg + 1) / n
        p0 = np.array([rv * math.cos(a0), rv * math.sin(a0)])
        p1 = np.array([rv * math.cos(a1), rv * math.sin(a1)])
        edge = p1 - p0
        c = np.array([packing.x[k], packing.y[k]])
        rel = c - p0
        gap = abs(rel[0] * edge[1] - rel[1] * edge[0]) / np.linalg.norm(edge)
        xi = r - gap
        expected = 3e5 * xi**1.5
        got = math.hypot(frame["fx"][k], frame["fy"][k])
        # the overlap (2e-5 m) carries the rounding of positions of 2e-2 m: ~1e-13 relative
        assert got == pytest.approx(expected, rel=1e-9), (frac, got / expected)


# --------------------------------------------------------------------------- failures


def test_liggghts_error_is_one_line_with_the_deck_line(tmp_path: Path) -> None:
    user = tmp_path / "tpl"
    (user / "liggghts").mkdir(parents=True)
    (user / "liggghts" / "in.drum.j2").write_text(
        '{% extends "liggghts/base.j2" %}\n{% block gravity %}fix bad grains nosuchstyle 1\n'
        "{% endblock %}\n")
    scene = scene_of("small", steps=10)
    with pytest.raises(EngineError) as info:
        liggghts.run(scene, tmp_path / "err", progress=False, templates=user,
                     packing=packing_of(scene))
    msg = str(info.value)
    assert "\n" not in msg
    assert "ERROR" in msg
    assert "nosuchstyle" in msg
    assert "in.drum:" in msg  # the deck line that failed
    manifest = rundir.read_manifest(tmp_path / "err")
    assert manifest["completed"] is False
    assert manifest["failure"] == msg


def test_lost_atoms_are_an_error(tmp_path: Path) -> None:
    """LIGGGHTS 3.8.0 silently drops atoms that leave the box unless told otherwise (a mesh
    drum once lost 199 of 200 grains without a word): the deck makes it an ERROR. A second
    grain stays in the box (with no atom left, the time-step check stops the run first:
    "Atom types must start from 1")."""
    from drumgen.scene import scene_from_dict

    scene = scene_from_dict({
        "name": "lost", "seed": 1, "gravity": 0.0, "drum": {"radius": 0.01, "wall": "none"},
        "grains": {"model": "spheres", "density": 2500.0,
                   "explicit": [{"x": 0.0, "y": 0.0, "vx": 1.0, "radius": 0.001},
                                {"x": 0.0, "y": -0.005, "radius": 0.001}]},
        "contact": {"law": "paper", "youngs": 3e5}, "run": {"dt": 1e-6, "steps": 20000}})
    with pytest.raises(EngineError, match="Lost atoms"):
        liggghts.run(scene, tmp_path / "lost", progress=False, packing=packing_of(scene))


def test_killed_run_is_incomplete(tmp_path: Path) -> None:
    """A run that never prints the marker (here: killed after 0.5 s) is reported incomplete."""
    scene = scene_of("small", steps=10_000_000)
    deck = liggghts.render(scene, tmp_path, packing=packing_of(scene), print_fidelity=False)
    ex = liggghts.execute(tmp_path, timeout=0.5)
    msg = liggghts.failure_message(ex, deck)
    assert msg is not None
    assert msg.startswith(("incomplete", "liggghts: exited"))


def test_interrupted_run_records_its_cost(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Ctrl-C (a KeyboardInterrupt in the progress loop at step >= 2000) stops LIGGGHTS and
    leaves a manifest saying so, with the wall time spent and the dump's last frame."""
    from drumgen.core import progress

    real = progress.Progress.update_to

    def interrupt(self, step):  # type: ignore[no-untyped-def]
        real(self, step)
        if step >= 2000:
            raise KeyboardInterrupt

    monkeypatch.setattr(progress.Progress, "update_to", interrupt)
    scene = scene_of("small", steps=1_000_000)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        liggghts.run(scene, out, progress=True, packing=packing_of(scene))
    m = rundir.read_manifest(out)
    assert m["completed"] is False
    assert m["failure"].startswith("interrupted")
    assert m["wall_s"] > 0
    assert 0 <= m["steps"] < 1_000_000
    assert m["dumps"] == ["dump.drum"]


def test_clump_at_rest_stays_at_rest(tmp_path: Path) -> None:
    """A bonded clump built at rest shape: no bond force (r0 as LIGGGHTS computes r) and the
    corner-middle contacts at zero overlap, so 200 steps without gravity leave it in place."""
    from drumgen.scene import scene_from_dict

    scene = scene_from_dict({
        "name": "rest", "seed": 1, "gravity": 0.0,
        "drum": {"radius": 0.02, "wall": "none"},
        "grains": {"model": "clumps", "density": 2500.0, "side_to_radius": 4.0,
                   "explicit": [{"x": 0.001, "y": -0.002, "side": 0.003, "angle": 0.3}]},
        "contact": {"law": "linear", "youngs": 1e4, "gamma_n": 1.5e4},
        "bonds": {"alpha": 1e4, "gamma_sp": 3e4},
        "run": {"dt": 1e-6, "steps": 200},
        "outputs": {"dump_every": 200, "columns": ["fx", "fy"]},
    })
    packing = packing_of(scene)
    manifest = liggghts.run(scene, tmp_path / "c", progress=False, packing=packing)
    assert manifest["completed"], manifest["failure"]
    last = _frames(tmp_path / "c" / liggghts.DUMP_FILE)[-1]
    assert np.all(last["fx"] == 0.0)
    assert np.all(last["fy"] == 0.0)
    np.testing.assert_array_equal(last["x"], packing.x)


def test_explicit_scene_keeps_fixed_grain(tmp_path: Path) -> None:
    scene = explicit_scene()
    packing = packing_of(scene)
    manifest = liggghts.run(scene, tmp_path / "e", progress=False, packing=packing)
    assert manifest["completed"], manifest["failure"]
    last = _frames(tmp_path / "e" / liggghts.DUMP_FILE)[-1]
    assert last["x"][2] == packing.x[2]
    assert last["y"][2] == packing.y[2]
    assert last["y"][0] != packing.y[0]  # the free ones moved


# --------------------------------------------------------------------------- the drag (slow)


def _angular_rate(frame: dumps.Frame, grains: np.ndarray) -> float:
    """L_z / I_z of the grains about the drum axis (orbital part), rad/s."""
    m = frame["mass"][grains]
    x, y = frame["x"][grains], frame["y"][grains]
    vx, vy = frame["vx"][grains], frame["vy"][grains]
    return float(np.sum(m * (x * vy - y * vx)) / np.sum(m * (x * x + y * y)))


def _drag_scene(count: int = 60, **changes: object):  # type: ignore[no-untyped-def]
    """``count`` grains of the small preset in a drum scaled to the same filling, Fr = 0.01,
    run for half a turn (from the generated packing: the bed falls, settles and is dragged)."""
    radius = 0.0231 * math.sqrt(count / 200)
    omega = -math.sqrt(0.01 * 9.81 / radius)
    steps = round(math.pi / abs(omega) / 2e-6)
    return scene_of("small", steps=steps, grains__count=count, drum__radius=radius,
                    drum__omega=omega, outputs__dump_every=steps,
                    outputs__observables=[], outputs__columns=["vx", "vy"], **changes)


@pytest.mark.parametrize("style", [
    "primitive", pytest.param("mesh", marks=pytest.mark.slow)])
def test_drum_drags_the_bed_in_half_a_turn(style: str, tmp_path: Path) -> None:
    """After half a turn the bed co-rotates: L_z/I_z about the axis within [0.3, 1] Omega (a
    bed sliding on the wall would stay near 0; more than Omega would mean a wrong sign or
    speed of the wall). Measured: 0.88 (primitive), 60 grains."""
    scene = _drag_scene(engines__liggghts__wall_style=style)
    manifest = liggghts.run(scene, tmp_path / "drag", progress=False, packing=packing_of(scene))
    assert manifest["completed"], manifest["failure"]
    last = _frames(tmp_path / "drag" / liggghts.DUMP_FILE)[-1]
    rate = _angular_rate(last, last["type"] == 1) / scene.drum.omega
    assert 0.3 <= rate <= 1.0, rate


@pytest.mark.slow
def test_drag_within_ten_percent_of_lammps(tmp_path: Path) -> None:
    """The small preset in LAMMPS (its own deck and runner) and LIGGGHTS from the same packing:
    the bed's rotation rates after half a turn agree within 10 % (different wall conventions and
    damping laws: a statistical, not a step-by-step, agreement). Measured: 0.629 and 0.633
    Omega. The small drum keeps the primitive wall's r/R_drum speed deficit at 4 %."""
    from drumgen.engines import lammps

    scene = _drag_scene(200)
    packing = packing_of(scene)
    rates = {}
    for name, engine in (("liggghts", liggghts), ("lammps", lammps)):
        manifest = engine.run(scene, tmp_path / name, progress=False, packing=packing)
        assert manifest["completed"], manifest["failure"]
        last = _frames(tmp_path / name / manifest["dumps"][0])[-1]
        rates[name] = _angular_rate(last, last["type"] == 1)
    assert rates["liggghts"] == pytest.approx(rates["lammps"], rel=0.10), rates
