"""``drumgen demo``'s page: ``DIR/index.html`` from ``templates/html/demo.html.j2``, one
self-contained file (images embedded) with the scene, the decks, the runs, their figures and
the table of the checks."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from drumgen.core.atomic import write_text
from drumgen.observables.plots import QUANTITIES, save
from drumgen.report.html import data_uri, render
from drumgen.scene.derived import froude

PAGE = "index.html"
FIGURES = "figures"
#: The engine whose snapshot and space-time plot the page shows, in order of preference.
SHOWN = ("lammps", "liggghts", "reference")
#: Line styles per engine (one colour each, the reference dashed), as in the compare report.
STYLE = {"reference": {"color": "tab:green", "ls": "--"}, "lammps": {"color": "tab:blue"},
         "liggghts": {"color": "tab:orange"}}


def theta_per_engine(series: Mapping[str, pd.DataFrame], path: Path) -> Path | None:
    """Θ(t) of every engine's run on one axis."""
    import matplotlib.pyplot as plt

    runs = {k: v for k, v in series.items() if "theta_deg" in v.columns and len(v)}
    if not runs:
        return None
    fig, ax = plt.subplots(figsize=(8.0, 4.0), layout="constrained")
    for name, df in runs.items():
        ax.plot(df["time_s"], df["theta_deg"], label=name, lw=1.4,
                **STYLE.get(name, {}))  # type: ignore[arg-type]
    ax.set_xlabel(QUANTITIES["time_s"])
    ax.set_ylabel(QUANTITIES["theta_deg"])
    ax.legend(title="engine")
    ax.grid(alpha=0.3)
    save(fig, path)
    return path


def _checks(checks_dir: Path, engines: Sequence[str]) -> dict[str, Any]:
    doc_path = checks_dir / "comparison.json"
    try:
        doc = json.loads(doc_path.read_text())
    except (OSError, ValueError):
        return {"total": 0, "passed_count": 0, "tiers": [], "engines": [], "summary": [],
                "rows": [], "report": str(checks_dir / "report.html"),
                "not_run": f"No comparison was written ({doc_path} missing)."}
    rows = [{"tier": int(c["tier"]), "engines": list(c["engines"]), "name": c["name"],
             "value": float(c["value"]) if c.get("value") is not None else math.nan,
             "tolerance": float(c["tolerance"]), "status": c["status"]}
            for c in doc.get("checks", [])]
    tiers = sorted({r["tier"] for r in rows}) or list(doc.get("tiers", []))
    under_test = [e for e in engines if any(r["engines"][-1] == e for r in rows)]
    summary = []
    for tier in tiers:
        cells = []
        for e in under_test:
            mine = [r for r in rows if r["tier"] == tier and r["engines"][-1] == e]
            if not mine:
                cells.append("the baseline" if e == "reference" else "not run")
                continue
            bad = [r for r in mine if r["status"] != "passed"]
            cells.append(f"passed {len(mine)} of {len(mine)}" if not bad else
                         f"failed {len(bad)} of {len(mine)}")
        summary.append({"tier": tier, "cells": cells})
    return {"total": len(rows), "passed_count": sum(r["status"] == "passed" for r in rows),
            "tiers": tiers, "engines": under_test, "summary": summary, "rows": rows,
            "report": (checks_dir / "report.html").as_posix(),
            "not_run": ("Tier 4 (steady ensembles of each engine against the reference, with a "
                        "power check) needs runs of many turns and is not run here: "
                        "drumgen compare SCENE runs all four tiers.")}


def write_page(out: Path, *, scene: Any, explanation: str, decks: list[dict[str, Any]],
               runs: Mapping[str, dict[str, Any]], errors: Mapping[str, str], checks_dir: Path,
               timings: Mapping[str, float]) -> Path:
    """Write ``out/index.html`` (and its figures in ``out/figures/``); returns its path."""

    out = Path(out)
    figs = out / FIGURES
    figs.mkdir(parents=True, exist_ok=True)
    engines = [*runs, *errors]
    series: dict[str, pd.DataFrame] = {}
    rows = []
    for e in [e for e in ("reference", "lammps", "liggghts") if e in engines]:
        folder = out / "runs" / e
        if e in errors:
            rows.append({"engine": e, "error": errors[e]})
            continue
        m = runs[e]["manifest"]
        try:
            table = pd.read_csv(folder / "observables.csv")
        except OSError:
            table = pd.DataFrame()
        series[e] = table
        theta_end = (float(table["theta_deg"].dropna().iloc[-1])
                     if "theta_deg" in table and table["theta_deg"].notna().any() else math.nan)
        rows.append({"engine": e, "error": None, "steps": m["steps"], "particles": m["particles"],
                     "run_s": runs[e]["run_s"], "rate": m["particle_steps_per_s"],
                     "theta_end": theta_end, "folder": folder.relative_to(out).as_posix()})
    figures = []
    shown = next((e for e in SHOWN if e in runs), None)
    if shown is not None:
        snap = out / "runs" / shown / "snapshot.png"
        if snap.exists():
            figures.append({"src": data_uri(snap), "caption": (
                f"The last frame of the {shown} run: every grain drawn to scale, coloured by its "
                "speed.")})
    theta = theta_per_engine(series, figs / "theta.png")
    if theta is not None:
        figures.append({"src": data_uri(theta), "caption": (
            "Θ(t), the inclination of the bed (centre-of-mass method), of each engine's run "
            "from the same settled start.")})
    if shown is not None:
        st = out / "runs" / shown / "spacetime.png"
        if st.exists():
            figures.append({"src": data_uri(st), "caption": (
                f"Space-time plot of the {shown} run: the signed velocity of the surface grains "
                "along the surface (uphill positive) against time.")})
    checks = _checks(checks_dir, engines)
    ok = not errors and checks["total"] > 0 and checks["passed_count"] == checks["total"]
    verdict = (f"Every run finished and all {checks['total']} checks passed." if ok else
               f"{checks['passed_count']} of {checks['total']} checks passed"
               + (f"; runs failed: {', '.join(errors)}" if errors else "") + ".")
    steps = scene.run.n_steps
    ctx = {
        "title": f"drumgen demo: the {scene.name} drum through every engine",
        "verdict": verdict,
        "scene": {"n_grains": scene.grains.n_grains(), "model": scene.grains.model,
                  "drum_radius_mm": 1e3 * scene.drum.radius, "omega": scene.drum.omega,
                  "froude": froude(scene), "dt": scene.run.dt, "steps": steps,
                  "duration": steps * scene.run.dt,
                  "turns": steps * scene.run.dt * abs(scene.drum.omega) / (2 * math.pi)},
        "explanation": explanation, "decks": decks, "runs": rows, "figures": figures,
        "checks": {**checks, "report": _rel(checks["report"], out)},
        "timings": dict(timings),
    }
    page = out / PAGE
    write_text(page, render("html/demo.html.j2", **ctx))
    return page


def _rel(path: str, base: Path) -> str:
    p = Path(path)
    return p.relative_to(base).as_posix() if p.is_relative_to(base) else p.as_posix()
