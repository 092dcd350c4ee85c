"""``drumgen run SCENE --engine E --out DIR`` and ``drumgen run --resume DIR --engine E``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from drumgen.cli.exits import fail
from drumgen.core.errors import DrumgenError
from drumgen.core.messages import one_line
from drumgen.core.staging import check_out_folder
from drumgen.engines import get_engine
from drumgen.engines.rundir import read_manifest
from drumgen.engines.settle import cached_settled, start_state
from drumgen.lifecycle import INTERRUPTED_EXIT, Interrupted
from drumgen.lifecycle.stop import Stop
from drumgen.model import resources
from drumgen.model.effects import check_time_step
from drumgen.model.packing import Packing
from drumgen.scene import load_scene

#: The engines that settle a run's start in its locked run folder (a run stopped or killed while
#: settling resumes): every engine.
SETTLE_IN_FOLDER = ("reference", "lammps", "liggghts")


def main(args: argparse.Namespace) -> int:
    """Run a scene into a new run folder, or continue the interrupted run of a folder."""
    resume = Path(args.resume) if args.resume else None
    if resume is not None:
        scene_path = resume / "scene.toml"
        out = resume
    else:
        if not args.scene or not args.out:
            return fail("run: give SCENE and --out DIR (or --resume DIR)")
        scene_path, out = Path(args.scene), Path(args.out)
    if resume is not None and args.force:
        return fail("run: --force empties a folder for a new run; it does not go with --resume")
    check_out_folder(out, "--resume" if resume is not None else "--out")
    scene = load_scene(scene_path)
    engine = get_engine(args.engine)
    resources.check(scene, args.engine, out=out, allow_long=args.allow_long,
                    label=one_line(str(scene_path)))
    start: Packing | Callable[[], Packing]
    if (args.engine in SETTLE_IN_FOLDER and scene.settle is not None
            and cached_settled(scene) is None):
        # settled in the locked run folder, its manifest written first: a run stopped or killed
        # while settling resumes (settling again: deterministic); the dt guard judges the
        # settled state there
        def start() -> Packing:
            return start_state(scene)
    else:
        try:
            with Stop():  # a signal stops it before the folder is touched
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
            packing=start)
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
        return fail(f"run incomplete: {manifest.get('failure')}")
    print(f"{out}: {manifest['steps']} steps of {manifest['particles']} particles in "
          f"{manifest['wall_s']:.1f} s ({manifest['particle_steps_per_s']:.3g} particle-steps/s)")
    return 0
