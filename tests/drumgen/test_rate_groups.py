"""The rate groups Fr, Pi_N, Pi_S, the Coulomb crossover speed and the smooth wall's grip
bound (drumgen.model.rate_groups), and `scene explain`'s block of them."""

from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest

from drumgen.cli import main
from drumgen.model.packing import Packing
from drumgen.model.rate_groups import (
    crossover_on_packing,
    grip_on_packing,
    pi_group,
    rate_groups,
    segment_centroid_distance,
)
from drumgen.scene import derived, scene_from_dict
from drumgen.scene.presets import NAMES as PRESETS
from drumgen.scene.presets import preset_text

#: float64 round-off of a few products and quotients (a handful of ulps, with margin)
ROUND_OFF = 1e-14


def _scene(preset: str, omega: float | None = None):  # type: ignore[no-untyped-def]
    data = tomllib.loads(preset_text(preset))
    if omega is not None:
        data["drum"]["omega"] = omega
    return scene_from_dict(data)


def test_pi_groups_of_the_paper_omega_on_the_full_spheres() -> None:
    # The paper's lowest Omega read as rad/s on the full spheres' preset (R 0.08 m,
    # gamma_S 3e4, gamma_N 1.5e4 1/s): Pi_S = 3e4 * 0.002 * 0.08 / 9.81, by hand 0.489297.
    rg = rate_groups(_scene("poeschel1995-spheres", omega=-0.002))
    assert rg.pi_s == pytest.approx(3e4 * 0.002 * 0.08 / 9.81, rel=ROUND_OFF)
    assert rg.pi_n == pytest.approx(1.5e4 * 0.002 * 0.08 / 9.81, rel=ROUND_OFF)
    assert rg.pi_s == pytest.approx(0.489297, abs=5e-7)  # six printed digits
    assert rg.froude == pytest.approx(0.002**2 * 0.08 / 9.81, rel=ROUND_OFF)
    assert rg.pi_spring is None


def test_pi_group_uses_the_speed_not_the_sense() -> None:
    assert pi_group(10.0, -2.0, 0.5, 9.81) == pi_group(10.0, 2.0, 0.5, 9.81)
    assert pi_group(10.0, 2.0, 0.5, 0.0) == math.inf


def test_the_linear_law_has_no_pi_s_but_the_springs_group() -> None:
    scene = _scene("poeschel1995-clumps")
    rg = rate_groups(scene)
    assert rg.pi_s is None
    assert rg.crossover is None
    assert rg.grip is None
    assert scene.bonds is not None
    assert rg.pi_spring == pytest.approx(
        scene.bonds.gamma_sp * abs(scene.drum.omega) * scene.drum.radius / scene.gravity,
        rel=ROUND_OFF)


def test_mu_zero_has_no_shear_group(small_dict) -> None:  # type: ignore[no-untyped-def]
    small_dict["contact"]["mu"] = 0.0
    rg = rate_groups(scene_from_dict(small_dict))
    assert rg.pi_s is None
    assert rg.crossover is None


def _two_grains(scene, overlap: float) -> Packing:  # type: ignore[no-untyped-def]
    """Two equal grains of the mean radius, one above the other, overlapping by ``overlap``."""
    r = scene.grains.mean_radius()
    m = derived.mass(scene, r)
    y = np.array([-scene.drum.radius / 2, -scene.drum.radius / 2 + 2 * r - overlap])
    k = 2
    zero = np.zeros(k)
    return Packing(id=np.arange(1, k + 1), type=np.ones(k, np.int64), mol=np.zeros(k, np.int64),
                   radius=np.full(k, r), mass=np.full(k, m), x=zero.copy(), y=y, vx=zero,
                   vy=zero, omegaz=zero, fixed=np.zeros(k, bool), wall_types=[],
                   box=np.zeros((3, 2)))


def test_crossover_on_a_packing_is_mu_f_over_gamma_meff(small_dict) -> None:  # type: ignore[no-untyped-def]
    scene = scene_from_dict(small_dict)
    xi = 1e-6
    v = crossover_on_packing(scene, _two_grains(scene, xi))
    c = scene.contact
    m = derived.mass(scene, scene.grains.mean_radius())
    expected = c.mu * c.youngs * xi**1.5 / (c.gamma_s * m / 2)
    # the overlap is recomputed from positions: 2r - |dy| loses digits of 2r/xi ~ 2e3 ulps
    assert v.bed_m_per_s == pytest.approx(expected, rel=1e-9)
    assert v.surface_m_per_s == pytest.approx(expected, rel=1e-9)


