"""The similarity study's driver: plan, run or resume, and tabulate the labelled runs of
``validation/paper/similarity/study.toml``.

    python validation/paper/similarity.py plan  [NAME ... | --experiment E]   # the --vary lines
    python validation/paper/similarity.py run   [NAME ... | --experiment E] [--jobs J]
    python validation/paper/similarity.py status
    python validation/paper/similarity.py commit                  # finished runs' small files
    python validation/paper/similarity.py table                   # similarity/runs.csv

Each labelled run is a one-point ``drumgen sweep`` (LAMMPS, one rank) in
``$DRUMGEN_PAPER_RUNS/similarity/<name>`` (default ``~/drumgen-paper-runs``): created on the
first ``run``, resumed by every later one (``drumgen sweep --resume``), then collected
(``drumgen sweep collect``). ``run`` runs J sweeps at a time (default 2), in the order of the
study file. A run's folder, once created, holds its own plan (``sweep.json``): the study file
only decides which folders exist, so editing a run's entry after it started changes nothing
for it (remove its folder to start it again).

``commit`` copies each finished run's small files (no dumps: the sweep's table and plan, the
point's observables, summary, manifest, scene, avalanches and figures, and the wall-slip table
of ``wall_slip.py``) into ``validation/paper/similarity/runs/<name>/``, and keeps a stopped
run's resumable state there (``drumgen sweep carry``), from which ``run`` continues on a
machine without the run folder; ``table`` builds
``validation/paper/similarity/runs.csv`` from those committed files alone, one row per
committed run (:data:`TABLE_COLUMNS`).

Damping scaled with Omega (``scale = "all"``): gamma_N and gamma_S of the grains and of the
wall are multiplied by Omega_ref / |Omega| = sqrt(ref_froude / froude) (the same drum), which
keeps Pi_S = gamma_S |Omega| R_drum / g and Pi_N = gamma_N |Omega| R_drum / g at the values of
the reference Froude number with the scene's gammas. ``scale = "shear"`` scales gamma_S only.
The reference is ``[study].ref_froude``, or a run's own ``ref_froude``, ``ref_omega`` (rad/s)
or ``ref_rev_per_s`` (turns per second: Omega_ref = 2 pi ref_rev_per_s), the last two read on
the run's own drum: Fr_ref = Omega_ref^2 R_drum / g (:func:`reference_froude`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
STUDY = HERE / "similarity" / "study.toml"
SCENES = HERE / "similarity" / "scenes"
COMMITTED = HERE / "similarity" / "runs"
TABLE = HERE / "similarity" / "runs.csv"
#: A committed run's top-level files and its point's files (what `drumgen sweep collect`
#: needs to rebuild sweep.csv, the events, and the figures drawn from the dumps).
RUN_FILES = ("sweep.csv", "fit.json", "sweep.json", "theta_series.png", "wall_slip.csv")
POINT_FILES = ("observables.csv", "summary.json", "manifest.json", "scene.toml",
               "avalanches.csv", "snapshot.png", "traces.png", "spacetime.png",
               "theta_speed.png", "series.png")
#: The columns of runs.csv: the run, what it simulates (Froude number, signed Omega, the rate
#: groups from |Omega|, the grain-grain gammas and R_drum), the steady angle with its 95 %
#: interval and stationarity, the steady sliding fraction, the wall-slip ratios, and the
#: committed file the figures come from.
TABLE_COLUMNS = ("name", "experiment", "fr", "omega", "pi_s", "pi_n", "gamma_s", "gamma_n",
                 "mu", "normal_force_floor", "wall", "turns", "theta_deg", "ci_low",
                 "ci_high", "stationary", "stationarity_reason", "sliding_fraction",
                 "shell_turn_ratio", "bed_turn_ratio", "source", "what")
SCALES = ("none", "all", "shear")
GAMMA_KEYS = {"all": ("contact.gamma_n", "contact.gamma_s",
                      "drum.wall_contact.gamma_n", "drum.wall_contact.gamma_s"),
              "shear": ("contact.gamma_s", "drum.wall_contact.gamma_s"),
              "none": ()}


@dataclass(frozen=True)
class LabelledRun:
    """One entry of the study file (its fields are described there)."""

    name: str
    experiment: str
    scene: str
    froude: float
    turns: float
    scale: str
    what: str
    set: dict[str, float] = field(default_factory=dict)
    ref_froude: float | None = None
    ref_omega: float | None = None
    ref_rev_per_s: float | None = None


def runs_root() -> Path:
    return Path(os.environ.get("DRUMGEN_PAPER_RUNS", Path.home() / "drumgen-paper-runs")) \
        / "similarity"


def load_study(path: Path = STUDY) -> tuple[float, list[LabelledRun]]:
    """(ref_froude, the labelled runs in file order); raises SystemExit on a bad entry."""
    data = tomllib.loads(path.read_text())
    ref = float(data["study"]["ref_froude"])
    runs = []
    for k, entry in enumerate(data.get("run", [])):
        run = LabelledRun(**entry)
        if run.scale not in SCALES:
            raise SystemExit(f"{path}: run[{k}].scale = {run.scale!r} (allowed: {SCALES})")
        if not (SCENES / f"{run.scene}.toml").is_file():
            raise SystemExit(f"{path}: run[{k}].scene = {run.scene!r} (no scenes/{run.scene}.toml)")
        given = [f for f in ("ref_froude", "ref_omega", "ref_rev_per_s")
                 if getattr(run, f) is not None]
        if len(given) > 1:
            raise SystemExit(f"{path}: run[{k}]: {', '.join(given)} (allowed: at most one "
                             "reference)")
        runs.append(run)
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        raise SystemExit(f"{path}: run names repeat")
    return ref, runs


def scene_gammas(scene: str) -> dict[str, float]:
    """The scene file's gamma_N and gamma_S of grains and wall (1/s), by dotted key."""
    data = tomllib.loads((SCENES / f"{scene}.toml").read_text())
    out = {}
    for key in GAMMA_KEYS["all"]:
        node: Any = data
        for part in key.split("."):
            node = node[part]
        out[key] = float(node)
    return out


