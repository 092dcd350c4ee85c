"""``drumgen bench WHAT --out DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from drumgen.bench import run_bench


def main(args: argparse.Namespace) -> int:
    """Run one benchmark into ``--out``."""
    return run_bench(args.what, Path(args.out), full=args.full)
