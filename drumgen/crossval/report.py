"""The ``drumgen compare`` report: ``report.md``, ``report.html`` (self-contained) and the PNGs
beside them.

Order: one summary table (engine × tier: status and worst margin = value / tolerance), the
checks that did not pass, the fidelity tables (each deck's verdicts beside the measured
difference of its law from the scene's law, per term), the plots (Θ(t) of every run on one
axis, the signed surface velocity's space-time plots stacked on one time axis, the tier-1
force-difference histograms, the e(v) curves, oblique impacts, the trajectory divergence of
tier 3), the small accuracy study, and every check with its tolerance and where the tolerance
comes from.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_text
from drumgen.crossval.checks import Check, summary
from drumgen.crossval.results import Results
from drumgen.crossval.tier2 import ANGLES_DEG
from drumgen.report import figures
from drumgen.report.document import Document, to_html, to_markdown

REPORT_MD = "report.md"
REPORT_HTML = "report.html"
TIER_NAMES = {1: "forces", 2: "analytic few-body", 3: "trajectories", 4: "ensembles"}


def _g(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return f"{v:.{digits}g}"
    return str(v)


def summary_rows(checks: list[Check], engines: list[str], tiers: list[int]) -> list[list[str]]:
    """Engine × tier cells: ``status (worst margin m)`` or ``-`` (no check)."""
    table = summary(checks)
    rows = []
    for e in engines:
        row = [e]
        for t in tiers:
            cell = table.get((e, t))
            if cell is None:
                row.append("-")
            else:
                n = cell["n"]
                text = (f"{cell['status']} ({n} check{'s' if n != 1 else ''}, worst margin "
                        f"{_g(cell['worst_margin'], 2)}")
                power = [c.details["power"]["t"] / c.details["power"]["t_crit"]
                         for c in checks if c.engine == e and c.tier == t
                         and isinstance(c.details.get("power"), dict)]
                if power:
                    text += f"; weakest power t/t* {_g(min(power), 2)}"
                row.append(text + ")")
        rows.append(row)
    return rows


def check_rows(checks: list[Check]) -> list[list[str]]:
    return [[c.status, str(c.tier), c.name, ", ".join(c.engines), c.metric, _g(c.value),
             _g(c.tolerance), _g(c.margin, 2), c.tolerance_source] for c in checks]


CHECK_HEADER = ["status", "tier", "check", "engines", "metric", "value", "tolerance", "margin",
                "tolerance source"]


def _tier4_rows(checks: list[Check]) -> list[list[str]]:
    rows = []
    for c in checks:
        if c.tier != 4 or "engine" not in c.details:
            continue
        d = c.details
        e, r, h = d["engine"], d["reference"], d["mu_half"]

        def ci(s: dict[str, Any]) -> str:
            return f"{_g(s['mean'], 4)} [{_g(s['ci_low'], 4)}, {_g(s['ci_high'], 4)}]"

        rows.append([c.engine, c.name, ci(r), ci(e), ci(h), _g(d["agreement"]["t"]),
                     _g(d["power"]["t"]), _g(d["agreement"]["t_crit"]), c.status])
    return rows


def build(res: Results) -> Document:
    """The report document; writes the PNGs into ``res.out``."""
    out = res.out
    sc = res.scene
    doc = Document(f"drumgen compare: {sc.name}")
    doc.p(f"Scene `{res.scene_path}` (sha256 {sc.sha256()[:16]}), engines: "
          f"{', '.join(res.engines)}; tiers {', '.join(map(str, res.tiers))}. "
          f"{sum(c.passed for c in res.checks)} of {len(res.checks)} checks passed. "
          f"Wall time {_g(res.timings_s.get('total', math.nan), 4)} s.")
    doc.h(1, "Summary")
    header = ["engine"] + [f"tier {t}: {TIER_NAMES[t]}" for t in res.tiers]
    doc.table(header, summary_rows(res.checks, res.engines, res.tiers))
    doc.p("Margin = value / tolerance of the check (≤ 1 passes; for tier 4 the Welch t "
          "statistic over its critical value). An `underpowered` check could not tell a "
          "wrong engine from a right one (the engine with μ halved was not rejected: power "
          "t/t* ≤ 1) and counts as not passed.")
    applicability = res.applicability  # clump scenes: drumgen.crossval.compare_clumps
    if applicability:
        doc.h(2, "Tiers that apply")
        doc.p("Every selected tier per deck engine: whether it ran for this scene and why "
              "(a tier that does not apply is listed here, not skipped).")
        doc.table(["tier", "engine", "applies", "why"], applicability)
    bad = [c for c in res.checks if not c.passed]
    if bad:
        doc.h(2, "Checks that did not pass")
        doc.table(CHECK_HEADER, check_rows(bad))
    if res.versions:
        doc.ul([f"{k}: {v}" for k, v in res.versions.items()])
    for note in res.notes:
        doc.p(note)

    # --- fidelity ------------------------------------------------------------------------
    if res.fidelity:
        doc.h(1, "Fidelity: each deck's verdicts and the measured law differences")
        doc.p("Each engine is compared with the reference running that engine's own law "
              "(tiers 1-4); how far that law is from the scene's own law is stated here: "
              "the deck's verdict per term (drumgen.engines.contact), and the difference "
              "measured on "
              "the start state with the tier-1 random velocities (max: max |X_engine - "
              "X_paper| over contacts / max |X_paper|; median: median per-contact relative "
              "difference).")
        for engine, rows in res.fidelity.items():
            doc.h(2, f"{engine}: the deck's verdicts")
            doc.table(["term", "verdict", "bound", "detail"],
                      [[r.term, r.verdict, _g(r.bound), r.detail] for r in rows])
            diffs = res.law_differences.get(engine, [])
            if diffs:
                verdict = {r.term: r.verdict for r in rows}
                alias = {"torque": "torque_arm", "wall_normal_elastic": "wall_elastic",
                         "wall_normal_damping": "wall_damping"}
                doc.h(2, f"{engine}: measured difference from the scene's law")
                doc.table(["term", "contacts", "max (rel. to max |X_paper|)",
                           "median per contact", "max |X_paper|", "deck's verdict"],
                          [[d.term, str(d.contacts), _g(d.max_rel), _g(d.median_rel),
                            _g(d.paper_scale), verdict.get(alias.get(d.term, d.term), "-")]
                           for d in diffs])

    # --- plots ---------------------------------------------------------------------------
    doc.h(1, "Plots")
    t4 = res.tier4
    if t4 is not None and t4.series:
        p = figures.theta_series(t4.series, out / "theta_t.png")
        if p:
            doc.img(p, "Theta(t) of every tier-4 run (reference with each engine's law dashed, "
                       "mu halved dotted); the shaded spin-up is dropped from the means")
        import pandas as pd

        tables = {}
        for name, d in t4.dirs.items():
            f = Path(d) / "spacetime.csv"
            if f.exists() and "mu-half" not in name:
                tables[name] = pd.read_csv(f)
        p = figures.spacetime_grid(tables, out / "spacetime.png")
        if p:
            doc.img(p, "The signed surface velocity along the surface (uphill positive) "
                       "against time, one panel per run, one colour scale")
        rows = _tier4_rows(res.checks)
        if rows:
            doc.h(2, "Tier 4: steady means with 95 % intervals")
            doc.table(["engine", "observable", "reference (engine's law)", "engine",
                       "engine, mu halved", "t (agreement)", "t (power)", "t*", "status"],
                      rows)
            doc.p(f"Welch t test on 8 block means per run; per-check alpha = "
                  f"{_g(t4.alpha)} (0.05 family-wise, Bonferroni). Passed: the engine is "
                  "consistent with the reference (t ≤ t*) and the engine with mu halved is not "
                  "(t > t*).")
    if res.tier1:
        p = figures.force_histograms(res.tier1, out / "force_differences.png")
        if p:
            doc.img(p, "Tier 1: per-grain force and torque differences in units of "
                       "eps sum|term| (bound 8)")
    t2 = res.tier2
    if t2 is not None and t2.e_engine:
        p = figures.restitution_curves(t2.speeds, t2.e_engine, t2.e_ode,
                                       out / "restitution.png")
        if p:
            doc.img(p, "Tier 2: coefficient of restitution e(v), engines (markers) against the "
                       "ODE solution of each engine's law (lines)")
    if t2 is not None and t2.oblique:
        p = figures.oblique_outcomes(ANGLES_DEG, t2.oblique, out / "oblique.png")
        if p:
            doc.img(p, "Tier 2: oblique wall impacts with friction: tangential velocity, spin "
                       "and kinetic-energy ratio against the angle, engines and ODE")
    t3 = res.tier3
    if t3 is not None and t3.curves:
        p = figures.divergence_curves(t3.curves, sc.run.dt, out / "divergence.png")
        if p:
            doc.img(p, "Tier 3: max |dx| / R between the reference and each engine; horizon "
                       "(1 % of R): " + ", ".join(
                           f"{e}: {_horizon(h, sc.run.dt)}" for e, h in t3.horizon.items()))

    # --- accuracy study ------------------------------------------------------------------
    doc.h(1, "Small accuracy study")
    if res.accuracy:
        _accuracy(doc, res.accuracy, out)
    else:
        doc.p(res.accuracy_note or "not run")

    # --- all checks ----------------------------------------------------------------------
    doc.h(1, "Every check")
    doc.table(CHECK_HEADER, check_rows(res.checks))
    if res.timings_s:
        doc.h(2, "Wall time per phase")
        doc.p("Tiers 1-3 and the accuracy study run in the main process while the tier-4 runs "
              "go on in worker processes; CPU seconds include the engines' processes.")
        doc.table(["phase", "wall (s)", "CPU (s)"],
                  [[k, _g(v, 4), _g(res.cpu_s.get(k), 4)] for k, v in res.timings_s.items()]
                  + [[k, "-", _g(v, 4)] for k, v in res.cpu_s.items()
                     if k not in res.timings_s])
    return doc


def _horizon(h: int | None, dt: float) -> str:
    return "not reached" if h is None else f"{h} steps ({_g(h * dt)} s)"


def _accuracy(doc: Document, acc: dict[str, Any], out: Path) -> None:
    """Render the accuracy study's dict (drumgen.bench.accuracy.small_study): scalars as a
    table, dicts of dicts and lists of row dicts as tables, lists of strings as bullets, PNG
    paths as images."""
    del out
    scalars = [[k, _g(v)] for k, v in acc.items() if isinstance(v, int | float | str | bool)
               and not (isinstance(v, str) and v.endswith(".png"))]
    if scalars:
        doc.table(["quantity", "value"], scalars)
    for k, v in acc.items():
        if isinstance(v, dict) and v and all(isinstance(r, dict) for r in v.values()):
            cols = list(dict.fromkeys(c for r in v.values() for c in r))
            doc.h(2, k)
            doc.table(["", *cols], [[str(name), *(_g(r.get(c)) for c in cols)]
                                    for name, r in v.items()])
        elif isinstance(v, list) and v and all(isinstance(x, str) and not x.endswith(".png")
                                               for x in v):
            doc.h(2, k)
            doc.ul(v)
        elif isinstance(v, list) and v and all(isinstance(r, dict) for r in v):
            cols = list(dict.fromkeys(c for r in v for c in r))
            doc.h(2, k)
            doc.table(cols, [[_g(r.get(c)) for c in cols] for r in v])
        elif isinstance(v, str | Path) and str(v).endswith(".png") and Path(v).exists():
            doc.img(Path(v), k)
        elif isinstance(v, list) and v and all(isinstance(x, str | Path) and str(x).endswith(
                ".png") for x in v):
            for x in v:
                if Path(x).exists():
                    doc.img(Path(x), f"{k}: {Path(x).name}")


def write(res: Results) -> tuple[Path, Path]:
    """Write report.md and report.html (and the PNGs) into ``res.out``."""
    doc = build(res)
    md = res.out / REPORT_MD
    html_path = res.out / REPORT_HTML
    write_text(md, to_markdown(doc, res.out))
    write_text(html_path, to_html(doc))
    return md, html_path
