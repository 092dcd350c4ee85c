"""The LIGGGHTS process: the binary and its launcher, its version, one supervised execution of
a deck and the one-line failure of an execution.

Running: ``stdbuf -oL liggghts -in ENTRY -echo screen -log LOG`` with the deck folder as working
directory (so paths with spaces never reach LIGGGHTS), under Open MPI's own launcher
``mpirun.openmpi --allow-run-as-root -np N`` for N > 1 ranks (the venv's ``mpirun`` is mpich's
and cannot start this Open MPI build). Thermo rows drive the progress bar; an ``ERROR`` line
(``ERROR on proc N`` included) becomes a one-line :class:`~drumgen.core.errors.EngineError`; a run
without the completion marker is incomplete.
"""

from __future__ import annotations

import functools
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drumgen.core import progress as progress_mod
from drumgen.core.errors import DrumgenError, EngineError
from drumgen.engines._deck import Deck
from drumgen.engines.liggghts.deck import ENTRY
from drumgen.engines.liggghts.log import LogState, parse_version
from drumgen.lifecycle import supervise

LOG_FILE = "log.liggghts"
STDOUT_FILE = "liggghts.out"
INSTALL_HINT = "apt-get install -y liggghts"


def binary() -> str:
    """Path of ``liggghts``, or a one-line :class:`EngineError` saying how to install it."""
    path = shutil.which("liggghts")
    if path is None:
        raise EngineError(f"liggghts: not found on PATH (install Debian's LIGGGHTS 3.8.0: "
                          f"{INSTALL_HINT})")
    return path


def launcher(ranks: int) -> list[str]:
    """The command prefix: ``stdbuf -oL`` (keeps ``ERROR on proc N`` lines) and, for ranks > 1,
    ``mpirun.openmpi --allow-run-as-root -np N``."""
    if not isinstance(ranks, int) or ranks < 1:
        raise DrumgenError(f"--ranks: {ranks!r} (allowed: an integer >= 1)")
    cmd: list[str] = []
    stdbuf = shutil.which("stdbuf")
    if stdbuf:
        cmd += [stdbuf, "-oL"]
    if ranks > 1:
        mpirun = shutil.which("mpirun.openmpi")
        if mpirun is None:
            raise EngineError("--ranks: mpirun.openmpi (Open MPI's launcher, which the liggghts "
                              "package is linked against) not found (apt-get install -y "
                              "openmpi-bin)")
        cmd += [mpirun, "--allow-run-as-root", "-np", str(ranks)]
    return cmd


@functools.cache
def version() -> str:
    """LIGGGHTS's version from its banner, e.g. ``LIGGGHTS-PUBLIC 3.8.0``."""
    # in a scratch folder: LIGGGHTS writes log.liggghts into its working directory even for -h
    with tempfile.TemporaryDirectory(prefix="drumgen-liggghts-") as scratch:
        out = subprocess.run([binary(), "-h", "-log", "none"], capture_output=True, text=True,
                             stdin=subprocess.DEVNULL, timeout=60, check=False, cwd=scratch)
    return parse_version(out.stdout + out.stderr)


@dataclass
class Execution:
    """One LIGGGHTS process: return code, wall time (s) and what its output said."""

    returncode: int
    wall_s: float
    log: LogState
    #: the signal of a stop request that ended it (the engine's group is ended: a resume
    #: continues from the newest sealed restart file), or None
    stopped_by: int | None = None


def execute(deck_dir: Path, *, ranks: int = 1, total_steps: int | None = None,
            progress: bool = False, desc: str = "liggghts",
            timeout: float | None = None, monitor: Any = None, entry: str = ENTRY,
            log: str = LOG_FILE, stdout_file: str = STDOUT_FILE, initial: int = 0,
            on_row: Callable[[int], None] | None = None) -> Execution:
    """Run ``entry`` in ``deck_dir`` (its working directory) and follow its output; the
    screen output is kept in ``stdout_file`` beside the deck (undecodable bytes replaced:
    LIGGGHTS 3.8.0 sometimes prints freed memory after an ERROR line), the log in ``log``.
    ``monitor`` (a :class:`drumgen.engines.watch.EngineMonitor`) sees every line and stops
    LIGGGHTS at its first violation; ``on_row(step)`` is called at every new thermo step (the
    runner seals restart files there) and once more at the end. ``initial``: the step the
    progress bar starts at. LIGGGHTS runs supervised
    (:func:`drumgen.lifecycle.supervise.engine`); a stop request ends its group."""
    cmd = [*launcher(ranks), binary(), "-in", entry, "-echo", "screen", "-log", log]
    deck_dir = Path(deck_dir)
    state = LogState()
    start = time.perf_counter()
    seen: int | None = None

    with (
        open(deck_dir / stdout_file, "w") as keep,
        # looked up at call time: a sweep point replaces it to write its progress file
        progress_mod.Progress(total_steps or 0, desc, enabled=progress and bool(total_steps),
                 initial=initial) as bar,
        supervise.engine(cmd, cwd=deck_dir, record_dir=deck_dir, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True,
                         errors="replace", bufsize=1) as sup,
    ):
        proc = sup.proc
        assert proc.stdout is not None
        deadline = None if timeout is None else start + timeout
        for line in proc.stdout:
            keep.write(line)
            state.feed(line)
            if state.step is not None and state.step != seen:
                seen = state.step
                bar.update_to(state.step)
                if on_row is not None:
                    on_row(state.step)
            if deadline is not None and time.perf_counter() > deadline:
                proc.kill()
                break
            if monitor is not None and monitor.feed(line) is not None:
                sup.terminate()
                break
        rc = proc.wait()
        proc.stdout.close()
    if on_row is not None and seen is not None:
        on_row(seen)
    return Execution(returncode=rc, wall_s=time.perf_counter() - start, log=state,
                     stopped_by=sup.stop_requested)


def failure_message(ex: Execution, deck: Deck | None = None) -> str | None:
    """The one-line failure of an execution (None when it completed): the first ERROR with the
    deck line that raised it (``in.drum:LINE: command``, from the echoed input)."""
    err = ex.log.first_error()
    if err is not None:
        cmd = ex.log.last_command
        where = ""
        if cmd:
            loc = deck.locate(cmd) if deck is not None else None
            where = f" (at {loc}: {cmd})" if loc else f" (after: {cmd})"
        return f"liggghts: {err}{where}"
    if ex.returncode != 0:
        return (f"liggghts: exited with code {ex.returncode} without an ERROR line "
                f"(see {STDOUT_FILE})")
    if not ex.log.completed:
        return "incomplete: no completion marker in the output (killed or crashed?)"
    return None
