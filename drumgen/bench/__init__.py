"""Benchmarks of drumgen (throughput, accuracy, stability, dump ingest).

Speed is always reported as a ratio against a baseline measured in the same run (e.g. the
reference DEM against LAMMPS on the same scene), never as a timed assertion in a test.
``drumgen bench WHAT --out DIR`` writes CSV, Markdown and PNG into DIR.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

BENCHES = {
    "throughput": "drumgen.bench.throughput",
    "accuracy": "drumgen.bench.accuracy",
    "stability": "drumgen.bench.stability",
    "dumps": "drumgen.bench.dumps",
}


def run_bench(what: str, out: Path, *, full: bool = False) -> int:
    """Run benchmark ``what``; returns the CLI exit code (0, or 1 when a check in it failed)."""
    module = importlib.import_module(BENCHES[what])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = module.run(out) if what == "dumps" else module.run(out, full=full)
    print(json.dumps(_summary(result), indent=2, default=str))
    if isinstance(result, dict) and result.get("passed") is False:
        return 1
    return 0


def _summary(result: object) -> object:
    if isinstance(result, dict):
        return {k: v for k, v in result.items() if not isinstance(v, list | dict) or k == "passed"}
    return result
