"""``drumgen run SCENE --engine E --out DIR`` and ``drumgen run --resume DIR --engine E``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drumgen.cli.exits import fail
from drumgen.core.messages import one_line
from drumgen.core.staging import check_out_folder
from drumgen.engines import get_engine
from drumgen.engines.settle import start_state
from drumgen.lifecycle import INTERRUPTED_EXIT, Interrupted
from drumgen.lifecycle.stop import Stop
from drumgen.model import resources
from drumgen.model.effects import check_time_step
from drumgen.scene import load_scene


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
            packing=start)
    except Interrupted as stop:
        sys.stderr.write(f"error: interrupted by {stop} before the first step ({hint})\n")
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
