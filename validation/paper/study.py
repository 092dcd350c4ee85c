"""The paper reproduction's driver: plan, run or resume, collect and render everything
``study.toml`` describes.

    python validation/paper/study.py plan    [NAME ...]        # the drumgen commands
    python validation/paper/study.py run     NAME ... [--seconds S] [--jobs J]
    python validation/paper/study.py collect NAME ...          # tables into validation/paper
    python validation/paper/study.py status  [NAME ...]
    python validation/paper/study.py render                    # REPORT.md (report.py)
    python validation/paper/study.py similarity VERB ...       # the labelled runs

``NAME`` is a sweep of ``study.toml`` (``full/spheres``, ``pilot/sens-spheres-mu0.1``, ...),
``pilot`` or ``full`` (every sweep of that size), or ``all``.

``run`` works in ``$DRUMGEN_PAPER_RUNS/<name>`` (default ``~/drumgen-paper-runs``), where the
dumps stay: it plans the sweep (``drumgen sweep SCENE --vary ... --out``; the scenes written
by ``make_scenes.py``), or resumes it (``drumgen sweep --resume``), or, where the folder is
missing but a resumable committed folder ``validation/paper/<name>`` holds a plan, restores the
run from it first. With ``--seconds S`` the sweep runs for at most S seconds and is then
interrupted (its points leave restart files; rerun to continue). Then it collects.

``collect`` turns a run folder into the committed tables under ``validation/paper/<name>``:
``drumgen sweep collect``; the folder's small files (a resumable sweep: ``drumgen sweep
carry``, which also keeps the unfinished points' state; otherwise the finished points'
tables, the plan and the figures of the lowest- and highest-Omega points); ``wall_slip.py``
(from the dumps) and ``sawtooth.py``; for a size with both models, ``compare_models.py``
(``claims.json``); for the full sweeps ``progress.json`` (steps run and left, rates, hours
left) and each model's ``runs.csv`` (every start and resume of every point).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
STUDY = HERE / "study.toml"
#: A done point's files that `drumgen sweep collect` needs, and the events.
POINT_FILES = ("observables.csv", "summary.json", "manifest.json", "scene.toml",
               "avalanches.csv")
#: A sweep's top-level files kept beside its points.
TOP_FILES = ("sweep.csv", "fit.json", "sweep.json", "theta_omega.png", "sweep_summary.png",
             "theta_series.png")
#: The figures drawn from the dumps, kept for the lowest- and highest-|Omega| points.
FIGURES = ("snapshot.png", "traces.png", "convection.png", "spacetime.png", "theta_speed.png",
           "series.png")
#: The full sweeps' progress: points at a time (one rank each on a 2-core machine).
PROGRESS_JOBS = 2
#: The columns of a full sweep's runs.csv (drumgen.sweep.status.run_log's keys, in order).
RUN_COLUMNS = ["ended", "point", "from_step", "to_step", "wall_s", "steps_per_s",
               "particle_steps_per_s"]


@dataclass(frozen=True)
class Sweep:
    """One ``[[sweep]]`` of the study file (its fields are described there)."""

    name: str
    scene: str
    turns: tuple[float, ...]
    froude: tuple[float, ...]
    ranks: int
    jobs: int
    resumable: bool
    what: str
    vary: tuple[str, ...] = field(default_factory=tuple)

    @property
    def mode(self) -> str:
        return self.name.split("/")[0]

    def vary_args(self) -> list[str]:
        """The ``--vary`` arguments: the labelled changes, then Froude number and turns."""
        zipped = ",".join(f"{short(f)}:{t:g}" for f, t in zip(self.froude, self.turns,
                                                              strict=True))
        return [*self.vary, f"froude+revolutions={zipped}"]


def short(x: float) -> str:
    """A Froude number as the study writes it: ``1e-4``, ``2.5e-4``, ``1.6e-3``."""
    mantissa, exponent = f"{x:e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"


def load(path: Path = STUDY) -> dict[str, Sweep]:
    """The study's sweeps by name; SystemExit (one line) on a bad entry."""
    data = tomllib.loads(path.read_text())
    window = tuple(float(f) for f in data["window"]["froude"])
    sweeps = {}
    for k, entry in enumerate(data.get("sweep", [])):
        entry = dict(entry)
        entry["froude"] = tuple(float(f) for f in entry.get("froude", window))
        entry["turns"] = tuple(float(t) for t in entry["turns"])
        entry["vary"] = tuple(entry.get("vary", ()))
        sweep = Sweep(**entry)
        if len(sweep.froude) != len(sweep.turns):
            raise SystemExit(f"{path}: sweep[{k}] {sweep.name}: {len(sweep.froude)} Froude "
                             f"numbers, {len(sweep.turns)} turns (allowed: one each)")
        sweeps[sweep.name] = sweep
    return sweeps


