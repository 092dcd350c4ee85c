"""``drumgen sweep collect DIR``: one table of every point's observables, and Θ against Ω.

Points: those of ``DIR/sweep.json`` if the folder has a plan, else every folder
``DIR/points/*/`` holding a ``summary.json`` or ``manifest.json`` (so that a folder of
committed per-point tables, ``points/NAME/{observables.csv, summary.json, manifest.json}``,
collects without scenes, dumps or plan). A completed point whose ``observables.csv`` or
``summary.json`` is missing or older than its manifest is observed first
(:func:`drumgen.observables.run.observe_run`, the scene's observables), if its dumps are there.

Writes (each to a temporary name moved into place):

* ``DIR/sweep.csv``: one row per point, in the plan's order (else by folder name): ``point``,
  ``status`` (``done``, ``incomplete``, ``pending``, ``unobserved``), ``engine``, ``froude``,
  ``omega_rad_per_s``, the varied values (``vary_<key>``), the steady Θ of
  :func:`drumgen.observables.steady.theta_vs_omega` (``theta_mean_deg``, ``theta_se_deg``,
  ``theta_ci_low_deg``, ``theta_ci_high_deg``, ``n_samples``, ``n_blocks``,
  ``block_lag1_corr``, ``steady_from_s``, and the stationarity decision of
  :mod:`drumgen.observables.stationarity`: ``stationary``, ``stationarity_reason``,
  ``equilibrated_from_s``, ``statistical_inefficiency``, ``n_effective``, ``turns_kept``,
  ``block_lag1_bound``), the simulated time and drum turns, the steady means
  of the surface speed and the S-shape measure, the mean number of convection cells, the
  intermittency (CV of v̄) and avalanche statistics (from each point's ``summary.json``), and
  the run cost (``particles``, ``steps``, ``wall_s``, ``particle_steps_per_s``);
* ``DIR/fit.json``: :func:`drumgen.observables.steady.fit_power_law` of Θ − Θ_c = A |Ω|^m over
  the points with a stationary steady Θ (``status`` ``ok``, ``underdetermined`` with fewer
  than 4 points or 3 distinct |Ω|, ``failed``, or ``at_bound``), with
  :func:`drumgen.observables.steady.fit_log_linear` of Θ = a + b log₁₀|Ω| (the power law's
  m → 0 limit) under ``log_linear``, plus the points used, those left out as not stationary
  (``left_out_not_stationary``, each with its reason) and the steady rule;
* ``DIR/theta_omega.png`` (Θ against |Ω| with 95 % intervals and the fit),
  ``DIR/sweep_summary.png`` (Θ, intermittency, cells and S-shape against the Froude number)
  and ``DIR/theta_series.png`` (every point's Θ(t) against drum turns, with the part its
  steady mean averages and that mean's 95 % interval: whether each point is steady, drifts
  or switches between states, at a glance; :func:`series_panels`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from drumgen.core.atomic import atomic_path, write_text
from drumgen.core.errors import DrumgenError
from drumgen.core.json_ready import json_ready
from drumgen.observables import plots
from drumgen.observables.run import observe_run
from drumgen.observables.steady import STATIONARITY_COLS, fit_theta_omega, theta_vs_omega
from drumgen.scene import load_scene
from drumgen.scene.derived import froude as froude_of
from drumgen.sweep import plan as sweep_plan
from drumgen.sweep.point import needs_observe

SWEEP_CSV = "sweep.csv"
FIT_JSON = "fit.json"
THETA_PNG = "theta_omega.png"
SUMMARY_PNG = "sweep_summary.png"
SERIES_PNG = "theta_series.png"
#: theta_series.png puts the points in one column up to this many, in two beyond
SERIES_ONE_COLUMN_MAX = 8

STEADY_RULE = ("Theta per point: first quarter of the recorded time span discarded, 8 blocks, "
               "Student-t 95 % interval (drumgen.observables.steady)")


def _read_json(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise DrumgenError(f"{path}: unreadable ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise DrumgenError(f"{path}: not a JSON object")
    return data


def discover(sweep_dir: Path) -> list[dict[str, Any]]:
    """The points to collect: ``name``, ``dir`` and, from a plan, ``values`` / ``omega``."""
    if (sweep_dir / sweep_plan.PLAN).is_file():
        plan = sweep_plan.load(sweep_dir)
        return [{"name": p["name"], "dir": plan.point_dir(p), "values": p["values"],
                 "omega": p["omega_rad_per_s"], "froude": p["froude"]} for p in plan.points]
    root = sweep_dir / sweep_plan.POINTS
    if not root.is_dir():
        raise DrumgenError(f"{sweep_dir}: no {sweep_plan.PLAN} and no {sweep_plan.POINTS}/ "
                           "folder (not a sweep folder)")
    found = []
    for d in sorted(root.iterdir()):
        if d.is_dir() and ((d / "summary.json").is_file() or (d / "manifest.json").is_file()):
            manifest = _read_json(d / "manifest.json") or {}
            values = (manifest.get("sweep") or {}).get("values") or {}
            found.append({"name": d.name, "dir": d, "values": values, "omega": None,
                          "froude": None})
    return found


def _get(d: dict[str, Any] | None, *keys: str) -> Any:
    for k in keys:
        if not isinstance(d, dict):
            return None
        d = d.get(k)
    return d


def _num(v: Any) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


def _point_row(pt: dict[str, Any], observe: bool) -> tuple[dict[str, Any], pd.DataFrame | None]:
    d: Path = pt["dir"]
    manifest = _read_json(d / "manifest.json")
    if manifest is not None and manifest.get("completed") and observe and needs_observe(d):
        observe_run(d)
    summary = _read_json(d / "summary.json")
    omega = _num(_get(summary, "scene", "omega_rad_per_s"))
    froude = _num(_get(summary, "scene", "froude"))
    if not math.isfinite(omega) and pt.get("omega") is not None:
        omega, froude = float(pt["omega"]), float(pt["froude"])
    if not math.isfinite(omega) and (d / "scene.toml").is_file():
        scene = load_scene(d / "scene.toml")
        omega, froude = scene.drum.omega, froude_of(scene)
    if manifest is None:
        status = "pending"
    elif not manifest.get("completed"):
        status = "incomplete"
    else:
        status = "done"
    series = None
    csv = d / "observables.csv"
    if status == "done":
        if summary is None or not csv.is_file():
            status = "unobserved"
        else:
            df = pd.read_csv(csv)
            if "theta_deg" in df.columns and len(df):
                series = pd.DataFrame({"run": pt["name"], "omega_rad_per_s": omega,
                                       "time_s": df["time_s"], "theta_deg": df["theta_deg"]})
    if series is not None:
        t = series["time_s"].to_numpy(float)
        sim_time = float(t[-1] - t[0]) if t.size else math.nan
    else:
        sim_time = math.nan
    aval = _get(summary, "results", "avalanches") or {}
    conv = _get(summary, "results", "convection") or {}
    row: dict[str, Any] = {
        "point": pt["name"], "status": status,
        "engine": (manifest or {}).get("engine", _get(summary, "engine")),
        "froude": froude, "omega_rad_per_s": omega,
    }
    for k, v in (pt.get("values") or {}).items():
        row[f"vary_{k}"] = v
    row.update({
        "sim_time_s": sim_time,
        "revolutions": (abs(omega) * sim_time / (2 * math.pi)
                        if math.isfinite(omega) and math.isfinite(sim_time) else math.nan),
        "surface_speed_mean_m_per_s": _num(_get(summary, "steady", "surface_speed_m_per_s",
                                                "mean")),
        "surface_speed_se_m_per_s": _num(_get(summary, "steady", "surface_speed_m_per_s",
                                              "se")),
        "surface_s_shape_mean": _num(_get(summary, "steady", "surface_s_shape", "mean")),
        "surface_s_shape_se": _num(_get(summary, "steady", "surface_s_shape", "se")),
        "n_cells_mean": _num(conv.get("n_cells_mean")),
        "n_cells_median": _num(conv.get("n_cells_median")),
        "intermittency_cv": _num(aval.get("intermittency_cv")),
        "n_avalanches": _num(aval.get("n_events")),
        "avalanche_rate_per_s": _num(aval.get("rate_per_s")),
        "avalanche_size_mean_deg": _num(aval.get("size_mean_deg")),
        "avalanche_time_fraction": _num(aval.get("time_fraction")),
        "particles": _num((manifest or {}).get("particles")),
        "steps": _num((manifest or {}).get("steps")),
        "wall_s": _num((manifest or {}).get("wall_s")),
        "particle_steps_per_s": _num((manifest or {}).get("particle_steps_per_s")),
    })
    return row, series


THETA_COLS = ["theta_mean_deg", "theta_se_deg", "theta_ci_low_deg", "theta_ci_high_deg",
              "n_samples", "n_blocks", "block_lag1_corr", "steady_from_s", *STATIONARITY_COLS]


def collect(
    sweep_dir: str | Path,
    *,
    observe: bool = True,
    plots: bool = True,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Gather the points of ``sweep_dir`` (module docstring); returns (table, fit)."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise DrumgenError(f"collect: {sweep_dir} is not a folder")
    pts = discover(sweep_dir)
    rows, parts = [], []
    for pt in pts:
        row, series = _point_row(pt, observe)
        rows.append(row)
        if series is not None:
            parts.append(series)
    table = pd.DataFrame(rows)
    if parts:
        long = pd.concat(parts, ignore_index=True)
        theta, fit = theta_vs_omega(long)
        theta = theta.drop(columns=["omega_rad_per_s"]).rename(columns={"run": "point"})
    else:
        theta = pd.DataFrame(columns=["point", *THETA_COLS])

        fit = fit_theta_omega([], [])
    if table.empty:
        table = pd.DataFrame(columns=["point", "status", "engine", "froude", "omega_rad_per_s",
                                      *THETA_COLS])
    else:
        head = [c for c in table.columns if c in ("point", "status", "engine", "froude",
                                                  "omega_rad_per_s") or c.startswith("vary_")]
        rest = [c for c in table.columns if c not in head]
        table = table[head].merge(theta, on="point", how="left")
        table = pd.concat([table, pd.DataFrame(rows)[rest]], axis=1)
    fit = dict(fit)
    finite = np.isfinite(pd.to_numeric(table["theta_mean_deg"], errors="coerce"))
    stationary = table["stationary"].astype("boolean").fillna(False).to_numpy(bool)
    used = table.loc[finite & stationary, "point"].tolist()
    fit["left_out_not_stationary"] = [
        {"point": r["point"], "reason": r["stationarity_reason"]}
        for r in table[finite & ~stationary].to_dict("records")]
    fit.update(points_used=used, n_points_total=len(table), model="Theta = Theta_c + A |Omega|^m",
               omega_unit="rad/s", theta_unit="deg", steady_rule=STEADY_RULE)
    with atomic_path(sweep_dir / SWEEP_CSV) as tmp:
        table.to_csv(tmp, index=False, float_format="%.10g")
    write_text(sweep_dir / FIT_JSON, json.dumps(json_ready(fit), indent=2, sort_keys=True) + "\n")
    if plots:
        _plots(table, fit, sweep_dir)
        if parts:
            plot_series(series_panels(long, table), str(sweep_dir / SERIES_PNG))
    return table, fit


def _plots(table: pd.DataFrame, fit: dict[str, Any], out: Path) -> None:
    ok = table[np.isfinite(pd.to_numeric(table["theta_mean_deg"], errors="coerce"))]
    if ok.empty:
        return
    plots.plot_theta_omega(ok.astype({c: float for c in ("omega_rad_per_s", "theta_mean_deg",
                                                          "theta_ci_low_deg",
                                                          "theta_ci_high_deg")}),
                           fit, str(out / THETA_PNG))
    plot_summary(ok, str(out / SUMMARY_PNG))


def plot_summary(table: pd.DataFrame, path: str) -> None:
    """Θ (95 % interval), the intermittency CV of v̄, the mean number of convection cells and
    the S-shape measure against the Froude number (log axis)."""
    import matplotlib.pyplot as plt


    fr = table["froude"].to_numpy(float)
    panels = [("theta_mean_deg", "Θ (deg)"), ("intermittency_cv", "CV of v̄"),
              ("n_cells_mean", "cells (mean)"), ("surface_s_shape_mean", "S-shape (−c₃R²)")]
    panels = [(c, lab) for c, lab in panels if c in table and table[c].notna().any()]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(6.0, 1.9 * len(panels) + 0.8),
                             squeeze=False)
    for ax, (col, label) in zip(axes[:, 0], panels, strict=True):
        y = table[col].to_numpy(float)
        if col == "theta_mean_deg":
            lo = y - table["theta_ci_low_deg"].to_numpy(float)
            hi = table["theta_ci_high_deg"].to_numpy(float) - y
            ax.errorbar(fr, y, yerr=[np.nan_to_num(lo), np.nan_to_num(hi)], fmt="o", capsize=3)
        else:
            ax.plot(fr, y, "o-")
        ax.set_ylabel(label)
        ax.set_xscale("log")
    axes[-1, 0].set_xlabel("Froude number Ω² R / g")
    fig.tight_layout()
    plots.save(fig, path)


def series_panels(long: pd.DataFrame, table: pd.DataFrame) -> list[dict[str, Any]]:
    """The panels of ``theta_series.png``, one per point of ``long`` (columns ``run``,
    ``omega_rad_per_s``, ``time_s`` in s, ``theta_deg``) in order of |Ω| (then name).

    Each: ``point``, ``froude`` and the steady columns of its ``table`` row (``NaN`` where
    absent), ``turns`` = (t − t₀)·|Ω|/2π (drum revolutions since the point's first frame t₀),
    ``theta_deg``, and ``steady_from_turns`` = (steady_from_s − t₀)·|Ω|/2π, where the steady
    mean's averaging starts."""
    rows = table.set_index("point") if "point" in table else pd.DataFrame()
    panels = []
    for name, grp in long.groupby("run", sort=False):
        g = grp.sort_values("time_s")
        t = g["time_s"].to_numpy(float)
        omega = abs(float(g["omega_rad_per_s"].iloc[0]))
        row = rows.loc[name] if name in rows.index else pd.Series(dtype=float)

        def col(c: str, row: pd.Series = row) -> float:
            return _num(row.get(c))

        turns = omega / (2 * math.pi)
        panels.append({
            "point": str(name), "omega_rad_per_s": omega, "froude": col("froude"),
            "turns": (t - t[0]) * turns, "theta_deg": g["theta_deg"].to_numpy(float),
            "steady_from_turns": (col("steady_from_s") - t[0]) * turns,
            "theta_mean_deg": col("theta_mean_deg"),
            "theta_ci_low_deg": col("theta_ci_low_deg"),
            "theta_ci_high_deg": col("theta_ci_high_deg"),
            "stationarity_reason": (str(row["stationarity_reason"])
                                    if "stationarity_reason" in row
                                    and isinstance(row["stationarity_reason"], str) else ""),
        })
    panels.sort(key=lambda p: (p["omega_rad_per_s"], p["point"]))
    return panels


def plot_series(panels: list[dict[str, Any]], path: str) -> None:
    """Θ(t) of every point against drum turns (:func:`series_panels`), one panel each: the
    part before the steady start greyed, the steady mean (line) and its 95 % interval (band)
    over the part it averages."""
    import matplotlib.pyplot as plt


    if not panels:
        return
    ncols = 1 if len(panels) <= SERIES_ONE_COLUMN_MAX else 2
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, sharex=True, squeeze=False,
                             figsize=(7.0 * ncols, 1.6 * nrows + 0.8))
    for ax, p in zip(axes.flat, panels, strict=False):
        ax.plot(p["turns"], p["theta_deg"], lw=0.7)
        start, end = p["steady_from_turns"], float(p["turns"][-1])
        if math.isfinite(start):
            ax.axvspan(0.0, start, color="0.9", lw=0)
            if math.isfinite(p["theta_mean_deg"]):
                ax.hlines(p["theta_mean_deg"], start, end, color="C3", lw=1.0)
                ax.fill_between([start, end], p["theta_ci_low_deg"], p["theta_ci_high_deg"],
                                color="C3", alpha=0.25, lw=0)
        fr = f"Fr {p['froude']:.2g}" if math.isfinite(p["froude"]) else p["point"]
        mean = (f": Θ = {p['theta_mean_deg']:.2f}° [{p['theta_ci_low_deg']:.2f}, "
                f"{p['theta_ci_high_deg']:.2f}]" if math.isfinite(p["theta_mean_deg"]) else "")
        flag = p.get("stationarity_reason", "")
        flag = "" if flag in ("", "stationary") else f" (not stationary: {flag})"
        ax.set_title(f"{fr}{mean}{flag}", fontsize=8, loc="left")
        ax.set_ylabel("Θ (deg)")
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    for ax in axes[-1, :]:
        ax.set_xlabel("drum turns since the first frame")
    fig.tight_layout()
    plots.save(fig, path)
