"""The committed reproduction tables regenerate: ``drumgen sweep collect`` on the per-point
files committed under validation/paper/<mode>/<model>/points/ (observables.csv, summary.json,
manifest.json only: no scenes or dumps; for a carried sweep not yet finished also its plan
and the unfinished points' manifests and scenes) reproduces the committed sweep.csv and
fit.json, and compare_models.py reproduces claims.json from those."""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drumgen.cli import main

PAPER = Path(__file__).resolve().parents[2] / "validation" / "paper"
COMMITTED = sorted(p.parent for p in PAPER.glob("*/*/sweep.csv"))
#: reproduction modes (pilot, full) whose cross-model claims are committed
CLAIMED = sorted(p.parent for p in PAPER.glob("*/claims.json"))
#: sweep.csv holds 10 significant digits (%.10g); recomputing the same doubles and writing them
#: again can differ at most in the last digit.
RTOL = 1e-9


def _same_table(got: pd.DataFrame, ref: pd.DataFrame) -> None:
    assert list(got.columns) == list(ref.columns)
    assert len(got) == len(ref)
    for c in ref.columns:
        if pd.api.types.is_numeric_dtype(ref[c]):
            np.testing.assert_allclose(got[c].to_numpy(float), ref[c].to_numpy(float),
                                       rtol=RTOL, atol=0, equal_nan=True, err_msg=c)
        else:
            assert got[c].tolist() == ref[c].tolist(), c


def _same_json(got, ref, where: str = "") -> None:  # type: ignore[no-untyped-def]
    if isinstance(ref, dict):
        assert set(got) == set(ref), where
        for k in ref:
            _same_json(got[k], ref[k], f"{where}.{k}")
    elif isinstance(ref, list):
        assert len(got) == len(ref), where
        for k, (g, r) in enumerate(zip(got, ref, strict=True)):
            _same_json(g, r, f"{where}[{k}]")
    elif isinstance(ref, float) and not isinstance(ref, bool):
        # fit.json/claims.json are written with repr (17 digits) from the same inputs
        assert got == pytest.approx(ref, rel=RTOL, abs=0), where
    else:
        assert got == ref, where


#: the float64 unit round-off
U = float(np.finfo(float).eps) / 2
#: round-offs in one residual (θ_i − Θ_c − A ω_i^m)/se_i: the power (numpy may use a SIMD libm
#: that differs between CPUs by a few ulps), the product, the two subtractions, the division
RESIDUAL_ULPS = 8
FIT_PARAMS = ("theta_c_deg", "A_deg", "m")


def _fit_resolution(ref: dict, table: pd.DataFrame) -> tuple[float, float]:  # type: ignore[type-arg]
    """(s, δχ²): how far, in units of each parameter's 1-σ error, float64 lets the optimum of a
    committed fit move between machines.

    Near its minimum χ²(p) = χ²_min + Δpᵀ C⁻¹ Δp (C the covariance, weighted fits; an unweighted
    fit's C is scaled by s² = χ²/dof): the optimizer cannot tell apart points whose χ² differs
    by less than the noise δχ² of evaluating it, so each |Δp_k| ≤ σ_k √δχ² (unweighted:
    σ_k √(δχ²/s²)), and two machines' optima differ by at most twice that. δχ² from the residuals:
    δ(r_i²) = 2 |r_i| δr_i with δr_i = RESIDUAL_ULPS u |θ_i| / se_i (se_i = 1 unweighted)."""
    done = table[(table["status"] == "done") & table["stationary"].astype(bool)]
    w = np.abs(done["omega_rad_per_s"].to_numpy(float))
    th = done["theta_mean_deg"].to_numpy(float)
    se = done["theta_se_deg"].to_numpy(float) if ref["weighted"] else np.ones_like(th)
    r = (th - ref["theta_c_deg"] - ref["A_deg"] * w ** ref["m"]) / se
    noise = float(np.sum(2 * np.abs(r) * RESIDUAL_ULPS * U * np.abs(th) / se))
    scale = 1.0 if ref["weighted"] else ref["chi2_red"]
    return 2 * float(np.sqrt(noise / scale)), noise


