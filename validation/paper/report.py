"""Render validation/paper/REPORT.md from the committed tables (REPORT.md.j2, Jinja).

    python validation/paper/report.py            # writes REPORT.md beside this file
    python validation/paper/report.py --check    # exit 1 if REPORT.md differs from a render

Every number in the report comes from a committed file through :func:`context`: the
presets (the mapping of the paper's Ω onto Froude numbers and rate groups), the sweeps'
``sweep.csv``, ``fit.json``, ``wall_slip.csv`` and ``sawtooth.csv`` under ``pilot/`` and
``full/``, the models' ``claims.json``, the similarity study's ``similarity/runs.csv`` and
the cost records (``full/<model>/runs.csv``, the points' manifests). The prose is the
template's; ``tests/validation/test_report.py`` renders it again and compares.
"""

from __future__ import annotations

import json
import math
import sys
import tomllib
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
import pandas as pd

from drumgen.model.rate_groups import rate_groups
from drumgen.scene import scene_from_dict
from drumgen.scene.presets import preset_text

HERE = Path(__file__).resolve().parent
TEMPLATE = "REPORT.md.j2"
REPORT = HERE / "REPORT.md"
#: The paper's lowest and highest Ω (its figures), as printed: a number per second.
PAPER_OMEGA = (0.002, 0.1)
#: The two readings of the paper's "1/s": radians or revolutions per second.
READINGS = {"rad/s": 1.0, "rev/s": 2.0 * math.pi}
#: The one speed the paper gives in an unambiguous unit: its power law Θ − Θ_c ∝ Ω^m holds
#: "for the interval 0 < Ω < 2 rpm"; "for larger angular velocities the profile is not close
#: to an even plane but S-shaped" (rev/min).
PAPER_FIT_RPM = 2.0
RAD_PER_S_PER_RPM = 2.0 * math.pi / 60.0
MODES = ("pilot", "full")
MODELS = ("spheres", "clumps")
SENSITIVITY = ("spheres-sd20", "spheres-mu0.1", "spheres-mugrains0.1", "spheres-ysi",
               "clumps-wall1.5r", "clumps-wall2r")
PRESET = {"spheres": "poeschel1995-spheres", "clumps": "poeschel1995-clumps"}


