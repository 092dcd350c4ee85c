"""``drumgen observe DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from drumgen.observables.run import observe_run


def main(args: argparse.Namespace) -> int:
    """Compute a run folder's observables: observables.csv, summary.json and the plots."""
    _df, summary = observe_run(Path(args.dir), names=args.names, all_=args.all,
                               progress=not args.quiet)
    print(f"{args.dir}: wrote observables.csv, summary.json and plots "
          f"({', '.join(sorted(summary.get('observables', [])))})")
    return 0
