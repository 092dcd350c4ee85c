"""The spheres' steady angle against the shear rate group, from the committed tables.

One figure, ``similarity/theta_pi_s.png``: Θ (deg, 95 % interval) against
Π_S = γ_S |Ω| R_drum / g for every complete labelled run of ``similarity/runs.csv`` with
friction between the grains (the μ = 0 runs stand at Θ = 0 and are the frictionless floor,
not a point of the law) and for the spheres' Froude sweeps at pilot and full size (the
preset's γ's, so Π_S grows with |Ω| there). Colour is the simulated Froude number
Fr = Ω² R_drum / g (a perceptual map on a log scale), the marker the wall, the fill the size.
If Θ follows the rate groups and not Fr, points of one Π_S and wall meet whatever their colour.
The paper's Ω = 0.002 … 0.1 s⁻¹ under both readings is shaded along the axis for the full-size
drum, and its Θ_c ≈ 8° drawn as a line. ``report.py`` draws it with every render
(:func:`draw`), passing the paper's Π_S ranges from its mapping of the paper's Ω.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.colors import LogNorm
from matplotlib.lines import Line2D

from drumgen.model.rate_groups import rate_groups
from drumgen.scene import load_scene

HERE = Path(__file__).resolve().parent
FIGURE = HERE / "similarity" / "theta_pi_s.png"
TABLE = HERE / "similarity" / "runs.csv"
#: The spheres' Froude sweeps drawn beside the labelled runs: (label, folder).
SWEEPS = (("pilot", HERE / "pilot" / "spheres"), ("full", HERE / "full" / "spheres"))
#: The paper's Θ_c (deg), as printed.
PAPER_THETA_C_DEG = 8.0
#: A drum radius (m) from which a run counts as full size (the pilot's is 80 mm / √6 ≈ 33 mm).
FULL_SIZE_RADIUS_M = 0.06
MARKERS = {"smooth": "o", "rough": "s"}
COLUMNS = ("label", "size", "wall", "fr", "pi_s", "theta_deg", "ci_low", "ci_high")


def _wall(text: str) -> str:
    return "rough" if str(text).startswith("rough") else "smooth"


def _size(radius_m: float) -> str:
    return "full" if radius_m >= FULL_SIZE_RADIUS_M else "pilot"


def labelled_points(table: pd.DataFrame, root: Path = HERE) -> pd.DataFrame:
    """The complete labelled runs with μ > 0, one row each (:data:`COLUMNS`); a run's size
    from the drum radius of its committed point scene (next to its ``source``)."""
    rows = []
    for r in table.to_dict("records"):
        if not float(r["mu"]) > 0.0 or not math.isfinite(float(r["theta_deg"])):
            continue
        scenes = sorted((root / str(r["source"])).parent.glob("points/*/scene.toml"))
        radius = load_scene(scenes[0]).drum.radius
        rows.append({"label": r["name"], "size": _size(radius), "wall": _wall(r["wall"]),
                     "fr": float(r["fr"]), "pi_s": float(r["pi_s"]),
                     "theta_deg": float(r["theta_deg"]), "ci_low": float(r["ci_low"]),
                     "ci_high": float(r["ci_high"])})
    return pd.DataFrame(rows, columns=list(COLUMNS))


def sweep_points(label: str, folder: Path) -> pd.DataFrame:
    """A committed sweep's points (:data:`COLUMNS`), Π_S from each point's own scene."""
    table = pd.read_csv(folder / "sweep.csv")
    rows = []
    for r in table.to_dict("records"):
        scene = load_scene(folder / "points" / str(r["point"]) / "scene.toml")
        rows.append({"label": f"{label} sweep {r['point']}", "size": _size(scene.drum.radius),
                     "wall": _wall(scene.drum.wall),
                     "fr": float(r["froude"]), "pi_s": rate_groups(scene).pi_s,
                     "theta_deg": float(r["theta_mean_deg"]),
                     "ci_low": float(r["theta_ci_low_deg"]),
                     "ci_high": float(r["theta_ci_high_deg"])})
    return pd.DataFrame(rows, columns=list(COLUMNS))


def plot(runs: pd.DataFrame, sweeps: dict[str, pd.DataFrame],
         paper: dict[str, tuple[float, float]], out: Path) -> Path:
    """Draw the figure to ``out`` (PNG) and return it."""
    every = pd.concat([runs, *sweeps.values()], ignore_index=True)
    norm = LogNorm(vmin=min(1e-6, every["fr"].min()), vmax=max(1e-2, every["fr"].max()))
    cmap = plt.get_cmap("viridis")
    fig, ax = plt.subplots(figsize=(7.2, 4.8), constrained_layout=True)
    for label, pts in sweeps.items():
        pts = pts.sort_values("pi_s")
        ax.plot(pts["pi_s"], pts["theta_deg"], color="0.6", lw=1.0, zorder=1,
                ls="-" if label == "full" else ":")
    for _, p in every.iterrows():
        colour = cmap(norm(p["fr"]))
        full = p["size"] == "full"
        ax.errorbar(p["pi_s"], p["theta_deg"],
                    yerr=[[p["theta_deg"] - p["ci_low"]], [p["ci_high"] - p["theta_deg"]]],
                    fmt=MARKERS[p["wall"]], ms=7 if full else 6, mew=1.3, capsize=2.5,
                    color=colour, mfc=colour if full else "white", mec=colour, zorder=3)
    ax.axhline(PAPER_THETA_C_DEG, color="0.3", ls="--", lw=1.0, zorder=0)
    ax.text(0.02, PAPER_THETA_C_DEG + 0.3, r"paper's $\Theta_c \approx 8°$",
            transform=ax.get_yaxis_transform(), fontsize=9, color="0.3")
    ax.set_xscale("log")
    lo, hi = ax.get_ylim()
    ax.set_ylim(min(lo, PAPER_THETA_C_DEG - 2.0), hi + 0.2 * (hi - lo))
    for (reading, (p_lo, p_hi)), row in zip(paper.items(), (0.94, 0.85), strict=False):
        ax.plot([p_lo, p_hi], [row, row], transform=ax.get_xaxis_transform(), lw=4,
                color="0.75", solid_capstyle="butt")
        ax.text(p_lo, row + 0.025, f"the paper's Ω = 0.002 … 0.1 s⁻¹ read as {reading} (full size)",
                transform=ax.get_xaxis_transform(), va="bottom", fontsize=8, color="0.3")
    ax.set_xlabel(r"$\Pi_S = \gamma_S\,|\Omega|\,R_{\rm drum}\,/\,g$ (dimensionless)")
    ax.set_ylabel(r"$\Theta$ (deg), 95 % interval")
    bar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax)
    bar.set_label(r"simulated $\mathrm{Fr} = \Omega^2 R_{\rm drum}\,/\,g$")
    handles = [Line2D([], [], ls="", marker=MARKERS[wall], color="0.2",
                      mfc="0.2" if size == "full size" else "white", label=f"{wall} wall, {size}")
               for wall in MARKERS for size in ("full size", "pilot")]
    handles += [Line2D([], [], color="0.6", ls="-", label="full-size Fr sweep (preset γ's)"),
                Line2D([], [], color="0.6", ls=":", label="pilot Fr sweep (preset γ's)")]
    ax.legend(handles=handles, loc="lower right", fontsize=8, framealpha=0.9)
    ax.set_title("Spheres: steady angle against the shear rate group", fontsize=11)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out


def draw(paper: dict[str, tuple[float, float]], out: Path = FIGURE) -> Path:
    """The figure from the committed tables; ``paper``: the full-size spheres' Π_S at the
    paper's lowest and highest Ω, per reading of its "1/s"."""
    runs = labelled_points(pd.read_csv(TABLE)) if TABLE.is_file() else pd.DataFrame(
        columns=list(COLUMNS))
    sweeps = {label: sweep_points(label, folder) for label, folder in SWEEPS}
    return plot(runs, sweeps, paper, out)
