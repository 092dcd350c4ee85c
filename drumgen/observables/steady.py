"""Steady means with confidence intervals (block averaging) and Θ against Ω: the fit
Θ − Θ_c = A |Ω|^m (the paper's eq. 14).

Spin-up rule (:func:`steady_slice`): the samples with t < t_0 + ``spinup_s`` are discarded; by
default ``spinup_s`` = :data:`SPINUP_FRACTION` (one quarter) of the recorded time span
t_end − t_0. A run whose transient is longer must pass ``spinup_s``.

Block averaging (:func:`block_average`): the steady samples are cut into ``n_blocks``
(default 8) equal consecutive blocks (the oldest remainder samples are dropped); the mean is
the mean of all kept samples, its standard error s_b/√n_b from the block means' standard
deviation s_b, and the confidence interval mean ± t_{(1+c)/2, n_b−1} · SE (Student t,
default c = 0.95). Blocks must be longer than the correlation time: the lag-1
autocorrelation of the block means is reported (``block_lag1_corr``), and every steady mean
carries the stationarity decision of :mod:`drumgen.observables.stationarity` (equilibration
detection, effective samples, the block means' correlation against its 95 % bound).

Fit (:func:`fit_power_law`): scipy.optimize.curve_fit of Θ = Θ_c + A |Ω|^m, weighted by the
standard errors when all are finite and positive (``absolute_sigma=True``: parameter errors
from the given errors), else unweighted (errors scaled by the residuals). Bounds: A ≥ 0,
0.01 ≤ m ≤ 10. Uncertainties are the square roots of the covariance's diagonal; the 95 %
intervals use Student t with n − 3 degrees of freedom. With fewer than 4 points or fewer
than 3 distinct |Ω| the fit is ``underdetermined`` (the table is still returned; no error).

Log-linear fit (:func:`fit_log_linear`): Θ = a + b log₁₀|Ω|, the m → 0 limit of the power law
(Θ_c + A |Ω|^m → Θ_c + A + A m ln|Ω|), by weighted linear least squares with the same
weighting rule. A sweep whose power-law optimum runs to the bound m = 0.01 has no threshold to
measure; its rise per decade, b (deg per decade of |Ω|; per decade of Fr = Ω² R/g it is b/2),
with its error, is then the number the points do determine. :func:`fit_theta_omega` (and so
:func:`theta_vs_omega`) returns it under the power-law dict's key ``log_linear``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats
from scipy.optimize import curve_fit

from drumgen.observables.base import DrumgenError
from drumgen.observables.stationarity import assess
from drumgen.scene import load_scene

#: Default spin-up: the first quarter of the recorded time span is discarded.
SPINUP_FRACTION = 0.25
#: Default number of blocks of the block average.
N_BLOCKS = 8


def steady_slice(
    time_s: np.ndarray, *, spinup_fraction: float | None = None, spinup_s: float | None = None
) -> slice:
    """The slice of samples after the spin-up (module docstring). ``time_s`` ascending."""
    t = np.asarray(time_s, dtype=float)
    if t.size == 0:
        return slice(0, 0)
    t0 = float(t[0])
    if spinup_s is None:
        frac = SPINUP_FRACTION if spinup_fraction is None else float(spinup_fraction)
        if not 0 <= frac < 1:
            raise DrumgenError(f"spinup_fraction = {frac} (allowed: 0 <= f < 1)")
        spinup_s = frac * (float(t[-1]) - t0)
    elif spinup_s < 0:
        raise DrumgenError(f"spinup_s = {spinup_s} (allowed: >= 0 s)")
    start = int(np.searchsorted(t, t0 + spinup_s - 1e-12 * max(abs(t0), 1.0), side="left"))
    return slice(min(start, t.size - 1), t.size)


def block_average(
    x: np.ndarray, n_blocks: int = N_BLOCKS, confidence: float = 0.95
) -> dict[str, float]:
    """Mean, standard error and Student-t confidence interval of ``x`` by block averaging
    (module docstring). NaN samples are dropped. With fewer samples than blocks each sample
    is a block; with fewer than 2 samples the errors are NaN."""
    f = np.asarray(x, dtype=float)
    f = f[np.isfinite(f)]
    out = {"mean": math.nan, "se": math.nan, "ci_low": math.nan, "ci_high": math.nan,
           "n_samples": int(f.size), "n_blocks": 0, "block_len": 0,
           "block_lag1_corr": math.nan}
    if f.size == 0:
        return out
    out["mean"] = float(np.mean(f))
    nb = min(int(n_blocks), f.size)
    if nb < 2:
        out["n_blocks"] = nb
        return out
    length = f.size // nb
    kept = f[f.size - nb * length :]
    means = kept.reshape(nb, length).mean(axis=1)
    mean = float(np.mean(kept))
    se = float(np.std(means, ddof=1) / math.sqrt(nb))
    half = float(stats.t.ppf(0.5 + confidence / 2.0, nb - 1)) * se
    lag1 = math.nan
    if nb >= 3 and np.std(means) > 0:
        d = means - means.mean()
        lag1 = float(np.dot(d[:-1], d[1:]) / np.dot(d, d))
    out.update(mean=mean, se=se, ci_low=mean - half, ci_high=mean + half, n_blocks=nb,
               block_len=int(length), block_lag1_corr=lag1)
    return out


def steady_mean(
    time_s: np.ndarray,
    values: np.ndarray,
    *,
    spinup_fraction: float | None = None,
    spinup_s: float | None = None,
    n_blocks: int = N_BLOCKS,
    confidence: float = 0.95,
    omega_rad_per_s: float = 0.0,
) -> dict[str, Any]:
    """:func:`block_average` of ``values`` after :func:`steady_slice`; adds ``steady_from_s``
    and the stationarity decision (:func:`drumgen.observables.stationarity.assess`:
    ``stationary``, ``stationarity_reason``, ``equilibrated_from_s``,
    ``statistical_inefficiency``, ``n_effective``, ``turns_kept`` with the drum's
    ``omega_rad_per_s``, ``block_lag1_bound``)."""
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(values, dtype=float)
    sl = steady_slice(t, spinup_fraction=spinup_fraction, spinup_s=spinup_s)
    out: dict[str, Any] = dict(block_average(x[sl], n_blocks, confidence))
    out["steady_from_s"] = float(t[sl][0]) if t[sl].size else math.nan
    out.update(assess(t, x, steady_from_s=out["steady_from_s"],
                      block_lag1_corr=out["block_lag1_corr"], n_blocks=out["n_blocks"],
                      omega_rad_per_s=omega_rad_per_s).as_dict())
    return out


def _power(omega: np.ndarray, theta_c: float, a: float, m: float) -> np.ndarray:
    return theta_c + a * np.power(omega, m)


#: ``curve_fit``'s ftol/xtol/gtol in :func:`fit_power_law` (a few float64 epsilons).
FIT_TOL = 1e-15
#: The bounds of (Θ_c, A, m) in :func:`fit_power_law`.
FIT_LOWER = (-np.inf, 0.0, 0.01)
FIT_UPPER = (np.inf, np.inf, 10.0)


def _fit_points(
    omega: Sequence[float] | np.ndarray,
    theta_deg: Sequence[float] | np.ndarray,
    se_deg: Sequence[float] | np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(|Ω|, Θ, se) as float arrays without the points a fit leaves out (non-finite Θ or Ω,
    Ω = 0)."""
    w = np.abs(np.asarray(omega, dtype=float))
    th = np.asarray(theta_deg, dtype=float)
    ok = np.isfinite(w) & np.isfinite(th) & (w > 0)
    se = None if se_deg is None else np.asarray(se_deg, dtype=float)[ok]
    return w[ok], th[ok], se