# --------------------------------------------------------------------------------------
# number formatting (the template's filters)
# --------------------------------------------------------------------------------------


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def sig(value: Any, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits, plain where %g is (from 10⁻⁴ up to
    10^digits), else as a·10ⁿ; a typographic minus for negative numbers; "n/a" for a missing
    or non-finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return "n/a"
    if not math.isfinite(x):
        return "n/a"
    text = f"{x:.{digits}g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        power = "10" + str(int(exponent)).translate(_SUPERSCRIPT)
        text = power if mantissa in ("1", "-1") else f"{mantissa}·{power}"
        if mantissa == "-1":
            text = "-" + text
    return text.replace("-", "−", 1) if text.startswith("-") else text


def fixed(value: Any, decimals: int = 2) -> str:
    """``value`` with ``decimals`` decimals; "n/a" when missing."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return "n/a"
    if not math.isfinite(x):
        return "n/a"
    text = f"{x:.{decimals}f}"
    return "−" + text[1:] if text.startswith("-") else text


def signed(value: Any, decimals: int = 2) -> str:
    """Like :func:`fixed` with a sign (a typographic minus)."""
    text = fixed(value, decimals)
    if text == "n/a" or text.startswith("−"):
        return text
    return "+" + text


# --------------------------------------------------------------------------------------
# the context
# --------------------------------------------------------------------------------------


def _preset_scene(model: str, omega: float | None = None):  # type: ignore[no-untyped-def]
    data = tomllib.loads(preset_text(PRESET[model]))
    if omega is not None:
        data["drum"]["omega"] = omega
    return scene_from_dict(data)


def _groups(model: str, omega: float) -> dict[str, Any]:
    """The full-size preset's groups at |Ω| = ``omega`` (rad/s, clockwise as the paper)."""
    scene = _preset_scene(model, -abs(omega))
    rg = rate_groups(scene)
    return {"omega": abs(omega), "froude": rg.froude, "pi_s": rg.pi_s, "pi_n": rg.pi_n,
            "pi_spring": rg.pi_spring,
            "v_star_surface": rg.crossover.surface_m_per_s if rg.crossover else None,
            "grip_deg": rg.grip.theta_deg if rg.grip is not None else None}


def reading_consistency(paper: list[dict[str, Any]]) -> dict[str, bool]:
    """Per reading of the paper's "1/s": whether its own statements agree with it. The paper
    shows its 0.1 s⁻¹ run S-shaped and its 0.002 s⁻¹ run nearly an even plane, and says the
    profile turns S-shaped above 2 rpm (:data:`PAPER_FIT_RPM`): a reading is consistent when it
    puts the paper's highest Ω above 2 rpm and its lowest below. ``paper``: :func:`mapping`'s
    rows of one model (each with ``reading`` and ``rpm``)."""
    out: dict[str, bool] = {}
    for reading in READINGS:
        rpm = sorted(row["rpm"] for row in paper if row["reading"] == reading)
        out[reading] = bool(rpm[0] < PAPER_FIT_RPM < rpm[-1])
    return out


def mapping() -> dict[str, Any]:
    """The paper's Ω under each reading, its 2 rpm, and the sweeps' window, in Fr and the Π's
    (each row with its speed in rpm)."""
    window = [float(f) for f in _sweep("full", "spheres")["froude"]]
    out: dict[str, Any] = {"window_froude": window, "models": {},
                           "fit_rpm": PAPER_FIT_RPM}
    for model in MODELS:
        scene = _preset_scene(model)
        big_r, g = scene.drum.radius, scene.gravity
        rows = [_groups(model, math.sqrt(fr * g / big_r)) | {"label": f"Fr {fr:g}"}
                for fr in window]
        paper = []
        for reading, factor in READINGS.items():
            for om in PAPER_OMEGA:
                paper.append(_groups(model, om * factor)
                             | {"label": f"{om:g} {reading}", "reading": reading})
        limit = _groups(model, PAPER_FIT_RPM * RAD_PER_S_PER_RPM) | {
            "label": f"{PAPER_FIT_RPM:g} rpm (the end of the paper's power law)"}
        for row in (*rows, *paper, limit):
            row["rpm"] = row["omega"] / RAD_PER_S_PER_RPM
        out["models"][model] = {"radius_m": big_r, "window": rows, "paper": paper,
                                "fit_limit": limit,
                                "consistent": reading_consistency(paper),
                                "gamma_s": scene.contact.gamma_s,
                                "gamma_n": scene.contact.gamma_n,
                                "gamma_sp": scene.bonds.gamma_sp if scene.bonds else None}
    return out


def _sweep(mode: str, model: str) -> pd.DataFrame:
    return pd.read_csv(HERE / mode / model / "sweep.csv")


def _optional_csv(path: Path) -> pd.DataFrame:
    return pd.read_csv(path) if path.is_file() else pd.DataFrame()


def sweep_rows(folder: Path) -> list[dict[str, Any]]:
    """A committed sweep's points with the figures the report quotes, in plan order."""
    table = pd.read_csv(folder / "sweep.csv")
    slip = _optional_csv(folder / "wall_slip.csv")
    saw = _optional_csv(folder / "sawtooth.csv")
    slip_by = {r["point"]: r for r in slip.to_dict("records")} if len(slip) else {}
    saw_by = {r["point"]: r for r in saw.to_dict("records")} if len(saw) else {}
    rows = []
    for r in table.to_dict("records"):
        s = slip_by.get(r["point"], {})
        w = saw_by.get(r["point"], {})
        rows.append({
            "point": r["point"], "froude": r["froude"], "omega": r["omega_rad_per_s"],
            "turns": r["revolutions"], "theta": r["theta_mean_deg"],
            "ci_low": r["theta_ci_low_deg"], "ci_high": r["theta_ci_high_deg"],
            "stationary": bool(r["stationary"]), "reason": r["stationarity_reason"],
            "lag1": r["block_lag1_corr"], "n_eff": r["n_effective"],
            "speed": r["surface_speed_mean_m_per_s"], "cv": r["intermittency_cv"],
            "events": r["n_avalanches"], "event_size": r["avalanche_size_mean_deg"],
            "s_shape": r["surface_s_shape_mean"], "s_shape_se": r["surface_s_shape_se"],
            "cells": r["n_cells_mean"], "shell": s.get("shell_turn_ratio", math.nan),
            "shell_median": s.get("shell_turn_ratio_median", math.nan),
            "shell_events": s.get("shell_turn_ratio_events_median", math.nan),
            "rise": w.get("rise_rate_over_omega_median", math.nan),
            "steps": r["steps"], "wall_s": r["wall_s"], "particles": r["particles"],
            "rate": r["particle_steps_per_s"],
        })
        rows[-1]["sharp"] = sharp_slips(rows[-1])
    return rows


def sweep_context(folder: Path) -> dict[str, Any]:
    fit = json.loads((folder / "fit.json").read_text())
    rows = sweep_rows(folder)
    return {"rows": rows, "at": {f"{r['froude']:g}": r for r in rows},
            "fit": fit, "log_linear": fit.get("log_linear", {}),
            "left_out": fit.get("left_out_not_stationary", []),
            "n": len(rows), "n_stationary": sum(r["stationary"] for r in rows),
            "path": str(folder.relative_to(HERE))}


#: The experiments whose runs test the similarity against the experiment's first run; E3's runs
#: use it (each stands for the paper's drum at one reading of its Ω) and compare with no run.
COMPARED = ("E1", "E2")

#: The surface figures a similarity row takes from its own sweep table (``source``): the
#: S-shape measure and its standard error, convection cells, the intermittency of v̄(t) and
#: the avalanches (the columns of ``drumgen sweep collect``).
SURFACE_COLUMNS = {"s_shape": "surface_s_shape_mean", "s_shape_se": "surface_s_shape_se",
                   "cells": "n_cells_mean", "cv": "intermittency_cv",
                   "events": "n_avalanches", "event_size": "avalanche_size_mean_deg"}

#: A surface reads as flat when its S-shape measure (the cubic term's height at the wall over
#: R_drum) is below this: at full size (R_drum = 80 mm) 4 mm, two grain diameters, the
#: resolution of a surface made of grains; the window's steadily flowing points stand at
#: |s| <= 0.01.
FLAT_S_SHAPE = 0.05


#: The paper's angle at its lowest Ω (0.002 s⁻¹), "Θ ≈ 8°", read as 8 ± 1° (it gives whole
#: degrees): a run's 95 % interval meeting [7°, 9°] is "near the paper's".
PAPER_LOW_THETA_DEG = 8.0
PAPER_DEGREE_PRECISION = 1.0

#: "Several" convection cells: a mean over the frame windows of at least 1.5 (more than one
#: cell in most windows).
SEVERAL_CELLS = 1.5

#: A "sharp" avalanche: a slip of Θ of at least 1° (the whole degrees the paper gives).
SHARP_SLIP_DEG = 1.0

#: A wall "grips" when the bed's outer shell turns at this fraction of Ω or more (the rough
#: walls' runs stand at 0.91 … 0.97, the smooth wall's at 0.68 … 0.73 in the window).
GRIPS_SHELL = 0.9

#: A bed "rests" when its outer shell turns at less than this fraction of Ω: the wall slides
#: under a heap that does not flow (the frictionless beds stand at 0.002 … 0.005).
RESTING_SHELL = 0.1

#: An emulation keeps a run's fluctuations when its intermittency CV(v̄) and its mean slip
#: both lie within this factor of the direct run's (single runs have no error on either, so a
#: factor, not an interval: the slip sizes of one run scatter by about that much between
#: halves of a turn).
FLUCTUATION_FACTOR = 2.0


def within_factor(a: float, b: float, factor: float = FLUCTUATION_FACTOR) -> bool | None:
    """Whether positive ``a`` and ``b`` lie within ``factor`` of each other; None if either is
    missing or not positive."""
    if not (math.isfinite(a) and math.isfinite(b)) or a <= 0 or b <= 0:
        return None
    return max(a, b) / min(a, b) <= factor


def sharp_slips(row: dict[str, Any]) -> bool:
    """Whether a sweep point's slips are sharp (mean ΔΘ ≥ :data:`SHARP_SLIP_DEG`)."""
    return bool(row["events"] > 0 and row["event_size"] >= SHARP_SLIP_DEG)


def paper_low_omega(row: dict[str, Any]) -> dict[str, Any]:
    """A run at the paper's lowest Ω held against the paper's claims there (see the rules
    above): ``near_8`` (its interval meets 8 ± 1°), ``flat``, ``several_cells``, ``sharp``
    (its mean slip is at least :data:`SHARP_SLIP_DEG`); None where a figure is missing."""
    surf = row["surface"]
    lo = PAPER_LOW_THETA_DEG - PAPER_DEGREE_PRECISION
    hi = PAPER_LOW_THETA_DEG + PAPER_DEGREE_PRECISION

    def known(x: float) -> bool:
        return x is not None and math.isfinite(x)

    return {"near_8": bool(row["ci_low"] <= hi and row["ci_high"] >= lo),
            "above_8": bool(row["ci_low"] > hi),
            "grips": bool(row["shell_turn_ratio"] >= GRIPS_SHELL),
            "rests": bool(row["shell_turn_ratio"] < RESTING_SHELL),
            "flat": surf["flat"],
            "several_cells": (surf["cells"] >= SEVERAL_CELLS) if known(surf["cells"]) else None,
            "sharp": (surf["event_size"] >= SHARP_SLIP_DEG) if known(surf["event_size"])
            else (False if surf["events"] == 0 else None)}


def _surface(row: dict[str, Any]) -> dict[str, Any]:
    """The row's surface figures from its committed sweep table (NaN where it has none)."""
    path = HERE / str(row["source"])
    table = _optional_csv(path)
    if not len(table):
        return dict.fromkeys(SURFACE_COLUMNS, math.nan) | {"flat": None}
    rec = table.iloc[0]
    out = {k: float(rec[c]) if c in rec else math.nan for k, c in SURFACE_COLUMNS.items()}
    out["flat"] = (abs(out["s_shape"]) < FLAT_S_SHAPE) if math.isfinite(out["s_shape"]) else None
    return out


def similarity_context() -> dict[str, Any]:
    """The similarity runs (``similarity/runs.csv``) by experiment, with each run's
    comparison to its experiment's reference run (the first of the experiment's rows in
    the study file; only the experiments of :data:`COMPARED`): the difference of the angles
    and the half-width of its 95 % interval, √(h_ref² + h²) from the two runs' own half-widths
    (independent runs); and each run's surface figures (:func:`_surface`)."""
    sys.path.insert(0, str(HERE))
    import similarity

    _ref, runs = similarity.load_study()
    table = _optional_csv(similarity.TABLE)
    by_name = {r["name"]: r for r in table.to_dict("records")} if len(table) else {}
    out: dict[str, Any] = {"experiments": {}, "n_planned": len(runs), "n_done": len(by_name)}
    for run in runs:
        exp = out["experiments"].setdefault(run.experiment, {"planned": [], "rows": []})
        exp["planned"].append(run)
        row = by_name.get(run.name)
        if row is not None:
            exp["rows"].append(dict(row))
    for name, exp in out["experiments"].items():
        ref = next((r for r in exp["rows"] if r["name"] == exp["planned"][0].name), None)
        if name not in COMPARED:
            ref = None
        exp["compared"] = name in COMPARED
        exp["reference"] = ref
        for row in exp["rows"]:
            row["surface"] = _surface(row)
            row["paper"] = paper_low_omega(row)
            row["is_reference"] = row is ref
            if ref is None or row is ref:
                row["delta"] = row["delta_hw"] = math.nan
                row["agrees"] = None
                continue
            h0 = 0.5 * (ref["ci_high"] - ref["ci_low"])
            h1 = 0.5 * (row["ci_high"] - row["ci_low"])
            row["delta"] = row["theta_deg"] - ref["theta_deg"]
            row["delta_hw"] = math.hypot(h0, h1)
            both = bool(row["stationary"]) and bool(ref["stationary"])
            row["agrees"] = (abs(row["delta"]) <= row["delta_hw"]) if both else None
    out["by_name"] = {row["name"]: row for exp in out["experiments"].values()
                      for row in exp["rows"]}
    preset_gamma_s = _preset_scene("spheres").contact.gamma_s
    for row in out["by_name"].values():
        row["scaling"] = preset_gamma_s / row["gamma_s"]
    out["emulation"] = emulation_reach(out["by_name"])
    out["rules"] = {"flat_s_shape": FLAT_S_SHAPE, "paper_theta": PAPER_LOW_THETA_DEG,
                    "paper_precision": PAPER_DEGREE_PRECISION, "several_cells": SEVERAL_CELLS,
                    "sharp_slip": SHARP_SLIP_DEG, "grips_shell": GRIPS_SHELL,
                    "resting_shell": RESTING_SHELL,
                    "fluctuation_factor": FLUCTUATION_FACTOR}
    return out


#: The emulation's test pair: the direct run a decade of Ω below the window and its emulation.
DIRECT_RUN, EMULATED_RUN = "e2-fr1e-6-direct", "e2-fr1e-4-emulated"


def emulation_reach(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """What the similarity runs show the emulation keeps, and how far: ``scaling`` is the
    largest γ scaling (preset γ_S over the run's) of a compared run that agrees with its
    reference (E1, E2; None if none does); ``keeps_cv`` and ``keeps_slip`` whether the
    emulation's CV(v̄) and mean slip lie within :data:`FLUCTUATION_FACTOR` of the direct run's
    (None while either run is missing)."""
    agreeing = [r["scaling"] for r in rows.values() if r.get("agrees")]
    direct, emulated = rows.get(DIRECT_RUN), rows.get(EMULATED_RUN)
    out: dict[str, Any] = {"scaling": max(agreeing) if agreeing else None,
                           "keeps_cv": None, "keeps_slip": None}
    if direct is not None and emulated is not None:
        out["keeps_cv"] = within_factor(direct["surface"]["cv"], emulated["surface"]["cv"])
        out["keeps_slip"] = within_factor(direct["surface"]["event_size"],
                                          emulated["surface"]["event_size"])
    out["keeps_fluctuations"] = (None if out["keeps_cv"] is None or out["keeps_slip"] is None
                                 else out["keeps_cv"] and out["keeps_slip"])
    return out


def claims_context(mode: str) -> dict[str, Any]:
    return json.loads((HERE / mode / "claims.json").read_text())


def cost_context() -> dict[str, Any]:
    """Per full-size model: points, particle-steps, point wall time, the rate total over
    total; and the similarity runs' rates (from their committed manifests)."""
    out: dict[str, Any] = {}
    for model in MODELS:
        rows = sweep_rows(HERE / "full" / model)
        ps = sum(r["particles"] * r["steps"] for r in rows)
        wall = sum(r["wall_s"] for r in rows)
        out[model] = {"points": len(rows), "particle_steps": ps, "wall_h": wall / 3600.0,
                      "rate": ps / wall if wall else math.nan,
                      "particles": rows[0]["particles"] if rows else math.nan}
    return out


def max_flowing_cells(runs: dict[str, dict[str, Any]], sweeps: list[dict[str, Any]]) -> float:
    """The most convection cells per window any run of ours counts whose bed flows: the
    similarity runs with μ > 0 whose bed does not rest, and the sweeps' points (the contexts
    :func:`sweep_context` built); NaN if none has a count."""
    cells = [r["surface"]["cells"] for r in runs.values()
             if r["mu"] > 0 and not r["paper"]["rests"]]
    cells += [r["cells"] for sweep in sweeps for r in sweep["rows"]]
    finite = [float(c) for c in cells if c is not None and math.isfinite(float(c))]
    return max(finite) if finite else math.nan


def stationary_ratio_mean(ratio: dict[str, Any], spheres: dict[str, Any],
                          clumps: dict[str, Any]) -> dict[str, Any]:
    """The clumps-to-spheres ratio of Θ (``claims.json``'s ``ratio_clumps_to_spheres``) over
    the Froude numbers where both sweeps' points are stationary: their mean and count."""
    kept = [r for fr, r in zip(ratio["froude"], ratio["ratio"], strict=True)
            if spheres["at"][f"{fr:g}"]["stationary"] and clumps["at"][f"{fr:g}"]["stationary"]]
    return {"mean": sum(kept) / len(kept) if kept else math.nan, "n": len(kept)}


def context() -> dict[str, Any]:
    ctx: dict[str, Any] = {"mapping": mapping(), "sweeps": {}, "sensitivity": {},
                           "claims": {m: claims_context(m) for m in MODES},
                           "similarity": similarity_context(), "cost": cost_context()}
    for mode in MODES:
        for model in MODELS:
            ctx["sweeps"][f"{mode}/{model}"] = sweep_context(HERE / mode / model)
        ctx["claims"][mode]["ratio_stationary"] = stationary_ratio_mean(
            ctx["claims"][mode]["ratio_clumps_to_spheres"], ctx["sweeps"][f"{mode}/spheres"],
            ctx["sweeps"][f"{mode}/clumps"])
    ctx["similarity"]["max_cells"] = max_flowing_cells(
        ctx["similarity"]["by_name"], [ctx["sweeps"][f"{mode}/spheres"] for mode in MODES])
    for name in SENSITIVITY:
        folder = HERE / "pilot" / f"sens-{name}"
        if (folder / "sweep.csv").is_file():
            ctx["sensitivity"][name] = sweep_context(folder)
    return ctx


def render(ctx: dict[str, Any] | None = None) -> str:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(HERE)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True)
    env.filters.update(sig=sig, fixed=fixed, signed=signed)
    env.globals.update(isfinite=lambda x: x is not None and math.isfinite(float(x)),
                       np=np)
    return env.get_template(TEMPLATE).render(**(ctx or context()))


def paper_pi_s_ranges(groups: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """Π_S at the paper's lowest and highest Ω per reading, from :func:`mapping`'s rows of one
    model (``mapping()["models"][model]``)."""
    out: dict[str, tuple[float, float]] = {}
    for reading in READINGS:
        values = [row["pi_s"] for row in groups["paper"] if row["reading"] == reading]
        out[reading] = (min(values), max(values))
    return out


def draw_figures(ctx: dict[str, Any]) -> list[Path]:
    """The report's own figures (beside the sweeps', which ``drumgen sweep collect`` draws):
    Θ against Π_S for the spheres (``rate_group_figure.py``)."""
    sys.path.insert(0, str(HERE))
    import rate_group_figure

    spheres = ctx["mapping"]["models"]["spheres"]
    return [rate_group_figure.draw(paper_pi_s_ranges(spheres))]


def main(argv: list[str]) -> int:
    ctx = context()
    text = render(ctx)
    if "--check" in argv:
        same = REPORT.is_file() and REPORT.read_text() == text
        print(f"{REPORT}: {'up to date' if same else 'differs from a fresh render'}")
        return 0 if same else 1
    REPORT.write_text(text)
    print(f"{REPORT}: rendered")
    for figure in draw_figures(ctx):
        print(f"{figure}: drawn")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
