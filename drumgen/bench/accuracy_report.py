"""Outputs of the work-precision study: the table, the figure and the Markdown summary.

Figure: one column per error measure; the top row is the work-precision diagram (error against
the modelled cost, one curve per method, one point per dt), the rows below show the same errors
against dt/dt_crit (each method's own critical step) and dt/t_contact (a common scale).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from drumgen.bench.accuracy_fit import OrderFit, cheapest, decade_levels
from drumgen.core.atomic import atomic_path

#: Columns of work_precision.csv, in order (units in the names where they have one; ``error``
#: has the unit in ``error_unit``).
COLUMNS = (
    "method", "measure", "case", "status", "dt", "dt_crit", "dt_over_dt_crit", "t_contact",
    "dt_over_t_contact", "binding", "steps", "particles", "force_evaluations", "error",
    "error_unit", "error_min", "error_max", "error_delta_max", "error_t_contact", "wall_s",
    "cost_per_particle_step_s", "cost_model_s", "note",
)

COLOURS = {"verlet": "tab:blue", "gear4": "tab:orange", "gear5": "tab:green",
           "gear6": "tab:red", "lammps-verlet": "tab:purple"}
MARKERS = {"verlet": "o", "gear4": "s", "gear5": "^", "gear6": "D", "lammps-verlet": "x"}

UNITS = {"impact_position": "m", "impact_extrema": "1 (relative)", "restitution": "1 (|Δe|)",
         "drum_window": "m", "energy_balance": "1 (relative)"}

DESCRIPTIONS = {
    "impact_position": "two-body Hertz impact, no damping: |x − x_exact| at t_end ≥ 2 t_c after "
                       "the contact (m), RMS over contact-onset phases",
    "impact_extrema": "δ_max and t_c from dense output (cubic Hermite) vs the closed forms: the "
                      "larger of the two relative RMS errors",
    "restitution": "two-body impact with γ_N = 1.5e3 1/s, force floored at 0: |e − e_ODE| "
                   "(solve_ivp DOP853, rtol 1e-12)",
    "drum_window": "small drum, RMS over grains of |x(T) − x_ref(T)| (m) against one shared "
                   "Gear-6 run at a step below every point",
    "energy_balance": "drum window: |ΔE_kin + ΔE_el − W_gravity − W_wall + D| / Σ|terms| "
                      "from the reference's energy ledger",
}


def write_table(rows: Sequence[dict[str, Any]], path: Path) -> pd.DataFrame:
    """Write ``rows`` as work_precision.csv (atomically); returns the DataFrame."""
    df = pd.DataFrame([{c: r.get(c, math.nan if c not in ("note",) else "") for c in COLUMNS}
                       for r in rows], columns=list(COLUMNS))
    with atomic_path(Path(path)) as tmp:
        df.to_csv(tmp, index=False)  # shortest round-trip repr: the table is exact
    return df


def plot(df: pd.DataFrame, measures: Sequence[str], path: Path,
         fits: dict[tuple[str, str], OrderFit] | None = None) -> None:
    """Write work_precision.png: rows error vs cost_model_s, vs dt/dt_crit, vs dt/t_contact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncol = len(measures)
    fig, axes = plt.subplots(3, ncol, figsize=(4.4 * ncol, 11), squeeze=False)
    xcols = (("cost_model_s", "cost model (s): particle force evaluations × c(N=2400)"),
             ("dt_over_dt_crit", "dt / dt_crit (each method's own)"),
             ("dt_over_t_contact", "dt / t_contact"))
    for j, measure in enumerate(measures):
        sub = df[df["measure"] == measure]
        for i, (xc, xl) in enumerate(xcols):
            ax = axes[i][j]
            for method in COLOURS:
                m = sub[(sub["method"] == method) & sub["status"].isin(["ok", "law differs"])]
                m = m[np.isfinite(m["error"].astype(float)) & (m["error"].astype(float) > 0)]
                if m.empty:
                    continue
                m = m.sort_values("dt")
                hollow = bool((m["status"] == "law differs").all())
                label = method + (" (law differs)" if hollow else "")
                fit = (fits or {}).get((method, measure))
                if fit is not None and i == 0:
                    label += f", p = {fit.order:.2f}"
                ax.loglog(m[xc].astype(float), m["error"].astype(float),
                          marker=MARKERS[method], color=COLOURS[method],
                          linestyle="--" if hollow else "-",
                          markerfacecolor="none" if hollow else COLOURS[method],
                          markersize=5, linewidth=1.2, label=label)
            ax.set_xlabel(xl, fontsize=8)
            if j == 0:
                ax.set_ylabel("error", fontsize=9)
            if i == 0:
                ax.set_title(f"{measure} [{UNITS.get(measure, '')}]", fontsize=10)
                ax.legend(fontsize=7, loc="best")
            ax.grid(True, which="major", alpha=0.3)
            ax.tick_params(labelsize=7)
    fig.suptitle("What accuracy costs in time: work-precision (one point per dt)", fontsize=12)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def _fmt(x: float, spec: str = ".3g") -> str:
    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def extrapolated_cost(df: pd.DataFrame, method: str, measure: str, level: float,
                      fit: OrderFit | None) -> float:
    """Modelled cost (s) for ``method`` to reach ``level`` below its finest measured point, by
    its fitted order (dt = (level / C)^(1/p), cost ∝ 1/dt from the finest point); NaN without
    a fit or when the fit does not decrease."""
    if fit is None or fit.order <= 0:
        return math.nan
    sub = df[(df["measure"] == measure) & (df["method"] == method) & (df["status"] == "ok")]
    if sub.empty:
        return math.nan
    fine = sub.loc[sub["dt"].idxmin()]
    dt_need = math.exp((math.log(level) - fit.log_constant) / fit.order)
    if not dt_need < float(fine["dt"]):
        return math.nan
    return float(fine["cost_model_s"]) * float(fine["dt"]) / dt_need


