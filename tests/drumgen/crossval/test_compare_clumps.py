"""``drumgen compare`` on clump scenes (:mod:`drumgen.crossval.compare_clumps`), end to end with
the real
engines: a tiny drum of 30 five-sphere grains (the ``poeschel1995-clumps`` preset's grains and
laws, settled for 0.2 s in LAMMPS) runs the tiers that apply (1 and 3), lists the others with
their reasons in comparison.json and the report, and exits 0; the paper's deformable grains and
the rigid variant both; a deliberately wrong contact stiffness in the LAMMPS deck fails tiers 1
and 3 with exit 1; a selection of tiers none of which applies is a one-line error (exit 2)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from drumgen.cli import main
from drumgen.crossval.checks import validate

#: The clumps preset shrunk to 30 grains in a drum of the preset's filling (radius 0.129 m x
#: 1.4 sqrt(30/1000): the generated lattice is looser), the drum turning at the preset's rate.
TINY_CLUMPS = """
name = "tiny-clumps"
seed = 12
gravity = 9.81

[drum]
radius = 0.031283
omega = -0.27576
wall = "rough"
wall_sphere_radius = 0.00075
wall_sphere_spacing = 0.00075

[drum.wall_contact]
youngs = 10000.0
gamma_n = 15000.0

[grains]
model = "clumps"
count = 30
side_mean = 0.003
side_sd = 0.0003
side_truncate_sd = 2.0
side_to_radius = 4.0
spoke_damping_mass = "corner"
clump_body = "BODY"
density = 2500.0
shape_2d = "sphere"

[contact]
law = "linear"
youngs = 10000.0
gamma_n = 15000.0
normal_force_floor = "none"

[bonds]
alpha = 10000.0
gamma_sp = 30000.0

[run]
dt = 2e-6
steps = 1000
integrator = "verlet"

