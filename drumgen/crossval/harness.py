"""What every ``drumgen compare`` run shares, for sphere scenes (:mod:`drumgen.crossval.compare`)
and clump scenes (:mod:`drumgen.crossval.compare_clumps`) alike: the validated engine and tier
lists, the output folder, progress lines, CPU accounting, the embedded accuracy study and the
printed result.
"""

from __future__ import annotations

import logging
import os
import resource
import shutil
import time
from pathlib import Path

from drumgen.bench.accuracy import small_study
from drumgen.core.errors import DrumgenError
from drumgen.crossval import checks as C
from drumgen.crossval.results import Results
from drumgen.engines import ENGINES

_logger = logging.getLogger(__name__)

COMPARISON_JSON = "comparison.json"
RUNS = "runs"
MARKER = ".drumgen-compare"
ALL_TIERS = (1, 2, 3, 4)


def parse_engines(engines: list[str] | str) -> list[str]:
    """The engine list, validated (known names, no repeats, at least one)."""
    names = [e.strip() for e in (engines.split(",") if isinstance(engines, str) else engines)
             if e.strip()]
    if not names:
        raise DrumgenError(f"--engines: empty (allowed: a comma-separated subset of "
                           f"{', '.join(ENGINES)})")
    for e in names:
        if e not in ENGINES:
            raise DrumgenError(f"--engines: {e!r} unknown (allowed: {', '.join(ENGINES)})")
    if len(set(names)) != len(names):
        raise DrumgenError(f"--engines: {','.join(names)} names an engine twice")
    return names


def parse_tiers(tiers: str | list[int]) -> list[int]:
    """The tier list (``"1,2,3,4"``), validated."""
    if isinstance(tiers, str):
        parts = [t.strip() for t in tiers.split(",") if t.strip()]
        try:
            vals = [int(t) for t in parts]
        except ValueError:
            raise DrumgenError(f"--tiers: {tiers!r} (allowed: a comma-separated subset of "
                               "1,2,3,4)") from None
    else:
        vals = list(tiers)
    if not vals or any(t not in ALL_TIERS for t in vals):
        raise DrumgenError(f"--tiers: {tiers!r} (allowed: a comma-separated subset of 1,2,3,4)")
    return sorted(set(vals))


def prepare_out(out: Path) -> Path:
    """Make (or reuse) the comparison folder ``out`` with an empty ``runs/`` inside."""
    out = Path(out)
    if out.exists() and any(out.iterdir()) and not (out / MARKER).exists():
        raise DrumgenError(f"--out: {out} exists and is not a drumgen compare folder "
                           "(choose an empty or new folder)")
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("drumgen compare output folder\n")
    runs = out / RUNS
    if runs.exists():
        shutil.rmtree(runs)
    runs.mkdir()
    return out


def log(msg: str) -> None:
    """One progress line (INFO on the ``drumgen.crossval.harness`` logger; the command shows
    it on stderr)."""
    _logger.info("%s", msg)


def workers() -> int:
    """Worker processes for the tier-4 runs: ``DRUMGEN_COMPARE_WORKERS``, else one per CPU."""
    env = os.environ.get("DRUMGEN_COMPARE_WORKERS")
    if env:
        try:
            n = int(env)
        except ValueError:
            raise DrumgenError(f"DRUMGEN_COMPARE_WORKERS = {env!r} (allowed: an integer >= 1)"
                               ) from None
        if n < 1:
            raise DrumgenError(f"DRUMGEN_COMPARE_WORKERS = {env!r} (allowed: an integer >= 1)")
        return n
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and of its finished children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_accuracy_study(res: Results) -> None:
    """The small accuracy study, embedded in the report (its timing recorded in ``res``)."""
    t0, c0 = time.perf_counter(), cpu_seconds()
    try:
        res.accuracy = small_study(res.out / "accuracy")
    except DrumgenError as exc:
        res.accuracy_note = f"The small accuracy study failed: {exc}"
    res.timings_s["accuracy study"] = time.perf_counter() - t0
    res.cpu_s["accuracy study"] = cpu_seconds() - c0
    log(f"accuracy study: {res.timings_s['accuracy study']:.1f} s")


def counts(checks: list[C.Check]) -> str:
    """``"3 passed, 1 failed"``: the checks counted by status."""
    n = {s: sum(c.status == s for c in checks) for s in C.STATUSES}
    return ", ".join(f"{v} {k}" for k, v in n.items() if v) or "no checks"


def print_result(res: Results) -> None:
    """The failed checks, one line each, then the summary line (stdout)."""
    bad = [c for c in res.checks if not c.passed]
    for c in bad:
        print(c.line())
    n = len(res.checks)
    cpu = next(iter(v for k, v in res.cpu_s.items() if k.startswith("total")), float("nan"))
    print(f"{res.out}: {n - len(bad)} of {n} checks passed; report {res.out / 'report.html'} "
          f"({res.timings_s['total']:.0f} s wall, {cpu:.0f} s CPU)")
