"""The ``drumgen`` command. Thin: every verb calls the library.

Exit codes: 0 success; 1 a comparison or check failed; 2 bad input, a refused run or a path
that cannot be read or written (one line on stderr, ``error: ...``, no traceback); 70 an
internal error (one line naming the file that holds the traceback; ``--debug`` prints it
instead); 75 a run or sweep stopped by SIGINT, SIGTERM or SIGHUP (resumable:
:data:`drumgen.lifecycle.INTERRUPTED_EXIT`); 130 interrupted otherwise.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from drumgen.core.errors import DrumgenError
from drumgen.core.messages import one_line

# Each verb imports its library when it runs, not at start-up: `drumgen --help`, `--version` and
# `scene validate` then start without pandas, matplotlib, scipy, MDAnalysis or the LAMMPS module.

#: Exit codes (README, "Errors and exit codes").
EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 70, 130

PRESETS = ("small", "poeschel1995-spheres", "poeschel1995-clumps")


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with a one-line ``error:`` message."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {one_line(f'{self.prog}: {message}')}\n")
        raise SystemExit(EXIT_INPUT)


def _fail(message: str) -> int:
    sys.stderr.write(f"error: {one_line(message)}\n")
    return EXIT_INPUT


# --------------------------------------------------------------------------------------
# scene
# --------------------------------------------------------------------------------------


def cmd_scene_new(args: argparse.Namespace) -> int:
    from drumgen.core.atomic import write_text
    from drumgen.core.staging import check_out_file
    from drumgen.scene.presets import preset_text

    check_out_file(args.out)
    text = preset_text(args.preset)
    write_text(Path(args.out), text)
    print(f"wrote {args.out} (preset {args.preset})")
    return 0


def cmd_scene_validate(args: argparse.Namespace) -> int:
    from drumgen.model.resources import summary_lines
    from drumgen.scene import load_scene

    scene = load_scene(args.file)
    print(f"{one_line(args.file)}: valid scene {scene.name!r} ({scene.grains.model}, "
          f"{scene.grains.n_grains()} grains)")
    print("estimated cost of a run (drumgen run refuses what this machine cannot do):")
    print("\n".join(summary_lines(scene)))
    return 0


def cmd_scene_explain(args: argparse.Namespace) -> int:
    from drumgen.model.explain import explain_text
    from drumgen.model.resources import summary_lines
    from drumgen.scene import load_scene

    scene = load_scene(args.file)
    text = explain_text(scene, packing_path=args.packing)
    print(text)
    print("")
    print("resources (estimated cost of one run; drumgen run refuses what this machine cannot "
          "do):")
    print("\n".join(summary_lines(scene)))
    return 0


# --------------------------------------------------------------------------------------
# engines
# --------------------------------------------------------------------------------------


def cmd_settle(args: argparse.Namespace) -> int:
    from drumgen.engines.settle import settle
    from drumgen.scene import load_scene

    scene = load_scene(args.scene)
    path = settle(scene, scene_path=Path(args.scene), out=Path(args.out) if args.out else None,
                  engine=args.engine, force=args.force)
    print(f"settled state: {path}")
    return 0


def cmd_deck(args: argparse.Namespace) -> int:

    from drumgen.core.staging import check_out_folder, staged_dir
    from drumgen.engines import get_engine
    from drumgen.scene import load_scene

    out = Path(args.out)
    check_out_folder(out)
    if not isinstance(args.ranks, int) or args.ranks < 1:
        return _fail(f"--ranks: {args.ranks!r} (allowed: an integer >= 1)")
    scene = load_scene(args.scene)
    engine = get_engine(args.engine)
    if args.job:
        with staged_dir(out) as tmp:
            path = engine.write_job(scene, Path(args.scene), tmp, scheduler=args.job,
                                    ranks=args.ranks, templates=args.templates)
        print(f"wrote {out / path.name}")
        return 0
    from drumgen.engines.decks import write_decks

    with staged_dir(out) as tmp:
        decks = write_decks(scene, args.engine, tmp, scene_path=Path(args.scene),
                            templates=Path(args.templates) if args.templates else None,
                            settle=not args.no_settle)

    def shown(path: object) -> str:  # the staging folder's paths as they are now in --out
        return str(path).replace(str(tmp), str(out))

    print(f"fidelity of the {args.engine} deck ({scene.contact.law} law):\n"
          f"{decks.fidelity_table}")
    print(f"wrote {shown(decks.entry)}" + (f" and the settling deck {shown(decks.settle_entry)}"
                                           if decks.settle_entry else ""))
    print("run by hand:")
    for line in decks.commands:
        print(f"  {shown(line)}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from drumgen.core.staging import check_out_folder
    from drumgen.engines import get_engine
    from drumgen.engines.rundir import read_manifest
    from drumgen.engines.settle import cached_settled, start_state
    from drumgen.lifecycle import INTERRUPTED_EXIT, Interrupted
    from drumgen.lifecycle.stop import Stop
    from drumgen.model import resources
    from drumgen.model.effects import check_time_step
    from drumgen.scene import load_scene

    resume = Path(args.resume) if args.resume else None
    if resume is not None:
        scene_path = resume / "scene.toml"
        out = resume
    else:
        if not args.scene or not args.out:
            return _fail("run: give SCENE and --out DIR (or --resume DIR)")
        scene_path, out = Path(args.scene), Path(args.out)
    if resume is not None and args.force:
        return _fail("run: --force empties a folder for a new run; it does not go with --resume")
    check_out_folder(out, "--resume" if resume is not None else "--out")
    scene = load_scene(scene_path)
    engine = get_engine(args.engine)
    resources.check(scene, args.engine, out=out, allow_long=args.allow_long,
                    label=one_line(str(scene_path)))
    if (args.engine in SETTLE_IN_FOLDER and scene.settle is not None
            and cached_settled(scene) is None):
        # settled in the locked run folder, its manifest written first: a run stopped or killed
        # while settling resumes (settling again: deterministic); the dt guard judges the
        # settled state there
        def start() -> Any:
            return start_state(scene)
    else:
        try:
            with Stop():  # settling (LIGGGHTS): a signal stops it before the folder is touched
                start = start_state(scene)  # else no computation: the cache or the packing
        except Interrupted as stop:
            sys.stderr.write(f"error: interrupted by {stop} while settling (nothing written)\n")
            return INTERRUPTED_EXIT
        # the dt guard before the run folder exists (the engine applies it again, and warns)
        check_time_step(scene, start, allow_unstable=args.allow_unstable_dt)
    hint = f"continue with drumgen run --resume {out} --engine {args.engine}"
    try:
        manifest = engine.run(
            scene, out, scene_path=scene_path, ranks=args.ranks, resume=resume is not None,
            allow_unstable_dt=args.allow_unstable_dt, progress=not args.quiet,
            templates=Path(args.templates) if args.templates else None, force=args.force,
            **({"start": start} if args.engine == "reference" else {"packing": start}),
        )
    except Interrupted as stop:
        try:
            stage = read_manifest(out).get("interrupted", {}).get("stage")
        except (DrumgenError, AttributeError):
            stage = None
        where = "while settling" if stage == "settling" else "before the first step"
        sys.stderr.write(f"error: interrupted by {stop} {where} ({hint})\n")
        return INTERRUPTED_EXIT
    if manifest.get("interrupted") and not manifest.get("completed"):
        got = manifest["interrupted"]
        sys.stderr.write(f"error: interrupted by {got.get('signal')} at step {got.get('step')} "
                         f"({hint})\n")
        return INTERRUPTED_EXIT
    if not manifest.get("completed"):
        return _fail(f"run incomplete: {manifest.get('failure')}")
    print(f"{out}: {manifest['steps']} steps of {manifest['particles']} particles in "
          f"{manifest['wall_s']:.1f} s ({manifest['particle_steps_per_s']:.3g} particle-steps/s)")
    return 0


def cmd_observe(args: argparse.Namespace) -> int:
    from drumgen.observables.run import observe_run

    _df, summary = observe_run(Path(args.dir), names=args.names, all_=args.all,
                               progress=not args.quiet)
    print(f"{args.dir}: wrote observables.csv, summary.json and plots "
          f"({', '.join(sorted(summary.get('observables', [])))})")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from drumgen.crossval.compare import run_compare

    ok = run_compare(Path(args.scene), [e.strip() for e in args.engines.split(",") if e.strip()],
                     Path(args.out), tiers=args.tiers)
    return 0 if ok else 1


def cmd_bench(args: argparse.Namespace) -> int:
    from drumgen.bench import run_bench

    return run_bench(args.what, Path(args.out), full=args.full)


def cmd_sweep(args: argparse.Namespace) -> int:
    from drumgen.lifecycle import INTERRUPTED_EXIT
    from drumgen.sweep import run_sweep

    try:
        return run_sweep(args)
    except KeyboardInterrupt:
        sys.stderr.write("error: sweep interrupted (continue with drumgen sweep --resume)\n")
        return INTERRUPTED_EXIT


def cmd_demo(args: argparse.Namespace) -> int:
    from drumgen.demo import run_demo
    from drumgen.report.demo import PAGE

    code = run_demo(Path(args.out), engines=args.engines)
    print(f"page: {Path(args.out) / PAGE}")
    return code


# --------------------------------------------------------------------------------------
# parser
# --------------------------------------------------------------------------------------


ENGINES = ("reference", "lammps", "liggghts")
#: The engines that settle a run's start in its locked run folder (a run stopped or killed while
#: settling resumes); LIGGGHTS, which cannot resume, settles before the folder is touched.
SETTLE_IN_FOLDER = ("reference", "lammps")
DECK_ENGINES = ("lammps", "liggghts")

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


def _sweep_action_parser(action: str) -> _Parser:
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
            sub = _sweep_action_parser(action).parse_args(args[1:])
            ns = argparse.Namespace() if namespace is None else namespace
            defaults = {"scene": action, "dir": None, "vary": [], "engine": "lammps",
                        "ranks": 1, "jobs": None, "out": None, "resume": None, "job": None,
                        "json": False, "runs": False, "to": None, "force": False,
                        "func": cmd_sweep}
            for key, value in {**defaults, **vars(sub)}.items():
                setattr(ns, key, value)
            return ns, []
        return super().parse_known_args(args, namespace)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="drumgen", description=__doc__.splitlines()[0])
    from drumgen.core.version import __version__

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
    new.set_defaults(func=cmd_scene_new)
    val = ssub.add_parser("validate", help="check a scene file")
    val.add_argument("file", metavar="FILE", help="the scene file (TOML)")
    val.set_defaults(func=cmd_scene_validate)
    exp = ssub.add_parser("explain", help="print effects, derived quantities and dt limits")
    exp.add_argument("file", metavar="FILE", help="the scene file (TOML)")
    exp.add_argument("--packing", default=None, metavar="DUMP",
                     help="a packing/settled dump for the dt limits")
    exp.set_defaults(func=cmd_scene_explain)

    st = sub.add_parser("settle", help="settle the packing under gravity (shared start state)")
    st.add_argument("scene", metavar="SCENE", help="the scene file (TOML)")
    st.add_argument("--out", default=None, metavar="FILE",
                    help="where to write the settled state (default: the cache, "
                         "$DRUMGEN_CACHE or ~/.cache/drumgen)")
    st.add_argument("--engine", default="lammps", choices=("lammps", "reference"),
                    help="the engine that settles (default: lammps)")
    st.add_argument("--force", action="store_true", help="recompute even if cached")
    st.set_defaults(func=cmd_settle)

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
    dk.set_defaults(func=cmd_deck)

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
    rn.set_defaults(func=cmd_run)

    ob = sub.add_parser("observe", help="compute observables of a run directory")
    ob.add_argument("dir", metavar="DIR", help="the run folder (drumgen run --out DIR)")
    ob.add_argument("--all", action="store_true", help="every observable, not only the scene's")
    ob.add_argument("--names", nargs="*", default=None, metavar="NAME",
                    help="the observables to compute (default: the scene's "
                         "outputs.observables), e.g. theta surface_speed spacetime")
    ob.add_argument("--quiet", action="store_true", help="no progress bar or progress lines")
    ob.set_defaults(func=cmd_observe)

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
    cp.set_defaults(func=cmd_compare)

    bn = sub.add_parser("bench", help="benchmarks: throughput, accuracy, stability, dumps")
    bn.add_argument("what", choices=("throughput", "accuracy", "stability", "dumps"),
                    help="which benchmark")
    bn.add_argument("--out", required=True, metavar="DIR", help="the folder for its results")
    bn.add_argument("--full", action="store_true",
                    help="the full sizes (slow: stability's full hard-case table, the largest "
                         "throughput sizes) instead of the CI sizes")
    bn.set_defaults(func=cmd_bench)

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
    sw.set_defaults(func=cmd_sweep)
    sub._parser_class = _Parser

    dm = sub.add_parser("demo", help="the whole pipeline on the small preset in a few minutes",
                        description="Scene, decks, one settled start, short runs of every "
                                    "engine, their observables, the checks that decide at that "
                                    "length (compare tiers 1-3) and one page, OUT/index.html.")
    dm.add_argument("--out", default="demo_out", metavar="DIR",
                    help="the output folder (default: demo_out)")
    dm.add_argument("--engines", default="reference,lammps,liggghts", metavar="LIST",
                    help="comma-separated engines (default: reference,lammps,liggghts)")
    dm.set_defaults(func=cmd_demo)
    return p


def _os_error(exc: OSError, args: argparse.Namespace) -> str:
    """One line for an OS error: the path (the error's, else the command's output or input)
    and the reason."""
    path = exc.filename
    if path is None:
        for name in ("out", "resume", "scene", "file", "dir"):
            value = getattr(args, name, None)
            if value:
                path = value
                break
    reason = exc.strerror or str(exc) or type(exc).__name__
    where = f"{path}" + (f" -> {exc.filename2}" if exc.filename2 else "") if path else "(path)"
    return f"{where}: {reason}"


def _crash_report(exc: BaseException) -> str:
    """Write the traceback of an internal error to a file; return where it is."""
    import os
    import tempfile
    import traceback

    from drumgen.engines.settle import cache_dir

    text = "".join(traceback.format_exception(exc))
    for folder in (cache_dir() / "crashes", Path(tempfile.gettempdir())):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix="drumgen-crash-", suffix=".txt", dir=folder)
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            return f"the traceback is in {name}"
        except OSError:
            continue
    return "rerun with --debug for the traceback"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; every failure is one line on stderr and an exit code (module doc)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    from drumgen.core.logs import configure

    configure()
    debug = bool(getattr(args, "debug", False))
    try:
        return func(args)
    except DrumgenError as exc:
        return _fail(str(exc) if str(exc) else type(exc).__name__)
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return EXIT_INTERRUPTED
    except OSError as exc:
        if debug:
            raise
        return _fail(_os_error(exc, args))
    except Exception as exc:  # the boundary: anything else is a bug, reported in one line
        if debug:
            raise
        where = _crash_report(exc)
        sys.stderr.write(f"error: {one_line(f'internal error ({type(exc).__name__}: {exc})', 300)}"
                         f"; {where} (exit code {EXIT_INTERNAL})\n")
        return EXIT_INTERNAL


if __name__ == "__main__":
    raise SystemExit(main())