def _same_fit(got: dict, ref: dict, table: pd.DataFrame) -> None:  # type: ignore[type-arg]
    """fit.json against the committed one: the exact fields exactly; the fitted parameters
    within the float64 resolution of the optimum (:func:`_fit_resolution`), not to the last
    digit (scipy's least squares reached the committed optimum along another path on a CPU
    with other SIMD kernels: 3e-7 relative, 3e-7 σ); their errors, evaluated at the moved
    optimum, within the sum of the parameters' moves in σ (the covariance changes by O(1)
    over 1 σ of the parameters: the power law's Jacobian ω^m ln ω changes by the factor
    ω^σ_m, ≤ 2.2 over these Ω), and χ²_red, the quantity the optimizer minimised, to the
    noise of evaluating it.

    A fit whose m ended on its bound (status at_bound) is compared alike: m sits on the bound
    on every machine, and Θ_c, A still come from the optimizer, along a valley Θ_c + A ≈ const
    whose length the covariance's σ measures (the full spheres fit moved A by 2.7e-8 relative,
    6e-9 σ, on an AMD EPYC against the committed one); the marginal σ_k bounds each move on the
    ellipsoid, the m-fixed slice of it too."""
    if ref["status"] not in ("ok", "at_bound"):
        _same_json(got, ref)
        return
    assert set(got) == set(ref)
    s, noise = _fit_resolution(ref, table)
    fitted = {k + suffix for k in FIT_PARAMS for suffix in ("", "_err", "_ci95")} | {"chi2_red"}
    _same_json({k: v for k, v in got.items() if k not in fitted},
               {k: v for k, v in ref.items() if k not in fitted})
    for k in FIT_PARAMS:
        assert abs(got[k] - ref[k]) <= s * ref[k + "_err"], k
        for suffix in ("_err", "_ci95"):
            assert got[k + suffix] == pytest.approx(ref[k + suffix], rel=len(FIT_PARAMS) * s), k
    # χ²_red to the noise of evaluating χ² (χ² is the sum of squared residuals, weighted or not)
    chi2 = ref["chi2_red"] * ref["dof"]
    assert got["chi2_red"] == pytest.approx(ref["chi2_red"], rel=noise / chi2 + RTOL)


