"""The LAMMPS deck without running LAMMPS: only what the scene calls for, the contact
coefficients and fidelity verdicts, injection, the data file, the output parser and restarts."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from helpers.lammps_scenes import NO_FRICTION, ROUGH, preset_dict, scene_of

from drumgen.core.errors import DrumgenError, SceneError
from drumgen.core.templating import DeckValueError, num, word
from drumgen.engines import lammps
from drumgen.engines._deck import Deck
from drumgen.engines.lammps import contact as catalogue
from drumgen.engines.lammps.deck import context, dump_columns, render_deck
from drumgen.engines.lammps.log import OutputParser
from drumgen.model.packing import make_packing
from drumgen.scene import scene_from_dict


def _render(scene, tmp_path: Path, name: str = "deck") -> Deck:  # type: ignore[no-untyped-def]
    return render_deck(scene, tmp_path / name, make_packing(scene))


def _commands(deck: Deck) -> list[str]:
    """Every command line of the deck and its include files (comments dropped)."""
    return [" ".join(t.split()) for _, _, t in deck.lines()
            if t.strip() and not t.lstrip().startswith("#")]


def _has(deck: Deck, pattern: str) -> bool:
    return any(re.match(pattern, c) for c in _commands(deck))


# --------------------------------------------------------------------------------------
# Only what the scene calls for
# --------------------------------------------------------------------------------------


def test_small_deck_has_every_concern(tmp_path: Path) -> None:
    deck = _render(scene_of("small"), tmp_path)
    text = deck.entry.read_text()
    for header in ("Units and dimension", "Particles", "Contact law", "Neighbour lists",
                   "Integration", "Wall: the smooth drum", "Gravity", "Output", "Run"):
        assert f"# --- {header}" in text
    assert text.rstrip().endswith('print "DRUMGEN_RUN_COMPLETE"')
    for pat in (r"units si$", r"dimension 2$", r"boundary f f p$", r"atom_style sphere$",
                r"fix integrate mobile nve/sphere$", r"fix planar all enforce2d$",
                r"fix gravity mobile gravity 9\.81\d* vector 0 -1 0$",
                r"region drum cylinder z 0 0 \S+ INF INF side in rotate v_drum_angle 0 0 0 0 0 1$",
                r"fix wall_grains grains wall/gran/region granular hertz \S+ 15000 damping "
                r"mass_velocity tangential linear_nohistory 2 0\.5 region drum$",
                r"dump_modify drum sort id format float %\.17g$",
                r"comm_modify vel yes$"):
        assert _has(deck, pat), pat
    assert not _has(deck, r"fix .* wall/gran .*zcylinder")  # never the broken shear wall


def test_no_tangential_force_without_friction(tmp_path: Path) -> None:
    deck = _render(scene_of("small", **NO_FRICTION), tmp_path)
    pair = [c for c in _commands(deck) if c.startswith("pair_coeff")]
    assert pair
    assert all(c.endswith("tangential linear_nohistory 0 0") for c in pair)
    wall = [c for c in _commands(deck) if "wall/gran/region" in c]
    assert wall
    assert all("linear_nohistory 0 0 region" in c for c in wall)
    # no friction means no rotational degrees of freedom either
    assert _has(deck, r"fix integrate mobile nve$")
    assert not _has(deck, r".*nve/sphere")


def test_no_gravity_fix_at_zero_g_and_no_wall_fix_without_wall(tmp_path: Path) -> None:
    deck = _render(scene_of("small", gravity=0.0), tmp_path, "g0")
    assert not _has(deck, r"fix \S+ \S+ gravity")
    deck = _render(scene_of("small", drum__wall="none", drum__wall_contact=None, gravity=0.0),
                   tmp_path, "nw")
    assert not _has(deck, r".*wall/gran")
    assert not _has(deck, r"region ")
    assert not _has(deck, r"fix \S+ \S+ (move|freeze)")


def test_drum_at_rest_has_a_static_region(tmp_path: Path) -> None:
    deck = _render(scene_of("small", drum__omega=0.0), tmp_path)
    assert _has(deck, r"region drum cylinder z 0 0 \S+ INF INF side in$")
    assert not _has(deck, r"variable drum_angle")


def test_rotation_off_uses_fix_nve_and_zero_spin(tmp_path: Path) -> None:
    deck = _render(scene_of("small", effects__rotation=False), tmp_path)
    assert _has(deck, r"fix integrate mobile nve$")
    assert _has(deck, r"set group grains omega 0 0 0$")
    assert not _has(deck, r"compute ke_rotation")


def test_disc_rule_integrates_discs(tmp_path: Path) -> None:
    deck = _render(scene_of("small", grains__shape_2d="disc", grains__thickness=0.002), tmp_path)
    assert _has(deck, r"fix integrate mobile nve/sphere disc$")
    assert _has(deck, r"variable e_rotation atom 0\.5\*0\.5\*mass\*radius\^2\*c_omega_z\^2$")


def test_rough_wall_is_a_moving_ring_of_frozen_atoms(tmp_path: Path) -> None:
    for omega, axis in ((-2.0608, "-1"), (1.5, "1")):
        scene = scene_of("small", drum__omega=omega, **ROUGH)
        deck = _render(scene, tmp_path, f"w{omega}")
        wt = catalogue.coefficients(scene, make_packing(scene))["wall_type"]
        assert wt == 2
        assert _has(deck, rf"group walls type {wt}$")
        assert _has(deck, rf"neigh_modify delay 0 every 1 check yes exclude type {wt} {wt}$")
        assert _has(deck, r"fix wall_freeze walls freeze$")
        period = 2.0 * math.pi / abs(omega)
        assert _has(deck, rf"fix wall_motion walls move rotate 0 0 0 0 0 {axis} {num(period)}$")
        assert not _has(deck, r"region ")


def test_clumps_are_blocks_of_the_same_deck(tmp_path: Path) -> None:
    """bpm/sphere atoms, bpm/spring bonds, special_bonds 1 1 1, the hooke law and the ring: all
    from the same base template (one deck, no second copy)."""
    scene = scene_of("poeschel1995-clumps", grains__count=40, drum__radius=0.03)
    deck = _render(scene, tmp_path)
    for pat in (r"atom_style bpm/sphere$", r"bond_style bpm/spring smooth no break no$",
                r"special_bonds lj/coul 1 1 1$", r"include bonds.in$",
                r"pair_coeff 1 1 hooke 10000 15000 damping mass_velocity tangential "
                r"linear_nohistory 0 0$", r"fix integrate mobile nve$",
                r"fix wall_motion walls move rotate 0 0 0 0 0 -1 \S+$",
                r"set group all x v_x_rest y v_y_rest$", r"run 0 post no$",
                r"comm_modify vel yes cutoff \S+$"):
        assert _has(deck, pat), pat
    assert deck.includes == ("contact.in", "bonds.in")
    templates = Path(lammps.__file__).resolve().parents[3] / "templates" / "lammps"
    assert sorted(p.name for p in templates.glob("*.j2")) == [
        "base.j2", "bonds.in.j2", "contact.in.j2", "forces.j2", "in.drum.j2", "macros.j2",
        "settle.j2"]


def test_dump_columns_follow_the_observables(tmp_path: Path) -> None:
    from drumgen.observables import REQUIRED_COLUMNS

    base = ["id", "type", "radius", "mass", "x", "y", "z"]
    assert dump_columns(scene_of("small", outputs__observables=["theta"])) == base
    cols = dump_columns(scene_of("small", outputs__observables=["kinetic_energy"],
                                 outputs__columns=["fx", "tqz"]))
    assert cols == [*base, "vx", "vy", "omegaz", "fx", "tqz"]
    assert set(REQUIRED_COLUMNS["kinetic_energy"]) <= set(cols)
    clumps = dump_columns(scene_of("poeschel1995-clumps", grains__count=10, drum__radius=0.03))
    assert clumps[:3] == ["id", "type", "mol"]


# --------------------------------------------------------------------------------------
# Coefficients and fidelity
# --------------------------------------------------------------------------------------


def test_hertz_coefficients_reproduce_the_papers_prefactor() -> None:
    scene = scene_of("small")
    pk = make_packing(scene)
    c = catalogue.coefficients(scene, pk)
    (p,) = c["pairs"]
    r = scene.grains.radius_mean
    # K sqrt(R_eff) = Y for two mean grains (to 2 roundings: sqrt and the division)
    assert p.K * math.sqrt(r * r / (2 * r)) == pytest.approx(scene.contact.youngs, rel=4e-16)
    assert p.eta == scene.contact.gamma_n
    assert p.mu == scene.contact.mu
    assert p.x_t * p.eta == pytest.approx(scene.contact.gamma_s, rel=2.3e-16)
    (w,) = c["walls"]
    reff = r * (-2 * scene.drum.radius) / (r - 2 * scene.drum.radius)
    assert reff == pytest.approx(r * 2 * scene.drum.radius / (2 * scene.drum.radius - r))
    assert w.K * math.sqrt(reff) == pytest.approx(scene.drum.wall_contact.youngs, rel=4e-16)


def test_radius_levels_give_exact_pair_and_wall_coefficients() -> None:
    scene = scene_of("small", contact__radius_levels=5)
    pk = make_packing(scene)
    c = catalogue.coefficients(scene, pk)
    assert len(c["pairs"]) == 15
    assert len(c["walls"]) == 5
    radii = c["type_radii"]
    for p in c["pairs"]:
        reff = radii[p.i] * radii[p.j] / (radii[p.i] + radii[p.j])
        assert p.K * math.sqrt(reff) == pytest.approx(scene.contact.youngs, rel=4e-16)
    assert set(np.unique(pk.radius)) <= set(radii.values())
    rows = {r.term: r for r in catalogue.fidelity(scene, pk)}
    assert rows["normal_elastic"].verdict == "exact_with_radius_levels"
    assert rows["wall_elastic"].verdict == "exact_with_radius_levels"


def test_fidelity_of_one_k_is_the_prefactor_spread_on_the_packing() -> None:
    """Without levels the verdict is approximate with the bound max |K sqrt(R_eff)/Y - 1| over
    the packing's neighbouring pairs, computed here independently by brute force."""
    scene = scene_of("small")
    pk = make_packing(scene)
    rows = {r.term: r for r in catalogue.fidelity(scene, pk)}
    ne = rows["normal_elastic"]
    assert ne.verdict == "approximate"
    r_bar = scene.grains.radius_mean
    g = pk.grain_mask
    x, y, rr = pk.x[g], pk.y[g], pk.radius[g]
    d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    gap = d - rr[:, None] - rr[None, :]
    iu = np.triu_indices(x.size, 1)
    for frac in catalogue.NEAR_GAP_FRACTIONS:
        near = gap[iu] < frac * r_bar
        if near.any():
            break
    a, b = iu[0][near], iu[1][near]
    ratio = np.sqrt((rr[a] * rr[b] / (rr[a] + rr[b])) / (r_bar / 2))
    assert ne.bound == pytest.approx(np.abs(ratio - 1).max(), rel=1e-12)
    assert 0.01 < ne.bound < 0.2  # 10 % radius spread: a few percent in the prefactor
    assert rows["torque_arm"].verdict == "approximate"
    assert rows["tangential"].verdict == "exact"