def _too_few(w: np.ndarray, n_params: int) -> str:
    """Why ``n_params`` parameters and their errors cannot be fitted to the |Ω| ``w`` (at least
    n_params + 1 points, so that one degree of freedom is left, and n_params distinct |Ω|);
    empty if they can."""
    n_distinct = int(np.unique(w).size)
    if w.size > n_params and n_distinct >= n_params:
        return ""
    return (f"{w.size} points with {n_distinct} distinct |Omega|: a {n_params}-parameter fit "
            f"needs at least {n_params + 1} points and {n_params} distinct |Omega|")


def _weighted(se: np.ndarray | None) -> bool:
    """Whether a fit is weighted: every standard error finite and positive."""
    return se is not None and bool(np.all(np.isfinite(se) & (se > 0)))


def fit_power_law(
    omega: Sequence[float] | np.ndarray,
    theta_deg: Sequence[float] | np.ndarray,
    se_deg: Sequence[float] | np.ndarray | None = None,
) -> dict[str, Any]:
    """Fit Θ = Θ_c + A |Ω|^m (module docstring). Returns ``status`` (``ok``,
    ``underdetermined``, ``failed``, ``at_bound``: a parameter ended on its bound, m ∈ [0.01, 10]
    or A ≥ 0), ``theta_c_deg``, ``A_deg``, ``m`` and their ``*_err``
    (1 σ) and ``*_ci95`` half-widths, ``chi2_red``, ``n_points``, ``dof``, ``weighted``,
    ``message``. Points with a non-finite Θ or Ω = 0 are left out.
    ``A_deg`` has units deg/(rad/s)^m."""
    w, th, se = _fit_points(omega, theta_deg, se_deg)
    out: dict[str, Any] = {"status": "underdetermined", "n_points": int(w.size),
                           "dof": max(int(w.size) - 3, 0), "weighted": False, "message": ""}
    for key in ("theta_c_deg", "A_deg", "m"):
        out[key] = out[key + "_err"] = out[key + "_ci95"] = math.nan
    out["chi2_red"] = math.nan
    if short := _too_few(w, 3):
        out["message"] = short
        return out
    weighted = _weighted(se)
    sigma = se if weighted else None
    # start: a straight line through the points (m = 1)
    slope, intercept = np.polyfit(w, th, 1)
    p0 = [float(intercept), max(float(slope), 1e-12), 1.0]
    try:
        popt, pcov = curve_fit(
            _power, w, th, p0=p0, sigma=sigma, absolute_sigma=weighted,
            bounds=(FIT_LOWER, FIT_UPPER), maxfev=20000,
            # converged to round-off, not to scipy's default 1.5e-8: the optimum then does not
            # depend on the optimizer's path, which changes between scipy releases (seen: A
            # moved by 3e-7 relative from one release to the next at the default tolerances)
            ftol=FIT_TOL, xtol=FIT_TOL, gtol=FIT_TOL,
        )
    except (RuntimeError, ValueError) as exc:
        out.update(status="failed", message=str(exc).splitlines()[0])
        return out
    err = np.sqrt(np.diag(pcov)) if np.all(np.isfinite(pcov)) else np.full(3, math.nan)
    dof = w.size - 3
    resid = th - _power(w, *popt)
    chi2 = float(np.sum((resid / se) ** 2)) if weighted else float(np.sum(resid**2))
    tq = float(stats.t.ppf(0.975, dof))
    for k, key in enumerate(("theta_c_deg", "A_deg", "m")):
        out[key] = float(popt[k])
        out[key + "_err"] = float(err[k])
        out[key + "_ci95"] = float(tq * err[k])
    out.update(status="ok" if np.all(np.isfinite(err)) else "underdetermined",
               chi2_red=chi2 / dof, weighted=weighted, dof=dof)
    if out["status"] != "ok":
        out["message"] = "covariance not finite (parameters not identifiable from these points)"
    on_bound = _on_bound(popt)
    if on_bound:
        hint = (" (m -> 0 is the log-linear limit Theta_c + A + A m ln|Omega|)"
                if ("m", FIT_LOWER[2]) in on_bound else "")
        names = ", ".join(f"{name} = {bound:g}" for name, bound in on_bound)
        out.update(status="at_bound", message=(
            f"{names} ended on its bound: the optimum lies outside the fit's range, so the "
            f"errors are not meaningful{hint}"))
    return out


