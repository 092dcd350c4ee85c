"""The parser of ``drumgen``: every verb, its options and help, and the command that runs it
(``command="module:function"`` of :mod:`drumgen.cli.commands`, loaded by :mod:`drumgen.cli.main`
only when that verb runs)."""

from __future__ import annotations

import argparse
import sys

from drumgen.cli.exits import EXIT_INPUT
from drumgen.core.messages import one_line
from drumgen.core.version import __version__
from drumgen.engines import DECK_ENGINES, ENGINES

#: The presets of ``drumgen scene new``.
PRESETS = ("small", "poeschel1995-spheres", "poeschel1995-clumps")

#: What the command is: the first line of the description of ``drumgen --help``.
DESCRIPTION = "The drumgen command: scenes, decks, runs, observables, comparisons and sweeps."


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with a one-line ``error:`` message."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {one_line(f'{self.prog}: {message}')}\n")
        raise SystemExit(EXIT_INPUT)


VARY_HELP = """\
--vary grammar (one --vary is one axis; several span their Cartesian product):

  KEY=V1,V2,...               one key over a list of numbers
  KEY1+KEY2=A1:B1,A2:B2,...   keys varied together: point k sets KEY1=Ak and KEY2=Bk

KEY is a dotted numeric scene field (drum.omega, contact.mu, grains.count, run.duration, ...;
docs/scene.md) or a derived key:
  froude        Fr = Omega^2 R_drum / g; sets drum.omega with the base scene's sense of rotation
  revolutions   N drum turns; sets run.duration = N 2 pi / |Omega| (applied last)
Points that change the packing (seed, grains.*, drum.radius, drum.wall*) settle their own start;
all others share the base scene's settled start. A key that changes nothing simulated for the
scene is refused: a parameter of an effect the scene switches off in every point (contact.mu
with contact.gamma_s = 0, bonds.alpha of rigid clumps, drum.wall_contact.* without a wall,
contact.gamma_n with effects.damping = false; docs/lifecycle.md has the table).

examples:
  drumgen sweep s.toml --vary froude=1e-4,1e-3,1e-2 --out sw/
  drumgen sweep s.toml --vary froude=1e-3,1e-2 --vary contact.mu=0.3,0.5 --jobs 2 --out sw/
  drumgen sweep s.toml --vary froude+revolutions=1e-4:2,1e-2:6 --engine liggghts --out sw/
  drumgen sweep s.toml --vary froude=1e-4,1e-3 --job slurm --ranks 4 --out sw/
  drumgen sweep s.toml --vary contact.mu=0.3,0.5 --out sw/ --force
                                          # sw/ holds another sweep: empty it first
  drumgen sweep --resume sw/              # the points not complete, interrupted ones first
  drumgen sweep collect sw/               # sweep.csv, fit.json, theta_series.png
  drumgen sweep status sw/ --jobs 2       # per point: state, steps, hours left
  drumgen sweep carry sw/ --to keep/      # the small resumable state, to go on elsewhere
"""

SWEEP_ACTIONS = ("collect", "status", "carry")


def sweep_action_parser(action: str) -> _Parser:
    """The parser of ``drumgen sweep ACTION DIR ...`` (its own arguments and help)."""
    helps = {
        "collect": "collect a sweep: sweep.csv (one row per point), fit.json (Theta - Theta_c "
                   "~ |Omega|^m and its log-linear limit) and theta_series.png",
        "status": "per point: done/running/interrupted, steps, failures; the measured rate and "
                  "the hours left",
        "carry": "copy the small resumable state of a sweep (no dumps) to another folder, to "
                 "continue elsewhere with drumgen sweep --resume",
    }
    ap = _Parser(prog=f"drumgen sweep {action}", description=helps[action])
    ap.add_argument("dir", nargs="?", metavar="DIR", help="the sweep folder (its --out)")
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)  # older form: --out DIR
    if action == "status":
        ap.add_argument("--jobs", type=int, default=None, metavar="J",
                        help="the hours left at J points at a time (default: as many as run "
                             "now)")
        ap.add_argument("--json", action="store_true", help="print the status as JSON")
        ap.add_argument("--runs", action="store_true",
                        help="list every start and resume of every point: steps, wall time, "
                             "steps/s")
    if action == "carry":
        ap.add_argument("--to", required=True, metavar="DEST",
                        help="the folder that receives the resumable state")
    return ap