def test_law_lammps_is_exact_and_liggghts_is_refused(tmp_path: Path) -> None:
    scene = scene_of("small", contact__law="lammps")
    rows = catalogue.fidelity(scene, make_packing(scene))
    assert {r.verdict for r in rows} == {"exact"}
    scene = scene_of("small", contact__law="liggghts")
    assert catalogue.fidelity(scene, make_packing(scene))[0].verdict == "not_expressible"
    with pytest.raises(DrumgenError, match=r"contact\.law: 'liggghts'"):
        render_deck(scene, tmp_path / "d", make_packing(scene))


def test_friction_without_normal_damping_is_refused() -> None:
    scene = scene_of("small", contact__gamma_n=0.0)
    with pytest.raises(DrumgenError, match=r"^contact.gamma_n: 0.0"):
        catalogue.coefficients(scene, make_packing(scene))


def test_fidelity_json_is_written(tmp_path: Path) -> None:
    deck = _render(scene_of("small"), tmp_path)
    data = json.loads((deck.dir / "fidelity.json").read_text())
    assert data["law"] == "paper"
    assert {t["term"] for t in data["terms"]} >= {"normal_elastic", "tangential", "torque_arm"}
    assert "normal_elastic" in deck.fidelity_table


# --------------------------------------------------------------------------------------
# Injection
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", ["a\nquit", "a;b", "a&b", "$x", "a#b", "a'b", 'a"b', "a b", "",
                                 "x" * 65])