def cheapest_tables(df: pd.DataFrame, measures: Sequence[str], methods: Sequence[str],
                    fits: dict[tuple[str, str], OrderFit] | None = None,
                    ) -> dict[str, list[dict[str, Any]]]:
    """Per measure and decade level: the cheapest measured point overall, and per method its
    cheapest measured cost or, beyond its finest step, the cost extrapolated by its fit
    (``per_method[m] = (cost, extrapolated)``)."""
    out: dict[str, list[dict[str, Any]]] = {}
    for measure in measures:
        sub = df[(df["measure"] == measure) & (df["status"] == "ok")]
        rows = [r for r in sub.to_dict("records") if math.isfinite(float(r["error"]))]
        table = []
        for level in decade_levels([float(r["error"]) for r in rows]):
            best = cheapest(rows, level)
            per: dict[str, tuple[float, bool]] = {}
            for m in methods:
                c = cheapest([r for r in rows if r["method"] == m], level)
                if c is not None:
                    per[m] = (c.cost_model_s, False)
                else:
                    per[m] = (extrapolated_cost(df, m, measure, level,
                                                (fits or {}).get((m, measure))), True)
            table.append({"level": level, "best": best, "per_method": per})
        out[measure] = table
    return out


def _cell(value: tuple[float, bool]) -> str:
    cost, extrapolated = value
    if not math.isfinite(cost):
        return "—"
    return f"~{cost:.3g}" if extrapolated else f"{cost:.3g}"