def reference_froude(run: LabelledRun, ref_froude: float) -> float:
    """The Froude number whose Pi's a scaled run keeps: the run's ``ref_froude``, else its
    ``ref_omega`` (rad/s) or ``ref_rev_per_s`` (1/s, Omega = 2 pi f) as Fr = Omega^2 R / g on
    the run's scene's drum, else the study's ``ref_froude``."""
    if run.ref_froude is not None:
        return run.ref_froude
    omega = run.ref_omega if run.ref_omega is not None else (
        None if run.ref_rev_per_s is None else 2.0 * math.pi * run.ref_rev_per_s)
    if omega is None:
        return ref_froude
    data = tomllib.loads((SCENES / f"{run.scene}.toml").read_text())
    return omega * omega * float(data["drum"]["radius"]) / float(data["gravity"])


def vary_spec(run: LabelledRun, ref_froude: float) -> str:
    """The run's one ``--vary`` axis (one point: every key zipped)."""
    values: dict[str, float] = {"froude": run.froude, "revolutions": run.turns}
    factor = math.sqrt(reference_froude(run, ref_froude) / run.froude)
    gammas = scene_gammas(run.scene)
    for key in GAMMA_KEYS[run.scale]:
        values[key] = gammas[key] * factor
    values.update({k: float(v) for k, v in run.set.items()})
    return "+".join(values) + "=" + ":".join(repr(float(v)) for v in values.values())


def drumgen() -> str:
    return os.environ.get("DRUMGEN", str(Path(sys.executable).with_name("drumgen")))