def test_model_bed_crossover_matches_the_column_formula(small_dict) -> None:  # type: ignore[no-untyped-def]
    scene = scene_from_dict(small_dict)
    v = rate_groups(scene).crossover
    assert v is not None
    c = scene.contact
    # the middle of the top three rows (row 1) carries 2 m g over two contacts at 30 degrees
    assert v.surface_m_per_s == pytest.approx(
        c.mu * (2 * 9.81 / math.sqrt(3)) / (c.gamma_s / 2), rel=ROUND_OFF)
    assert v.bed_m_per_s > v.surface_m_per_s


def test_segment_centroid_of_a_half_disc() -> None:
    # a half disc's centroid lies 4R/(3 pi) from the centre
    assert segment_centroid_distance(2.0, math.pi / 2) == pytest.approx(8 / (3 * math.pi),
                                                                         rel=ROUND_OFF)


def test_grip_bound_is_the_torque_balance_on_a_packing(small_dict) -> None:  # type: ignore[no-untyped-def]
    scene = scene_from_dict(small_dict)
    big_r = scene.drum.radius
    r = scene.grains.mean_radius()
    pk = _two_grains(scene, 0.0)
    # grain 0 on the wall's bottom, grain 1 well inside
    pk.y[0] = -(big_r - r)
    pk.y[1] = -(big_r - r) + 4 * r
    g = grip_on_packing(scene, pk)
    assert g.wall_grains == 1
    m = pk.mass[0]
    r_cm = abs(pk.y.mean())
    assert g.r_cm_m == pytest.approx(r_cm, rel=ROUND_OFF)
    wc = scene.drum.wall_contact
    assert wc is not None
    torque_wall = wc.gamma_s * m * abs(scene.drum.omega) * big_r * big_r
    assert g.sin_theta == pytest.approx(torque_wall / (2 * m * scene.gravity * r_cm),
                                        rel=ROUND_OFF)


def test_grip_bound_at_the_paper_lowest_omega_is_a_few_degrees() -> None:
    # the full spheres' smooth wall at 0.002 rad/s cannot hold the paper's 8 degrees
    g = rate_groups(_scene("poeschel1995-spheres", omega=-0.002)).grip
    assert g is not None
    assert g.theta_deg < 8.0
    # and the bound scales with |Omega|: sin Theta <= ... |Omega|
    g10 = rate_groups(_scene("poeschel1995-spheres", omega=-0.02)).grip
    assert g10 is not None
    assert g10.sin_theta == pytest.approx(10 * g.sin_theta, rel=ROUND_OFF)


def test_rough_wall_has_no_viscous_grip_bound(small_dict) -> None:  # type: ignore[no-untyped-def]
    d = copy.deepcopy(small_dict)
    d["drum"].update(wall="rough", wall_sphere_radius=d["grains"]["radius_mean"])
    rg = rate_groups(scene_from_dict(d))
    assert rg.grip is None
    assert rg.crossover is not None


@pytest.mark.parametrize("preset", PRESETS)
def test_explain_prints_the_groups_of_every_preset(preset, tmp_path, capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("DRUMGEN_CACHE", str(tmp_path / "cache"))  # the model bed, not a cache
    path = tmp_path / "s.toml"
    assert main(["scene", "new", "--preset", preset, "--out", str(path)]) == 0
    capsys.readouterr()
    assert main(["scene", "explain", str(path)]) == 0
    out = capsys.readouterr().out
    scene = _scene(preset)
    rg = rate_groups(scene)
    assert f"Pi_N = gamma_N |Omega| R/g             {rg.pi_n:.4g}" in out
    if rg.pi_s is None:
        assert "Pi_S                                   does not apply" in out
        assert f"Pi_Sp = gamma_Sp |Omega| R/g           {rg.pi_spring:.4g}" in out
    else:
        assert f"Pi_S = gamma_S |Omega| R/g             {rg.pi_s:.4g}" in out
        assert "Coulomb crossover v*" in out
        assert "grip bound" in out