def fit_log_linear(
    omega: Sequence[float] | np.ndarray,
    theta_deg: Sequence[float] | np.ndarray,
    se_deg: Sequence[float] | np.ndarray | None = None,
) -> dict[str, Any]:
    """Fit Θ = a + b log₁₀|Ω| (module docstring) by linear least squares.

    Weighted by 1/se² when every ``se_deg`` is finite and positive (covariance (XᵀWX)⁻¹, the
    errors taken as given), else unweighted (covariance scaled by χ²/dof). Returns ``status``
    (``ok``; ``underdetermined`` with fewer than 3 points or 2 distinct |Ω|, where no error can
    be estimated), ``intercept_deg`` (a: Θ at |Ω| = 1 rad/s), ``slope_deg_per_decade`` (b, deg
    per decade of |Ω|), their ``*_err`` (1 σ) and ``*_ci95`` half-widths (Student t, n − 2
    degrees of freedom), ``chi2_red``, ``n_points``, ``dof``, ``weighted``, ``model``,
    ``message``. Points with a non-finite Θ or Ω = 0 are left out."""
    w, th, se = _fit_points(omega, theta_deg, se_deg)
    out: dict[str, Any] = {"status": "underdetermined", "model": "Theta = a + b log10|Omega|",
                           "n_points": int(w.size), "dof": max(int(w.size) - 2, 0),
                           "weighted": False, "message": "", "chi2_red": math.nan}
    for key in ("intercept_deg", "slope_deg_per_decade"):
        out[key] = out[key + "_err"] = out[key + "_ci95"] = math.nan
    if short := _too_few(w, 2):
        out["message"] = short
        return out
    weighted = _weighted(se)
    sigma = se if weighted else np.ones_like(th)
    design = np.column_stack([np.ones_like(w), np.log10(w)]) / sigma[:, None]
    coef, *_ = np.linalg.lstsq(design, th / sigma, rcond=None)
    dof = w.size - 2
    chi2 = float(np.sum((th / sigma - design @ coef) ** 2))
    cov = np.linalg.inv(design.T @ design)
    if not weighted:
        cov = cov * chi2 / dof
    err = np.sqrt(np.diag(cov))
    tq = float(stats.t.ppf(0.975, dof))
    for k, key in enumerate(("intercept_deg", "slope_deg_per_decade")):
        out[key] = float(coef[k])
        out[key + "_err"] = float(err[k])
        out[key + "_ci95"] = float(tq * err[k])
    out.update(status="ok", chi2_red=chi2 / dof, weighted=weighted, dof=dof)
    return out


