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


def mapping() -> dict[str, Any]:
    """The paper's Ω under each reading, and the sweeps' window, in Fr and the Π's."""
    window = [float(f) for f in _sweep("full", "spheres")["froude"]]
    out: dict[str, Any] = {"window_froude": window, "models": {}}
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
        out["models"][model] = {"radius_m": big_r, "window": rows, "paper": paper,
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
            "shell_events": s.get("shell_turn_ratio_events_median", math.nan),
            "rise": w.get("rise_rate_over_omega_median", math.nan),
            "steps": r["steps"], "wall_s": r["wall_s"], "particles": r["particles"],
            "rate": r["particle_steps_per_s"],
        })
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
    out["rules"] = {"flat_s_shape": FLAT_S_SHAPE, "paper_theta": PAPER_LOW_THETA_DEG,
                    "paper_precision": PAPER_DEGREE_PRECISION, "several_cells": SEVERAL_CELLS,
                    "sharp_slip": SHARP_SLIP_DEG}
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


def context() -> dict[str, Any]:
    ctx: dict[str, Any] = {"mapping": mapping(), "sweeps": {}, "sensitivity": {},
                           "claims": {m: claims_context(m) for m in MODES},
                           "similarity": similarity_context(), "cost": cost_context()}
    for mode in MODES:
        for model in MODELS:
            ctx["sweeps"][f"{mode}/{model}"] = sweep_context(HERE / mode / model)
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
