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
    from drumgen.explain import explain_text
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
    import contextlib
    import io

    from drumgen.core.staging import check_out_folder, staged_dir
    from drumgen.engines import get_engine
    from drumgen.engines.settle import start_state
    from drumgen.scene import load_scene

    out = Path(args.out)
    check_out_folder(out)
    if not isinstance(args.ranks, int) or args.ranks < 1:
        return _fail(f"--ranks: {args.ranks!r} (allowed: an integer >= 1)")
    scene = load_scene(args.scene)
    engine = get_engine(args.engine)
    shown = io.StringIO()
    with staged_dir(out) as tmp, contextlib.redirect_stdout(shown):
        if args.job:
            path = engine.write_job(scene, Path(args.scene), tmp, scheduler=args.job,
                                    ranks=args.ranks, templates=args.templates)
            name = path.name
        else:
            deck = engine.render(scene, tmp, scene_path=Path(args.scene),
                                 templates=Path(args.templates) if args.templates else None,
                                 packing=start_state(scene))
            name = deck.entry.name
    sys.stdout.write(shown.getvalue().replace(str(tmp), str(out)))
    print(f"wrote {out / name}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from drumgen.core.staging import check_out_folder
    from drumgen.engines import get_engine
    from drumgen.engines.settle import start_state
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
    from drumgen.lifecycle import INTERRUPTED_EXIT, Interrupted

    if resume is not None and args.force:
        return _fail("run: --force empties a folder for a new run; it does not go with --resume")
    check_out_folder(out, "--resume" if resume is not None else "--out")
    scene = load_scene(scene_path)
    engine = get_engine(args.engine)
    resources.check(scene, args.engine, out=out, allow_long=args.allow_long,
                    label=one_line(str(scene_path)))
    from drumgen.lifecycle.stop import Stop

    try:
        with Stop():  # settling: a signal stops it before the run folder is touched
            start = start_state(scene)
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
        sys.stderr.write(f"error: interrupted by {stop} before the first step ({hint})\n")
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

    _df, summary = observe_run(Path(args.dir), names=args.names, all_=args.all)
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

    return run_demo(Path(args.out), engines=args.engines)


# --------------------------------------------------------------------------------------
# parser
# --------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="drumgen", description=__doc__.splitlines()[0])
    from drumgen.core.version import __version__

    p.add_argument("--version", action="version", version=f"drumgen {__version__}")
    p.add_argument("--debug", action="store_true",
                   help="print the traceback of an internal error instead of one line")
    sub = p.add_subparsers(dest="verb", required=True, parser_class=_Parser)

    scene = sub.add_parser("scene", help="create, validate and explain scene files")
    ssub = scene.add_subparsers(dest="action", required=True, parser_class=_Parser)
    new = ssub.add_parser("new", help="write a preset scene")
    new.add_argument("--preset", required=True, choices=PRESETS)
    new.add_argument("--out", required=True)
    new.set_defaults(func=cmd_scene_new)
    val = ssub.add_parser("validate", help="check a scene file")
    val.add_argument("file")
    val.set_defaults(func=cmd_scene_validate)
    exp = ssub.add_parser("explain", help="print effects, derived quantities and dt limits")
    exp.add_argument("file")
    exp.add_argument("--packing", default=None, help="a packing/settled dump for the dt limits")
    exp.set_defaults(func=cmd_scene_explain)

    st = sub.add_parser("settle", help="settle the packing under gravity (shared start state)")
    st.add_argument("scene")
    st.add_argument("--out", default=None, help="where to write the settled state (default: cache)")
    st.add_argument("--engine", default="lammps", choices=("lammps", "reference"))
    st.add_argument("--force", action="store_true", help="recompute even if cached")
    st.set_defaults(func=cmd_settle)

    dk = sub.add_parser("deck", help="render an engine deck")
    dk.add_argument("scene")
    dk.add_argument("--engine", required=True, choices=("lammps", "liggghts"))
    dk.add_argument("--out", required=True)
    dk.add_argument("--templates", default=None, help="a folder of user templates, searched first")
    dk.add_argument("--job", default=None, choices=("slurm",), help="write a batch job script")
    dk.add_argument("--ranks", type=int, default=1)
    dk.set_defaults(func=cmd_deck)

    rn = sub.add_parser(
        "run", help="run a scene with an engine",
        description="Run SCENE with an engine into the run folder DIR (--out DIR), or continue "
        "the interrupted run in DIR (--resume DIR --engine E). The folder is locked for the "
        "whole run and owned by it: another run into it is refused unless --force.",
        epilog="SIGINT, SIGTERM and SIGHUP stop the run at a step boundary after a checkpoint "
        "(manifest: completed false) with exit code 75; continue it with --resume. Exit codes: "
        "0 complete, 1 a check failed, 2 bad input or a refused folder, 75 interrupted.")
    rn.add_argument("scene", nargs="?")
    rn.add_argument("--engine", required=True, choices=("reference", "lammps", "liggghts"))
    rn.add_argument("--out", default=None)
    rn.add_argument("--resume", default=None, help="continue an interrupted run in DIR")
    rn.add_argument("--force", action="store_true",
                    help="empty --out DIR first when it holds another run")
    rn.add_argument("--ranks", type=int, default=1)
    rn.add_argument("--templates", default=None)
    rn.add_argument("--allow-unstable-dt", action="store_true")
    rn.add_argument("--allow-long", action="store_true",
                    help="run beyond the step budget (drumgen.model.resources.STEP_BUDGET)")
    rn.add_argument("--quiet", action="store_true", help="no progress bar")
    rn.set_defaults(func=cmd_run)

    ob = sub.add_parser("observe", help="compute observables of a run directory")
    ob.add_argument("dir")
    ob.add_argument("--all", action="store_true", help="every observable, not only the scene's")
    ob.add_argument("--names", nargs="*", default=None)
    ob.set_defaults(func=cmd_observe)

    cp = sub.add_parser("compare", help="cross-validate engines on one scene")
    cp.add_argument("scene")
    cp.add_argument("--engines", default="reference,lammps,liggghts")
    cp.add_argument("--out", required=True)
    cp.add_argument("--tiers", default="1,2,3,4")
    cp.set_defaults(func=cmd_compare)

    bn = sub.add_parser("bench", help="benchmarks: throughput, accuracy, stability, dumps")
    bn.add_argument("what", choices=("throughput", "accuracy", "stability", "dumps"))
    bn.add_argument("--out", required=True)
    bn.add_argument("--full", action="store_true", help="full sizes (slow)")
    bn.set_defaults(func=cmd_bench)

    sw = sub.add_parser("sweep", help="parameter sweeps (resumable; cluster job scripts)")
    sw.add_argument("scene", nargs="?",
                    help="the scene file, or `collect`, `carry` or `status`")
    sw.add_argument("dir", nargs="?",
                    help="with `collect`, `carry` or `status`: the sweep folder")
    sw.add_argument("--to", default=None,
                    help="with `carry`: the folder that receives the resumable state")
    sw.add_argument("--vary", action="append", default=[])
    sw.add_argument("--engine", default="lammps")
    sw.add_argument("--ranks", type=int, default=1)
    sw.add_argument("--jobs", type=int, default=None,
                    help="points at a time (default 1; with `status`: as many as run now)")
    sw.add_argument("--out", default=None)
    sw.add_argument("--resume", default=None)
    sw.add_argument("--job", default=None, choices=("slurm",))
    sw.add_argument("--allow-long", action="store_true",
                    help="points beyond the step budget (drumgen.model.resources.STEP_BUDGET)")
    sw.add_argument("--json", action="store_true",
                    help="with `status`: print the status as JSON")
    sw.add_argument("--runs", action="store_true",
                    help="with `status`: list every recorded run (steps, wall time, rate)")
    sw.set_defaults(func=cmd_sweep)

    dm = sub.add_parser("demo", help="the main job on the small preset")
    dm.add_argument("--out", default="demo_out")
    dm.add_argument("--engines", default="reference,lammps,liggghts")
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
