"""Engine subprocesses under supervision.

:func:`engine` starts an engine command (``lmp``, ``mpirun ... lmp``, ``stdbuf -oL liggghts``)
in its own process group and keeps it tied to drumgen:

* a watchdog process (:data:`WATCHDOG`, a few lines of Python started with setsid, ignoring the
  stop signals) holds the read end of a pipe whose write end only drumgen has; when drumgen
  dies, by any signal, SIGKILL included, the pipe reads end-of-file and the watchdog kills the
  engine's whole process group (SIGTERM, then SIGKILL after :data:`KILL_AFTER_S`): MPI
  launchers and wrapper scripts (the pip package's ``lmp`` is a Python script that starts the
  binary) included;
* the direct child also asks the kernel for ``SIGKILL`` on its parent's death
  (``prctl(PR_SET_PDEATHSIG)``, Linux), which covers the instant before the watchdog knows the
  group;
* its pid and process group are recorded in ``DIR/.engine.json`` while it runs, and
  :func:`live_writers` finds a process still working in a folder (that record, and on Linux
  every process whose working directory is the folder), so a resume never runs beside one;
* a stop request (:mod:`drumgen.lifecycle.stop`) creates the deck's stop file when the deck
  has one (LAMMPS: ``fix halt`` ends the run at a step boundary and writes a restart file),
  and ends the group after :data:`STOP_GRACE_S` if the engine has not stopped by then;
  without a stop file the group is ended at once.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_json
from drumgen.lifecycle import stop as stop_mod

RECORD = ".engine.json"
#: Seconds an engine has to stop after its stop file appears before its group is ended.
STOP_GRACE_S = 120.0
#: Seconds between SIGTERM and SIGKILL when a group is ended.
KILL_AFTER_S = 10.0

WATCHDOG = r"""
import os, select, signal, sys, time
for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
    signal.signal(s, signal.SIG_IGN)
fd = int(sys.argv[1]); kill_after = float(sys.argv[2])
buf = b""
while not buf.endswith(b"\n"):
    got = os.read(fd, 64)
    if not got:
        sys.exit(0)
    buf += got
pgid = int(buf)
def alive():
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
while True:
    r, _, _ = select.select([fd], [], [], 1.0)
    if not r:
        if not alive():
            sys.exit(0)
        continue
    if os.read(fd, 1):
        sys.exit(0)
    for sig, wait in ((signal.SIGTERM, kill_after), (signal.SIGKILL, 0.0)):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            sys.exit(0)
        end = time.monotonic() + wait
        while time.monotonic() < end and alive():
            time.sleep(0.05)
    sys.exit(0)
