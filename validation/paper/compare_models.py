"""The spheres-against-clumps numbers and figures of REPORT.md, from the collected tables.

    python validation/paper/compare_models.py MODE_DIR     # e.g. validation/paper/pilot

Reads ``MODE_DIR/<model>/sweep.csv`` and ``fit.json`` for the models present (spheres,
clumps) and writes

* ``MODE_DIR/claims.json``: per model the fit (Theta_c, m with 1-sigma errors and status) and
  the log-linear fit (Theta = a + b log10|Omega|: the slope b in deg per decade of |Omega|), the
  steady Theta, intermittency (CV of the mean surface speed), avalanche count, mean number of
  convection cells and S-shape measure at the lowest and the highest Froude number, the run
  cost (wall seconds, particle-steps per second, summed over points); and, when both models
  are present, the ratio Theta_clumps / Theta_spheres at each common Froude number with its
  1-sigma error (standard errors propagated in quadrature) and their mean;
* ``MODE_DIR/models_theta.png`` (Theta against Fr, both models, 95 % intervals) and
  ``MODE_DIR/models_intermittency.png`` (CV of v against Fr).

Everything is computed from the committed tables, so it regenerates exactly
(tests/drumgen/test_sweep_paper.py).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from drumgen.core.json_ready import json_ready

MODELS = ("spheres", "clumps")
AT = ("froude", "omega_rad_per_s", "theta_mean_deg", "theta_se_deg", "theta_ci_low_deg",
      "theta_ci_high_deg", "intermittency_cv", "n_avalanches", "avalanche_rate_per_s",
      "n_cells_mean", "surface_s_shape_mean", "revolutions", "sim_time_s")


def _row(table: pd.DataFrame, k: int) -> dict[str, Any]:
    r = table.iloc[k]
    return {c: (float(r[c]) if c in r and pd.notna(r[c]) else None) for c in AT}


def model_claims(d: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    table = pd.read_csv(d / "sweep.csv")
    fit = json.loads((d / "fit.json").read_text())
    done = table[table["theta_mean_deg"].notna()].sort_values("froude").reset_index(drop=True)
    out: dict[str, Any] = {
        "points": len(table), "points_with_theta": len(done),
        "fit": {k: fit.get(k) for k in ("status", "theta_c_deg", "theta_c_deg_err", "m",
                                        "m_err", "A_deg", "A_deg_err", "chi2_red", "n_points",
                                        "message")},
        "log_linear": {k: fit.get("log_linear", {}).get(k)
                       for k in ("status", "slope_deg_per_decade", "slope_deg_per_decade_err",
                                 "intercept_deg", "intercept_deg_err", "chi2_red", "n_points",
                                 "message")},
        "froude_range": [float(done["froude"].min()), float(done["froude"].max())]
        if len(done) else None,
        "theta_range_deg": [float(done["theta_mean_deg"].min()),
                            float(done["theta_mean_deg"].max())] if len(done) else None,
        "lowest": _row(done, 0) if len(done) else None,
        "highest": _row(done, len(done) - 1) if len(done) else None,
        "particles": int(table["particles"].max()) if table["particles"].notna().any() else None,
        "wall_s_total": float(table["wall_s"].sum()),
        "particle_steps_per_s_mean": float(table["particle_steps_per_s"].mean()),
        "sim_time_s_total": float(table["sim_time_s"].sum()),
    }
    return done, out


def main(argv: list[str]) -> int:
    mode_dir = Path(argv[1]) if len(argv) > 1 else Path(__file__).parent / "pilot"
    tables: dict[str, pd.DataFrame] = {}
    claims: dict[str, Any] = {"mode": mode_dir.name, "models": {}}
    for m in MODELS:
        if (mode_dir / m / "sweep.csv").is_file():
            tables[m], claims["models"][m] = model_claims(mode_dir / m)
    if not tables:
        sys.stderr.write(f"compare_models.py: no <model>/sweep.csv under {mode_dir}\n")
        return 2
    if len(tables) == 2:
        s, c = tables["spheres"], tables["clumps"]
        merged = s.merge(c, on="froude", suffixes=("_s", "_c"))
        ratio = merged["theta_mean_deg_c"] / merged["theta_mean_deg_s"]
        err = ratio * np.sqrt((merged["theta_se_deg_c"] / merged["theta_mean_deg_c"]) ** 2
                              + (merged["theta_se_deg_s"] / merged["theta_mean_deg_s"]) ** 2)
        claims["ratio_clumps_to_spheres"] = {
            "froude": merged["froude"].tolist(), "ratio": ratio.tolist(),
            "ratio_err": err.tolist(), "mean": float(ratio.mean()),
            "rule": "Theta_clumps / Theta_spheres at equal Froude number; 1-sigma error from "
                    "the block-average standard errors in quadrature",
        }
    (mode_dir / "claims.json").write_text(json.dumps(json_ready(claims), indent=2) + "\n")
    _plots(tables, mode_dir)
    print(f"{mode_dir / 'claims.json'}: {', '.join(tables)}")
    return 0


def _plots(tables: dict[str, pd.DataFrame], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    for m, t in tables.items():
        y = t["theta_mean_deg"].to_numpy(float)
        lo = y - t["theta_ci_low_deg"].to_numpy(float)
        hi = t["theta_ci_high_deg"].to_numpy(float) - y
        ax.errorbar(t["froude"], y, yerr=[np.nan_to_num(lo), np.nan_to_num(hi)], fmt="o-",
                    capsize=3, label=m)
    ax.set_xscale("log")
    ax.set_xlabel("Froude number Ω² R / g")
    ax.set_ylabel("steady Θ (deg, 95 % interval)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "models_theta.png", dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for m, t in tables.items():
        ax.plot(t["froude"], t["intermittency_cv"], "o-", label=m)
    ax.set_xscale("log")
    ax.set_xlabel("Froude number Ω² R / g")
    ax.set_ylabel("intermittency: CV of v̄ (steady part)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "models_intermittency.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