def _load(script: str):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(Path(script).stem, PAPER / script)
    assert spec is not None
    assert spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while it loads
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.skipif(not COMMITTED, reason="no committed tables under validation/paper yet")
@pytest.mark.parametrize("model_dir", COMMITTED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_collect_on_committed_tables_reproduces_committed_numbers(model_dir: Path,
                                                                  tmp_path: Path) -> None:
    work = tmp_path / model_dir.name
    carried = (model_dir / "scenes").is_dir()  # a carried sweep (unfinished)
    # a carried sweep planned but not started has no point folders yet; a collected one has
    points = sorted((model_dir / "points").iterdir()) if (model_dir / "points").is_dir() else []
    assert points or carried
    if carried:  # its plan names the points not started yet (collected as pending)
        work.mkdir()
        shutil.copy2(model_dir / "sweep.json", work / "sweep.json")
    for p in points:
        (work / "points" / p.name).mkdir(parents=True)
        done = json.loads((p / "manifest.json").read_text()).get("completed")
        # a complete point: its tables; an unfinished one (carried): its manifest and scene
        names = (("observables.csv", "summary.json", "manifest.json") if done or not carried
                 else ("manifest.json", "scene.toml"))
        for name in names:
            shutil.copy2(p / name, work / "points" / p.name / name)
    assert main(["sweep", "collect", "--out", str(work)]) == 0
    _same_table(pd.read_csv(work / "sweep.csv"), pd.read_csv(model_dir / "sweep.csv"))
    got = json.loads((work / "fit.json").read_text())
    ref = json.loads((model_dir / "fit.json").read_text())
    _same_fit(got, ref, pd.read_csv(model_dir / "sweep.csv"))
    # the plot is regenerated where one is committed (a sweep with no point done has none)
    assert (work / "theta_omega.png").is_file() == (model_dir / "theta_omega.png").is_file()
    assert (work / "theta_series.png").is_file() == (model_dir / "theta_series.png").is_file()


@pytest.mark.skipif(not CLAIMED, reason="no committed claims.json under validation/paper yet")
@pytest.mark.parametrize("mode_dir", CLAIMED, ids=lambda p: p.name)
def test_compare_models_reproduces_claims(mode_dir: Path, tmp_path: Path) -> None:
    mod = _load("compare_models.py")
    work = tmp_path / mode_dir.name
    for model in mod.MODELS:
        if (mode_dir / model / "sweep.csv").is_file():
            (work / model).mkdir(parents=True)
            for name in ("sweep.csv", "fit.json"):
                shutil.copy2(mode_dir / model / name, work / model / name)
    assert mod.main(["compare_models.py", str(work)]) == 0
    _same_json(json.loads((work / "claims.json").read_text()),
               json.loads((mode_dir / "claims.json").read_text()))


PROGRESS = PAPER / "full" / "progress.json"


@pytest.mark.skipif(not PROGRESS.is_file(), reason="no full-size sweep committed yet")
def test_progress_reproduces_committed_progress(tmp_path: Path) -> None:
    """The full sweeps' progress and run logs come from the committed plans and the points'
    manifests (drumgen sweep status, through study.py's progress)."""
    study = _load("study.py")
    for plan in (PAPER / "full").glob("*/sweep.json"):
        (tmp_path / plan.parent.name).mkdir()
        shutil.copy2(plan, tmp_path / plan.parent.name / "sweep.json")
        for m in plan.parent.glob("points/*/manifest.json"):
            dest = tmp_path / m.relative_to(PAPER / "full")
            dest.parent.mkdir(parents=True)
            shutil.copy2(m, dest)
    study.progress(tmp_path)
    _same_json(json.loads((tmp_path / "progress.json").read_text()),
               json.loads(PROGRESS.read_text()))
    for plan in (PAPER / "full").glob("*/sweep.json"):  # every start and resume of the points
        name = plan.parent.name
        made, kept = tmp_path / name / "runs.csv", plan.parent / "runs.csv"
        assert made.is_file() == kept.is_file(), name
        if kept.is_file():
            assert made.read_text() == kept.read_text(), name


def test_the_study_file_describes_every_committed_sweep() -> None:
    """study.toml is the one description: each committed sweep's plan (its --vary axes and
    ranks, in sweep.json) is what the study file's entry of that name asks for."""
    study = _load("study.py")
    sweeps = study.load()
    for model_dir in COMMITTED:
        name = str(model_dir.relative_to(PAPER))
        plan = json.loads((model_dir / "sweep.json").read_text())
        assert name in sweeps, name
        assert plan["vary"] == sweeps[name].vary_args(), name
        assert plan["ranks"] == sweeps[name].ranks, name
        assert plan["engine"] == "lammps"
    assert {str(d.relative_to(PAPER)) for d in COMMITTED} == set(sweeps)


def test_cost_estimate_reads_the_study_file() -> None:
    froude, turns = _load("estimate_cost.py").full_plan()
    sweep = _load("study.py").load()["full/spheres"]
    assert (froude, turns) == (list(sweep.froude), list(sweep.turns))
    assert len(froude) >= 6  # at least 6 values of Omega


@pytest.mark.parametrize("earlier", [None, "", "\n"], ids=["none", "empty", "headerless"])
def test_wall_slip_table_with_no_point_complete_reads_back(tmp_path: Path, earlier) -> None:
    """A sweep with no complete point yet: wall_slip.py writes the header alone, and the next
    collection reads it back (pandas cannot parse the headerless file an empty table would
    leave)."""
    mod = _load("wall_slip.py")
    src, dest = tmp_path / "sweep", tmp_path / "dest"
    src.mkdir()
    (src / "sweep.json").write_text(json.dumps(
        {"points": [{"name": "p00", "dir": "points/p00", "froude": 1e-4,
                     "omega_rad_per_s": -0.1}]}))
    if earlier is not None:
        dest.mkdir()
        (dest / "wall_slip.csv").write_text(earlier)
    for _ in range(2):  # the collection that writes the table, then the next one that reads it
        assert mod.main(["wall_slip.py", str(src), str(dest)]) == 0
        table = pd.read_csv(dest / "wall_slip.csv")
        assert list(table.columns) == list(mod.COLUMNS)
        assert table.empty


def test_wall_slip_tells_a_bed_slipping_back_from_one_turning_with_the_drum(
        small_dict: dict, tmp_path: Path) -> None:
    """A point whose grains turn rigidly with the drum, w = Omega, except in the two frames
    inside its one avalanche, where the whole bed turns back at -Omega: the events' medians
    are -1 for the shell and the bed, the frames' median +1 (float64 round-off of w = Omega
    recomputed from positions and velocities: 1e-12 relative is far above it)."""
    from drumgen.dumps import DumpWriter
    from drumgen.scene import dump_toml, load_scene

    mod = _load("wall_slip.py")
    run = tmp_path / "point"
    run.mkdir()
    (run / "scene.toml").write_text(dump_toml(small_dict))
    scene = load_scene(run / "scene.toml")
    omega, big_r, dt = scene.drum.omega, scene.drum.radius, scene.run.dt
    assert omega != 0.0
    (run / "manifest.json").write_text(json.dumps({"wall_types": [], "dumps": ["dump.drum"]}))
    rho = np.array([0.2, 0.5, 0.9, 0.97]) * big_r  # two grains in the outer shell, two inside
    phi = np.array([0.3, 2.0, -1.0, 4.0])
    x, y = rho * np.cos(phi), rho * np.sin(phi)
    steps = [0, 100, 200, 300, 400, 500, 600, 700]
    in_event = {500, 600}
    (run / "avalanches.csv").write_text(f"onset_s,end_s\n{500 * dt!r},{600 * dt!r}\n")
    cols = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy"]
    box = np.array([[-big_r, big_r], [-big_r, big_r], [-1e-3, 1e-3]])
    with DumpWriter(run / "dump.drum", cols) as dw:
        for s in steps:
            w = -omega if s in in_event else omega
            dw.write_frame(s, box, {"id": np.arange(1, 5), "type": np.ones(4, int),
                                    "radius": np.full(4, 1e-3), "mass": np.ones(4), "x": x,
                                    "y": y, "z": np.zeros(4), "vx": -w * y, "vy": w * x},
                           time=s * dt)
    got = mod.point_slip(run)
    assert got["event_frames"] == 2
    assert got["shell_turn_ratio_events_median"] == pytest.approx(-1.0, rel=1e-12)
    assert got["bed_turn_ratio_events_median"] == pytest.approx(-1.0, rel=1e-12)
    # the sampled frames are the last three quarters (steps 200..700): four turn with the drum
    assert got["frames"] == 6
    assert got["shell_turn_ratio_median"] == pytest.approx(1.0, rel=1e-12)
    assert got["shell_stuck_fraction_ge0.9"] == pytest.approx(4 / 6, rel=1e-12)
    # without an avalanche table there are no event frames and the medians are empty
    (run / "avalanches.csv").unlink()
    bare = mod.point_slip(run)
    assert bare["event_frames"] == 0
    assert np.isnan(bare["shell_turn_ratio_events_median"])


def _rotating_point(run: Path, small_dict: dict, rho, phi, w_of_grain, spin=None):  # type: ignore[no-untyped-def]
    """A point folder whose one-frame-per-step dump has grains at polar (rho, phi) moving
    at angular speed w_of_grain (rad/s) about the axis, each spinning at ``spin`` (rad/s)
    when given (else no omegaz column)."""
    from drumgen.dumps import DumpWriter
    from drumgen.scene import dump_toml, load_scene

    run.mkdir()
    (run / "scene.toml").write_text(dump_toml(small_dict))
    scene = load_scene(run / "scene.toml")
    big_r = scene.drum.radius
    (run / "manifest.json").write_text(json.dumps({"wall_types": [], "dumps": ["dump.drum"]}))
    x, y = rho * np.cos(phi), rho * np.sin(phi)
    k = rho.size
    cols = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy"]
    frame = {"id": np.arange(1, k + 1), "type": np.ones(k, int), "radius": np.full(k, 1e-3),
             "mass": np.full(k, 2e-6), "x": x, "y": y, "z": np.zeros(k),
             "vx": -w_of_grain * y, "vy": w_of_grain * x}
    if spin is not None:
        cols.append("omegaz")
        frame["omegaz"] = spin
    box = np.array([[-big_r, big_r], [-big_r, big_r], [-1e-3, 1e-3]])
    with DumpWriter(run / "dump.drum", cols) as dw:
        for s in range(0, 800, 100):
            dw.write_frame(s, box, frame, time=s * scene.run.dt)
    return scene


def test_bed_turn_ratio_is_angular_momentum_over_rigid_rotation(small_dict: dict,
                                                                tmp_path: Path) -> None:
    """The bed ratio L / (I Omega): exactly 1 for a bed turning rigidly with the drum (spins
    included: each sphere spins at Omega too), and the mass-weighted share of the moving grains
    when only some move. The unweighted mean of w over grains, which this replaces, reads 0.25
    for the second bed below, where one grain next to the axis turns and the bed stands still;
    the angular momentum reads (r_0^2 / sum r^2) = 1.6e-4. Float64 round-off of sums over
    four grains: 1e-12 relative is far above it."""
    mod = _load("wall_slip.py")
    rho = np.array([0.01, 0.5, 0.9, 0.97])
    phi = np.array([0.3, 2.0, -1.0, 4.0])
    omega = -2.0
    small_dict["drum"]["omega"] = omega
    scene = _rotating_point(tmp_path / "rigid", small_dict, rho * small_dict["drum"]["radius"],
                            phi, np.full(4, omega), spin=np.full(4, omega))
    assert scene.drum.omega == omega
    rigid = mod.point_slip(tmp_path / "rigid")
    assert rigid["bed_turn_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert rigid["shell_turn_ratio"] == pytest.approx(1.0, rel=1e-12)
    # one grain near the axis turns with the drum, the other three rest; no spins dumped
    moving = np.array([omega, 0.0, 0.0, 0.0])
    _rotating_point(tmp_path / "axis", small_dict, rho * small_dict["drum"]["radius"], phi,
                    moving)
    axis = mod.point_slip(tmp_path / "axis")
    expected = rho[0] ** 2 / np.sum(rho**2)
    assert axis["bed_turn_ratio"] == pytest.approx(expected, rel=1e-12)
    assert axis["bed_turn_ratio"] < 1e-3
    assert axis["shell_turn_ratio"] == pytest.approx(0.0, abs=1e-12)


def test_sawtooth_measures_the_rise_between_events_and_the_fall_in_them(
        small_dict: dict, tmp_path: Path) -> None:
    """A Theta(t) sawtooth built exactly: between events Theta rises at 0.8 |Omega|, in each
    event (onset..end, 0.4 s) it falls by 3 deg, and the frame at each event's end sits 1 deg
    below the rising line (the bed's rebound: a frame of the event, which the rising phase
    must leave out). Rates are exact up to float64 round-off of a least-squares line through
    exact points (1e-9 relative is far above it)."""
    from drumgen.scene import dump_toml, load_scene

    mod = _load("sawtooth.py")
    point = tmp_path / "sweep" / "points" / "p00"
    point.mkdir(parents=True)
    (point / "scene.toml").write_text(dump_toml(small_dict))
    omega = abs(load_scene(point / "scene.toml").drum.omega)
    assert omega > 0.0
    rise = 0.8 * np.degrees(omega)  # deg/s
    dt, period, fall_s, drop = 0.1, 4.0, 0.4, 3.0
    t = np.round(np.arange(0.0, 40.0 + dt / 2, dt), 10)
    onsets = np.arange(12.0, 40.0 - period / 2, period)  # all in the steady part (t > 10 s)
    theta = 10.0 + rise * t
    for t0 in onsets:  # each event lowers everything after it by the rise plus the drop
        after = t >= t0
        theta[after] -= np.minimum(t[after] - t0, fall_s) * (rise + drop / fall_s)
        theta[np.isclose(t, t0 + fall_s)] -= 1.0
    pd.DataFrame({"time_s": t, "theta_deg": theta}).to_csv(point / "observables.csv",
                                                           index=False)
    pd.DataFrame({"onset_s": onsets, "end_s": onsets + fall_s,
                  "duration_s": np.full(onsets.size, fall_s),
                  "size_deg": np.full(onsets.size, drop + rise * fall_s)}).to_csv(
        point / "avalanches.csv", index=False)
    got = mod.point_sawtooth(point)
    assert got["events"] == onsets.size
    assert got["rising_phases"] == onsets.size - 1
    for q in ("median", "q25", "q75"):
        assert got[f"rise_rate_over_omega_{q}"] == pytest.approx(0.8, rel=1e-9)
    assert got["fall_rate_over_omega_mean"] == pytest.approx(
        np.radians(drop + rise * fall_s) / fall_s / omega, rel=1e-9)
    assert got["event_time_fraction"] == pytest.approx(onsets.size * fall_s / 30.0, rel=1e-9)
    # a steadily flowing point: no events, so no phases, empty rates and no time in events
    (point / "avalanches.csv").write_text(
        "onset_s,end_s,duration_s,size_deg,theta_before_deg,peak_speed_m_per_s,onset_step,"
        "complete\n")
    flow = mod.point_sawtooth(point)
    assert (flow["events"], flow["rising_phases"], flow["event_time_fraction"]) == (0, 0, 0.0)
    assert np.isnan(flow["rise_rate_over_omega_median"])
    assert mod.main(["sawtooth.py", str(tmp_path / "sweep")]) == 0
    assert pd.read_csv(tmp_path / "sweep" / "sawtooth.csv")["point"].tolist() == ["p00"]


SAWTOOTH = sorted(p.parent for p in PAPER.glob("*/*/sawtooth.csv"))


@pytest.mark.skipif(not SAWTOOTH, reason="no committed sawtooth.csv under validation/paper yet")
@pytest.mark.parametrize("model_dir", SAWTOOTH, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_sawtooth_on_committed_tables_reproduces_committed_numbers(model_dir: Path,
                                                                   tmp_path: Path) -> None:
    """REPORT's stick-slip rates come from sawtooth.py over the committed points' tables
    (written with 10 digits, like sweep.csv: RTOL)."""
    mod = _load("sawtooth.py")
    for p in sorted((model_dir / "points").iterdir()):
        for name in ("observables.csv", "avalanches.csv", "scene.toml"):
            if (p / name).is_file():
                (tmp_path / "points" / p.name).mkdir(parents=True, exist_ok=True)
                shutil.copy2(p / name, tmp_path / "points" / p.name / name)
    assert mod.main(["sawtooth.py", str(tmp_path)]) == 0
    _same_table(pd.read_csv(tmp_path / "sawtooth.csv"), pd.read_csv(model_dir / "sawtooth.csv"))