[settle]
# 0.4 s: after 0.2 s such a bed still crashes (tests/helpers/clumps.FALL_STEPS)
duration = 0.4
ke_per_grain = 1e-12
"""


def _scene_file(tmp_path_factory: pytest.TempPathFactory, body: str) -> Path:
    path = tmp_path_factory.mktemp(f"clumps-{body}") / f"{body}.toml"
    path.write_text(TINY_CLUMPS.replace("BODY", body))
    return path


@pytest.fixture(scope="module")
def springs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _scene_file(tmp_path_factory, "springs")


@pytest.fixture(scope="module")
def rigid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _scene_file(tmp_path_factory, "rigid")


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
               ) -> None:
    """Settle into a cache of the test session; leave the small accuracy study (a sphere study,
    tested with drumgen.bench) out of these runs."""
    import drumgen.crossval.harness

    monkeypatch.setenv("DRUMGEN_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))

    def no_study(res):  # type: ignore[no-untyped-def]
        res.accuracy_note = "left out in this test"

    monkeypatch.setattr(drumgen.crossval.harness, "run_accuracy_study", no_study)


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(args)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _applies(doc: dict) -> dict[tuple[int, str], tuple[bool, str]]:  # type: ignore[type-arg]
    return {(r["tier"], r["engine"]): (r["applies"], r["why"]) for r in doc["applicability"]}


@pytest.mark.lammps
@pytest.mark.liggghts
def test_compare_runs_the_tiers_that_apply_and_lists_the_others(
        springs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    rc, stdout, err = _run(["compare", str(springs), "--engines", "reference,lammps,liggghts",
                            "--out", str(out)], capsys)
    doc = json.loads((out / "comparison.json").read_text())
    assert validate(doc) == []
    assert rc == 0, stdout
    got = {(c["tier"], c["name"], tuple(c["engines"])): c for c in doc["checks"]}
    assert set(got) == {(1, "clump forces (springs)", ("reference", "lammps")),
                        (1, "clump forces (bonds)", ("reference", "liggghts")),
                        (3, "clump trajectory (springs)", ("reference", "lammps")),
                        (3, "clump trajectory (bonds)", ("reference", "liggghts"))}
    assert all(c["status"] == "passed" and c["passed"] for c in doc["checks"])
    for e in ("lammps", "liggghts"):
        t1 = got[(1, f"clump forces ({'springs' if e == 'lammps' else 'bonds'})",
                  ("reference", e))]["details"]
        print(e, "tier 1:", t1["worst_force"], "eps;", t1["contacts"], "contacts,",
              t1["wall_contacts"], "wall contacts,", t1["bonds"], "bonds")
        # the settled bed: 8 bonds per grain, grains on each other and on the ring
        assert t1["bonds"] == 240
        assert t1["contacts"] > 100
        assert t1["wall_contacts"] > 5
    for e, variant in (("lammps", "springs"), ("liggghts", "bonds")):
        t3 = got[(3, f"clump trajectory ({variant})", ("reference", e))]
        assert t3["details"]["steps"] == 1000
        assert t3["tolerance"] == 1e-12
        print(e, "tier 3:", t3["value"], "R")
    # every (tier, engine) is listed with whether it ran and why
    applies = _applies(doc)
    assert set(applies) == {(t, e) for t in (1, 2, 3, 4) for e in ("lammps", "liggghts")}
    ran = {k for k, (yes, _) in applies.items() if yes}
    assert ran == {(1, "lammps"), (3, "lammps"), (1, "liggghts"), (3, "liggghts")}
    assert all(why for _, why in applies.values())
    assert "sphere pairs" in applies[(2, "lammps")][1]
    assert "not expressible" in applies[(3, "liggghts")][1]  # what the tier does not measure
    assert all("mu halved" in applies[(4, e)][1] for e in ("lammps", "liggghts"))
    assert "tier 4 (lammps): does not apply" in err
    md = (out / "report.md").read_text()
    assert md.splitlines()[0] == "# drumgen compare: tiny-clumps"
    assert "### Tiers that apply" in md
    assert "| tier | engine | applies | why |" in md
    assert md.count("| no | ") == 4  # tiers 2 and 4 of both engines
    html = (out / "report.html").read_text()
    assert "<th>applies</th>" in html
    assert not re.search(r'(src|href)="(?!data:)', html)  # self-contained
    assert (out / "force_differences.png").stat().st_size > 0
    assert (out / "divergence.png").stat().st_size > 0
    assert "4 of 4 checks passed" in stdout


@pytest.mark.lammps
@pytest.mark.liggghts
def test_compare_rigid_clumps(rigid: Path, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    """Rigid grains: fix rigid/small (LAMMPS) and fix rigid molecule (LIGGGHTS) against the
    reference's rigid bodies, forces (tier 1) and step by step (tier 3, 1e-11 R)."""
    out = tmp_path / "cmp"
    rc, stdout, _ = _run(["compare", str(rigid), "--engines", "lammps,liggghts", "--out",
                          str(out), "--tiers", "1,3"], capsys)
    doc = json.loads((out / "comparison.json").read_text())
    assert rc == 0, stdout
    got = {(c["tier"], c["engines"][-1]): c for c in doc["checks"]}
    assert set(got) == {(1, "lammps"), (1, "liggghts"), (3, "lammps"), (3, "liggghts")}
    assert all(c["status"] == "passed" for c in doc["checks"])
    assert all(c["name"].endswith("(rigid)") for c in doc["checks"])
    for e in ("lammps", "liggghts"):
        d = got[(1, e)]["details"]
        print(e, "tier 1:", d["worst_force"], "eps;", d["contacts"], "contacts,",
              d["wall_contacts"], "wall contacts")
        assert d["contacts"] > 10
        assert d["wall_contacts"] > 0
        assert d["bonds"] == 0
    for e in ("lammps", "liggghts"):
        assert got[(3, e)]["tolerance"] == 1e-11
        assert got[(3, e)]["details"]["steps"] == 1000
        print(e, "tier 3:", got[(3, e)]["value"], "R")
    assert "4 of 4 checks passed" in stdout


def _perturb_youngs(deck_dir: Path, factor: float) -> None:
    """Multiply the stiffness Y of every ``hooke`` pair_coeff line of a LAMMPS deck's
    contact.in (``pair_coeff i j hooke Y eta ...``)."""
    path = deck_dir / "contact.in"
    lines = []
    for line in path.read_text().splitlines():
        toks = line.split()
        if toks and toks[0] == "pair_coeff" and "hooke" in toks:
            k = toks.index("hooke") + 1
            toks[k] = repr(float(toks[k]) * factor)
            line = " ".join(toks)
        lines.append(line)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.lammps