"""

_PR_SET_PDEATHSIG = 1


def _child_setup(parent: int) -> None:
    """In the engine child before exec: SIGKILL when drumgen dies; default signal actions
    (a background job starts with SIGINT ignored, and exec keeps that)."""
    for s in stop_mod.SIGNALS:
        signal.signal(s, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # drumgen died before the request took effect
        os._exit(1)


class Supervised:
    """A running engine (:func:`engine`): ``proc`` is its :class:`subprocess.Popen`."""

    def __init__(self, proc: subprocess.Popen[Any], watchdog: subprocess.Popen[bytes] | None,
                 pipe_w: int | None, record: Path | None, stop_file: Path | None) -> None:
        self.proc = proc
        self.pgid = proc.pid
        self._watchdog = watchdog
        self._pipe_w = pipe_w
        self._record = record
        self.stop_file = stop_file
        self._timers: list[threading.Timer] = []
        self.stop_requested: int | None = None

    def _later(self, seconds: float, fn: Any) -> None:
        t = threading.Timer(seconds, fn)
        t.daemon = True
        t.start()
        self._timers.append(t)

    def _killpg(self, sig: int) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.pgid, sig)

    def terminate(self) -> None:
        """End the whole group: SIGTERM, SIGKILL after :data:`KILL_AFTER_S`."""
        self._killpg(signal.SIGTERM)
        self._later(KILL_AFTER_S, lambda: self._killpg(signal.SIGKILL))

    def request_stop(self, signum: int, again: bool = False) -> None:
        """A stop request (from a signal handler): the stop file, or the end of the group."""
        if self.stop_requested is None:
            self.stop_requested = signum
        if again or self.stop_file is None:
            self.terminate()
            return
        with contextlib.suppress(OSError):
            self.stop_file.touch()
        self._later(STOP_GRACE_S, self.terminate)

    def close(self) -> None:
        """After the engine ended: cancel the timers, release the watchdog, drop the record."""
        for t in self._timers:
            t.cancel()
        if self._pipe_w is not None:
            with contextlib.suppress(OSError):
                os.write(self._pipe_w, b"q")  # a normal end: the watchdog leaves the group be
            os.close(self._pipe_w)
            self._pipe_w = None
        if self._watchdog is not None:
            with contextlib.suppress(subprocess.TimeoutExpired):
                self._watchdog.wait(timeout=5)
        if self._record is not None:
            self._record.unlink(missing_ok=True)
        if self.stop_file is not None:
            self.stop_file.unlink(missing_ok=True)


@contextlib.contextmanager
def engine(cmd: Sequence[str], *, cwd: Path, record_dir: Path | None = None,
           stop_file: str | None = None, **popen_kw: Any) -> Iterator[Supervised]:
    """Start ``cmd`` in ``cwd`` supervised (module docstring); while the block runs, stop
    requests of the active :class:`~drumgen.lifecycle.stop.Stop` go to it. On leaving the
    block with an exception the group is ended and waited for."""
    cwd = Path(cwd)
    r, w = os.pipe()
    watchdog = subprocess.Popen([sys.executable, "-c", WATCHDOG, str(r), str(KILL_AFTER_S)],
                                pass_fds=(r,), start_new_session=True,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    os.close(r)
    stop_path = cwd / stop_file if stop_file else None
    if stop_path is not None:
        stop_path.unlink(missing_ok=True)
    parent = os.getpid()
    try:
        proc = subprocess.Popen(list(cmd), cwd=cwd, process_group=0,
                                preexec_fn=lambda: _child_setup(parent), **popen_kw)
    except BaseException:
        os.close(w)
        watchdog.wait()
        raise
    os.write(w, f"{proc.pid}\n".encode())
    record = None
    if record_dir is not None:
        record = Path(record_dir) / RECORD
        write_json(record, {"pid": proc.pid, "pgid": proc.pid, "argv": list(cmd),
                            "cwd": str(cwd.resolve()), "drumgen_pid": parent,
                            "started": time.time()})
    sup = Supervised(proc, watchdog, w, record, stop_path)
    try:
        with stop_mod.current().deferred(sup.request_stop):
            yield sup
    except BaseException:
        sup.terminate()
        with contextlib.suppress(Exception):
            proc.wait()
        raise
    finally:
        if proc.poll() is None:
            sup.terminate()
            proc.wait()
        sup.close()


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def live_writers(folder: Path) -> list[int]:
    """Pids of processes that still work in ``folder``: the recorded engine group if it lives,
    and (Linux) every other process whose working directory is inside the folder."""
    folder = Path(folder).resolve()
    found: set[int] = set()
    rec = folder / RECORD
    if rec.is_file():
        try:
            data = json.loads(rec.read_text())
            pgid = int(data["pgid"])
        except (OSError, ValueError, KeyError, TypeError):
            pgid = 0
        if pgid > 0 and _group_alive(pgid):
            found.add(pgid)
    proc_root = Path("/proc")
    if proc_root.is_dir():
        me = os.getpid()
        for entry in proc_root.iterdir():
            if not entry.name.isdigit() or int(entry.name) == me:
                continue
            try:
                cwd = Path(os.readlink(entry / "cwd"))
            except OSError:
                continue
            if cwd == folder or folder in cwd.parents:
                found.add(int(entry.name))
    return sorted(found)
