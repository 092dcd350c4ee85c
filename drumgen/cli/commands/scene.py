"""``drumgen scene new|validate|explain``."""

from __future__ import annotations

import argparse
from pathlib import Path

from drumgen.core.atomic import write_text
from drumgen.core.messages import one_line
from drumgen.core.staging import check_out_file
from drumgen.model.explain import explain_text
from drumgen.model.resources import summary_lines
from drumgen.scene import load_scene
from drumgen.scene.presets import preset_text


def new(args: argparse.Namespace) -> int:
    """Write a preset scene to ``--out``."""
    check_out_file(args.out)
    text = preset_text(args.preset)
    write_text(Path(args.out), text)
    print(f"wrote {args.out} (preset {args.preset})")
    return 0


def validate(args: argparse.Namespace) -> int:
    """Check a scene file and print the estimated cost of a run."""
    scene = load_scene(args.file)
    print(f"{one_line(args.file)}: valid scene {scene.name!r} ({scene.grains.model}, "
          f"{scene.grains.n_grains()} grains)")
    print("estimated cost of a run (drumgen run refuses what this machine cannot do):")
    print("\n".join(summary_lines(scene)))
    return 0


def explain(args: argparse.Namespace) -> int:
    """Print a scene's effects, derived quantities, dt limits and resources."""
    scene = load_scene(args.file)
    text = explain_text(scene, packing_path=args.packing)
    print(text)
    print("")
    print("resources (estimated cost of one run; drumgen run refuses what this machine cannot "
          "do):")
    print("\n".join(summary_lines(scene)))
    return 0
