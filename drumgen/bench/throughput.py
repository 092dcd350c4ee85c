"""``drumgen bench throughput``: particle-steps per second of the reference DEM (Verlet,
Gear-6, with and without friction) beside LAMMPS on one rank, on the identical scene and work,
measured in the same run; plus LAMMPS and LIGGGHTS on 1 and 2 ranks at 2400 grains.

The scene is the ``poeschel1995-spheres`` preset with the drum scaled to keep its filling at N
grains and the ``lammps`` contact law, so that the reference computes exactly what the deck
computes. Every engine starts from the same settled bed (settled once by LAMMPS for
:data:`SETTLE_S` s and cached). Dumps are off (one frame at the start and end). LAMMPS's rate is
from its own loop time; the reference's from the wall time of its time loop.

LAMMPS and the reference Verlet run alternately :data:`REPEATS` times at each size, and each
is credited with its fastest repetition: on a machine whose cores are shared (with other jobs,
or other machines on the same host) interference only ever slows a run, and the speed of the
cores was seen to change by 1.6× within a minute here, so one run after the other can be off
by that factor, while the fastest of interleaved repetitions is each engine's speed with the
least interference (the rationale of ``timeit``). The range of the ratio over the interleaved
pairs is reported beside it.

Reported as ratios to LAMMPS measured in the same run, never as timed assertions. Outputs:
``throughput.csv``, ``throughput.md``, ``throughput.png`` (cost per particle-step against N).
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
import tomllib
from pathlib import Path
from typing import Any

import pandas as pd

from drumgen.bench import lammps_throughput, liggghts_throughput
from drumgen.core.atomic import atomic_path, write_text
from drumgen.core.progress import Progress
from drumgen.engines import lammps, reference
from drumgen.engines.settle import start_state
from drumgen.model import effects as physics
from drumgen.scene import Scene, scene_from_dict
from drumgen.scene.presets import preset_text

#: Settling time of the benchmark beds (s): enough for the lattice to fall and compact into a
#: bed with ~2 contacts per grain (the reference's bench measured this at 0.16 s for 2400).
SETTLE_S = 0.16

#: 2400 is the paper's sphere count; 200 is the CI comparison's scene size, where the fixed cost
#: of a reference step (numpy calls, bookkeeping) weighs most.
SIZES = (200, 2400, 10000, 20000)

#: Particle-steps per measurement: ~10 s at 6e6 particle-steps/s.
WORK = 6e7

#: Interleaved repetitions of LAMMPS and the reference Verlet at each size (see the module
#: docstring: each is credited with its fastest).
REPEATS = 3


def bench_scene(n: int, steps: int, *, friction: bool = True, integrator: str = "verlet",
                dt: float | None = None) -> Scene:
    """The spheres preset at ``n`` grains (drum radius × √(n/2400)), the ``lammps`` law, no dumps
    between the first and last step, settling for :data:`SETTLE_S`."""
    data = copy.deepcopy(tomllib.loads(preset_text("poeschel1995-spheres")))
    data["name"] = f"bench-{n}"
    data["grains"]["count"] = n
    data["drum"]["radius"] = data["drum"]["radius"] * math.sqrt(n / 2400.0)
    data["contact"]["law"] = "lammps"
    data["run"].pop("duration", None)
    data["run"]["steps"] = steps
    if integrator != "verlet":
        data["run"]["integrator"] = "gear"
        data["run"]["gear_values"] = int(integrator[-1])
    if dt is not None:
        data["run"]["dt"] = dt
    data["settle"] = {"duration": SETTLE_S, "dt": 2e-6}
    data["outputs"] = {"dump_every": steps, "observables": []}
    if not friction:
        data["effects"] = {"friction": False}
    return scene_from_dict(data, label="<bench>")


def _settled(n: int, steps: int) -> Any:
    return start_state(bench_scene(n, steps))


def _reference(scene: Scene, packing: Any, out: Path) -> dict[str, Any]:
    if out.exists():
        shutil.rmtree(out)
    return reference.run(scene, out, packing=packing, progress=False, track_energy=False)


def _lammps(scene: Scene, packing: Any, out: Path, ranks: int = 1) -> dict[str, Any]:
    if out.exists():
        shutil.rmtree(out)
    return lammps.run(scene, out, packing=packing, ranks=ranks, progress=False)


def run(out: Path, *, full: bool = False, sizes: tuple[int, ...] = SIZES,
        work: float = WORK, parallel: bool = True, repeats: int = REPEATS) -> dict[str, Any]:
    """Run the throughput benchmark into ``out``; returns a summary dict."""
    out = Path(out)
    load_start = os.getloadavg()[0]
    work = work * (3 if full else 1)
    scratch = out / "runs"
    rows: list[dict[str, Any]] = []
    bar = Progress(len(sizes) * (2 * repeats + 2), "bench throughput (runs)")
    done = 0
    for n in sizes:
        steps = max(200, int(work / n))
        packing = _settled(n, steps)
        base = bench_scene(n, steps)
        lammps_rates: list[float] = []
        verlet_rates: list[float] = []
        for _ in range(repeats):  # interleaved: LAMMPS, reference, LAMMPS, reference, ...
            m = _lammps(base, packing, scratch / f"lammps-{n}")
            lammps_rates.append(n * m["steps"] / m["loop_s"] if m.get("loop_s")
                                else m["particle_steps_per_s"])
            r = _reference(base, packing, scratch / f"reference-verlet-{n}")
            verlet_rates.append(r["particle_steps_per_s"])
            done += 2
            bar.update_to(done)
        lammps_rate = max(lammps_rates)
        pairs = [v / lam for v, lam in zip(verlet_rates, lammps_rates, strict=True)]
        rows.append(_row("lammps-verlet", n, lammps_rates, base, "verlet", lammps_rate))
        rows.append(_row("reference-verlet", n, verlet_rates, base, "verlet", lammps_rate,
                         pairs))
        scene = bench_scene(n, steps, friction=False)
        r = _reference(scene, packing, scratch / f"reference-verlet-frictionless-{n}")
        rows.append(_row("reference-verlet-frictionless", n, [r["particle_steps_per_s"]],
                         scene, "verlet", lammps_rate))
        done += 1
        bar.update_to(done)
        dt6 = physics.critical_time_step(base, packing, integrator="gear6").dt_crit / 4
        g6 = bench_scene(n, max(200, steps // 2), integrator="gear6", dt=dt6)
        r = _reference(g6, packing, scratch / f"reference-gear6-{n}")
        rows.append(_row("reference-gear6", n, [r["particle_steps_per_s"]], g6, "gear6",
                         lammps_rate))
        done += 1
        bar.update_to(done)
    bar.close()
    table = pd.DataFrame(rows)
    engines: dict[str, Any] = {}
    if parallel:
        engines = _parallel(scratch)  # their run folders go with the scratch folder
    machine = {"cores": os.cpu_count(), "load_average_1min_start": load_start,
               "load_average_1min_end": os.getloadavg()[0], "repeats": repeats}
    ref = table[table.method == "reference-verlet"].set_index("n")
    small, large = min(sizes), max(sizes)
    summary = {
        "csv": "throughput.csv",
        "ratio_verlet_to_lammps_at_smallest": float(ref.loc[small, "ratio_to_lammps"]),
        "pair_ratio_range_at_smallest": [float(ref.loc[small, "pair_ratio_low"]),
                                         float(ref.loc[small, "pair_ratio_high"])],
        "cost_growth_largest_over_smallest": float(
            ref.loc[large, "cost_per_particle_step_s"]
            / ref.loc[small, "cost_per_particle_step_s"]),
        "frictionless_speedup": float(frictionless_speedups(table).mean()),
        **machine,
        "engines": engines,
    }
    _write(out, table, summary)
    shutil.rmtree(scratch, ignore_errors=True)
    return summary


def _row(method: str, n: int, rates: list[float], scene: Scene, integ: str, lammps_rate: float,
         pair_ratios: list[float] | None = None) -> dict[str, Any]:
    """One table row from the method's measured ``rates`` (particle-steps/s, one per
    repetition): the credited rate (the fastest), its ratio to LAMMPS's credited rate, the
    number of repetitions, the slowest rate, and for the interleaved methods the range of the
    ratio over the interleaved pairs (blank for a single run)."""
    rate = max(rates)
    dt_crit = physics.critical_time_step(scene, physics.reference_bed(scene),
                                         integrator=integ).dt_crit
    cost = 1.0 / rate
    return {
        "method": method, "n": n, "particle_steps_per_s": rate,
        "cost_per_particle_step_s": cost, "ratio_to_lammps": rate / lammps_rate,
        "repeats": len(rates),
        "slowest_particle_steps_per_s": min(rates),
        "pair_ratio_low": min(pair_ratios) if pair_ratios else math.nan,
        "pair_ratio_high": max(pair_ratios) if pair_ratios else math.nan,
        "dt_crit_s": dt_crit,
        # cost of one simulated second of n grains at dt_crit / 4
        "cost_per_simulated_s_at_quarter_dt_crit_s": cost * n / (dt_crit / 4),
    }


def frictionless_speedups(table: pd.DataFrame) -> pd.Series:
    """Per N: the reference Verlet's rate without friction over its rate with it."""
    a = table[table.method == "reference-verlet"].set_index("n")["particle_steps_per_s"]
    b = table[table.method == "reference-verlet-frictionless"].set_index("n")[
        "particle_steps_per_s"]
    return (b / a).sort_index()


