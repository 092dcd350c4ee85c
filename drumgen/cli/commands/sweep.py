"""``drumgen sweep ...``: new sweeps, resumes and the sweep actions (collect, status, carry)."""

from __future__ import annotations

import argparse
import sys

from drumgen.lifecycle import INTERRUPTED_EXIT
from drumgen.sweep import run_sweep


def main(args: argparse.Namespace) -> int:
    """Run the sweep verb; an interrupt ends it with the resumable exit code."""
    try:
        return run_sweep(args)
    except KeyboardInterrupt:
        sys.stderr.write("error: sweep interrupted (continue with drumgen sweep --resume)\n")
        return INTERRUPTED_EXIT
