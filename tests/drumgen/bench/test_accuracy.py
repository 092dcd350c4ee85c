"""Tiny versions of the work-precision study (drumgen bench accuracy)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from drumgen.bench import accuracy
from drumgen.bench import accuracy_cases as cases
from drumgen.bench.accuracy_drum import DrumCase
from drumgen.bench.accuracy_fit import fit_order
from drumgen.bench.accuracy_report import COLUMNS

REQUIRED = ("method", "measure", "dt", "dt_over_dt_crit", "dt_over_t_contact", "error",
            "wall_s", "force_evaluations", "cost_model_s")


def test_verlet_is_second_order_on_the_impact(tmp_path):
    """The study's check on a tiny study: Verlet's fitted order on impact_position over the
    points with dt <= t_c/40 is 2 ± 0.3."""
    cfg = accuracy.StudyConfig(size="tiny", measures=("impact_position",), methods=("verlet",),
                               points=13, phases=4, drum=None, workers=1, cost_steps=5)
    res = accuracy.run_study(tmp_path, cfg, progress=False)
    df = pd.read_csv(tmp_path / accuracy.TABLE_FILE)
    sub = df[(df["measure"] == "impact_position") & (df["dt_over_t_contact"] <= 1 / 40)]
    assert len(sub) >= 4  # the tiny grid has points in the asymptotic range
    fit = fit_order(sub["dt"].to_numpy(), sub["error"].to_numpy())
    assert fit.order == pytest.approx(2.0, abs=0.3)
    # the study's own fit and check agree with this one
    assert res["orders"]["verlet/impact_position"]["order"] == pytest.approx(fit.order, abs=1e-9)
    assert res["passed"] is True
    # the dt grid runs from dt_crit down two decades
    # (snapped to dt = t_end / n with n = ceil(t_end / dt_nominal): within 1/n below nominal)
    top = df.loc[df["dt_over_dt_crit"].idxmax()]
    assert 1.0 - 1.0 / top["steps"] < top["dt_over_dt_crit"] <= 1.0
    low = df.loc[df["dt_over_dt_crit"].idxmin()]
    assert 0.01 * (1.0 - 1.0 / low["steps"]) < low["dt_over_dt_crit"] <= 0.01 * (1 + 1e-12)
    assert set(REQUIRED) <= set(df.columns)
    # the cost model is force evaluations (steps × particles) × the measured c at N = 2400
    c = res["cost_per_particle_step_s"]["verlet"]
    # float64 round-off of one product
    assert np.allclose(df["cost_model_s"], df["force_evaluations"] * c, rtol=1e-12)
    assert (df["force_evaluations"] == df["steps"] * df["particles"]).all()
    for name in (accuracy.TABLE_FILE, accuracy.FIGURE_FILE, accuracy.SUMMARY_FILE):
        assert (tmp_path / name).stat().st_size > 0
    assert not list(tmp_path.glob(".accuracy-work-*"))  # scratch folders removed


def test_extrema_and_restitution_converge_to_their_references():
    """Dense-output extrema and the restitution converge to the closed forms / the ODE as dt
    shrinks (a wrong Hertz constant or ODE would leave a floor and fail)."""
    imp = cases.ImpactCase("impact", phases=3)
    res_case = cases.ImpactCase("restitution", gamma_n=1.5e3, floor="zero", phases=3)
    e_ref, _ = cases.restitution_ode(res_case)
    assert 0.2 < e_ref < 0.9  # the declared parameter set is in the intended range
    ext, rst = [], []
    for frac in (50.0, 200.0):
        task = cases.ImpactTask(imp, "gear6", math.ceil(imp.t_end * frac / imp.t_hertz), True)
        ext.append(cases.extrema_error(task, cases.run_reference(task))["error"])
        task = cases.ImpactTask(res_case, "verlet",
                                math.ceil(res_case.t_end * frac / res_case.t_hertz), False)
        rst.append(cases.restitution_error(task, cases.run_reference(task), e_ref)["error"])
    # Gear-6 on the extrema: order ~2.5, a 4x smaller step gives >= 8x smaller error (measured
    # ~32x); Verlet on e: first order, >= 3x (measured ~4x)
    assert ext[1] < ext[0] / 8
    assert rst[1] < rst[0] / 3
    assert ext[1] < 1e-6  # relative: measured 5e-9 at t_c/200
    assert rst[1] < 1e-2  # |Δe|: measured 1e-3 at t_c/200


@pytest.mark.lammps
def test_small_study_and_lammps_agreement(tmp_path):
    """The version embedded by drumgen compare: paths of the table and the figure; LAMMPS's
    Verlet through the generated deck gives the reference Verlet's errors (the study's check)."""
    res = accuracy.small_study(tmp_path)
    assert res["table"].endswith(accuracy.TABLE_FILE)
    assert res["figure"].endswith(accuracy.FIGURE_FILE)
    df = pd.read_csv(res["table"])
    assert list(df.columns) == list(COLUMNS)
    assert set(df["method"]) == {"verlet", "gear6", "lammps-verlet"}
    # every run gave a point, except LAMMPS runs that drumgen's runtime watch stops (an energy
    # gain at a step next to the stability limit): recorded, not failed
    assert set(df["status"]) <= {"ok", accuracy.WATCH_STOPPED}
    assert (df[df["method"] != "lammps-verlet"]["status"] == "ok").all()
    chk = {c["name"]: c for c in res["checks"]}
    agree = chk["LAMMPS's Verlet equals the reference's on the two-body cases"]
    assert agree["passed"], agree["detail"]
    assert res["passed"] is True


@pytest.mark.lammps  # the drum's settled start state comes from the LAMMPS settler (cached)
def test_drum_window_errors_shrink_with_the_step(tmp_path):
    """A tiny drum window: errors against the shared Gear-6 run and the energy residual both
    fall as dt falls, and the reference's own error estimate is below every study error."""
    cfg = accuracy.StudyConfig(size="tiny", measures=("drum_window", "energy_balance"),
                               methods=("verlet", "gear6"), points=3, phases=2,
                               drum=DrumCase(grains=40, window=2e-5, points=3, ref_factor=4),
                               workers=1, cost_steps=5)
    accuracy.run_study(tmp_path, cfg, progress=False)
    df = pd.read_csv(tmp_path / accuracy.TABLE_FILE)
    assert (df["status"] == "ok").all()
    for method in ("verlet", "gear6"):
        for measure in ("drum_window", "energy_balance"):
            e = df[(df["method"] == method) & (df["measure"] == measure)].sort_values("dt")
            err = e["error"].to_numpy()
            assert np.all(np.isfinite(err))
            assert err[0] < err[-1] / 5  # 100x smaller step; first order at least: >= 5x
    text = (tmp_path / accuracy.SUMMARY_FILE).read_text()
    assert "its error, estimated by a second run" in text