def test_a_wrong_coefficient_in_the_clump_deck_fails_with_exit_1(
        springs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every LAMMPS deck rendered in this test has Y (1 + 1e-6): the real LAMMPS runs it, the
    reference keeps the right Y; tier 1 (contact forces 1e-6 relative, ~1e9 eps of their size)
    and tier 3 (1000 steps with spheres displaced by ~1e-6 of their overlaps, decades above
    1e-12 R) fail, and the CLI exits 1 printing them. (The settled start state comes from the
    cache of the passing test, or is settled with the same wrong deck: it is only the start.)"""
    from drumgen.crossval import forces
    from drumgen.engines import lammps
    from drumgen.engines.lammps import deck as lammps_deck

    original = lammps_deck.render_deck

    def wrong(*args, **kwargs):  # type: ignore[no-untyped-def]
        deck = original(*args, **kwargs)
        if (deck.dir / "contact.in").exists():
            _perturb_youngs(deck.dir, 1.0 + 1e-6)
        return deck

    monkeypatch.setattr(lammps_deck, "render_deck", wrong)
    monkeypatch.setattr(lammps, "render_deck", wrong)
    monkeypatch.setattr(forces, "render_deck", wrong)  # tier 1's forces deck
    out = tmp_path / "cmp"
    rc, stdout, _ = _run(["compare", str(springs), "--engines", "reference,lammps", "--out",
                          str(out), "--tiers", "1,3"], capsys)
    assert rc == 1
    doc = json.loads((out / "comparison.json").read_text())
    status = {(c["tier"], c["name"]): c for c in doc["checks"]}
    assert status[(1, "clump forces (springs)")]["status"] == "failed"
    assert status[(3, "clump trajectory (springs)")]["status"] == "failed"
    print("wrong Y: tier 1", status[(1, "clump forces (springs)")]["value"], "eps; tier 3",
          status[(3, "clump trajectory (springs)")]["value"], "R")
    assert status[(1, "clump forces (springs)")]["value"] > 1e6  # ~1e-6 / eps
    assert "failed       tier 1 clump forces (springs) [reference, lammps]" in stdout
    assert "failed       tier 3 clump trajectory (springs) [reference, lammps]" in stdout


@pytest.mark.parametrize(("extra", "message"), [
    (["--engines", "reference,lammps", "--tiers", "2"], "no check applies to a clump scene"),
    (["--engines", "reference", "--tiers", "2"], "no check applies to a clump scene"),
    (["--engines", "liggghts", "--tiers", "2,4"], "no check applies to a clump scene"),
])
def test_only_inapplicable_tiers_exit_2(extra: list[str], message: str, springs: Path,
                                        tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    rc, _, err = _run(["compare", str(springs), "--out", str(tmp_path / "cmp"), *extra], capsys)
    assert rc == 2
    assert message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "cmp").exists()  # checked before any work


def test_applicability_rows() -> None:
    """Tier 4 is listed as not run for every deck engine (with what crossval.clumps says of it
    in principle); the reference has no rows (it is the baseline)."""

    from helpers import clumps as cs

    from drumgen.crossval.compare_clumps import TIER4_NOT_RUN, applicability

    rows = applicability(cs.small_drum(30), ["reference", "lammps", "liggghts"], [1, 2, 3, 4])
    assert [(r.tier, r.engine, r.applies) for r in rows] == [
        (1, "lammps", True), (2, "lammps", False), (3, "lammps", True), (4, "lammps", False),
        (1, "liggghts", True), (2, "liggghts", False), (3, "liggghts", True),
        (4, "liggghts", False)]
    assert all(r.why.startswith(TIER4_NOT_RUN) for r in rows if r.tier == 4)
    # why tier 4 is not run: its power run (mu halved) is the very same scene for clumps
    from drumgen.crossval.tier4 import ensemble_scene, mu_halved

    ens = ensemble_scene(cs.small_drum(30))
    assert mu_halved(ens).sha256() == ens.sha256()
