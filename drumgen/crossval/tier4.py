"""Tier 4 of ``drumgen compare``: ensembles. The scene's drum, settled and turned (the scene's
run length), once per engine and once by the reference with that engine's own law, all from
the same start state; observables from the dumps (:func:`drumgen.observables.run.observe_run`):
mean Θ (``theta_deg``), mean surface speed (``surface_speed_m_per_s``) and the kinetic energy
(``ke_trans_J + ke_rot_J``), each a steady mean with its standard error from block averages
(:func:`drumgen.observables.steady.steady_mean`: first quarter dropped, 8 blocks, the same rule
as ``summary.json``).

The test ("intervals consistent"): Welch's two-sample t test on the block means,

    t = |m_engine − m_ref| / sqrt(se_engine² + se_ref²),
    ν = (se_e² + se_r²)² / (se_e⁴/(n_e − 1) + se_r⁴/(n_r − 1))   (Welch–Satterthwaite),

consistent when t ≤ t*_{1−α/2}(ν), with α = 0.05 / K Bonferroni-corrected over the K tier-4
agreement checks of the comparison (family-wise false-alarm rate ≤ 5 %).

Power check: the same test between the reference and the engine run with μ halved (grains and
wall) must find them inconsistent (t > t*); if it does not, the run was too short to tell a
wrong engine from a right one and the check is ``underpowered``, not passed.

Gear integrators are refused here: Gear-6 needs a much smaller step than the ensemble's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from drumgen.core.errors import DrumgenError
from drumgen.crossval.checks import FAILED, PASSED, UNDERPOWERED, Check, failed_check
from drumgen.crossval.runs import baseline_scene, with_updates
from drumgen.crossval.tier3 import divergence
from drumgen.observables.steady import steady_mean
from drumgen.scene import Scene

#: (column, label, unit) of the compared observables; ``ke_J`` = ke_trans_J + ke_rot_J.
OBSERVABLES = (("theta_deg", "mean Theta", "deg"),
               ("surface_speed_m_per_s", "mean surface speed", "m/s"),
               ("ke_J", "kinetic energy", "J"))
NEEDED = ("theta", "surface_speed", "kinetic_energy", "spacetime")
FAMILY_ALPHA = 0.05
MU_FACTOR = 0.5

#: Run names of one engine's ensemble: the engine, its baseline and the power run.
def run_names(engine: str) -> dict[str, str]:
    return {"engine": engine, "reference": f"reference-{engine}-law",
            "power": f"{engine}-mu-half"}


def ensemble_scene(scene: Scene) -> Scene:
    """The scene with the observables tier 4 needs (their dump columns) added."""
    names = list(dict.fromkeys([*scene.outputs.observables, *NEEDED]))
    return with_updates(scene, outputs={"observables": names})


def mu_halved(scene: Scene) -> Scene:
    """``scene`` with μ halved for grains and wall."""
    wc = scene.drum.wall_contact
    drum = {} if wc is None else {"wall_contact": {**wc.model_dump(mode="json"),
                                                   "mu": wc.mu * MU_FACTOR}}
    return with_updates(scene, contact={"mu": scene.contact.mu * MU_FACTOR}, drum=drum)


def jobs(scene: Scene, engines: list[str]) -> list[tuple[str, str, Scene]]:
    """(run name, engine, scene) of every tier-4 run, longest first (the reference)."""
    if scene.run.integrator != "verlet":
        raise DrumgenError(f"tier 4: run.integrator = {scene.run.integrator!r} (allowed: "
                           "verlet; Gear-6 needs a much smaller step than the ensemble's, keep "
                           "it out of tier 4)")
    ens = ensemble_scene(scene)
    out_ref, out_eng = [], []
    for e in engines:
        if e == "reference":
            continue
        names = run_names(e)
        out_ref.append((names["reference"], "reference", baseline_scene(ens, e)))
        deck = without_restarts(ens) if e == "liggghts" else ens
        out_eng.append((names["engine"], e, deck))
        out_eng.append((names["power"], e, mu_halved(deck)))
    return out_ref + out_eng


def without_restarts(scene: Scene) -> Scene:
    """``scene`` writing no restart file before its end. LIGGGHTS builds its neighbour lists
    again at every step it writes a restart file, which changes the summation order and so,
    the flow being chaotic, the trajectory; tier 4's runs are never resumed, so its LIGGGHTS
    runs write none and stay the runs its ensemble statistics were set up on."""
    return with_updates(scene, run={"checkpoint_every": scene.run.n_steps + 1})


def load_series(run_dir: Path) -> pd.DataFrame:
    """``observables.csv`` of an observed run with ``ke_J`` added."""
    df = pd.read_csv(Path(run_dir) / "observables.csv")
    if "ke_trans_J" in df.columns:
        df["ke_J"] = df["ke_trans_J"] + df.get("ke_rot_J", 0.0)
    return df


def stats_of(df: pd.DataFrame, column: str) -> dict[str, float]:
    return steady_mean(df["time_s"].to_numpy(float), df[column].to_numpy(float))


def welch(a: dict[str, float], b: dict[str, float], alpha: float) -> dict[str, float]:
    """Welch's statistic of two block-average results (module docstring)."""
    from scipy import stats

    va, vb = a["se"] ** 2, b["se"] ** 2
    se = math.sqrt(va + vb)
    t = abs(a["mean"] - b["mean"]) / se if se > 0 else (0.0 if a["mean"] == b["mean"]
                                                         else math.inf)
    na, nb = max(a["n_blocks"] - 1, 1), max(b["n_blocks"] - 1, 1)
    den = va * va / na + vb * vb / nb
    nu = (va + vb) ** 2 / den if den > 0 else float(na + nb)
    crit = float(stats.t.ppf(1.0 - alpha / 2.0, nu))
    return {"t": float(t), "nu": float(nu), "t_crit": crit, "difference": a["mean"] - b["mean"],
            "se_difference": se}


