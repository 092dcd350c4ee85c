"""``drumgen demo``: the main job on the small preset."""

from __future__ import annotations

import argparse
from pathlib import Path

from drumgen.demo import run_demo
from drumgen.report.demo import PAGE


def main(args: argparse.Namespace) -> int:
    """Run the demo into ``--out``; print where its page is."""
    code = run_demo(Path(args.out), engines=args.engines)
    print(f"page: {Path(args.out) / PAGE}")
    return code
