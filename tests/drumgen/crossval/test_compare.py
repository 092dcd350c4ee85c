"""``drumgen compare`` end to end on a tiny drum (40 grains, tiers 1 and 3, reference and
LAMMPS): exit 0 with every check passed and a well-formed comparison.json and report; exit 1
when the LAMMPS deck carries a deliberately wrong coefficient; a one-line error (exit 2), not a
traceback, for a missing engine binary and for bad arguments. The full comparison (all tiers,
all engines, the CI scene) is CI's job (.ci/run), not a unit test."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from drumgen.cli import main
from drumgen.crossval.checks import validate

TINY = """
name = "tiny"
seed = 4
gravity = 9.81

[drum]
radius = 0.0103
omega = -3.09
wall = "smooth"

[drum.wall_contact]
youngs = 316227.76601683796
gamma_n = 15000.0
gamma_s = 30000.0
mu = 0.5

[grains]
model = "spheres"
count = 40
radius_mean = 0.001
radius_sd = 0.0001
density = 2500.0

[contact]
law = "paper"
youngs = 316227.76601683796
gamma_n = 15000.0
gamma_s = 30000.0
mu = 0.5

[run]
dt = 2e-6
steps = 2000
integrator = "verlet"

[settle]
duration = 0.1
ke_per_grain = 1e-12
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("tiny")
    path = d / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
               ) -> None:
    """Settle into a cache of the test session, not the user's; leave the small accuracy study
    (30 s, tested with drumgen.bench) out of these runs."""
    import drumgen.crossval.harness

    monkeypatch.setenv("DRUMGEN_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))

    def no_study(res):  # type: ignore[no-untyped-def]
        res.accuracy_note = "left out in this test"

    monkeypatch.setattr(drumgen.crossval.harness, "run_accuracy_study", no_study)


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(args)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.mark.lammps
def test_compare_passes_and_writes_the_report(tiny: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    rc, stdout, _ = _run(["compare", str(tiny), "--engines", "reference,lammps", "--out",
                          str(out), "--tiers", "1,3"], capsys)
    doc = json.loads((out / "comparison.json").read_text())
    assert validate(doc) == []
    assert rc == 0, stdout
    tiers = {c["tier"] for c in doc["checks"]}
    assert tiers == {1, 3}
    assert all(c["passed"] and c["status"] == "passed" for c in doc["checks"])
    assert {tuple(c["engines"]) for c in doc["checks"]} == {("reference", "lammps")}
    md = (out / "report.md").read_text()
    assert md.splitlines()[0] == "# drumgen compare: tiny"
    assert "## Summary" in md
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html
    # self-contained: no external images, scripts or style sheets
    assert not re.search(r'(src|href)="(?!data:)', html)
    assert (out / "force_differences.png").stat().st_size > 0
    assert (out / "divergence.png").stat().st_size > 0


def _perturb_k(deck_dir: Path, factor: float) -> None:
    """Multiply the Hertz K of every pair_coeff line of a LAMMPS deck's contact.in."""
    path = deck_dir / "contact.in"
    lines = []
    for line in path.read_text().splitlines():
        toks = line.split()
        if toks and toks[0] == "pair_coeff" and "hertz" in toks:
            k = toks.index("hertz") + 1
            toks[k] = repr(float(toks[k]) * factor)
            line = " ".join(toks)
        lines.append(line)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.lammps
def test_a_wrong_coefficient_in_the_deck_fails_with_exit_1(
        tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every LAMMPS deck rendered in this test has K (1 + 1e-6): the real LAMMPS runs it, the
    reference keeps the right K; tier 1 (forces 1e-6 relative, ~1e9 eps) and tier 3 (grains
    displaced by ~1e-6 of their overlaps, far above 1e-12 R) fail, and the CLI exits 1
    printing them."""
    from drumgen.crossval import forces
    from drumgen.engines import lammps
    from drumgen.engines.lammps import deck as lammps_deck

    original = lammps_deck.render_deck

    def wrong(*args, **kwargs):  # type: ignore[no-untyped-def]
        deck = original(*args, **kwargs)
        _perturb_k(deck.dir, 1.0 + 1e-6)
        return deck

    monkeypatch.setattr(lammps_deck, "render_deck", wrong)
    monkeypatch.setattr(lammps, "render_deck", wrong)
    monkeypatch.setattr(forces, "render_deck", wrong)  # tier 1's forces deck
    out = tmp_path / "cmp"
    rc, stdout, _ = _run(["compare", str(tiny), "--engines", "reference,lammps", "--out",
                          str(out), "--tiers", "1,3"], capsys)
    assert rc == 1
    doc = json.loads((out / "comparison.json").read_text())
    failed = {(c["tier"], c["name"]) for c in doc["checks"] if c["status"] == "failed"}
    assert (1, "forces, random state") in failed
    assert (1, "forces, hand-made contacts") in failed
    assert (3, "trajectory") in failed
    assert "failed       tier 1 forces, random state [reference, lammps]" in stdout


def test_missing_liggghts_binary_is_a_one_line_error(
        tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    from drumgen.engines import liggghts

    monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    liggghts.version.cache_clear()
    out = tmp_path / "cmp"
    rc, _, err = _run(["compare", str(tiny), "--engines", "reference,liggghts", "--out",
                       str(out)], capsys)
    liggghts.version.cache_clear()
    assert rc == 2
    assert err.count("\n") == 1
    assert err.startswith("error: liggghts: not found on PATH")
    assert "Traceback" not in err
    assert not out.exists()  # checked before any work


def test_missing_lammps_binary_is_a_one_line_error(
        tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    from drumgen.engines import lammps

    monkeypatch.setattr(lammps, "lmp_path", lambda: tmp_path / "nowhere" / "lmp")
    lammps.version.cache_clear()
    rc, _, err = _run(["compare", str(tiny), "--engines", "lammps", "--out",
                       str(tmp_path / "cmp")], capsys)
    lammps.version.cache_clear()
    assert rc == 2
    assert err.count("\n") == 1
    assert err.startswith("error: LAMMPS:")
    assert "not found" in err


@pytest.mark.parametrize(("extra", "message"), [
    (["--engines", "reference,gromacs"], "--engines: 'gromacs' unknown"),
    (["--engines", "lammps,lammps"], "names an engine twice"),
    (["--tiers", "1,5"], "--tiers: '1,5'"),
    (["--engines", "reference", "--tiers", "1,3,4"], "no check to run"),
])
def test_bad_arguments_exit_2(extra: list[str], message: str, tiny: Path, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    args = ["compare", str(tiny), "--out", str(tmp_path / "cmp"), *extra]
    rc, _, err = _run(args, capsys)
    assert rc == 2
    assert message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "cmp").exists()


def test_an_unrelated_output_folder_is_not_overwritten(tiny: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("x")
    rc, _, err = _run(["compare", str(tiny), "--engines", "reference", "--out", str(out),
                       "--tiers", "2"], capsys)
    assert rc == 2
    assert "is not a drumgen compare folder" in err
    assert (out / "thesis.tex").read_text() == "x"