def summary_markdown(info: dict[str, Any], df: pd.DataFrame,
                     fits: dict[tuple[str, str], OrderFit], measures: Sequence[str],
                     methods: Sequence[str]) -> str:
    """The text of summary.md."""
    lines: list[str] = []
    add = lines.append
    add("# What accuracy costs in time: work-precision study")
    add("")
    add(f"`drumgen bench accuracy` ({info['size']} size), total runtime "
        f"{info['runtime_s']:.0f} s on {info['workers']} worker processes; drumgen "
        f"{info['versions'].get('drumgen', '?')}, LAMMPS {info['versions'].get('lammps', '?')}.")
    add("")
    add("Error against cost, one curve per method, one point per dt: `work_precision.png`; "
        "every point: `work_precision.csv`.")
    add("")
    add("## Measures (each against a reference of known accuracy)")
    add("")
    for m in measures:
        add(f"- `{m}`: {DESCRIPTIONS[m]}.")
    add("")
    for note in info.get("case_notes", []):
        add(f"- {note}")
    add("")
    add("## Cost model")
    add("")
    add("`cost_model_s` = `force_evaluations` (steps × particles; one force evaluation per step "
        "for every method) × c, the cost per particle-step measured in this run on a dense bed "
        "of N = 2400 grains (the `poeschel1995-spheres` drum): the reference's integrators "
        "through the scene path, LAMMPS (1 rank) from its loop time. `wall_s` is the measured "
        "time loop of each run itself (LAMMPS: its `Loop time`, which includes writing the "
        "per-step dump the dense output needs), dominated by start-up and per-call overhead "
        "for two bodies.")
    add("")
    add("| method | c (s per particle-step) | particle-steps/s |")
    add("|---|---|---|")
    for m in methods:
        c = info["cost_per_particle_step_s"].get(m, math.nan)
        add(f"| {m} | {_fmt(c)} | {_fmt(1.0 / c if c else math.nan)} |")
    add("")
    add("## Critical time steps")
    add("")
    add("dt_crit of each method from its own stability interval over the case's rates "
        "(two-body: `stability_interval` over ω and γ_N; drum: `critical_time_step` on the "
        "settled packing). The study's steps run from dt_crit down two decades.")
    add("")
    cases = info["cases"]
    add("| case | t_contact (s) | " + " | ".join(f"{m} dt_crit (s)" for m in methods) + " |")
    add("|---|---|" + "---|" * len(methods))
    for name, c in cases.items():
        cells = [f"{_fmt(c['dt_crit'].get(m, math.nan))} ({c['binding'].get(m, '')})"
                 for m in methods]
        add(f"| {name} | {_fmt(c['t_contact'])} | " + " | ".join(cells) + " |")
    add("")
    for name, c in cases.items():
        v, g6 = c["dt_crit"].get("verlet"), c["dt_crit"].get("gear6")
        if v and g6:
            add(f"- {name}: Verlet's dt_crit is {v / g6:.1f}× Gear-6's "
                f"({c['binding'].get('gear6', '')} binds Gear-6).")
    add("")
    add("## Observed order per method and measure")
    add("")
    add("Least-squares slope of log error against log dt over the points with "
        "dt ≤ t_contact/40 and dt ≤ 0.5 dt_crit whose error is above the measure's floor "
        "(round-off, or 10× the drum reference's own error); ± is the standard error of the "
        "slope from the residuals (1σ); n = points fitted.")
    add("")
    add("| method | " + " | ".join(measures) + " |")
    add("|---|" + "---|" * len(measures))
    for m in methods:
        cells = []
        for meas in measures:
            f = fits.get((m, meas))
            cells.append("—" if f is None else
                         f"{f.order:.2f} ± {_fmt(f.stderr, '.2f')} (n={f.n})")
        add(f"| {m} | " + " | ".join(cells) + " |")
    add("")
    for line in info.get("order_notes", []):
        add(f"- {line}")
    add("")
    add("## Cheapest method and dt per accuracy level")
    add("")
    add("For each level, the measured point with error ≤ level and the smallest cost_model_s "
        "(over status `ok` rows). The per-method columns give each method's cheapest modelled "
        "cost (s) reaching the level; `~` marks a cost extrapolated by the method's fitted "
        "order beyond its finest step (dt_crit/100: the study does not go further), — : "
        "neither measured nor extrapolable.")
    tables = cheapest_tables(df, measures, methods, fits)
    for meas in measures:
        add("")
        add(f"### {meas} [{UNITS[meas]}]")
        add("")
        add("| level | cheapest | dt (s) | dt/dt_crit | error | cost (s) | "
            + " | ".join(methods) + " |")
        add("|---|---|---|---|---|---|" + "---|" * len(methods))
        for row in tables[meas]:
            b = row["best"]
            per = " | ".join(_cell(row["per_method"][m]) for m in methods)
            if b is None:
                add(f"| {row['level']:.0e} | — | | | | | {per} |")
            else:
                add(f"| {row['level']:.0e} | **{b.method}** | {b.dt:.3g} | "
                    f"{b.dt_over_dt_crit:.3g} | {b.error:.2e} | {b.cost_model_s:.3g} | {per} |")
    add("")
    add("## Checks")
    add("")
    for chk in info["checks"]:
        add(f"- {'PASS' if chk['passed'] else 'FAIL'}: {chk['name']}: {chk['detail']}")
    add("")
    add("## Findings against what was measured before this study")
    add("")
    for line in info.get("findings", []):
        add(f"- {line}")
    add("")
    if info.get("not_run"):
        add("## Not run")
        add("")
        for line in info["not_run"]:
            add(f"- {line}")
        add("")
    return "\n".join(lines) + "\n"
