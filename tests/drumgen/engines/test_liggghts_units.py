"""The LIGGGHTS engine's parts on their own: mesh geometry, data-file masses, the output
parser and the contact catalogue's coefficients and fidelity (no binary needed)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from drumgen.engines.liggghts import contact as cat
from drumgen.engines.liggghts import data as liggghts_data
from drumgen.engines.liggghts import mesh as liggghts_mesh
from drumgen.engines.liggghts.log import parse_text, parse_version
from drumgen.model.packing import radius_levels

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_liggghts_support import (
    compressed_packing,
    packing_of,
    scene_of,
    small_clumps,
    with_clump_model,
)

EPS = np.finfo(float).eps


# --------------------------------------------------------------------------- mesh


@pytest.mark.parametrize(("radius", "sag"), [(0.08, 2.5e-7), (0.0231, 1e-7), (0.01, 1e-4)])
def test_segment_count_is_the_smallest_with_the_sag(radius: float, sag: float) -> None:
    n = liggghts_mesh.segment_count(radius, sag)
    assert liggghts_mesh.chord_sag(radius, n) <= sag
    if n > liggghts_mesh.MIN_SEGMENTS:
        assert liggghts_mesh.chord_sag(radius, n - 1) > sag
    # the small-angle estimate pi sqrt(R/(2 s)) is within one segment (sag ~ R pi^2/(2 n^2))
    estimate = math.ceil(math.pi * math.sqrt(radius / (2 * sag)))
    assert n <= max(liggghts_mesh.MIN_SEGMENTS, estimate + 1)


def test_paper_drum_needs_1300_to_2000_segments() -> None:
    """The paper's drum: median overlap 2.5e-5 m (settled bed, docs/engines.md), sag 1 % of it."""
    n = liggghts_mesh.segment_count(0.08, liggghts_mesh.SAG_FRACTION * 2.5e-5)
    assert 1200 <= n <= 2000


def test_polygon_straddles_the_circle() -> None:
    for n in (360, 1257, 2001):
        rv = liggghts_mesh.vertex_radius(0.08, n)
        chord = rv * math.cos(math.pi / n)
        # mean of vertex and chord-midpoint distance is R, to a few ulp of R
        assert 0.5 * (rv + chord) == pytest.approx(0.08, rel=4 * EPS)