def _parallel(out: Path) -> dict[str, Any]:
    """LAMMPS and LIGGGHTS decks at 2400 grains on 1 and 2 ranks (their own benchmarks)."""
    res: dict[str, Any] = {}
    try:
        lam = lammps_throughput.run(out / "lammps_ranks")
        res["lammps_2_over_1_ranks"] = lam.get("speedup_2_over_1")
        res["lammps_ranks"] = lam.get("results")
    except Exception as exc:  # a missing engine is reported, not fatal
        res["lammps_ranks_error"] = f"{type(exc).__name__}: {exc}"
    try:
        lig = liggghts_throughput.run(out / "liggghts_ranks")
        res["liggghts_ranks"] = lig.get("rows")
        res["liggghts_2_over_1_ranks"] = lig.get("speedup_2_over_1_primitive")
    except Exception as exc:
        res["liggghts_ranks_error"] = f"{type(exc).__name__}: {exc}"
    return res


def _write(out: Path, table: pd.DataFrame, summary: dict[str, Any]) -> None:
    """``throughput.csv``, ``summary.json`` (the machine, the parallel decks, the headline
    ratios), ``throughput.md`` (:func:`render_markdown` of the two) and ``throughput.png``."""
    with atomic_path(out / "throughput.csv") as tmp:
        table.to_csv(tmp, index=False)
    write_text(out / "summary.json", json.dumps(summary, indent=2, default=float) + "\n")
    plot(table, out / "throughput.png")
    write_text(out / "throughput.md", render_markdown(table, summary))