def run_one(run: LabelledRun, ref_froude: float) -> int:
    """Create or resume the run's sweep, then collect it; the sweep's exit code."""
    out = runs_root() / run.name
    log = runs_root() / f"{run.name}.log"
    kept = COMMITTED / run.name
    if not (out / "sweep.json").is_file() and (kept / "sweep.json").is_file() \
            and not _finished(kept):
        shutil.copytree(kept, out)  # continue from the committed resumable state
    if (out / "sweep.json").is_file():
        cmd = [drumgen(), "sweep", "--resume", str(out), "--jobs", "1"]
    else:
        cmd = [drumgen(), "sweep", str(SCENES / f"{run.scene}.toml"),
               "--vary", vary_spec(run, ref_froude), "--engine", "lammps", "--ranks", "1",
               "--jobs", "1", "--allow-long", "--out", str(out)]  # a labelled run may be long
    with log.open("a") as fh:
        fh.write(" ".join(cmd) + "\n")
        fh.flush()
        rc = subprocess.call(cmd, stdout=fh, stderr=subprocess.STDOUT)
        if (out / "sweep.json").is_file():
            subprocess.call([drumgen(), "sweep", "collect", str(out)], stdout=fh,
                            stderr=subprocess.STDOUT)
    print(f"{run.name}: exit {rc}", flush=True)
    return rc


def _finished(folder: Path) -> bool:
    """Whether the one-point sweep in ``folder`` has a finished, observed point."""
    plan = json.loads((folder / "sweep.json").read_text())
    (point,) = plan["points"]
    return (folder / point["dir"] / "summary.json").is_file()


def commit_run(run: LabelledRun) -> str | None:
    """Commit a run into ``COMMITTED/<name>``: a finished run's small files (after its
    wall-slip table is written there), or an unfinished (stopped) run's resumable state
    (``drumgen sweep carry``: restart file and the frames run so far), from which ``run``
    continues where the run folder is gone. "finished", "resumable" or None (not started)."""
    src = runs_root() / run.name
    plan_file = src / "sweep.json"
    if not plan_file.is_file():
        return None
    plan = json.loads(plan_file.read_text())
    (point,) = plan["points"]
    pdir = src / point["dir"]
    if not (pdir / "summary.json").is_file():
        subprocess.check_call([drumgen(), "sweep", "carry", str(src), "--to",
                               str(COMMITTED / run.name)], stdout=subprocess.DEVNULL)
        return "resumable"
    dest = COMMITTED / run.name
    keep = dest / "wall_slip.csv"
    kept = keep.read_bytes() if keep.is_file() else None
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "points" / point["name"]).mkdir(parents=True)
    if kept is not None:  # a row wall_slip.py keeps where the dumps are gone
        keep.write_bytes(kept)
    subprocess.check_call([sys.executable, str(HERE / "wall_slip.py"), str(src), str(dest)],
                          stdout=subprocess.DEVNULL)
    for name in RUN_FILES:
        if (src / name).is_file():
            shutil.copy2(src / name, dest / name)
    for name in POINT_FILES:
        if (pdir / name).is_file():
            shutil.copy2(pdir / name, dest / "points" / point["name"] / name)
    return "finished"


def _steady(summary: dict[str, Any], column: str, key: str = "mean") -> float:
    value = summary.get("steady", {}).get(column, {}).get(key)
    return math.nan if value is None else float(value)