def fit_theta_omega(
    omega: Sequence[float] | np.ndarray,
    theta_deg: Sequence[float] | np.ndarray,
    se_deg: Sequence[float] | np.ndarray | None = None,
) -> dict[str, Any]:
    """Both fits of Θ against Ω: :func:`fit_power_law`'s dict, with :func:`fit_log_linear`'s
    under ``log_linear``."""
    fit = fit_power_law(omega, theta_deg, se_deg)
    fit["log_linear"] = fit_log_linear(omega, theta_deg, se_deg)
    return fit


def _on_bound(popt: np.ndarray) -> list[tuple[str, float]]:
    """(name, bound) of each fitted parameter that sits on a finite bound (relative 1e-9, far
    above the optimiser's 1e-15 tolerance and far below any distance an interior optimum keeps);
    empty if none."""
    return [(name, bound)
            for name, value, lo, hi in zip(("Theta_c", "A", "m"), popt, FIT_LOWER, FIT_UPPER,
                                           strict=True)
            for bound in (lo, hi)
            if np.isfinite(bound) and abs(value - bound) <= 1e-9 * max(abs(bound), 1.0)]


#: The stationarity columns of :func:`theta_vs_omega`'s table (and so of ``sweep.csv``).
STATIONARITY_COLS = ("stationary", "stationarity_reason", "equilibrated_from_s",
                     "statistical_inefficiency", "n_effective", "turns_kept",
                     "block_lag1_bound")

RunSeries = tuple[float, Sequence[float] | np.ndarray, Sequence[float] | np.ndarray]


