"""The similarity study's driver: plan, run or resume, and tabulate the labelled runs of
``validation/paper/similarity/study.toml``.

    python validation/paper/similarity.py plan  [NAME ... | --experiment E]   # the --vary lines
    python validation/paper/similarity.py run   [NAME ... | --experiment E] [--jobs J]
    python validation/paper/similarity.py status

Each labelled run is a one-point ``drumgen sweep`` (LAMMPS, one rank) in
``$DRUMGEN_PAPER_RUNS/similarity/<name>`` (default ``~/drumgen-paper-runs``): created on the
first ``run``, resumed by every later one (``drumgen sweep --resume``), then collected
(``drumgen sweep collect``). ``run`` runs J sweeps at a time (default 2), in the order of the
study file. A run's folder, once created, holds its own plan (``sweep.json``): the study file
only decides which folders exist, so editing a run's entry after it started changes nothing
for it (remove its folder to start it again).

Damping scaled with Omega (``scale = "all"``): gamma_N and gamma_S of the grains and of the
wall are multiplied by Omega_ref / |Omega| = sqrt(ref_froude / froude) (the same drum), which
keeps Pi_S = gamma_S |Omega| R_drum / g and Pi_N = gamma_N |Omega| R_drum / g at the values of
the reference Froude number with the scene's gammas. ``scale = "shear"`` scales gamma_S only.
"""

from __future__ import annotations

import argparse
import math
import os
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


def vary_spec(run: LabelledRun, ref_froude: float) -> str:
    """The run's one ``--vary`` axis (one point: every key zipped)."""
    values: dict[str, float] = {"froude": run.froude, "revolutions": run.turns}
    factor = math.sqrt((run.ref_froude or ref_froude) / run.froude)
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
    if (out / "sweep.json").is_file():
        cmd = [drumgen(), "sweep", "--resume", str(out), "--jobs", "1"]
    else:
        cmd = [drumgen(), "sweep", str(SCENES / f"{run.scene}.toml"),
               "--vary", vary_spec(run, ref_froude), "--engine", "lammps", "--ranks", "1",
               "--jobs", "1", "--out", str(out)]
    with log.open("a") as fh:
        fh.write(" ".join(cmd) + "\n")
        fh.flush()
        rc = subprocess.call(cmd, stdout=fh, stderr=subprocess.STDOUT)
        if (out / "sweep.json").is_file():
            subprocess.call([drumgen(), "sweep", "collect", str(out)], stdout=fh,
                            stderr=subprocess.STDOUT)
    print(f"{run.name}: exit {rc}", flush=True)
    return rc


def select(runs: list[LabelledRun], names: list[str], experiment: str | None) -> list[LabelledRun]:
    known = {r.name for r in runs}
    bad = [n for n in names if n not in known]
    if bad:
        raise SystemExit(f"similarity.py: unknown run(s) {bad} (allowed: {sorted(known)})")
    return [r for r in runs if (not names or r.name in names)
            and (experiment is None or r.experiment == experiment)]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="similarity.py", description=__doc__.splitlines()[0])
    ap.add_argument("verb", choices=("plan", "run", "status"))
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
