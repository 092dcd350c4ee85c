"""PNG plots of the observables (matplotlib, Agg backend). Every file is written to a
temporary name in its directory and moved into place, so a reader never sees half a file."""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import ticker
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure

DPI = 120


def out_path(out_dir: str | os.PathLike[str], stem: str) -> str:
    """``out_dir/stem.png``."""
    return str(Path(out_dir) / f"{stem}.png")


def save(fig: Figure, path: str | os.PathLike[str]) -> None:
    """Write ``fig`` as PNG to ``path`` through a temporary file and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=DPI, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)


def _drum(ax: Any, radius: float) -> None:
    ax.add_patch(plt.Circle((0, 0), radius, fill=False, color="0.3", lw=1.0))
    ax.set_xlim(-1.05 * radius, 1.05 * radius)
    ax.set_ylim(-1.05 * radius, 1.05 * radius)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_snapshot(df: pd.DataFrame, drum_radius: float, path: str, title: str = "") -> None:
    """Spheres drawn to scale, coloured by their grain's speed (blue slow, red fast)."""
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    d = 2.0 * df["radius_m"].to_numpy(float)
    coll = EllipseCollection(d, d, np.zeros_like(d), units="xy",
                             offsets=df[["x_m", "y_m"]].to_numpy(float),
                             offset_transform=ax.transData, cmap="jet")
    coll.set_array(df["speed_m_per_s"].to_numpy(float))
    ax.add_collection(coll)
    _drum(ax, drum_radius)
    fig.colorbar(coll, ax=ax, label="speed (m/s)")
    ax.set_title(title)
    save(fig, path)


def plot_traces(df: pd.DataFrame, drum_radius: float, path: str) -> None:
    """Paths of the grains' centres of mass (lab frame) over the window."""
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    for _, g in df.groupby("grain", sort=False):
        ax.plot(g["x_m"].to_numpy(), g["y_m"].to_numpy(), lw=0.4, color="k", alpha=0.6)
    _drum(ax, drum_radius)
    steps = df["step"]
    ax.set_title(f"traces, steps {int(steps.min())}–{int(steps.max())}")
    save(fig, path)


def plot_spacetime(t: np.ndarray, s: np.ndarray, v: np.ndarray, path: str) -> None:
    """Speed along the surface (x) against time (y), colour = speed (the paper's fig. 7; blue
    slow, red fast). The colour scale ends at the 99th percentile so that a few fast grains
    do not wash out the rest; empty bins are white."""
    fig, ax = plt.subplots(figsize=(6.0, 7.0))
    finite = v[np.isfinite(v)]
    vmax = float(np.percentile(finite, 99)) if finite.size else None
    mesh = ax.pcolormesh(s, t, np.ma.masked_invalid(v), shading="nearest", cmap="jet",
                         vmin=0.0, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label="speed (m/s)")
    ax.set_xlabel("position along the surface s (m, uphill positive)")
    ax.set_ylabel("time (s)")
    save(fig, path)


def plot_theta_speed(series: pd.DataFrame, events: pd.DataFrame, path: str) -> None:
    """Θ(t) and v̄(t) (the paper's fig. 9) with avalanche onsets marked."""
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7.0, 5.0))
    t = series["time_s"].to_numpy(float)
    a1.plot(t, series["theta_deg"].to_numpy(float), lw=0.8)
    a1.set_ylabel("Θ (deg)")
    a2.plot(t, series["surface_speed_m_per_s"].to_numpy(float), lw=0.8, color="C3")
    a2.set_ylabel("v̄ (m/s)")
    a2.set_xlabel("time (s)")
    for onset in events.get("onset_s", []):
        for a in (a1, a2):
            a.axvline(float(onset), color="0.6", lw=0.5, ls=":")
    save(fig, path)


def plot_stream(centres: np.ndarray, fields: dict[str, Any], drum_radius: float,
                path: str) -> None:
    """Mean velocity field (arrows) and stream function (contours) of one window, cells
    marked (+ counter-clockwise, x clockwise)."""
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    psi = np.ma.masked_invalid(fields["psi"])
    xx, yy = np.meshgrid(centres, centres)
    if psi.count() > 3:
        top = float(np.max(np.abs(psi))) or 1.0
        cs = ax.contourf(xx, yy, psi, levels=np.linspace(-top, top, 21), cmap="RdBu_r")
        fig.colorbar(cs, ax=ax, label="ψ (m²/s; > 0 counter-clockwise)")
    mask = fields["mask"]
    ax.quiver(xx[mask], yy[mask], fields["u"][mask], fields["v"][mask], width=0.002)
    for r, c, sign in fields.get("cells", []):
        ax.plot(centres[c], centres[r], "k+" if sign > 0 else "kx", ms=12, mew=2)
    _drum(ax, drum_radius)
    ax.set_title(f"window {fields.get('window', '')}: {len(fields.get('cells', []))} cells")
    save(fig, path)


