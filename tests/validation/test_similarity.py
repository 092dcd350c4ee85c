"""The similarity study (validation/paper/similarity.py, similarity/study.toml): its labelled
runs hold the rate groups they claim to hold, and its committed table regenerates."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drumgen.model.rate_groups import pi_group
from drumgen.scene import load_scene
from drumgen.sweep.spec import parse_vary, point_data, points

PAPER = Path(__file__).resolve().parents[2] / "validation" / "paper"
#: runs.csv holds 10 significant digits (%.10g)
RTOL = 1e-9
#: float64 round-off of sqrt, a product and the Pi's quotient (a few ulps, with margin)
ROUND_OFF = 1e-14


def _load():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("similarity", PAPER / "similarity.py")
    assert spec is not None
    assert spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["similarity"] = mod  # dataclasses look their module up while it loads
    spec.loader.exec_module(mod)
    return mod


SIM = _load()
REF_FROUDE, RUNS = SIM.load_study()


def _scene_of(run):  # type: ignore[no-untyped-def]
    """The scene the run's one sweep point simulates (the --vary the driver passes)."""
    import tomllib

    base = tomllib.loads((SIM.SCENES / f"{run.scene}.toml").read_text())
    (point,) = points(parse_vary([SIM.vary_spec(run, REF_FROUDE)]))
    from drumgen.scene import scene_from_dict

    return scene_from_dict(point_data(base, point.values))


def _reference_scene(run):  # type: ignore[no-untyped-def]
    """The scene of the Froude number whose groups the run keeps, with the scene's gammas."""
    import tomllib

    base = tomllib.loads((SIM.SCENES / f"{run.scene}.toml").read_text())
    (point,) = points(parse_vary([f"froude={SIM.reference_froude(run, REF_FROUDE)!r}"]))
    from drumgen.scene import scene_from_dict

    return scene_from_dict(point_data(base, point.values))


def test_the_study_has_e1_and_e2() -> None:
    experiments = {r.experiment for r in RUNS}
    assert {"E1", "E2"} <= experiments
    assert len(RUNS) >= 10


@pytest.mark.parametrize("run", RUNS, ids=lambda r: r.name)
def test_each_run_holds_the_groups_it_claims(run) -> None:  # type: ignore[no-untyped-def]
    scene, ref = _scene_of(run), _reference_scene(run)
    assert scene.drum.omega == pytest.approx(
        math.copysign(math.sqrt(run.froude * scene.gravity / scene.drum.radius),
                      scene.drum.omega), rel=ROUND_OFF)
    assert scene.drum.omega < 0  # the paper's clockwise sense is kept
    for grains, wall in ((scene.contact, scene.drum.wall_contact),
                         (ref.contact, ref.drum.wall_contact)):
        assert wall is not None
        assert grains.gamma_s == wall.gamma_s  # grains and wall scaled alike
        assert grains.gamma_n == wall.gamma_n

    def pis(s):  # type: ignore[no-untyped-def]
        return (pi_group(s.contact.gamma_s, s.drum.omega, s.drum.radius, s.gravity),
                pi_group(s.contact.gamma_n, s.drum.omega, s.drum.radius, s.gravity))

    (ps, pn), (ps_ref, pn_ref) = pis(scene), pis(ref)
    ratio = math.sqrt(run.froude / SIM.reference_froude(run, REF_FROUDE))
    if run.scale == "all":
        assert ps == pytest.approx(ps_ref, rel=ROUND_OFF)
        assert pn == pytest.approx(pn_ref, rel=ROUND_OFF)
    elif run.scale == "shear":
        assert ps == pytest.approx(ps_ref, rel=ROUND_OFF)
        assert pn == pytest.approx(pn_ref * ratio, rel=ROUND_OFF)
    else:
        assert ps == pytest.approx(ps_ref * ratio, rel=ROUND_OFF)
        assert pn == pytest.approx(pn_ref * ratio, rel=ROUND_OFF)
    for key, value in run.set.items():
        section, name = key.split(".")
        assert getattr(getattr(scene, section), name) == value


def test_the_scenes_differ_from_the_pilot_only_where_they_say() -> None:
    import tomllib

    make = importlib.util.spec_from_file_location("make_scenes", PAPER / "make_scenes.py")
    assert make is not None
    assert make.loader is not None
    mod = importlib.util.module_from_spec(make)
    make.loader.exec_module(mod)
    dicts = mod.scene_dicts()
    for path in sorted(SIM.SCENES.glob("*.toml")):
        data = tomllib.loads(path.read_text())
        base = dicts["spheres" if path.stem.startswith("spheres-full") else "spheres-pilot"]
        assert data["outputs"]["observables"] == [*base["outputs"]["observables"],
                                                  "sliding_fraction"]
        for section in ("grains", "run", "settle"):
            assert data[section] == base[section], (path.name, section)
        assert data["drum"]["radius"] == base["drum"]["radius"]
        assert load_scene(path).grains.n_grains() == base["grains"]["count"]


@pytest.mark.skipif(not SIM.TABLE.is_file(), reason="no committed similarity table yet")
def test_committed_table_regenerates(tmp_path: Path) -> None:
    out = tmp_path / "runs.csv"
    SIM.write_table(RUNS, out)
    got, ref = pd.read_csv(out), pd.read_csv(SIM.TABLE)
    assert list(got.columns) == list(ref.columns) == list(SIM.TABLE_COLUMNS)
    assert got["name"].tolist() == ref["name"].tolist()
    for c in ref.columns:
        if pd.api.types.is_numeric_dtype(ref[c]) and not pd.api.types.is_bool_dtype(ref[c]):
            np.testing.assert_allclose(got[c].to_numpy(float), ref[c].to_numpy(float),
                                       rtol=RTOL, atol=0, equal_nan=True, err_msg=c)
        else:
            assert got[c].tolist() == ref[c].tolist(), c


@pytest.mark.parametrize(("reading", "omega"), [("ref_omega", 0.002),
                                                ("ref_rev_per_s", 2.0 * math.pi * 0.002)])
def test_e3_keeps_the_paper_omegas_groups(reading: str, omega: float) -> None:
    """E3's scaled runs hold the Pi_S of the paper's 0.002 s^-1 in its reading, on the full
    drum: Pi_S = gamma_S |Omega| R / g with the scene's gamma_S and that Omega."""
    e3 = [r for r in RUNS if r.experiment == "E3" and getattr(r, reading) is not None]
    assert e3
    for run in e3:
        scene = _scene_of(run)
        import tomllib

        base = tomllib.loads((SIM.SCENES / f"{run.scene}.toml").read_text())
        want = pi_group(base["contact"]["gamma_s"], omega, scene.drum.radius, scene.gravity)
        got = pi_group(scene.contact.gamma_s, scene.drum.omega, scene.drum.radius,
                       scene.gravity)
        assert got == pytest.approx(want, rel=ROUND_OFF)
        assert scene.grains.n_grains() == 2400
