"""``drumgen compare SCENE --out DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from drumgen.crossval.compare import run_compare


def main(args: argparse.Namespace) -> int:
    """Cross-validate engines on one scene; exit 1 when a check fails."""
    ok = run_compare(Path(args.scene), [e.strip() for e in args.engines.split(",") if e.strip()],
                     Path(args.out), tiers=args.tiers)
    return 0 if ok else 1