def test_scene_names_that_could_inject_are_rejected(bad: str) -> None:
    data = preset_dict("small")
    data["name"] = bad
    with pytest.raises(SceneError, match="name"):
        scene_from_dict(data)


@pytest.mark.parametrize(("field", "value"), [
    (("drum", "radius"), "0.02\nquit"), (("drum", "omega"), "1; quit"),
    (("contact", "youngs"), "1e5 & shell"), (("run", "dt"), "${dt}"),
    (("grains", "radius_mean"), "1e-3 # c"), (("outputs", "dump_every"), "100"),
])
def test_numbers_given_as_strings_are_rejected(field: tuple[str, str], value: str) -> None:
    data = preset_dict("small")
    data[field[0]][field[1]] = value
    with pytest.raises(SceneError, match=".".join(field)):
        scene_from_dict(data)


@pytest.mark.parametrize("bad", ["1", "1;quit", "1\n", True, float("nan"), float("inf"), None,
                                 [1.0]])
def test_num_filter_refuses_everything_but_finite_numbers(bad: object) -> None:
    with pytest.raises(DeckValueError):
        num(bad)


@pytest.mark.parametrize("bad", ["a b", "a\nb", "a;b", "$a", "a&b", "#", "a'b", 'a"b', "a/b", "",
                                 3])