def plot_force_distribution(dist: pd.DataFrame, path: str) -> None:
    """P(f), f = F_n/⟨F_n⟩, log scale."""
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    mid = 0.5 * (dist["f_low"] + dist["f_high"])
    pdf = dist["pdf"].to_numpy(float)
    ax.semilogy(mid, np.where(pdf > 0, pdf, np.nan), "o-", ms=3)
    ax.set_xlabel("F_n / ⟨F_n⟩")
    ax.set_ylabel("probability density")
    save(fig, path)


def plot_theta_omega(table: pd.DataFrame, fit: dict[str, Any], path: str) -> None:
    """Steady Θ against |Ω| with confidence intervals and the fitted Θ_c + A |Ω|^m.

    Two panels of the same points: a linear Ω axis from 0 (where the threshold Θ_c of the
    power law sits) and a logarithmic one (sweeps are spaced evenly in log Fr, so there the
    points are evenly spread and a log-linear rise, the m → 0 limit, is a straight line: the
    log-linear fit of ``fit["log_linear"]``, dashed, where it is ``ok``).
    """
    fig, (ax_lin, ax_log) = plt.subplots(1, 2, figsize=(10.0, 5.2), sharey=True)
    fig.subplots_adjust(bottom=0.28)
    # legends under the panels, off the points
    below = {"loc": "upper center", "bbox_to_anchor": (0.5, -0.14), "fontsize": "small",
             "frameon": False}
    w = np.abs(table["omega_rad_per_s"].to_numpy(float))
    th = table["theta_mean_deg"].to_numpy(float)
    lo = th - table["theta_ci_low_deg"].to_numpy(float)
    hi = table["theta_ci_high_deg"].to_numpy(float) - th
    finite = w.size > 0 and math.isfinite(float(w.max()))
    positive = w[np.isfinite(w) & (w > 0)]
    # the curves' |Ω| on the log panel: the points' range and a margin
    w_log = (np.geomspace(positive.min() / 1.2, positive.max() * 1.2, 200) if positive.size
             else None)
    steady = (table["stationary"].astype("boolean").fillna(False).to_numpy(bool)
              if "stationary" in table else np.ones(w.size, bool))
    for ax in (ax_lin, ax_log):
        for sel, style in ((steady, {"fmt": "o", "color": "C0"}),
                           (~steady, {"fmt": "o", "mfc": "white", "color": "C0",
                                      "label": "not stationary (left out of the fits)"})):
            if sel.any():
                ax.errorbar(w[sel], th[sel], yerr=[np.nan_to_num(lo[sel]), np.nan_to_num(hi[sel])],
                            capsize=3, **style)
    if fit.get("status") == "ok" and finite:
        label = (f"Θ_c = {fit['theta_c_deg']:.3g} ± {fit['theta_c_deg_err']:.2g}°, "
                 f"m = {fit['m']:.3g} ± {fit['m_err']:.2g}")
        curves = [(ax_lin, np.linspace(0.0, float(w.max()) * 1.05, 200))]
        if w_log is not None:
            curves.append((ax_log, w_log))
        for ax, ww in curves:
            ax.plot(ww, fit["theta_c_deg"] + fit["A_deg"] * ww ** fit["m"], "-", label=label)
        ax_lin.legend(**below)
    else:
        fig.suptitle(f"power-law fit Θ_c + A |Ω|^m: {fit.get('status', 'n/a')}")
    lin = fit.get("log_linear", {})
    if lin.get("status") == "ok" and w_log is not None:
        label = (f"a + b log₁₀|Ω|: b = {lin['slope_deg_per_decade']:.2f} ± "
                 f"{lin['slope_deg_per_decade_err']:.2f}° per decade\n"
                 f"χ²_red = {lin['chi2_red']:.2g} ({lin['dof']} dof)")
        line = lin["intercept_deg"] + lin["slope_deg_per_decade"] * np.log10(w_log)
        ax_log.plot(w_log, line, "--", label=label)
    if ax_log.get_legend_handles_labels()[0]:  # either fit's curve, or both
        ax_log.legend(**below)
    for ax in (ax_lin, ax_log):
        ax.set_xlabel("|Ω| (rad/s)")
    ax_lin.set_ylabel("Θ (deg)")
    if finite:
        ax_lin.set_xlim(left=0)
    if positive.size:
        ax_log.set_xscale("log")
        ax_log.xaxis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        ax_log.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
        ax_log.xaxis.set_minor_formatter(ticker.NullFormatter())
    save(fig, path)