def table_rows(runs: list[LabelledRun]) -> list[dict[str, Any]]:
    """One row per committed run (:data:`TABLE_COLUMNS`), from ``COMMITTED`` alone."""
    import pandas as pd

    from drumgen.model.rate_groups import pi_group
    from drumgen.scene import load_scene

    rows = []
    for run in runs:
        dest = COMMITTED / run.name
        if not (dest / "sweep.json").is_file() or not _finished(dest):
            continue
        sweep = pd.read_csv(dest / "sweep.csv").iloc[0]
        (pdir,) = sorted((dest / "points").iterdir())
        scene = load_scene(pdir / "scene.toml")
        summary = json.loads((pdir / "summary.json").read_text())
        slip = pd.read_csv(dest / "wall_slip.csv") if (dest / "wall_slip.csv").is_file() \
            else pd.DataFrame()
        slip_row = slip.iloc[0] if len(slip) else {}
        c, d = scene.contact, scene.drum
        wall = d.wall if d.wall != "rough" else (
            f"rough (spheres r {d.wall_sphere_radius * 1e3:g} mm, {d.ring_spacing * 1e3:g} mm "
            "apart)")
        rows.append({
            "name": run.name, "experiment": run.experiment,
            "fr": float(sweep["froude"]), "omega": d.omega,
            "pi_s": pi_group(c.gamma_s, d.omega, d.radius, scene.gravity),
            "pi_n": pi_group(c.gamma_n, d.omega, d.radius, scene.gravity),
            "gamma_s": c.gamma_s, "gamma_n": c.gamma_n, "mu": c.mu,
            "normal_force_floor": c.normal_force_floor, "wall": wall,
            "turns": float(sweep["revolutions"]),
            "theta_deg": float(sweep["theta_mean_deg"]),
            "ci_low": float(sweep["theta_ci_low_deg"]),
            "ci_high": float(sweep["theta_ci_high_deg"]),
            "stationary": bool(sweep["stationary"]),
            "stationarity_reason": str(sweep["stationarity_reason"]),
            "sliding_fraction": _steady(summary, "sliding_fraction"),
            "shell_turn_ratio": float(slip_row.get("shell_turn_ratio", math.nan)),
            "bed_turn_ratio": float(slip_row.get("bed_turn_ratio", math.nan)),
            "source": str((dest / "sweep.csv").relative_to(HERE)),
            "what": run.what,
        })
    return rows


def write_table(runs: list[LabelledRun], path: Path = TABLE) -> int:
    """Write :func:`table_rows` to ``path`` (CSV, 10 significant digits); the row count."""
    import pandas as pd

    rows = table_rows(runs)
    pd.DataFrame(rows, columns=list(TABLE_COLUMNS)).to_csv(path, index=False,
                                                            float_format="%.10g")
    return len(rows)


def select(runs: list[LabelledRun], names: list[str], experiment: str | None) -> list[LabelledRun]:
    known = {r.name for r in runs}
    bad = [n for n in names if n not in known]
    if bad:
        raise SystemExit(f"similarity.py: unknown run(s) {bad} (allowed: {sorted(known)})")
    return [r for r in runs if (not names or r.name in names)
            and (experiment is None or r.experiment == experiment)]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="similarity.py", description=__doc__.splitlines()[0])
    ap.add_argument("verb", choices=("plan", "run", "status", "commit", "table"))
    ap.add_argument("names", nargs="*")
    ap.add_argument("--experiment", default=None)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    ref, runs = load_study()
    chosen = select(runs, args.names, args.experiment)
    if args.verb == "plan":
        for r in chosen:
            print(f"{r.name}: --vary {vary_spec(r, ref)}")
        return 0
    if args.verb == "commit":
        states = {r.name: commit_run(r) for r in chosen}
        done = [f"{n} ({st})" for n, st in states.items() if st]
        print(f"{COMMITTED}: {len(done)} runs committed ({', '.join(done) or 'none'})")
        return 0
    if args.verb == "table":
        print(f"{TABLE}: {write_table(runs)} runs")
        return 0
    if args.verb == "status":
        for r in chosen:
            out = runs_root() / r.name
            if (out / "sweep.json").is_file():
                subprocess.call([drumgen(), "sweep", "status", str(out)])
            else:
                print(f"{r.name}: not started")
        return 0
    runs_root().mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        codes = list(pool.map(lambda r: run_one(r, ref), chosen))
    return max(codes, default=0)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