def test_stl_geometry(tmp_path: Path) -> None:
    scene = scene_of("small", engines__liggghts__wall_style="mesh")
    packing = packing_of(scene)
    spec = liggghts_mesh.mesh_spec(scene, 1e-5, packing)
    path = liggghts_mesh.write_stl(tmp_path / "drum.stl", spec)
    lines = path.read_text().splitlines()
    assert lines[0] == "solid drum"
    assert lines[-1] == "endsolid drum"
    verts = np.array([[float(v) for v in ln.split()[1:]] for ln in lines
                      if ln.strip().startswith("vertex")]).reshape(-1, 3, 3)
    assert verts.shape[0] == spec.triangles
    radial = np.hypot(verts[..., 0], verts[..., 1])
    assert np.allclose(radial, spec.vertex_radius, rtol=4 * EPS, atol=0)
    zs = np.unique(verts[..., 2])
    assert zs.size == spec.rows + 1
    assert spec.rows % 2 == 1
    assert not np.any(zs == 0.0)  # no triangle edge in the grains' plane
    # every triangle angle above MIN_ANGLE_DEG (LIGGGHTS warns below 0.5 deg) and above the
    # curvature setting (LIGGGHTS refuses curvature > an element angle)
    a, b, c = verts[:, 0], verts[:, 1], verts[:, 2]

    def angle(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        u, w = q - p, r - p
        cos = np.sum(u * w, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        return np.degrees(np.arccos(np.clip(cos, -1, 1)))

    smallest = np.minimum(np.minimum(angle(a, b, c), angle(b, c, a)), angle(c, a, b)).min()
    assert smallest >= liggghts_mesh.MIN_ANGLE_DEG - 1e-9
    assert smallest >= liggghts_mesh.ANGLE_OVER_CURVATURE * spec.curvature_deg - 1e-9
    assert spec.curvature_deg > 360.0 / spec.segments


# --------------------------------------------------------------------------- data file


@pytest.mark.parametrize(("dimension", "style"),
                         [(2, "granular"), (3, "granular"), (2, "hybrid granular molecular"),
                          (3, "hybrid granular molecular")])
def test_density_column_gives_the_scene_masses(dimension: int, style: str) -> None:
    scene = scene_of("small")
    packing = packing_of(scene)
    layout = liggghts_data.DataLayout(dimension=dimension, atom_style=style, n_types=2,
                                      box=packing.box)
    masses = liggghts_data.engine_masses(packing, layout)
    # LIGGGHTS multiplies its volume by the density: m/V*V is m to 2 ulp
    np.testing.assert_allclose(masses, packing.mass, rtol=2 * EPS, atol=0)


def test_volume_rules_match_liggghts_measurements() -> None:
    r = np.array([1e-3])
    # measured in LIGGGHTS 3.8.0 (docs/engines.md): granular 2D rho pi r^2, otherwise 4/3 pi r^3
    assert liggghts_data.liggghts_volume(r, 2, "granular")[0] == pytest.approx(math.pi * 1e-6,
                                                                               rel=EPS)
    for dim, style in ((3, "granular"), (2, "hybrid granular molecular")):
        assert liggghts_data.liggghts_volume(r, dim, style)[0] == pytest.approx(
            4.0 / 3.0 * math.pi * 1e-9, rel=2 * EPS)


def test_wall_spheres_are_heavy(tmp_path: Path) -> None:
    scene = scene_of("small", drum__wall="rough", drum__wall_sphere_radius=0.0005)
    packing = packing_of(scene)
    layout = liggghts_data.DataLayout(dimension=3, atom_style="granular", n_types=2,
                                      box=packing.box)
    m = liggghts_data.engine_masses(packing, layout)
    wall = ~packing.grain_mask
    m_i = packing.mass[packing.grain_mask].max()
    m_w = m[wall].min()
    # m_eff = m_i m_w/(m_i + m_w) is m_i to round-off
    assert m_i * m_w / (m_i + m_w) == pytest.approx(m_i, rel=EPS)
    path = liggghts_data.write_data(tmp_path / "p.data", packing, layout)
    text = path.read_text()
    assert f"{packing.n} atoms" in text
    assert "Velocities" in text


# --------------------------------------------------------------------------- output parser


def test_parser_reads_thermo_errors_warnings_and_marker() -> None:
    text = "\n".join([
        "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26-19:42:32 by buildd)",
        "fix drum all wall/gran model hertz/stiffness tangential no_history primitive type 2",
        "WARNING: ",
        "\tThe contact model you specified is not located in any whitelist.",
        "\tBecause of this the model will be run in an unoptimized version.",
        "",
        " (./src/contact_models.h:364)",
        "    Step    Atoms       ke_grain            CPU ",
        "       0      200              0              0 ",
        "    1000      200  1.6139104e-06    0.006545388 ",
        "Loop time of 0.5 on 2 procs for 1000 steps with 200 atoms, finish time x",
        "run 5",
        "ERROR on proc 1: Lost atoms: original 200 current 199 (./src/thermo.cpp:443)",
        'print "DRUMGEN_RUN_COMPLETE"',
    ])
    st = parse_text(text)
    assert st.step == 1000
    assert st.loops == [(0.5, 2, 1000, 200)]
    assert len(st.warnings) == 1
    assert "not located in any whitelist" in st.warnings[0]
    assert st.first_error() == ("ERROR on proc 1: Lost atoms: original 200 current 199 "
                                "(./src/thermo.cpp:443)")
    assert st.last_command == "run 5"
    assert not st.completed  # the echoed print command is not the marker's output
    assert parse_text("DRUMGEN_RUN_COMPLETE\n").completed
    assert parse_version(text) == "LIGGGHTS-PUBLIC 3.8.0"
    plain = parse_text("ERROR: Unknown command: fixx all (./src/input.cpp:250)\n")
    assert plain.first_error() == "ERROR: Unknown command: fixx all (./src/input.cpp:250)"


# --------------------------------------------------------------------------- catalogue


def test_hertz_coefficients_per_type_pair() -> None:
    scene = scene_of("small", contact__radius_levels=3)
    packing = packing_of(scene)
    co = cat.pair_coefficients(scene, packing)
    levels = radius_levels(scene)
    assert levels is not None
    xi_ref = cat.reference_overlap(scene, packing)
    for i in range(3):
        for j in range(3):
            rstar = levels[i] * levels[j] / (levels[i] + levels[j])
            # kn sqrt(R* xi) xi = Y xi^1.5; gamman sqrt(R* xi_ref) = gamma_N
            assert co["kn"][i, j] * math.sqrt(rstar) == pytest.approx(scene.contact.youngs,
                                                                      rel=4 * EPS)
            assert co["gamman"][i, j] * math.sqrt(rstar * xi_ref) == pytest.approx(
                scene.contact.gamma_n, rel=4 * EPS)
            assert co["coefficientFriction"][i, j] == scene.contact.mu
        # the wall row: R* = R_i at a LIGGGHTS wall, the wall's own parameters
        wc = scene.drum.wall_contact
        assert co["kn"][i, 3] * math.sqrt(levels[i]) == pytest.approx(wc.youngs, rel=4 * EPS)
    assert np.all(co["kt"] == 0.0)
    assert np.array_equal(co["kn"], co["kn"].T)


def test_hooke_coefficients_are_the_scenes() -> None:
    scene = scene_of("small", engines__liggghts__normal_model="hooke")
    packing = packing_of(scene)
    co = cat.pair_coefficients(scene, packing)
    xi_ref = cat.reference_overlap(scene, packing)
    # secant stiffness: kn xi_ref = Y xi_ref^1.5
    assert co["kn"][0, 0] == pytest.approx(scene.contact.youngs * math.sqrt(xi_ref), rel=EPS)
    assert co["gamman"][0, 0] == scene.contact.gamma_n
    assert co["gammat"][0, 0] == scene.contact.gamma_s
    clumps = small_clumps()
    assert cat.normal_model(clumps) == "hooke"  # the linear law is always hooke/stiffness
    cc = cat.pair_coefficients(clumps, packing_of(clumps))
    assert np.all(cc["kn"][:2, :2] == clumps.contact.youngs)
    assert np.all(cc["coefficientFriction"] == 0.0)


def test_rigid_clumps_correct_the_body_mass() -> None:
    from drumgen.model.clumps import mean_clump_masses

    scene = with_clump_model(small_clumps(), "rigid")
    co = cat.pair_coefficients(scene, packing_of(scene))
    m_c, m_m, big_m = mean_clump_masses(scene)
    # gamman * m_eff(bodies) = gamma_N * m_eff(spheres) for the mean clump
    assert co["gamman"][0, 0] * big_m / 2 == pytest.approx(scene.contact.gamma_n * m_c / 2,
                                                           rel=4 * EPS)
    assert co["gamman"][0, 1] * big_m / 2 == pytest.approx(
        scene.contact.gamma_n * m_c * m_m / (m_c + m_m), rel=4 * EPS)


def test_damping_fidelity_is_the_overlap_ratio() -> None:
    """On a packing with contacts, the hertz variant's damping ratio over the paper's is
    sqrt(xi/xi_ref) (radius levels make R*/R*_type = 1): its 10-90 % range is reported."""
    scene = scene_of("small", contact__radius_levels=8)
    packing = compressed_packing(scene)
    ov = cat.packing_overlaps(scene, packing)
    assert ov.pair_xi.size > 100
    xi_ref = cat.reference_overlap(scene, packing)
    assert xi_ref == pytest.approx(float(np.median(ov.pair_xi)), rel=EPS)
    rows = {r.term: r for r in cat.fidelity(scene, packing)}
    lo, hi = np.percentile(np.sqrt(ov.pair_xi / xi_ref), [10, 90])
    assert rows["normal_damping"].verdict == "approximate"
    assert rows["normal_damping"].bound == pytest.approx(max(1 - lo, hi - 1), rel=1e-12)
    assert rows["normal_elastic"].verdict == "exact_with_radius_levels"
    # the paper's arm R against LIGGGHTS's R - xi/2: relative difference xi/(2R)
    assert ov.wall_xi.size > 0
    assert rows["torque_arm"].bound == pytest.approx(
        max(np.max(ov.pair_xi / (2 * ov.pair_rmin)), np.max(ov.wall_xi / (2 * ov.wall_r))),
        rel=1e-12)
    hooke = scene_of("small", contact__radius_levels=8, engines__liggghts__normal_model="hooke")
    rows = {r.term: r for r in cat.fidelity(hooke, packing)}
    assert rows["normal_damping"].verdict == "exact"
    assert rows["normal_elastic"].verdict == "approximate"


def test_override_of_the_reference_overlap() -> None:
    scene = scene_of("small", engines__liggghts__damping_ref_overlap=3e-5)
    assert cat.reference_overlap(scene, packing_of(scene)) == 3e-5
