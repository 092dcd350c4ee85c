"""Fits, checks and the words of the work-precision study's summary (from its table).

Observed orders are fitted (:func:`drumgen.bench.accuracy_fit.fit_order`) over each method's
asymptotic range: dt ≤ t_contact / FIT_CONTACT_FRACTION and dt ≤ FIT_CRIT_FRACTION dt_crit, with
errors above the measure's floor (:data:`FLOORS`; for the drum window also 10× the reference
run's own error). The findings compare the study's numbers with what was measured before it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from drumgen.bench import accuracy_cases as cases
from drumgen.bench import accuracy_drum as drum
from drumgen.bench.accuracy_cost import N_COST
from drumgen.bench.accuracy_fit import OrderFit, fit_order, fit_range_mask

if TYPE_CHECKING:
    from drumgen.bench.accuracy_config import StudyConfig

#: Fit range: dt ≤ t_contact / FIT_CONTACT_FRACTION and dt ≤ FIT_CRIT_FRACTION dt_crit (the dt
#: guard's warning fraction: above it a step is stable but not in its asymptotic range).
FIT_CONTACT_FRACTION = 40.0
FIT_CRIT_FRACTION = 0.5

#: Error floors below which a point measures round-off, not the method. Positions of 1 mm:
#: an ulp is 2.2e-19 m and ~1e4-1e5 steps accumulate ~1e-17 m; 1e-15 m leaves a factor 100.
#: Relative quantities (t_c, δ_max, e, energy residual) from sums of ~1e4 terms: ~1e-14.
FLOORS = {"impact_position": 1e-15, "impact_extrema": 1e-12, "restitution": 1e-12,
          "drum_window": 1e-15, "energy_balance": 1e-12}

#: The study's check: Verlet's order on impact_position over dt ≤ t_c/40 is 2 ± 0.3.
VERLET_ORDER, VERLET_ORDER_TOL = 2.0, 0.3

#: LAMMPS's Verlet and the reference's run the same arithmetic up to the Hertz prefactor's
#: operation order (K √(R_eff ξ) ξ against Y ξ^{3/2}: an ulp per force evaluation); over ≤ 2e3
#: steps that moves an error of ≥ 1e-12 (in the measure's unit) by far less than 1e-6 of itself.
LAMMPS_AGREEMENT_REL = 1e-6


# --------------------------------------------------------------------------------------
# Fits, checks and the words of the summary
# --------------------------------------------------------------------------------------


def fit_points(df: pd.DataFrame, method: str, measure: str,
               ref_error: float = math.nan) -> tuple[np.ndarray, np.ndarray]:
    """(dt, error) of the points a fit of (method, measure) uses (see FIT_* and FLOORS)."""
    sub = df[(df["method"] == method) & (df["measure"] == measure) & (df["status"] == "ok")]
    if sub.empty:
        return np.zeros(0), np.zeros(0)
    dt = sub["dt"].to_numpy(float)
    err = sub["error"].to_numpy(float)
    floor = FLOORS[measure]
    if measure == "drum_window" and math.isfinite(ref_error):
        floor = max(floor, 10.0 * ref_error)
    dt_max = min(float(sub["t_contact"].iloc[0]) / FIT_CONTACT_FRACTION,
                 FIT_CRIT_FRACTION * float(sub["dt_crit"].iloc[0]))
    mask = fit_range_mask(dt, err, dt_max=dt_max, floor=floor)
    return dt[mask], err[mask]


def fit_all(df: pd.DataFrame, ref_error: float) -> dict[tuple[str, str], OrderFit]:
    """The order fit of every (method, measure) with at least 3 points in its range."""
    out: dict[tuple[str, str], OrderFit] = {}
    if df.empty:
        return out
    for (method, measure), _ in df.groupby(["method", "measure"]):
        dt, err = fit_points(df, method, measure, ref_error)
        if dt.size >= 3:
            out[(method, measure)] = fit_order(dt, err)
    return out


def run_checks(df: pd.DataFrame, fits: dict[tuple[str, str], OrderFit],
            failures: list[str]) -> list[dict[str, Any]]:
    checks = []
    f = fits.get(("verlet", "impact_position"))
    if f is not None:
        checks.append({"name": "velocity Verlet's order on impact_position (dt <= t_c/40)",
                       "value": f.order, "expected": VERLET_ORDER, "tolerance": VERLET_ORDER_TOL,
                       "passed": f.consistent_with(VERLET_ORDER, VERLET_ORDER_TOL),
                       "counts": True,
                       "detail": f"{f.describe()}, expected {VERLET_ORDER} ± {VERLET_ORDER_TOL}"})
    checks.append({"name": "every run completed", "value": len(failures), "passed": not failures,
                   "counts": True, "detail": "no failed run" if not failures else
                   f"{len(failures)} failed, first: {failures[0]}"})
    worst = _lammps_agreement(df)
    if worst is not None:
        checks.append({"name": "LAMMPS's Verlet equals the reference's on the two-body cases",
                       "value": worst, "tolerance": LAMMPS_AGREEMENT_REL,
                       "passed": worst <= LAMMPS_AGREEMENT_REL, "counts": True,
                       "detail": f"largest relative difference of the errors at the same dt "
                                 f"{worst:.2e} (tolerance {LAMMPS_AGREEMENT_REL:g}: same "
                                 "arithmetic up to the Hertz prefactor's operation order)"})
    return checks


def _lammps_agreement(df: pd.DataFrame) -> float | None:
    worst = None
    for measure in ("impact_position", "impact_extrema", "restitution"):
        a = df[(df["method"] == "verlet") & (df["measure"] == measure) & (df["status"] == "ok")]
        b = df[(df["method"] == "lammps-verlet") & (df["measure"] == measure)
               & (df["status"] == "ok")]
        if a.empty or b.empty:
            continue
        m = a.merge(b, on="steps", suffixes=("_v", "_l"))
        ev, el = m["error_v"].to_numpy(float), m["error_l"].to_numpy(float)
        ok = np.isfinite(ev) & np.isfinite(el) & (ev > FLOORS[measure])
        if ok.any():
            rel = float(np.max(np.abs(el[ok] - ev[ok]) / ev[ok]))
            worst = rel if worst is None else max(worst, rel)
    return worst


def _interp_error(df: pd.DataFrame, method: str, measure: str, dt: float) -> float:
    """The measured error of ``method`` at ``dt`` by log-log interpolation (NaN outside)."""
    sub = df[(df["method"] == method) & (df["measure"] == measure) & (df["status"] == "ok")]
    sub = sub[np.isfinite(sub["error"].astype(float)) & (sub["error"].astype(float) > 0)]
    if len(sub) < 2:
        return math.nan
    sub = sub.sort_values("dt")
    x, y = np.log(sub["dt"].to_numpy(float)), np.log(sub["error"].to_numpy(float))
    lx = math.log(dt)
    if lx < x[0] or lx > x[-1]:
        return math.nan
    return float(np.exp(np.interp(lx, x, y)))


def summary_info(cfg: StudyConfig, cost: dict[str, float], info_cases: dict[str, Any],
          fits: dict[tuple[str, str], OrderFit], df: pd.DataFrame, checks: list[dict[str, Any]],
          e_ref: float, ref_error: float, lammps_floor: float, version: str,
          lammps_version: str) -> dict[str, Any]:
    notes = [
        f"Two-body parameter set (declared; the reference's collision tests): R = 1 mm, "
        f"ρ = 2500 kg/m³, sphere mass, Y = 1e4 N/m^1.5 (the paper's law), v = 0.1 m/s; "
        f"δ_max = {cases.IMPACT.delta_max:.4g} m, t_c = {cases.IMPACT.t_hertz:.4g} s. Each run "
        f"holds {cfg.phases} pairs whose contacts start at k/{cfg.phases} of a step; errors are "
        "RMS over them (error_min/error_max in the table: the onset phase matters).",
    ]
    if "restitution" in info_cases:
        notes.append(f"restitution: γ_N = 1.5e3 1/s, normal force floored at 0; "
                     f"e_ODE = {e_ref:.10f} (0.2 < e < 0.9).")
    if "drum" in info_cases and cfg.drum is not None:
        d = info_cases["drum"]
        ref = d.get("reference", {})
        notes.append(
            f"drum: {cfg.drum.grains} spheres of the `small` preset's paper law in a drum of "
            f"R = {drum.drum_scene(cfg.drum.grains).drum.radius * 1e3:.2f} mm at Fr = "
            f"{drum.FROUDE}, from the settled state, window {cfg.drum.window * 1e3:g} ms "
            f"(inside tier 3's 1000 steps of 2e-6 s of agreement to 1e-12 R̄: shorter than the "
            f"divergence horizon). Reference: Gear-6, {ref.get('steps')} steps of "
            f"{ref.get('dt', math.nan):.3g} s ({cfg.drum.ref_factor}× below the smallest study "
            f"step); its error, estimated by a second run at twice that step, is "
            f"{ref_error:.2e} m = {ref_error / 1e-3:.1e} R̄ (fits use points above 10× that).")
        if math.isfinite(lammps_floor):
            notes.append(
                f"drum, lammps-verlet: the deck's law differs from the paper's (torque arm "
                f"R − ξ/2, one K for two mean grains, the wall's finite-difference velocity), so "
                f"its drum-window error stays ≥ {lammps_floor:.2e} m at every dt (status `law "
                f"differs`, not fitted): below that, a smaller LAMMPS step buys nothing for "
                f"the paper's model.")
    findings = _findings(df, fits, info_cases, cfg)
    not_run = []
    stopped = df[df["status"] == "stopped by watch"] if "status" in df else df.iloc[0:0]
    for _, r in stopped.drop_duplicates(["method", "case", "dt"]).iterrows():
        why = str(r["note"]).split("watch: ", 1)[-1]
        not_run.append(f"{r['method']} on {r['case']} at dt = {r['dt']:.3g} s "
                       f"(dt/dt_crit = {r['dt_over_dt_crit']:.2f}): stopped by drumgen's runtime "
                       f"watch, as `drumgen run` would be ({why}); the reference's runs have no "
                       "watch here, so their point at this dt is in the table.")
    if "lammps-verlet" in cfg.methods and "energy_balance" in cfg.measures:
        not_run.append("lammps-verlet × energy_balance: the LAMMPS deck keeps no energy ledger "
                       "(rows with status `not run`).")
    return {"size": cfg.size, "workers": cfg.workers,
            "versions": {"drumgen": version, "lammps": lammps_version},
            "cost_per_particle_step_s": cost, "n_cost": N_COST, "cases": info_cases,
            "case_notes": notes, "order_notes": [], "checks": checks, "findings": findings,
            "not_run": not_run}


def _equal_dt_ratio(df: pd.DataFrame, measure: str, a: str, b: str) -> tuple[float, float]:
    """(dt, error_a / error_b) at the geometric middle of the dt range both methods cover."""
    def span(m: str) -> tuple[float, float]:
        sub = df[(df["measure"] == measure) & (df["method"] == m) & (df["status"] == "ok")]
        if sub.empty:
            return math.nan, math.nan
        return float(sub["dt"].min()), float(sub["dt"].max())

    (a0, a1), (b0, b1) = span(a), span(b)
    lo, hi = max(a0, b0), min(a1, b1)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        return math.nan, math.nan
    dt = math.sqrt(lo * hi)
    return dt, _interp_error(df, a, measure, dt) / _interp_error(df, b, measure, dt)


def _spread(df: pd.DataFrame, method: str) -> float:
    sub = df[(df["measure"] == "impact_position") & (df["status"] == "ok")
             & (df["method"] == method)]
    if sub.empty:
        return math.nan
    return float(np.nanmax((sub["error_max"] / sub["error_min"]).replace([np.inf], np.nan)))


def _findings(df: pd.DataFrame, fits: dict[tuple[str, str], OrderFit],
              info_cases: dict[str, Any], cfg: StudyConfig) -> list[str]:
    out = []
    f = fits.get(("verlet", "impact_position"))
    if f is not None:
        verdict = "reproduced" if abs(f.order - 2.0) <= VERLET_ORDER_TOL else "refuted"
        out.append(f"Verlet's order on impact_position: before 2.0; here {f.describe()} "
                   f"({verdict}).")
    gears = [(m, fits.get((m, "impact_position"))) for m in ("gear4", "gear5", "gear6")]
    gears = [(m, g) for m, g in gears if g is not None]
    if gears:
        inside = all(2.2 - 2 * g.stderr <= g.order <= 2.7 + 2 * g.stderr for _, g in gears)
        txt = ", ".join(f"{m} {g.order:.2f} ± {g.stderr:.2f}" for m, g in gears)
        verdict = "reproduced: each within 2 SE of 2.2–2.7" if inside else "refuted"
        out.append(f"Gear orders on impact_position: before ≈ 2.2–2.7 (the ξ^(3/2) onset caps "
                   f"them); here {txt} ({verdict}).")
    if "impact" in info_cases and "impact_position" in cfg.measures:
        tc = info_cases["impact"]["t_contact"]
        ratios = []
        fv = fits.get(("verlet", "impact_position"))
        for m in ("gear4", "gear5", "gear6"):
            fg = fits.get((m, "impact_position"))
            if fv is None or fg is None:
                continue
            parts = [f"{float(fv.predict(tc / k) / fg.predict(tc / k)):.1f}× at t_c/{k:g}"
                     for k in (40.0, 100.0, 200.0)]
            if fg.order > fv.order:
                # ratio(dt) = exp(cv − cg) dt^(pv − pg) = 100
                dt100 = math.exp((math.log(100.0) - (fv.log_constant - fg.log_constant))
                                 / (fv.order - fg.order))
                parts.append(f"100× at t_c/{tc / dt100:.0f}")
            ratios.append(f"{m}: " + ", ".join(parts))
        if ratios:
            out.append("Error of Verlet over Gear's at equal dt on impact_position, from the "
                       "fits (before: ≈ 100×): " + "; ".join(ratios) + ". The ratio grows "
                       "like dt^(p_Verlet − p_Gear).")
        sub = df[(df["measure"] == "impact_position") & (df["status"] == "ok")
                 & df["method"].str.startswith("gear")]
        if not sub.empty:
            spread = (sub["error_max"] / sub["error_min"]).replace([np.inf], np.nan)
            out.append(f"The contact-onset phase matters: for Gear, the worst onset phase's "
                       f"error is up to {np.nanmax(spread):.0f}× the best's at the same dt "
                       f"(median {np.nanmedian(spread):.0f}×; Verlet: "
                       f"{_spread(df, 'verlet'):.1f}×), so single-phase comparisons scatter; "
                       "the table's errors are RMS over the phases.")
    for meas in ("restitution", "drum_window"):
        parts = [f"{m} {fits[(m, meas)].order:.2f} ± {fits[(m, meas)].stderr:.2f}"
                 for m in ("verlet", "lammps-verlet", "gear4", "gear5", "gear6")
                 if (m, meas) in fits]
        if parts:
            v = fits.get(("verlet", meas))
            verdict = ""
            if v is not None:
                verdict = (" — Verlet first order with velocity-dependent forces: "
                           + ("reproduced" if abs(v.order - 1.0) <= 0.3 else "refuted"))
            out.append(f"Orders on {meas} (velocity-dependent forces): " + ", ".join(parts)
                       + verdict + ".")
            if meas == "restitution":
                out.append("restitution: every method is first order, and at equal dt their "
                           "errors nearly coincide (panel dt/t_contact): the dashpot force "
                           "γ_N m_eff v jumps from 0 at the contact onset inside a step, a "
                           "first-order error no stored value removes.")
            if meas == "drum_window":
                g = [fits[(m, meas)] for m in ("gear4", "gear5", "gear6") if (m, meas) in fits]
                if g and v is not None:
                    out.append("drum_window: Gear's errors follow no clean power law (apparent "
                               f"orders {min(x.order for x in g):.2f}–"
                               f"{max(x.order for x in g):.2f}): every contact onset is a "
                               "dashpot force jump inside a step and stick-slip switches the "
                               "Coulomb branch, so the errors are event-dominated; Gear's "
                               "extra stored values buy no higher order on the drum.")
    for meas in ("drum_window", "energy_balance"):
        parts = []
        for m in ("gear4", "gear5", "gear6"):
            dt, ratio = _equal_dt_ratio(df, meas, "verlet", m)
            if math.isfinite(ratio):
                parts.append(f"{m} {ratio:.1f}× (dt = {dt:.2g} s)")
        if parts:
            out.append(f"{meas} at equal dt, Verlet's error over Gear's (measured, log-log "
                       "interpolation at the middle of the common dt range): "
                       + ", ".join(parts) + ".")
    for name, c in info_cases.items():
        v, g = c["dt_crit"].get("verlet"), c["dt_crit"].get("gear6")
        if v and g:
            out.append(f"{name}: Gear-6 needs a {v / g:.1f}× smaller step than Verlet "
                       f"(dt_crit {g:.3g} s vs {v:.3g} s, bound by {c['binding'].get('gear6')}).")
    return out


