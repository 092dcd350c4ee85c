"""The physics core: only the effects a scene calls for; the dt guard."""

from __future__ import annotations

import itertools
import math

import pytest

from drumgen.cli import main
from drumgen.core.errors import DtGuardError
from drumgen.model import effects as physics
from drumgen.model.packing import make_packing
from drumgen.scene import scene_from_dict

OPTIONS = {
    "mu": (0.0, 0.5),
    "gamma_n": (0.0, 1.5e4),
    "gravity": (0.0, 9.81),
    "omega": (0.0, -2.0),
    "wall": ("smooth", "none"),
    "floor": ("none", "zero"),
}


def _scene(base: dict, mu, gamma_n, gravity, omega, wall, floor):  # type: ignore[no-untyped-def]
    d = {**base, "drum": dict(base["drum"]), "contact": dict(base["contact"])}
    d["contact"].update(mu=mu, gamma_n=gamma_n, normal_force_floor=floor)
    d["gravity"] = gravity
    d["drum"]["omega"] = omega
    d["drum"]["wall"] = wall
    d["drum"]["wall_contact"] = {**base["drum"]["wall_contact"], "mu": mu, "gamma_n": gamma_n}
    if wall == "none":
        del d["drum"]["wall_contact"]
    return scene_from_dict(d)


@pytest.mark.parametrize("combo", list(itertools.product(*OPTIONS.values())))
def test_nothing_inactive_appears(small_dict, combo) -> None:  # type: ignore[no-untyped-def]
    mu, gamma_n, gravity, omega, wall, floor = combo
    if gravity > 0 and wall == "none":
        from drumgen.core.errors import SceneError

        with pytest.raises(SceneError, match="fall out"):  # refused by validation
            _scene(small_dict, *combo)
        return
    names = physics.active_effects(_scene(small_dict, *combo)).names()
    assert ("tangential_force" in names) == (mu > 0)
    assert ("rotation" in names) == (mu > 0)  # mu = 0: no rotational degrees of freedom
    assert ("wall_tangential_force" in names) == (mu > 0 and wall != "none")
    assert ("normal_damping" in names) == (gamma_n > 0)
    assert ("gravity" in names) == (gravity > 0)
    assert ("drum_rotation" in names) == (omega != 0 and wall != "none")
    assert ("smooth_wall" in names) == (wall == "smooth")
    assert "rough_wall" not in names
    assert "bonds" not in names
    assert ("normal_force_floor" in names) == (floor == "zero")
    assert "normal_elastic" in names


def test_switches_turn_effects_off(small_dict) -> None:  # type: ignore[no-untyped-def]
    small_dict["effects"] = {"friction": False, "gravity": False, "damping": False}
    names = physics.active_effects(scene_from_dict(small_dict)).names()
    assert not {"tangential_force", "rotation", "gravity", "normal_damping"} & set(names)
    small_dict["effects"] = {"rotation": False}
    names = physics.active_effects(scene_from_dict(small_dict)).names()
    assert "tangential_force" in names
    assert "rotation" not in names


def test_clumps_effects() -> None:
    from drumgen.scene import load_scene
    from drumgen.scene.presets import preset_path

    scene = load_scene(str(preset_path("poeschel1995-clumps")))
    names = physics.active_effects(scene).names()
    assert {"bonds", "bond_damping", "rough_wall", "normal_elastic", "normal_damping"} <= set(names)
    assert "tangential_force" not in names
    assert "rotation" not in names


def test_max_coordination() -> None:
    assert physics.max_coordination(1.0, 1.0) == 6  # hexagonal: six equal discs touch one
    assert physics.max_coordination(10.0, 1.0) == 34  # floor(pi / asin(1/11))


def test_tangential_pair_rate_matches_the_docs(small_dict) -> None:  # type: ignore[no-untyped-def]
    """docs/physics.md: lambda_t = gamma_s (1 + m R^2 / I) = 3.5 gamma_s for sphere inertia."""
    scene = scene_from_dict(small_dict)
    rates = {r.effect: r for r in physics.pair_rates(scene)}
    z = physics.max_coordination(1.2e-3, 0.8e-3)
    assert math.isclose(rates["tangential_force"].value, z * 3.5 * 3e4, rel_tol=1e-12)