def theta_vs_omega(
    runs: pd.DataFrame | Iterable[RunSeries | Mapping[str, Any]],
    *,
    spinup_fraction: float | None = None,
    spinup_s: float | None = None,
    n_blocks: int = N_BLOCKS,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Steady Θ per run and the power-law fit.

    ``runs``: a long DataFrame with ``omega_rad_per_s``, ``time_s``, ``theta_deg`` (and
    ``run`` naming each run; without it each Ω is one run), or an iterable of
    ``(omega, time_s, theta_deg)`` or mappings with those keys (and optional ``run``).
    Returns (table, fit): one row per run with ``run``, ``omega_rad_per_s``,
    ``theta_mean_deg``, ``theta_se_deg``, ``theta_ci_low_deg``, ``theta_ci_high_deg``,
    ``n_samples``, ``n_blocks``, ``block_lag1_corr``, ``steady_from_s`` and the
    :data:`STATIONARITY_COLS`, sorted by |Ω|; and :func:`fit_theta_omega`'s dict over the
    stationary runs only, with ``left_out_not_stationary`` (each other run and its reason)."""
    series: list[tuple[str, float, np.ndarray, np.ndarray]] = []
    if isinstance(runs, pd.DataFrame):
        need = {"omega_rad_per_s", "time_s", "theta_deg"}
        missing = need - set(runs.columns)
        if missing:
            raise DrumgenError(f"theta_vs_omega: columns missing: {sorted(missing)}")
        key = "run" if "run" in runs.columns else "omega_rad_per_s"
        for name, grp in runs.groupby(key, sort=False):
            g = grp.sort_values("time_s")
            series.append((str(name), float(g["omega_rad_per_s"].iloc[0]),
                           g["time_s"].to_numpy(float), g["theta_deg"].to_numpy(float)))
    else:
        for k, item in enumerate(runs):
            if isinstance(item, Mapping):
                om, t, th = item["omega_rad_per_s"], item["time_s"], item["theta_deg"]
                name = str(item.get("run", k))
            else:
                om, t, th = item
                name = str(k)
            series.append((name, float(om), np.asarray(t, float), np.asarray(th, float)))
    rows = []
    for name, om, t, th in series:
        st = steady_mean(t, th, spinup_fraction=spinup_fraction, spinup_s=spinup_s,
                         n_blocks=n_blocks, omega_rad_per_s=om)
        rows.append({
            "run": name, "omega_rad_per_s": om, "theta_mean_deg": st["mean"],
            "theta_se_deg": st["se"], "theta_ci_low_deg": st["ci_low"],
            "theta_ci_high_deg": st["ci_high"], "n_samples": st["n_samples"],
            "n_blocks": st["n_blocks"], "block_lag1_corr": st["block_lag1_corr"],
            "steady_from_s": st["steady_from_s"],
            **{k: st[k] for k in STATIONARITY_COLS},
        })
    cols = ["run", "omega_rad_per_s", "theta_mean_deg", "theta_se_deg", "theta_ci_low_deg",
            "theta_ci_high_deg", "n_samples", "n_blocks", "block_lag1_corr", "steady_from_s",
            *STATIONARITY_COLS]
    table = pd.DataFrame(rows, columns=cols)
    if len(table):
        table = table.iloc[np.argsort(np.abs(table["omega_rad_per_s"].to_numpy()),
                                      kind="stable")].reset_index(drop=True)
    fit_rows = table[table["stationary"].astype(bool)] if len(table) else table
    fit = dict(fit_theta_omega(fit_rows["omega_rad_per_s"], fit_rows["theta_mean_deg"],
                               fit_rows["theta_se_deg"]))
    fit["left_out_not_stationary"] = [
        {"run": r["run"], "reason": r["stationarity_reason"]}
        for r in table.to_dict("records") if not r["stationary"]]
    return table, fit


def runs_from_dirs(run_dirs: Iterable[str | Path]) -> pd.DataFrame:
    """The long table for :func:`theta_vs_omega` from run directories that ``observe`` has
    processed: Ω from ``DIR/scene.toml``, Θ(t) from ``DIR/observables.csv``."""
    parts = []
    for d in run_dirs:
        d = Path(d)
        csv = d / "observables.csv"
        if not csv.is_file():
            raise DrumgenError(f"{csv}: missing (run `drumgen observe {d}` first)")
        df = pd.read_csv(csv)
        if "theta_deg" not in df.columns:
            raise DrumgenError(f"{csv}: no theta_deg column (observe with theta)")
        scene = load_scene(d / "scene.toml")
        parts.append(pd.DataFrame({"run": str(d), "omega_rad_per_s": scene.drum.omega,
                                   "time_s": df["time_s"], "theta_deg": df["theta_deg"]}))
    if not parts:
        return pd.DataFrame(columns=["run", "omega_rad_per_s", "time_s", "theta_deg"])
    return pd.concat(parts, ignore_index=True)


def fit_to_json(fit: Mapping[str, Any]) -> str:
    """The fit dict as JSON with NaN written as null."""
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in fit.items()}
    return json.dumps(clean, indent=2, sort_keys=True)