@dataclass
class Tier4Data:
    """For the report: per run name, its time series (time_s, theta_deg, ...) and run dir."""

    series: dict[str, pd.DataFrame] = field(default_factory=dict)
    dirs: dict[str, Path] = field(default_factory=dict)
    alpha: float = math.nan


def evaluate(engines: list[str], dirs: dict[str, Path], errors: dict[str, str],
             log: Callable[[str], None] = lambda _s: None) -> tuple[list[Check], Tier4Data]:
    """The tier-4 checks from the observed run directories ``dirs`` (run name -> dir; a run
    that failed is in ``errors`` with its message)."""
    deck = [e for e in engines if e != "reference"]
    k = len(deck) * len(OBSERVABLES)
    alpha = FAMILY_ALPHA / max(k, 1)
    data = Tier4Data(alpha=alpha)
    checks: list[Check] = []
    source = (f"Welch t test on block means (8 blocks, first quarter dropped), 95 % "
              f"family-wise: alpha = 0.05/{k} per check (Bonferroni); power: the same test must "
              "reject the engine with mu halved")
    for name, d in dirs.items():
        if name not in errors:
            data.series[name] = load_series(d)
            data.dirs[name] = d
    for e in deck:
        names = run_names(e)
        missing = [names[r] for r in ("engine", "reference", "power") if names[r] in errors]
        for col, label, unit in OBSERVABLES:
            metric = f"Welch t of {label} ({unit}), engine vs reference"
            if missing:
                checks.append(failed_check(
                    4, label, ("reference", e), metric,
                    "; ".join(f"{m}: {errors[m]}" for m in missing), math.nan, source))
                continue
            a = stats_of(data.series[names["engine"]], col)
            b = stats_of(data.series[names["reference"]], col)
            c = stats_of(data.series[names["power"]], col)
            agree = welch(a, b, alpha)
            power = welch(c, b, alpha)
            if agree["t"] > agree["t_crit"]:
                status = FAILED
            elif power["t"] <= power["t_crit"]:
                status = UNDERPOWERED
            else:
                status = PASSED
            keep = ("mean", "se", "ci_low", "ci_high", "n_samples", "n_blocks",
                    "block_lag1_corr", "steady_from_s")
            details: dict[str, Any] = {
                "engine": {q: a[q] for q in keep}, "reference": {q: b[q] for q in keep},
                "mu_half": {q: c[q] for q in keep}, "agreement": agree, "power": power,
                "alpha": alpha, "unit": unit,
            }
            if max(abs(a["block_lag1_corr"] or 0), abs(b["block_lag1_corr"] or 0)) > 0.3:
                details["note"] = "block means correlated (lag-1 > 0.3): the interval may be narrow"
            chk = Check(4, label, ("reference", e), metric, agree["t"], agree["t_crit"], source,
                        status, details)
            checks.append(chk)
            log(f"tier 4 {e} {label}: {status} (t = {agree['t']:.2f}, power t = "
                f"{power['t']:.2f}, t* = {agree['t_crit']:.2f})")
    return checks, data


def horizon(ref_dir: Path, eng_dir: Path, r_bar: float, fraction: float = 0.01
            ) -> tuple[int | None, np.ndarray, np.ndarray]:
    """First dumped step where the two ensemble runs part by ``fraction`` R̄ (tier 3's
    horizon, at the dump interval's resolution), and the divergence curve (steps, max|dx|/R̄)."""
    steps, d = divergence(ref_dir, eng_dir)
    apart = np.flatnonzero(d > fraction * r_bar)
    return (int(steps[apart[0]]) if apart.size else None), steps, d / r_bar