def labelled_runs_file(path: Path = STUDY) -> Path:
    return HERE / tomllib.loads(path.read_text())["labelled_runs"]


def runs_root() -> Path:
    return Path(os.environ.get("DRUMGEN_PAPER_RUNS", Path.home() / "drumgen-paper-runs"))


def drumgen() -> str:
    return os.environ.get("DRUMGEN", str(Path(sys.executable).with_name("drumgen")))


def select(sweeps: dict[str, Sweep], names: list[str]) -> list[Sweep]:
    out: list[Sweep] = []
    for name in names or ["all"]:
        if name == "all":
            chosen = list(sweeps.values())
        elif name in ("pilot", "full"):
            chosen = [s for s in sweeps.values() if s.mode == name]
        elif name in sweeps:
            chosen = [sweeps[name]]
        else:
            raise SystemExit(f"study.py: unknown sweep {name!r} (allowed: all, pilot, full, "
                             f"{', '.join(sweeps)})")
        out.extend(s for s in chosen if s not in out)
    return out


def plan_command(sweep: Sweep, scenes: Path, out: Path) -> list[str]:
    cmd = [drumgen(), "sweep", str(scenes / f"{sweep.scene}.toml")]
    for v in sweep.vary_args():
        cmd += ["--vary", v]
    return [*cmd, "--engine", "lammps", "--ranks", str(sweep.ranks), "--jobs",
            str(sweep.jobs), "--out", str(out)]


def _call(cmd: list[str], timeout: float | None = None) -> int:
    print("+ " + " ".join(cmd), flush=True)
    proc = subprocess.Popen(cmd)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.terminate()  # SIGTERM: the points stop after a checkpoint
        return proc.wait()


def run(sweep: Sweep, seconds: float | None, jobs: int | None) -> int:
    """Plan, restore or resume the sweep's run folder (module docstring), then collect."""
    work = runs_root() / sweep.name
    committed = HERE / sweep.name
    if not (work / "sweep.json").is_file() and sweep.resumable \
            and (committed / "sweep.json").is_file():
        print(f"study.py: restoring {work} from {committed}")
        work.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(committed, work)
    if (work / "sweep.json").is_file():
        cmd = [drumgen(), "sweep", "--resume", str(work), "--jobs", str(jobs or sweep.jobs)]
    else:
        scenes = runs_root() / "scenes"
        if not scenes.is_dir():
            subprocess.check_call([sys.executable, str(HERE / "make_scenes.py"), str(scenes)])
        work.parent.mkdir(parents=True, exist_ok=True)
        cmd = plan_command(sweep, scenes, work)
    rc = _call(cmd, timeout=seconds)
    if (work / "sweep.json").is_file():
        collect(sweep)
    return rc