def plot(table: pd.DataFrame, path: Path) -> None:
    """Cost per particle-step (ns) against N, one line per method (log N)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    colours = plt.get_cmap("viridis")
    methods = sorted(table["method"].unique())
    for k, method in enumerate(methods):
        grp = table[table.method == method].sort_values("n")
        ax.plot(grp["n"], grp["cost_per_particle_step_s"] * 1e9, "o-", label=method,
                color=colours(k / max(1, len(methods) - 1)))
    ax.set_xscale("log")
    ax.set_xlabel("grains N")
    ax.set_ylabel("cost per particle-step (ns)")
    ax.set_title("throughput (lower is faster), measured in one run")
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)


def render_markdown(table: pd.DataFrame, summary: dict[str, Any]) -> str:
    """``throughput.md`` from the table and the summary: the headline figures (the reference
    Verlet against LAMMPS at every size, its cost growth, frictionless and Gear-6 against it),
    every row, and the parallel decks. Pure: the committed folder renders to its own file."""
    rows = table.set_index(["method", "n"])
    sizes = sorted(table["n"].unique())
    lines = ["# Throughput (particle-steps per second), measured in one run", "",
             f"Machine: {summary['cores']} cores, 1-minute load average "
             f"{summary['load_average_1min_start']:.2f} at the start and "
             f"{summary['load_average_1min_end']:.2f} at the end (a load near the core count "
             "means other jobs shared the cores: the multi-rank rows suffer first). LAMMPS and "
             f"the reference Verlet ran alternately, {summary['repeats']} times each per size; "
             "each is credited with its fastest repetition (interference only slows a run), "
             "and the ratio's range over the interleaved pairs is given beside it.", "",
             "## Headline figures", "", "| figure | measured |", "|---|---|"]
    for n in sizes:
        r = rows.loc[("reference-verlet", n)]
        lines.append(f"| reference Verlet / LAMMPS (1 rank), {n} grains | "
                     f"**{r.ratio_to_lammps:.2f}** (pairs {r.pair_ratio_low:.2f}–"
                     f"{r.pair_ratio_high:.2f}) |")
    lines.append(f"| cost per particle-step, {sizes[-1]} over {sizes[0]} grains (reference "
                 f"Verlet) | {summary['cost_growth_largest_over_smallest']:.2f} |")
    lines.append("| frictionless over frictional (reference Verlet), per particle-step | "
                 + ", ".join(f"{f:.2f}× at {n}" for n, f in frictionless_speedups(table).items())
                 + " |")
    lines.append("| reference Gear-6 / LAMMPS | "
                 + ", ".join(f"{rows.loc[('reference-gear6', n), 'ratio_to_lammps']:.2f} at {n}"
                             for n in sizes) + " |")
    lines += ["", "## Every row", "",
              "| method | N | runs | particle-steps/s | ratio to LAMMPS (1 rank) | ratio range "
              "over the pairs | cost per simulated s at dt_crit/4 (s) |",
              "|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        per_s = r.cost_per_simulated_s_at_quarter_dt_crit_s
        spread = ("-" if math.isnan(r.pair_ratio_low)
                  else f"{r.pair_ratio_low:.2f}–{r.pair_ratio_high:.2f}")
        lines.append(f"| {r.method} | {r.n} | {r.repeats} | {r.particle_steps_per_s:.3g} | "
                     f"{r.ratio_to_lammps:.2f} | {spread} | {per_s:.3g} |")
    engines = summary.get("engines") or {}
    lines += ["", "## Parallel decks at 2400 grains (each engine's own loop time)", "",
              "| engine | ranks | particle-steps/s | speed-up over 1 rank |", "|---|---|---|---|"]
    for key in ("lammps", "liggghts"):
        items = engines.get(f"{key}_ranks") or []
        one = next((i["particle_steps_per_s"] for i in items if i.get("ranks") == 1), None)
        for item in items:
            rate = item["particle_steps_per_s"]
            up = f"{rate / one:.2f}" if one else "-"
            lines.append(f"| {key} | {item['ranks']} | {rate:.3g} | {up} |")
    for key in ("lammps_ranks_error", "liggghts_ranks_error"):
        if key in engines:
            lines.append(f"\n{key}: {engines[key]}")
    return "\n".join(lines) + "\n"
