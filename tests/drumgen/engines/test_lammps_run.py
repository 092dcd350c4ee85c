"""The LAMMPS runner against the real LAMMPS (pip build): presets run without errors or
warnings, the run directory, errors quoting the deck line, incomplete runs, resume, settling,
user templates, MPI ranks, the sense of rotation, and the data file read bitwise."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from drumgen import dumps
from drumgen.core.errors import EngineError
from drumgen.engines import lammps, rundir
from drumgen.model.packing import Packing, make_packing

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_lammps_support import scene_of

pytestmark = pytest.mark.lammps


def _run(scene, out: Path, **kw):  # type: ignore[no-untyped-def]
    return lammps.run(scene, out, progress=False, packing=kw.pop("packing", None)
                      or make_packing(scene), **kw)


@pytest.mark.parametrize("preset", ["small", "poeschel1995-spheres", "poeschel1995-clumps"])
def test_every_preset_deck_runs_without_errors_or_warnings(preset: str, tmp_path: Path) -> None:
    scene = scene_of(preset, 300, outputs__dump_every=100)
    out = tmp_path / "run"
    m = _run(scene, out)
    assert m["completed"]
    assert m["failure"] is None
    assert m["warnings"] == []
    log = (out / "log.lammps").read_text()
    assert "WARNING" not in log
    assert "ERROR" not in log
    # the run-directory contract
    assert set(rundir.REQUIRED_KEYS) <= set(m)
    assert m["engine"] == "lammps"
    assert m["engine_version"] == lammps.version()
    assert m["deck"] == "in.drum"
    assert (out / "in.drum").exists()
    assert m["steps"] == 300
    assert m["particles"] == make_packing(scene).n
    assert m["scene_sha256"] == scene.sha256()
    assert m["ranks"] == 1
    assert m["wall_types"] == ([3] if preset.endswith("clumps") else [])
    with dumps.read(out / m["dumps"][0]) as traj:
        assert list(traj.steps) == [0, 100, 200, 300]
        cols = set(traj[0].columns)
    assert {"id", "type", "radius", "mass", "x", "y", "z"} <= cols
    assert ("mol" in cols) == preset.endswith("clumps")
    fid = json.loads((out / "fidelity.json").read_text())
    assert fid["engine"] == "lammps"
    assert fid["terms"]


def test_data_file_is_read_bitwise(tmp_path: Path) -> None:
    """Positions, radii, masses (the scene's rule, set exactly), velocities and spins at step 0
    equal the packing's float64 values bit for bit."""
    scene = scene_of("small", 1, grains__shape_2d="disc", grains__thickness=0.002,
                     outputs__dump_every=1, outputs__columns=["vx", "vy", "omegaz"])
    pk = make_packing(scene)
    rng = np.random.default_rng(3)
    pk = pk.with_state(pk.x, pk.y, rng.normal(0, 0.01, pk.n), rng.normal(0, 0.01, pk.n),
                       rng.normal(0, 10.0, pk.n))
    m = _run(scene, tmp_path / "run", packing=pk)
    with dumps.read(tmp_path / "run" / m["dumps"][0]) as traj:
        f = traj[0]
        for col, ref in (("x", pk.x), ("y", pk.y), ("radius", pk.radius), ("mass", pk.mass),
                         ("vx", pk.vx), ("vy", pk.vy), ("omegaz", pk.omegaz)):
            assert np.array_equal(np.asarray(f[col]), ref), col
    # the disc rule: m = pi r^2 t rho, not read_data's 4/3 pi r^3 rho
    assert np.allclose(pk.mass, math.pi * pk.radius**2 * 0.002 * 2500.0, rtol=1e-15)


def test_lammps_error_quotes_the_deck_line(tmp_path: Path) -> None:
    """A LAMMPS ERROR becomes one EngineError line naming the deck file and line."""
    user = tmp_path / "tpl" / "lammps"
    user.mkdir(parents=True)
    (user / "in.drum.j2").write_text(
        '{% extends "lammps/base.j2" %}\n{% block gravity %}\n'
        "fix             gravity mobile gravity 9.81 vector 0 -1\n{% endblock %}\n")
    scene = scene_of("small", 10)
    with pytest.raises(EngineError) as err:
        _run(scene, tmp_path / "run", templates=tmp_path / "tpl")
    msg = str(err.value)
    assert "\n" not in msg
    line = next(k for k, t in enumerate((tmp_path / "run" / "in.drum").read_text().splitlines(), 1)
                if t.startswith("fix             gravity"))
    assert msg.startswith("LAMMPS ERROR: ")
    assert f"in.drum:{line}: fix gravity mobile" in msg
    m = rundir.read_manifest(tmp_path / "run")
    assert m["completed"] is False
    assert m["failure"] == msg


def test_run_without_marker_is_incomplete(tmp_path: Path) -> None:
    """A run that stops before the completion marker (here a user template's ``quit``) is
    reported incomplete, not completed."""
    user = tmp_path / "tpl" / "lammps"
    user.mkdir(parents=True)
    (user / "in.drum.j2").write_text(
        '{% extends "lammps/base.j2" %}\n{% block run %}\nrun 50\nquit\n{% endblock %}\n')
    m = _run(scene_of("small", 100), tmp_path / "run", templates=tmp_path / "tpl")
    assert m["completed"] is False
    assert m["failure"].startswith("incomplete")
    assert m["steps"] == 50


def test_user_template_extends_and_overrides_one_block(tmp_path: Path) -> None:
    """A user folder's lammps/in.drum.j2 extends ours, overrides the gravity block (adding a
    fix) and keeps the rest: the deck runs and the extra fix acts (gravity doubled)."""
    user = tmp_path / "tpl" / "lammps"
    user.mkdir(parents=True)
    (user / "in.drum.j2").write_text(
        '{% extends "lammps/base.j2" %}\n{% block gravity %}\n{{ super() }}'
        "# user: a second gravity fix\n"
        "fix             extra_gravity mobile gravity {{ gravity | num }} vector 0 -1 0\n\n"
        "{% endblock %}\n")
    scene = scene_of("small", 200, outputs__dump_every=200, drum__omega=0.0)
    free = make_packing(scene)
    m = _run(scene, tmp_path / "run", templates=tmp_path / "tpl", packing=free)
    deck = (tmp_path / "run" / "in.drum").read_text()
    assert "fix             extra_gravity mobile gravity" in deck
    assert "fix             gravity mobile gravity" in deck  # super(): our block kept
    assert "include         contact.in" in deck  # the other blocks untouched
    with dumps.read(tmp_path / "run" / m["dumps"][0]) as traj:
        vy = np.asarray(traj[-1]["vy"])
    # free fall for 200 steps of 2e-6 s (no grain touches anything yet on the lattice):
    # vy = -2 g t exactly up to round-off of 200 additions
    t = 200 * scene.run.dt
    assert np.allclose(vy, -2.0 * scene.gravity * t, rtol=1e-12)


@pytest.mark.parametrize(("wall", "omega"), [("smooth", 2.0), ("smooth", -2.0),
                                              ("rough", 2.0), ("rough", -2.0)])
def test_wall_drags_in_the_sense_of_omega(wall: str, omega: float, tmp_path: Path) -> None:
    """Positive omega is counter-clockwise about +z: a grain resting at the bottom of the drum
    is dragged towards +x by omega > 0 and towards -x by omega < 0 (smooth region and rough
    ring of wall spheres alike)."""
    r = 0.001
    big_r = 0.0231
    changes = {"drum__omega": omega, "grains__count": None, "outputs__dump_every": 2000,
               "outputs__observables": [], "outputs__columns": ["vx"],
               "grains__explicit": [{"x": 0.0, "y": -(big_r - r) + 1e-6, "radius": r}]}
    if wall == "rough":
        changes.update(drum__wall="rough", drum__wall_sphere_radius=0.0005)
    scene = scene_of("small", 2000, **changes)
    m = _run(scene, tmp_path / "run")
    with dumps.read(tmp_path / "run" / m["dumps"][0]) as traj:
        f = traj[-1]
        vx = float(np.asarray(f["vx"])[np.asarray(f["type"]) == 1][0])
    # after 4 ms the grain moves with the wall at a good fraction of |omega| R (1e-3 of it is
    # far above round-off and far below the wall speed)
    assert math.copysign(1.0, vx) == math.copysign(1.0, omega)
    assert abs(vx) > 1e-3 * abs(omega) * big_r


def test_resume_continues_an_interrupted_run(tmp_path: Path) -> None:
    """A run from the settled bed (grains in damped contact), interrupted after its restart at
    step 400 (a user template's ``quit`` at 450), is continued by resume=True to the end.

    The resumed dump equals, bit for bit, a run split at the checkpoint in one process
    (``run 400 upto`` then ``run 600 upto``): the restart file carries the whole state. It is
    not bitwise equal to one uninterrupted ``run 600`` after the checkpoint, and must not be
    claimed to be: LAMMPS runs its setup at every run start, whose force evaluation sees the
    full-step velocities v(n) where a continuing run's force at step n saw v(n - 1/2), so every
    dashpot force changes once by gamma m_eff (dt/2) a(n) (read_restart's docs: granular pair
    styles do not restart exactly). Up to the checkpoint both runs are the same run."""
    from drumgen.engines.settle import start_state

    scene = scene_of("small", 600, settle=True, outputs__dump_every=100,
                     run__checkpoint_every=200, outputs__columns=["vx", "vy", "omegaz"])
    pk = start_state(scene)
    full = _run(scene, tmp_path / "full", packing=pk)
    restart = f"restart 200 {lammps.RESTART_FILES[0]} {lammps.RESTART_FILES[1]}\n"
    templates = {}
    for name, block in (("cut", "run 450 upto\nquit\n"),
                        ("split", "run 400 upto\nrun 600 upto\n")):
        user = tmp_path / f"tpl-{name}" / "lammps"
        user.mkdir(parents=True)
        (user / "in.drum.j2").write_text(
            '{% extends "lammps/base.j2" %}\n{% block run %}\n' + restart + block
            + "{% endblock %}\n")
        templates[name] = user.parent
    split = _run(scene, tmp_path / "split", templates=templates["split"], packing=pk)
    cut = _run(scene, tmp_path / "cut", templates=templates["cut"], packing=pk)
    assert cut["completed"] is False
    resumed = _run(scene, tmp_path / "cut", resume=True, packing=pk)
    assert resumed["completed"]
    assert resumed["steps"] == 600
    assert resumed["resumed_from"] == [400]
    # both runs of the folder recorded, the summed wall time their sum (same additions: exact)
    assert [(r["from_step"], r["to_step"]) for r in resumed["runs"]] == [
        (0, cut["steps"]), (400, 600)]
    assert resumed["wall_s"] == 0.0 + resumed["runs"][0]["wall_s"] + resumed["runs"][1]["wall_s"]
    # the resumed run's watch read only its own frames (400, 500, 600), its budget from 400
    assert resumed["watch"]["frames_checked"] == 3
    assert resumed["watch"]["energy_budget_from_step"] == 400
    assert resumed["watch"]["energy_checked"] is True
    cols = ("x", "y", "vx", "vy", "omegaz")
    with dumps.read(tmp_path / "split" / split["dumps"][0]) as a, \
            dumps.read(tmp_path / "cut" / resumed["dumps"][0]) as b:
        assert list(a.steps) == list(b.steps) == [0, 100, 200, 300, 400, 500, 600]
        for fa, fb in zip(a, b, strict=True):
            for c in cols:
                assert np.array_equal(np.asarray(fa[c]), np.asarray(fb[c])), (fa.step, c)
    with dumps.read(tmp_path / "full" / full["dumps"][0]) as a, \
            dumps.read(tmp_path / "cut" / resumed["dumps"][0]) as b:
        frames = {int(fa.step): (fa, fb) for fa, fb in zip(a, b, strict=True)}
        for step in (0, 100, 200, 300, 400):
            fa, fb = frames[step]
            for c in cols:
                assert np.array_equal(np.asarray(fa[c]), np.asarray(fb[c])), (step, c)
        fa, fb = frames[600]
        # the bed is in contact and dragged by the wall: the setup's dashpot change shows
        assert np.abs(np.asarray(fa["vx"])).max() > 0.0
        assert any(not np.array_equal(np.asarray(fa[c]), np.asarray(fb[c])) for c in cols)


def test_resume_without_restart_file_is_a_one_line_error(tmp_path: Path) -> None:
    scene = scene_of("small", 10, outputs__dump_every=1000)
    out = tmp_path / "run"
    _run(scene, out)
    m = rundir.read_manifest(out)
    m["completed"] = False
    rundir.write_manifest(out, m)
    for name in ("restart.a.drum", "restart.b.drum"):
        (out / name).unlink(missing_ok=True)
    with pytest.raises(EngineError, match="no readable restart file"):
        _run(scene, out, resume=True)


def test_two_ranks(tmp_path: Path) -> None:
    """mpirun -np 2 of the mpich wheel runs the same deck (fix balance) to completion."""
    scene = scene_of("small", 300, outputs__dump_every=300)
    m = _run(scene, tmp_path / "run", ranks=2)
    assert m["completed"]
    assert m["ranks"] == 2
    assert m["warnings"] == []
    assert "Loop time of" in (tmp_path / "run" / "log.lammps").read_text()
    assert " on 2 procs for 300 steps" in (tmp_path / "run" / "log.lammps").read_text()


def test_bad_ranks_is_a_one_line_error(tmp_path: Path) -> None:
    from drumgen.core.errors import DrumgenError

    with pytest.raises(DrumgenError, match="--ranks"):
        _run(scene_of("small", 10), tmp_path / "run", ranks=0)


def test_settle_writes_a_settled_packing(tmp_path: Path) -> None:
    """Settling under gravity with the drum at rest: the bed falls, comes to rest below the
    threshold (or runs the full duration), and the result is a packing dump with velocities;
    ids, radii, masses and the rough wall's ring are kept."""
    scene = scene_of("small", settle=True, settle__duration=0.08, **{
        "drum__wall": "rough", "drum__wall_sphere_radius": 0.0008})
    pk = make_packing(scene)
    out = lammps.settle(scene, pk, tmp_path / "settled.dump", progress=False)
    q = Packing.read(out, pk.wall_types)
    assert np.array_equal(q.id, pk.id)
    assert np.array_equal(q.radius, pk.radius)
    assert np.array_equal(q.mass, pk.mass)
    assert np.array_equal(q.type, pk.type)
    g = pk.grain_mask
    wall = ~g
    assert wall.any()
    for a, b in ((q.x, pk.x), (q.y, pk.y), (q.vx, pk.vx), (q.omegaz, pk.omegaz)):
        assert np.array_equal(a[wall], b[wall])  # the ring keeps its position and motion
    # the bed fell: its centre of mass went down by more than a grain radius
    assert q.y[g].mean() < pk.y[g].mean() - scene.grains.mean_radius()
    # and the halt criterion or the duration ended the settling: slow grains (the paper's law
    # creeps, so not all zero)
    ke = 0.5 * (q.mass[g] * (q.vx[g] ** 2 + q.vy[g] ** 2)).sum() / g.sum()
    assert 0.0 < ke < 1e-6
    assert not list(tmp_path.glob(".settle-*"))  # the work folder is removed


def test_write_job_renders_deck_and_script(tmp_path: Path) -> None:
    scene = scene_of("small", 1000)
    out = tmp_path / "a deck; $x"
    path = lammps.write_job(scene, None, out, "slurm", 8, packing=make_packing(scene))
    text = path.read_text()
    assert "#SBATCH --ntasks=8" in text
    assert "-in in.drum" in text
    assert (out / "in.drum").exists()
    assert (out / "data.drum").exists()
    assert str(out) not in text  # no user path in the script either
    from drumgen.core.errors import DrumgenError

    with pytest.raises(DrumgenError, match="--job"):
        lammps.write_job(scene, None, out, "pbs", 8, packing=make_packing(scene))


def test_missing_binary_is_a_one_line_error(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the lmp executable the runner fails before any work with one line naming it."""
    monkeypatch.setattr(lammps, "lmp_path", lambda: tmp_path / "no-such-lmp")
    with pytest.raises(EngineError) as err:
        _run(scene_of("small", 10), tmp_path / "run")
    assert "\n" not in str(err.value)
    assert "no-such-lmp not found" in str(err.value)
    assert not (tmp_path / "run").exists()