def commit_tables(src: Path, dest: Path) -> int:
    """Copy a sweep's small files (no dumps) into ``dest``: the top files, every done point's
    :data:`POINT_FILES`, and the lowest- and highest-|Omega| points' figures as
    ``figures/<low|high>_<figure>``; the number of done points. ``drumgen sweep collect
    DEST`` reproduces ``DEST/sweep.csv`` and ``DEST/fit.json`` from these files alone."""
    plan = json.loads((src / "sweep.json").read_text())
    kept = {n: (dest / n).read_bytes() for n in ("wall_slip.csv", "sawtooth.csv")
            if (dest / n).is_file()}  # rows whose dumps are gone stay
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "points").mkdir(parents=True)
    for name, blob in kept.items():
        (dest / name).write_bytes(blob)
    for name in TOP_FILES:
        if (src / name).is_file():
            shutil.copy2(src / name, dest / name)
    done = []
    for p in plan["points"]:
        d = src / p["dir"]
        if not (d / "summary.json").is_file():
            continue
        out = dest / "points" / p["name"]
        out.mkdir()
        for name in POINT_FILES:
            if (d / name).is_file():
                shutil.copy2(d / name, out / name)
        done.append(p)
    if done:
        fig = dest / "figures"
        fig.mkdir()
        by_omega = sorted(done, key=lambda p: abs(p["omega_rad_per_s"]))
        for tag, p in (("low", by_omega[0]), ("high", by_omega[-1])):
            for name in FIGURES:
                f = src / p["dir"] / name
                if f.is_file():
                    shutil.copy2(f, fig / f"{tag}_{name}")
    return len(done)


def progress(full: Path) -> dict[str, Any]:
    """``full/progress.json`` and each model's ``runs.csv`` from the committed full sweeps'
    plans and manifests (drumgen.sweep.status); the progress dict."""
    import pandas as pd

    from drumgen.sweep.status import format_status, run_log, status

    out: dict[str, Any] = {"jobs": PROGRESS_JOBS, "models": {}}
    for plan in sorted(full.glob("*/sweep.json")):
        st = status(plan.parent, jobs=PROGRESS_JOBS)
        print(format_status(st))
        del st["sweep"]  # the folder's path on this machine
        out["models"][plan.parent.name] = st
        rows = run_log(plan.parent)
        if rows:  # none where the manifests predate the record of each run
            tmp = plan.parent / "runs.csv.tmp"
            pd.DataFrame(rows, columns=RUN_COLUMNS).to_csv(tmp, index=False,
                                                          float_format="%.6g")
            tmp.replace(plan.parent / "runs.csv")
    tmp = full / "progress.json.tmp"
    tmp.write_text(json.dumps(out, indent=2) + "\n")
    tmp.replace(full / "progress.json")
    return out


def collect(sweep: Sweep) -> None:
    """The committed tables of one sweep from its run folder (module docstring)."""
    work, dest = runs_root() / sweep.name, HERE / sweep.name
    subprocess.check_call([drumgen(), "sweep", "collect", str(work)])
    if sweep.resumable:
        subprocess.check_call([drumgen(), "sweep", "carry", str(work), "--to", str(dest)])
    else:
        print(f"{dest}: {commit_tables(work, dest)} points")
    subprocess.check_call([sys.executable, str(HERE / "wall_slip.py"), str(work), str(dest)])
    subprocess.check_call([sys.executable, str(HERE / "sawtooth.py"), str(dest)])
    mode = HERE / sweep.mode
    if all((mode / m / "sweep.csv").is_file() for m in ("spheres", "clumps")):
        subprocess.check_call([sys.executable, str(HERE / "compare_models.py"), str(mode)])
    if sweep.mode == "full":
        progress(mode)


def main(argv: list[str]) -> int:
    if argv[:1] == ["similarity"]:
        return subprocess.call([sys.executable, str(HERE / "similarity.py"), *argv[1:]])
    ap = argparse.ArgumentParser(prog="study.py", description=__doc__.splitlines()[0])
    ap.add_argument("verb", choices=("plan", "run", "collect", "status", "render"))
    ap.add_argument("names", nargs="*")
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--jobs", type=int, default=None)
    args = ap.parse_args(argv)
    if args.verb == "render":
        return subprocess.call([sys.executable, str(HERE / "report.py")])
    chosen = select(load(), args.names)
    rc = 0
    for sweep in chosen:
        work = runs_root() / sweep.name
        if args.verb == "plan":
            print(" ".join(plan_command(sweep, runs_root() / "scenes", work)))
        elif args.verb == "status":
            folder = work if (work / "sweep.json").is_file() else HERE / sweep.name
            subprocess.call([drumgen(), "sweep", "status", str(folder)])
        elif args.verb == "collect":
            collect(sweep)
        else:
            rc = max(rc, run(sweep, args.seconds, args.jobs))
    return rc


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