class _SweepParser(_Parser):
    """``drumgen sweep``: a new sweep (``SCENE --vary ... --out DIR``), ``--resume DIR``, or one
    of :data:`SWEEP_ACTIONS` with its own parser (``drumgen sweep collect DIR``)."""

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[no-untyped-def, override]
        args = list(sys.argv[1:] if args is None else args)
        if args and args[0] in SWEEP_ACTIONS:
            action = args[0]
            sub = sweep_action_parser(action).parse_args(args[1:])
            ns = argparse.Namespace() if namespace is None else namespace
            defaults = {"scene": action, "dir": None, "vary": [], "engine": "lammps",
                        "ranks": 1, "jobs": None, "out": None, "resume": None, "job": None,
                        "json": False, "runs": False, "to": None, "force": False,
                        "command": "sweep:main"}
            for key, value in {**defaults, **vars(sub)}.items():
                setattr(ns, key, value)
            return ns, []
        return super().parse_known_args(args, namespace)


def build_parser() -> argparse.ArgumentParser:
    """The ``drumgen`` parser; each verb's namespace names its command (``args.command``)."""
    p = _Parser(prog="drumgen", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"drumgen {__version__}")
    p.add_argument("--debug", action="store_true",
                   help="print the traceback of an internal error instead of one line")
    sub = p.add_subparsers(dest="verb", required=True, parser_class=_Parser, metavar="VERB")

    scene = sub.add_parser("scene", help="create, validate and explain scene files")
    ssub = scene.add_subparsers(dest="action", required=True, parser_class=_Parser)
    new = ssub.add_parser("new", help="write a preset scene")
    new.add_argument("--preset", required=True, choices=PRESETS,
                     help="which preset: small (about 200 spheres, the demo's), "
                          "poeschel1995-spheres or poeschel1995-clumps (the paper's)")
    new.add_argument("--out", required=True, metavar="FILE", help="the scene file to write")
    new.set_defaults(command="scene:new")
    val = ssub.add_parser("validate", help="check a scene file")
    val.add_argument("file", metavar="FILE", help="the scene file (TOML)")
    val.set_defaults(command="scene:validate")
    exp = ssub.add_parser("explain", help="print effects, derived quantities and dt limits")
    exp.add_argument("file", metavar="FILE", help="the scene file (TOML)")
    exp.add_argument("--packing", default=None, metavar="DUMP",
                     help="a packing/settled dump for the dt limits")
    exp.set_defaults(command="scene:explain")

    st = sub.add_parser("settle", help="settle the packing under gravity (shared start state)")
    st.add_argument("scene", metavar="SCENE", help="the scene file (TOML)")
    st.add_argument("--out", default=None, metavar="FILE",
                    help="where to write the settled state (default: the cache, "
                         "$DRUMGEN_CACHE or ~/.cache/drumgen)")
    st.add_argument("--engine", default="lammps", choices=("lammps", "reference"),
                    help="the engine that settles (default: lammps)")
    st.add_argument("--force", action="store_true", help="recompute even if cached")
    st.set_defaults(command="settle:main")

    dk = sub.add_parser("deck", help="render an engine deck and the settling deck beside it",
                        description="Write the main deck of an engine into --out (its data "
                                    "file holds the settled start) and the settling deck into "
                                    "OUT/settle/, and print the two commands to run them by "
                                    "hand. Settles first (LAMMPS, cached by scene hash) unless "
                                    "--no-settle.")
    dk.add_argument("scene", metavar="SCENE", help="the scene file (TOML)")
    dk.add_argument("--engine", required=True, choices=DECK_ENGINES,
                    help="which engine's deck: lammps or liggghts")
    dk.add_argument("--out", required=True, metavar="DIR", help="the folder to write the deck in")
    dk.add_argument("--templates", default=None, metavar="DIR",
                    help="a folder of user templates, searched before the built-in ones (a "
                         "template there may extend ours and override one block)")
    dk.add_argument("--job", default=None, choices=("slurm",),
                    help="also write a batch job script for this scheduler")
    dk.add_argument("--ranks", type=int, default=1, metavar="N",
                    help="MPI ranks of the job script (with --job; default 1)")
    dk.add_argument("--no-settle", action="store_true",
                    help="run nothing: the main deck starts from a state settled earlier if "
                         "there is one, else from the generated packing")
    dk.set_defaults(command="deck:main")

    rn = sub.add_parser(
        "run", help="run a scene with an engine",
        description="Run SCENE with an engine into the run folder DIR (--out DIR), or continue "
        "the interrupted run in DIR (--resume DIR --engine E). The folder is locked for the "
        "whole run and owned by it: another run into it is refused unless --force.",
        epilog="SIGINT, SIGTERM and SIGHUP stop the run at a step boundary after a checkpoint "
        "(manifest: completed false) with exit code 75; continue it with --resume. A start "
        "state still to be settled is settled in the run folder (manifest: stage settling), so "
        "a run stopped or killed while settling resumes too (it settles again, to the same "
        "state). Each part of the run (the first and each --resume) is in the manifest's runs, "
        "a killed one closed by the next resume. Exit codes: 0 complete, 1 a check failed, 2 "
        "bad input or a refused folder, 75 interrupted.")
    rn.add_argument("scene", nargs="?", metavar="SCENE",
                    help="the scene file (TOML); not with --resume")
    rn.add_argument("--engine", required=True, choices=ENGINES,
                    help="reference (drumgen's numpy DEM), lammps or liggghts")
    rn.add_argument("--out", default=None, metavar="DIR",
                    help="the run folder to create (scene copy, dumps, manifest.json)")
    rn.add_argument("--resume", default=None, metavar="DIR",
                    help="continue an interrupted run in DIR (from its last checkpoint)")
    rn.add_argument("--force", action="store_true",
                    help="empty --out DIR first when it holds another run")
    rn.add_argument("--ranks", type=int, default=1, metavar="N",
                    help="MPI ranks (lammps, liggghts; default 1)")
    rn.add_argument("--templates", default=None, metavar="DIR",
                    help="a folder of user deck templates, searched first")
    rn.add_argument("--allow-unstable-dt", action="store_true",
                    help="run even if dt is above the stability limit of the integrator")
    rn.add_argument("--allow-long", action="store_true",
                    help="run beyond the step budget (drumgen.model.resources.STEP_BUDGET)")
    rn.add_argument("--quiet", action="store_true", help="no progress bar or progress lines")
    rn.set_defaults(command="run:main")

    ob = sub.add_parser("observe", help="compute observables of a run directory")
    ob.add_argument("dir", metavar="DIR", help="the run folder (drumgen run --out DIR)")
    ob.add_argument("--all", action="store_true", help="every observable, not only the scene's")
    ob.add_argument("--names", nargs="*", default=None, metavar="NAME",
                    help="the observables to compute (default: the scene's "
                         "outputs.observables), e.g. theta surface_speed spacetime")
    ob.add_argument("--quiet", action="store_true", help="no progress bar or progress lines")
    ob.set_defaults(command="observe:main")

    cp = sub.add_parser("compare", help="cross-validate engines on one scene")
    cp.add_argument("scene", metavar="SCENE", help="the scene file (TOML)")
    cp.add_argument("--engines", default="reference,lammps,liggghts", metavar="LIST",
                    help="comma-separated engines (default: reference,lammps,liggghts)")
    cp.add_argument("--out", required=True, metavar="DIR",
                    help="the folder for comparison.json, report.md, report.html and runs/")
    cp.add_argument("--tiers", default="1,2,3,4", metavar="LIST",
                    help="comma-separated tiers: 1 forces, 2 few-body cases against closed "
                         "forms, 3 short trajectories step by step, 4 steady ensembles with a "
                         "power check (default: 1,2,3,4)")
    cp.set_defaults(command="compare:main")

    bn = sub.add_parser("bench", help="benchmarks: throughput, accuracy, stability, dumps")
    bn.add_argument("what", choices=("throughput", "accuracy", "stability", "dumps"),
                    help="which benchmark")
    bn.add_argument("--out", required=True, metavar="DIR", help="the folder for its results")
    bn.add_argument("--full", action="store_true",
                    help="the full sizes (slow: stability's full hard-case table, the largest "
                         "throughput sizes) instead of the CI sizes")
    bn.set_defaults(command="bench:main")

    sub._parser_class = _SweepParser  # this verb's own parser class (argparse has no kwarg)
    sw = sub.add_parser("sweep", help="parameter sweeps (resumable; cluster job scripts)",
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        usage="drumgen sweep SCENE --vary SPEC [--vary SPEC ...] --out DIR "
                              "[options]\n       drumgen sweep --resume DIR [--jobs J]\n"
                              "       drumgen sweep {collect,status,carry} DIR ... (see "
                              "drumgen sweep ACTION --help)",
                        description="One run per point of a parameter grid, from one settled "
                                    "start, J points at a time; resumable.",
                        epilog=VARY_HELP)
    sw.add_argument("scene", nargs="?", metavar="SCENE", help="the base scene file (TOML)")
    sw.add_argument("dir", nargs="?", help=argparse.SUPPRESS)
    sw.add_argument("--to", default=None, help=argparse.SUPPRESS)
    sw.add_argument("--vary", action="append", default=[], metavar="SPEC",
                    help="one axis of the grid: KEY=V1,V2,... or KEY1+KEY2=A1:B1,... "
                         "(the grammar below); repeat for more axes")
    sw.add_argument("--engine", default="lammps", choices=ENGINES,
                    help="the engine of every point (default: lammps)")
    sw.add_argument("--ranks", type=int, default=1, metavar="N",
                    help="MPI ranks per point (default 1)")
    sw.add_argument("--jobs", type=int, default=None, metavar="J",
                    help="points at a time (default 1)")
    sw.add_argument("--out", default=None, metavar="DIR", help="the sweep folder to create")
    sw.add_argument("--resume", default=None, metavar="DIR",
                    help="run the points of DIR that are not complete (interrupted ones first)")
    sw.add_argument("--force", action="store_true",
                    help="empty --out DIR first when it holds another sweep (refused while a "
                         "process still runs that sweep or one of its points)")
    sw.add_argument("--job", default=None, choices=("slurm",),
                    help="write an array job script for this scheduler instead of running")
    sw.add_argument("--allow-long", action="store_true",
                    help="points beyond the step budget (drumgen.model.resources.STEP_BUDGET)")
    sw.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    sw.add_argument("--runs", action="store_true", help=argparse.SUPPRESS)
    sw.set_defaults(command="sweep:main")
    sub._parser_class = _Parser

    dm = sub.add_parser("demo", help="the whole pipeline on the small preset in a few minutes",
                        description="Scene, decks, one settled start, short runs of every "
                                    "engine, their observables, the checks that decide at that "
                                    "length (compare tiers 1-3) and one page, OUT/index.html.")
    dm.add_argument("--out", default="demo_out", metavar="DIR",
                    help="the output folder (default: demo_out)")
    dm.add_argument("--engines", default="reference,lammps,liggghts", metavar="LIST",
                    help="comma-separated engines (default: reference,lammps,liggghts)")
    dm.set_defaults(command="demo:main")
    return p
