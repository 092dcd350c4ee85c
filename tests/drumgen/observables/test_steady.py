"""Steady means by block averaging and the fit Θ − Θ_c = A Ω^m on synthetic data with a
known answer (power laws with known exponent and noise)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from drumgen.observables.steady import (
    block_average,
    fit_log_linear,
    fit_power_law,
    steady_mean,
    steady_slice,
    theta_vs_omega,
)

OMEGAS = np.array([0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0])  # rad/s
THETA_C, AMP, M = 8.0, 20.0, 0.8  # deg, deg/(rad/s)^m, 1


def test_spinup_rule_discards_the_first_quarter():
    t = np.arange(101) * 0.5  # 0 .. 50 s
    sl = steady_slice(t)
    assert t[sl][0] == 12.5  # t0 + (50 - 0)/4
    assert t[steady_slice(t, spinup_s=3.0)][0] == 3.0
    assert t[steady_slice(t, spinup_fraction=0.0)][0] == 0.0


def test_block_average_of_known_blocks():
    # 8 blocks of constant values 0..7: mean 3.5, SE = sd(0..7)/sqrt 8 exactly
    x = np.repeat(np.arange(8.0), 5)
    b = block_average(x, n_blocks=8)
    assert b["mean"] == 3.5
    se = np.std(np.arange(8.0), ddof=1) / math.sqrt(8)
    assert b["se"] == pytest.approx(se, rel=1e-14)
    from scipy import stats

    assert b["ci_high"] - b["mean"] == pytest.approx(stats.t.ppf(0.975, 7) * se, rel=1e-14)
    assert b["n_blocks"] == 8
    assert b["block_len"] == 5


def test_block_average_interval_covers_the_true_mean_at_its_rate():
    # AR(1) noise (correlation time ~10 samples) about 2.0: over 200 independent series
    # the 95 % interval must cover 2.0 in about 95 % of them. Blocks of 250 samples are
    # 25 correlation times, so the block means are nearly independent. Bound [0.88, 0.99]:
    # binomial sd of the coverage at n = 200 is 1.5 %, so the bounds are > 4 sd from 0.95.
    rng = np.random.default_rng(5)
    phi, covered = 0.9, 0
    for _ in range(200):
        e = rng.standard_normal(2000)
        x = np.empty_like(e)
        x[0] = e[0] / math.sqrt(1 - phi**2)
        for k in range(1, e.size):
            x[k] = phi * x[k - 1] + e[k]
        b = block_average(2.0 + x, n_blocks=8)
        covered += b["ci_low"] <= 2.0 <= b["ci_high"]
    assert 0.88 <= covered / 200 <= 0.99


def series(omega, rng, n=400, sd=0.5):
    """Θ(t) of one run: a spin-up transient over the first 10 % and noise of sd deg."""
    t = np.linspace(0.0, 40.0, n)
    steady = THETA_C + AMP * abs(omega) ** M
    spin = np.where(t < 4.0, -steady * (1 - t / 4.0), 0.0)
    return t, steady + spin + sd * rng.standard_normal(n)


def test_theta_vs_omega_recovers_the_exponent():
    rng = np.random.default_rng(7)
    runs = [(om, *series(om, rng)) for om in -OMEGAS]  # clockwise drums: |Ω| is used
    table, fit = theta_vs_omega(runs)
    assert list(table["omega_rad_per_s"]) == list(-OMEGAS)
    # steady means: the spin-up (first 10 %) is inside the discarded quarter
    want = THETA_C + AMP * OMEGAS**M
    se = table["theta_se_deg"].to_numpy()
    assert np.all(np.abs(table["theta_mean_deg"] - want) < 4 * se)
    assert fit["status"] == "ok"
    assert fit["weighted"]
    # the truth within 3 of the fit's standard errors (a 99.7 % statement for a fixed seed)
    assert abs(fit["m"] - M) < 3 * fit["m_err"]
    assert abs(fit["theta_c_deg"] - THETA_C) < 3 * fit["theta_c_deg_err"]
    assert fit["m_err"] < 0.1  # and the data constrain m usefully


def test_fit_interval_coverage():
    # The 1-sigma errors of the weighted fit are honest: over 150 noisy draws the truth lies
    # within ±1.96 m_err in 95 % of them. Bounds [0.85, 1.0]: binomial sd 1.8 % at n = 150,
    # and the linearised covariance is only asymptotically exact.
    rng = np.random.default_rng(9)
    sd = 0.3 * np.ones(OMEGAS.size)
    hits = 0
    for _ in range(150):
        th = THETA_C + AMP * OMEGAS**M + sd * rng.standard_normal(OMEGAS.size)
        fit = fit_power_law(OMEGAS, th, sd)
        assert fit["status"] == "ok"
        hits += abs(fit["m"] - M) <= 1.96 * fit["m_err"]
    assert 0.85 <= hits / 150 <= 1.0


def test_unweighted_fit_without_errors():
    th = THETA_C + AMP * OMEGAS**M
    fit = fit_power_law(OMEGAS, th)
    assert not fit["weighted"]
    # noise-free data: the optimiser's tolerance (~1e-8 relative) sets the agreement
    assert fit["m"] == pytest.approx(M, rel=1e-5)
    assert fit["theta_c_deg"] == pytest.approx(THETA_C, rel=1e-5)


@pytest.mark.parametrize("omegas", [[0.1, 0.2, 0.3], [0.1, 0.1, 0.2, 0.2]])
def test_too_few_points_are_underdetermined_not_an_error(omegas):
    rng = np.random.default_rng(1)
    runs = pd.concat([
        pd.DataFrame({"run": f"r{k}", "omega_rad_per_s": om, "time_s": t, "theta_deg": th})
        for k, om in enumerate(omegas) for t, th in [series(om, rng)]
    ])
    table, fit = theta_vs_omega(runs)
    assert len(table) == len(omegas)
    assert table["theta_mean_deg"].notna().all()
    assert fit["status"] == "underdetermined"
    assert math.isnan(fit["m"])
    assert fit["message"]


def test_steady_mean_reports_where_it_starts():
    t = np.linspace(0, 10, 11)
    st = steady_mean(t, t)
    assert st["steady_from_s"] == 3.0  # first sample at or after 2.5 s
    assert st["mean"] == pytest.approx(np.mean(t[3:]), rel=1e-15)


def test_log_linear_data_end_on_the_m_bound():
    # Θ exactly linear in ln Ω has no power-law threshold: the optimum is m -> 0, so the fit
    # must end on m's lower bound and say so instead of reporting errors as if it were ok.
    w = np.array([0.11, 0.175, 0.278, 0.443, 0.700, 1.107])
    th = 22.0 + 2.1 * np.log(w)
    fit = fit_power_law(w, th, np.full(w.size, 0.05))
    assert fit["status"] == "at_bound"
    # on the bound: _on_bound's 1e-9 relative, well inside approx's default 1e-6
    assert fit["m"] == pytest.approx(0.01)
    assert "m = 0.01" in fit["message"]


def test_log_linear_fit_recovers_the_slope_where_the_power_law_ends_on_its_bound():
    # the same log-linear data: the power law cannot measure them, the log-linear fit does,
    # exactly (noise-free; float64 round-off of a 2-parameter least squares, 1e-12 relative)
    w = np.array([0.11, 0.175, 0.278, 0.443, 0.700, 1.107])
    th = 22.0 + 4.8 * np.log10(w)
    fit = fit_log_linear(w, th, np.full(w.size, 0.05))
    assert fit["status"] == "ok"
    assert fit["weighted"]
    assert fit["dof"] == 4
    assert fit["slope_deg_per_decade"] == pytest.approx(4.8, rel=1e-12)
    assert fit["intercept_deg"] == pytest.approx(22.0, rel=1e-12)
    assert fit["chi2_red"] < 1e-20  # residuals at round-off (1e-14 deg) over se = 0.05 deg
    # weighted errors are the given ones propagated: sd(b) = se / sqrt(sum (x - x̄)^2)
    x = np.log10(w)
    assert fit["slope_deg_per_decade_err"] == pytest.approx(
        0.05 / np.sqrt(np.sum((x - x.mean()) ** 2)), rel=1e-12)


def test_theta_vs_omega_reports_the_log_linear_fit():
    rng = np.random.default_rng(4)
    runs = pd.concat([
        pd.DataFrame({"run": f"r{k}", "omega_rad_per_s": om, "time_s": t, "theta_deg": th})
        for k, om in enumerate(OMEGAS) for t, th in [series(om, rng)]
    ])
    table, fit = theta_vs_omega(runs)
    lin = fit["log_linear"]
    assert lin["status"] == "ok"
    assert lin["n_points"] == len(table)
    direct = fit_log_linear(table["omega_rad_per_s"], table["theta_mean_deg"],
                            table["theta_se_deg"])
    assert lin == direct


def test_log_linear_interval_coverage():
    # 95 % intervals of the slope cover the truth in 95 % of noisy draws (weighted, errors
    # known: the linear estimator is exactly normal). Bounds [0.91, 0.99]: ±4 binomial sd
    # (0.97 % at n = 500; a false failure about once in 10⁴ seeds).
    rng = np.random.default_rng(12)
    w = np.array([0.11, 0.175, 0.278, 0.443, 0.700, 1.107])
    sd = np.full(w.size, 0.3)
    hits = 0
    for _ in range(500):
        th = 20.0 + 3.0 * np.log10(w) + sd * rng.standard_normal(w.size)
        fit = fit_log_linear(w, th, sd)
        hits += abs(fit["slope_deg_per_decade"] - 3.0) <= 1.96 * fit["slope_deg_per_decade_err"]
    assert 0.91 <= hits / 500 <= 0.99


@pytest.mark.parametrize("omegas", [[0.1, 0.2], [0.1, 0.1, 0.1]])
def test_log_linear_needs_three_points_and_two_omegas(omegas):
    fit = fit_log_linear(omegas, np.ones(len(omegas)))
    assert fit["status"] == "underdetermined"
    assert math.isnan(fit["slope_deg_per_decade"])
    assert fit["message"]


def test_unweighted_log_linear_scales_errors_by_the_residuals():
    rng = np.random.default_rng(5)
    w = np.geomspace(0.1, 1.0, 6)
    th = 20.0 + 3.0 * np.log10(w) + 0.2 * rng.standard_normal(w.size)
    fit = fit_log_linear(w, th)
    assert not fit["weighted"]
    x = np.log10(w)
    b, a = np.polyfit(x, th, 1)
    resid = th - (a + b * x)
    s2 = np.sum(resid**2) / (w.size - 2)
    # the textbook formulas; round-off of both computations, 1e-10 relative
    assert fit["slope_deg_per_decade"] == pytest.approx(b, rel=1e-10)
    assert fit["slope_deg_per_decade_err"] == pytest.approx(
        np.sqrt(s2 / np.sum((x - x.mean()) ** 2)), rel=1e-10)