def test_word_filter_refuses_what_could_inject(bad: object) -> None:
    with pytest.raises(DeckValueError):
        word(bad)


def test_filters_pass_ordinary_values() -> None:
    assert num(0.1) == "0.10000000000000001"
    assert float(num(0.1)) == 0.1
    assert num(np.float64(2.5)) == "2.5"
    assert num(np.int64(3)) == "3"
    assert num(-7) == "-7"
    assert word("dump.drum") == "dump.drum"


def test_no_deck_line_carries_a_special_character(tmp_path: Path) -> None:
    """No command in any rendered deck contains ; & $ or quotes (the only quoted texts are the
    completion marker and the constant stop command) - what a scene value would need to add a
    command."""
    from drumgen.engines.lammps.deck import STOP_COMMAND

    for scene in (scene_of("small"), scene_of("small", **ROUGH, contact__radius_levels=3),
                  scene_of("poeschel1995-clumps", grains__count=20, drum__radius=0.03)):
        deck = _render(scene, tmp_path, scene.drum.wall + str(scene.contact.radius_levels))
        for c in _commands(deck):
            if c in ('print "DRUMGEN_RUN_COMPLETE"', STOP_COMMAND):
                continue
            assert not set(c) & set(";&$'\"#\\"), c


# --------------------------------------------------------------------------------------
# The settling deck
# --------------------------------------------------------------------------------------


def test_settle_context_is_the_drum_at_rest() -> None:
    scene = scene_of("small", settle=True)
    pk = make_packing(scene)
    ctx = context(scene, pk, phase="settle")
    assert ctx["rotating"] is False
    assert ctx["dump_file"] is None
    assert ctx["n_steps"] == round(scene.settle.duration / scene.run.dt)
    # the halt check waits for the highest grain to fall to the bottom: sqrt(2 h / g)
    h = pk.y.max() + scene.drum.radius
    assert ctx["halt_after"] == math.ceil(math.sqrt(2 * h / scene.gravity) / scene.run.dt)
    assert ctx["ke_per_grain"] == scene.settle.ke_per_grain


# --------------------------------------------------------------------------------------
# Output parsing, error location, restarts
# --------------------------------------------------------------------------------------


def test_parser_reads_banner_thermo_errors_and_marker() -> None:
    p = OutputParser({"fix g all gravity 9.81 vector 0 -1"})
    lines = [
        "LAMMPS (22 Jul 2025 - Update 4)",
        "   Step          Time       v_ke_per_grain    CPULeft",
        "         0   0              0              0",
        "       100   0.0002         1.5e-11        0.1",
        "Loop time of 0.25 on 2 procs for 100 steps with 200 atoms",
        "WARNING: Something odd (src/src/thing.cpp:12)",
        'print "DRUMGEN_RUN_COMPLETE"',
        "fix g all gravity 9.81 vector 0 -1",
        "ERROR: Illegal fix gravity command: missing argument(s) (src/src/fix_gravity.cpp:62)",
        "Last input line: fix g all gravity 9.81 vector 0 -1",
    ]
    steps = [p.feed(line) for line in lines]
    o = p.out
    assert steps[2:4] == [0, 100]
    assert o.version == "22 Jul 2025 - Update 4"
    assert o.loop_s == 0.25
    assert o.loop_steps == 100
    assert o.procs == 2
    assert o.atoms == 200
    assert o.warnings == ["WARNING: Something odd"]
    assert o.completed is False  # the echoed print command is not the marker
    p.feed("DRUMGEN_RUN_COMPLETE")
    assert o.completed is True
    assert o.errors == ["Illegal fix gravity command: missing argument(s)"]
    assert o.last_input == o.last_command == "fix g all gravity 9.81 vector 0 -1"


def test_deck_locates_a_command(tmp_path: Path) -> None:
    deck = _render(scene_of("small"), tmp_path)
    where = deck.locate("pair_style   granular")
    assert where == "contact.in:" + str(next(
        k for k, t in enumerate((deck.dir / "contact.in").read_text().splitlines(), 1)
        if t.startswith("pair_style")))
    assert deck.locate("no such command") is None


def test_paper_and_lammps_laws_give_the_same_commands(tmp_path: Path) -> None:
    """The paper's law is mapped onto LAMMPS's law with the same coefficients (only comments and
    verdicts differ), so tier 1 compares a paper scene's deck against the reference running
    LAMMPS's own law."""
    for extra in ({}, {"contact__radius_levels": 4, **ROUGH}):
        paper = _render(scene_of("small", **extra), tmp_path, f"paper{len(extra)}")
        own = _render(scene_of("small", contact__law="lammps", **extra), tmp_path,
                      f"own{len(extra)}")
        assert _commands(paper) == _commands(own)
