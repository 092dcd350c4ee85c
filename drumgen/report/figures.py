"""The cross-validation report's figures (matplotlib, Agg backend; PNG written atomically by
:func:`drumgen.observables.plots.save`). Each function returns the path it wrote, or None when
there is nothing to plot."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from drumgen.observables.plots import CMAP_SIGNED, QUANTITIES, save

BOUND = 8.0


def _style(name: str) -> dict[str, object]:
    """Colour per engine, dashed for the reference, dotted for the μ/2 power runs."""
    colours = {"lammps": "tab:blue", "liggghts": "tab:orange", "reference": "tab:green"}
    engine = next((e for e in ("liggghts", "lammps") if e in name), "reference")
    style: dict[str, object] = {"color": colours[engine], "lw": 1.0}
    if name.startswith("reference"):
        style.update(ls="--", color={"lammps": "tab:cyan", "liggghts": "tab:red"}.get(
            engine, "tab:green"))
    if "mu-half" in name:
        style.update(ls=":", lw=1.2)
    return style


def theta_series(series: Mapping[str, pd.DataFrame], path: Path) -> Path | None:
    """Θ(t) of every tier-4 run on one axis."""
    runs = {k: v for k, v in series.items() if "theta_deg" in v.columns}
    if not runs:
        return None
    fig, ax = plt.subplots(figsize=(10.0, 4.2), layout="constrained")
    for name, df in runs.items():
        ax.plot(df["time_s"], df["theta_deg"], label=name, **_style(name))  # type: ignore[arg-type]
    t_end = max(float(df["time_s"].iloc[-1]) for df in runs.values())
    ax.axvspan(0, 0.25 * t_end, color="0.9", zorder=0, label="spin-up (dropped)")
    ax.set_xlabel(QUANTITIES["time_s"])
    ax.set_ylabel(QUANTITIES["theta_deg"])
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save(fig, path)
    return path


def spacetime_grid(tables: Mapping[str, pd.DataFrame], path: Path) -> Path | None:
    """The signed surface velocity along the surface (uphill positive) against time, one panel
    per run, stacked on one time axis (the paper's fig. 7 for each engine): diverging colours
    symmetric about 0, one scale for every panel (the 99th percentile of |v|), empty bins
    grey."""
    tabs = {k: v for k, v in tables.items() if len(v) and "velocity_s_m_per_s" in v.columns}
    if not tabs:
        return None
    values = np.concatenate([t["velocity_s_m_per_s"].to_numpy(float) for t in tabs.values()])
    finite = np.abs(values[np.isfinite(values)])
    vmax = float(np.percentile(finite, 99)) if finite.size else 1.0
    vmax = vmax if vmax > 0 else 1.0
    fig, axes = plt.subplots(len(tabs), 1, figsize=(9.0, 1.9 * len(tabs) + 1.0), sharex=True,
                             squeeze=False, layout="constrained")
    mesh = None
    for ax, (name, df) in zip(axes[:, 0], tabs.items(), strict=True):
        piv = df.pivot_table(index="time_s", columns="s_m", values="velocity_s_m_per_s",
                             dropna=False)
        t = piv.index.to_numpy(float)
        s_m = piv.columns.to_numpy(float)
        ax.set_facecolor("0.85")
        mesh = ax.pcolormesh(t, s_m * 1e3, np.ma.masked_invalid(piv.to_numpy(float)).T,
                             shading="nearest", cmap=CMAP_SIGNED, vmin=-vmax, vmax=vmax)
        ax.set_title(name, loc="left")
        ax.set_ylabel("s (mm)")
    axes[-1, 0].set_xlabel(QUANTITIES["time_s"])
    if mesh is not None:
        fig.colorbar(mesh, ax=axes[:, 0].tolist(), shrink=0.8,
                     label="velocity along the surface (m/s)\n< 0 downhill")
    fig.supylabel("position along the surface, uphill positive", fontsize=10)
    save(fig, path)
    return path


def force_histograms(results: Sequence[object], path: Path) -> Path | None:
    """Per-grain |ΔF| / (ε Σ|F_term|) and |Δτ| / (ε Σ|τ_term|) of every tier-1 comparison,
    with the bound 8 ε."""
    res = list(results)
    if not res:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.6), sharey=True)
    bins = np.concatenate([[0.0], np.logspace(-3, 2, 41)])
    for ax, attr, label in ((axes[0], "force_ratio", "|dF| / (eps sum|F|)"),
                            (axes[1], "torque_ratio", "|dtau| / (eps sum|tau|)")):
        for r in res:
            vals = np.asarray(getattr(r, attr), float)
            vals = np.clip(vals, 1e-3, 1e2)
            ax.hist(vals, bins=bins, histtype="step", label=f"{r.engine}, {r.state}")  # type: ignore[attr-defined]
        ax.axvline(BOUND, color="k", ls="--", lw=1.0, label="bound 8")
        ax.set_xscale("log")
        ax.set_xlabel(label + " per grain (0 shown at 1e-3)")
    axes[0].set_ylabel("grains")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    save(fig, path)
    return path


def restitution_curves(speeds: Sequence[float], e_engine: Mapping[str, Sequence[float]],
                       e_ode: Mapping[str, Sequence[float]], path: Path) -> Path | None:
    """e(v) of every engine (markers) and the ODE solution of its law (lines)."""
    if not e_engine:
        return None
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    v = np.asarray(speeds, float)
    laws = {"reference": "paper law", "lammps": "LAMMPS law", "liggghts": "LIGGGHTS law"}
    for name, e in e_engine.items():
        st = _style(name)
        if name in e_ode:
            ax.plot(v, e_ode[name], color=st["color"], lw=1.0,
                    label=f"ODE, {laws.get(name, name)}")
        ax.plot(v, e, "o", color=st["color"], mfc="none", label=name)
    ax.set_xscale("log")
    ax.set_xlabel("impact speed (m/s)")
    ax.set_ylabel("coefficient of restitution e")
    ax.set_ylim(0.0, 1.0)
    ax.axhspan(0.2, 0.9, color="0.95", zorder=0)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(fig, path)
    return path


def oblique_outcomes(angles: Sequence[float], outcomes: Mapping[str, Mapping[str, Sequence[float]]],
                     path: Path) -> Path | None:
    """Oblique wall impacts: v_t,out / v and ω R / v against the angle, engines (markers) and
    the ODE solutions (lines)."""
    if not outcomes:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.4))
    a = np.asarray(angles, float)
    for name, d in outcomes.items():
        ode = name.endswith("(ODE)")
        st = _style(name.replace(" (ODE)", ""))
        kw = {"color": st["color"], "lw": 1.0} if ode else {"color": st["color"], "marker": "o",
                                                            "ls": "none", "mfc": "none"}
        axes[0].plot(a, d["vt"], label=name, **kw)  # type: ignore[arg-type]
        axes[1].plot(a, d["spin"], **kw)  # type: ignore[arg-type]
        axes[2].plot(a, np.asarray(d["energy_ratio"]), **kw)  # type: ignore[arg-type]
    axes[0].set_ylabel("v_t,out / v")
    axes[1].set_ylabel("omega_out R / v")
    axes[2].set_ylabel("KE_out / KE_in")
    axes[2].axhline(1.0, color="k", ls="--", lw=0.8)
    for ax in axes:
        ax.set_xlabel("impact angle from the normal (deg)")
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    save(fig, path)
    return path


def divergence_curves(curves: Mapping[str, tuple[Sequence[int], Sequence[float]]], dt: float,
                      path: Path) -> Path | None:
    """max over grains |x_engine − x_reference| / R̄ against time (tier 3)."""
    if not curves:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for name, (steps, d) in curves.items():
        s = np.asarray(steps, float)
        dd = np.asarray(d, float)
        keep = dd > 0
        ax.plot(s[keep] * dt, dd[keep], label=name, **_style(name))  # type: ignore[arg-type]
    ax.axhline(1e-12, color="k", ls="--", lw=0.8, label="1e-12 (first 1000 steps)")
    ax.axhline(1e-2, color="k", ls=":", lw=0.8, label="1 % of R (horizon)")
    ax.axvline(1000 * dt, color="0.6", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("max |dx| / R_mean")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(fig, path)
    return path


def finite(x: float | None) -> bool:
    return x is not None and isinstance(x, float | int) and math.isfinite(x)