def test_packing_rates_below_the_gershgorin_bound(small_dict) -> None:  # type: ignore[no-untyped-def]
    """The assembled eigenvalue is bounded by the coordination bound (Gershgorin)."""
    scene = scene_from_dict(small_dict)
    pk = make_packing(scene)
    # a packing whose grains touch: shrink the lattice by moving grains onto each other is hard;
    # use a contact gap so neighbours on the lattice count as contacts
    rates = {r.effect: r.value for r in physics.packing_rates(scene, pk, contact_gap=2.5e-4)}
    bound = {r.effect: r.value for r in physics.pair_rates(scene)}
    for key in ("normal_damping", "tangential_force"):
        assert 0 < rates[key] <= bound[key] * (1 + 1e-9), key


def test_dense_bed_rates_between_pair_rate_and_bound(small_dict) -> None:  # type: ignore[no-untyped-def]
    """A coordination-6 bed relaxes faster than one pair but no faster than the bound."""
    scene = scene_from_dict(small_dict)
    bed = physics.reference_bed(scene)
    dense = {r.effect: r.value for r in physics.packing_rates(scene, bed, contact_gap=1e-9)}
    bound = {r.effect: r.value for r in physics.pair_rates(scene)}
    pair_t = 3.5 * 3e4  # one pair: gamma_s (1 + m R^2/I), sphere inertia (docs/physics.md)
    assert pair_t < dense["tangential_force"] <= bound["wall_tangential_force"]
    assert 1.5e4 < dense["normal_damping"] <= bound["normal_damping"]


def test_guard_refuses_warns_accepts(small_dict, write_scene, capsys) -> None:  # type: ignore[no-untyped-def]
    scene = scene_from_dict(small_dict)
    rep = physics.critical_time_step(scene)
    dt_crit = rep.dt_crit
    assert rep.binding.effect in {"tangential_force", "wall_tangential_force"}
    small_dict["run"]["dt"] = 1.1 * dt_crit
    with pytest.raises(DtGuardError) as info:
        physics.check_time_step(scene_from_dict(small_dict))
    assert "largest allowed dt" in str(info.value)
    assert rep.binding.effect in str(info.value)
    _, warn = physics.check_time_step(scene_from_dict(small_dict), allow_unstable=True)
    assert warn is not None
    small_dict["run"]["dt"] = 0.7 * dt_crit
    _, warn = physics.check_time_step(scene_from_dict(small_dict))
    assert warn is not None
    assert "inaccurate" in warn
    small_dict["run"]["dt"] = 0.4 * dt_crit
    _, warn = physics.check_time_step(scene_from_dict(small_dict))
    assert warn is None


def test_presets_pass_without_warning() -> None:
    from drumgen.scene import load_scene
    from drumgen.scene.presets import NAMES, preset_path

    for name in NAMES:
        scene = load_scene(str(preset_path(name)))
        _, warn = physics.check_time_step(scene, physics.reference_bed(scene))
        assert warn is None, (name, warn)


def test_gear6_needs_a_smaller_step_than_verlet(small_dict) -> None:  # type: ignore[no-untyped-def]
    scene = scene_from_dict(small_dict)
    v = physics.critical_time_step(scene, integrator="verlet")
    g6 = physics.critical_time_step(scene, integrator="gear6")
    # Both are bound by the tangential dashpot coupled to rotation; the ratio of the dt limits
    # is then exactly the ratio of the integrators' stability intervals on that test problem
    # (Gear-6 translation + Gear-4 rotation: 0.327 vs Verlet's 2.0; damping alone, docs/physics.md's
    # 0.164, would give 12x).
    assert v.binding.effect == g6.binding.effect == "wall_tangential_force"
    ratio = physics.stability_interval("verlet", "tangential") / physics.stability_interval(
        "gear6", "tangential", 4)
    assert v.dt_crit / g6.dt_crit == pytest.approx(ratio, rel=1e-12)  # float64 round-off
    assert ratio > 5


def test_explain_prints_limits(small_dict, write_scene, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["scene", "explain", str(write_scene(small_dict))]) == 0
    out = capsys.readouterr().out
    for word in ("Froude", "damping ratio", "restitution", "hydrostatic", "gear6", "verlet",
                 "tangential_force", "contact time / rotation period"):
        assert word in out, word
