"""``drumgen settle SCENE``."""

from __future__ import annotations

import argparse
from pathlib import Path

from drumgen.engines.settle import settle
from drumgen.scene import load_scene


def main(args: argparse.Namespace) -> int:
    """Settle the scene's packing under gravity (the shared start state); print its path."""
    scene = load_scene(args.scene)
    path = settle(scene, scene_path=Path(args.scene), out=Path(args.out) if args.out else None,
                  engine=args.engine, force=args.force)
    print(f"settled state: {path}")
    return 0
