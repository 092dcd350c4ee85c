"""LIGGGHTS restart files: which are whole, which a resume reads, and the checks before it.

A run deck writes ``restart.<step>.drum`` every ``checkpoint_every`` steps (``restart N
restart.*.drum``). LIGGGHTS 3.8.0 writes a restart file in place and checks nothing when it
reads one: a file cut short is read without an error (measured: a file cut to 72 % of its
27846 bytes read back as 200 atoms at its step), and one cut inside its header can keep
``read_restart`` busy for minutes. So drumgen seals the files itself:

- LIGGGHTS writes a step's dump frame, then its restart file, then its thermo row. A thermo
  row at step S ≥ K therefore means ``restart.K.drum`` is whole: the runner then writes its
  sha256 beside it (``restart.K.drum.sha256``, the ``sha256sum`` format, written atomically;
  :func:`seal`) and removes all but the newest :data:`KEEP` sealed files;
- a resume reads the newest sealed file whose sha256 still matches (:func:`latest_restart`).
  A file without a seal (the process ended while writing it, or before the runner saw the
  next thermo row) or whose bytes changed since is passed over; when none is left although
  the run got beyond step 0, the resume is refused with one line (:func:`check_restart`).
"""

from __future__ import annotations

import hashlib
import logging
import re
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_text
from drumgen.engines.liggghts.deck import RESTART_PATTERN
from drumgen.lifecycle.folder import Refused, check_dumps
from drumgen.scene import Scene

_logger = logging.getLogger(__name__)

#: Sealed restart files kept in a run folder (the newest; older ones are removed).
KEEP = 2
SEAL_SUFFIX = ".sha256"
_NAME = re.compile(r"^restart\.(\d+)\.drum$")


def restart_files(run_dir: Path) -> dict[int, Path]:
    """The run folder's restart files by step (sealed or not)."""
    found = {}
    for p in Path(run_dir).glob(RESTART_PATTERN):
        m = _NAME.match(p.name)
        if m and p.is_file():
            found[int(m.group(1))] = p
    return found


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
    return h.hexdigest()


def _seal_path(path: Path) -> Path:
    return path.with_name(path.name + SEAL_SUFFIX)


def is_sealed(path: Path) -> bool:
    """Whether ``path`` has a seal and its bytes still give the sealed sha256."""
    seal = _seal_path(path)
    try:
        recorded = seal.read_text().split()[0]
    except (OSError, IndexError):
        return False
    return path.is_file() and _sha256(path) == recorded


def seal(run_dir: Path, step: int) -> list[int]:
    """Seal every restart file at or before ``step`` (a thermo row's step: its file is whole)
    that has no seal yet, then remove sealed files older than the newest :data:`KEEP` and
    unsealed ones older than the newest sealed (left by a process that ended while writing
    them). Returns the steps of the files kept sealed, oldest first."""
    files = restart_files(run_dir)
    for k, path in sorted(files.items()):
        if k <= step and not _seal_path(path).exists():
            write_text(_seal_path(path), f"{_sha256(path)}  {path.name}\n")
    sealed = sorted(k for k, p in files.items() if _seal_path(p).exists())
    keep = set(sealed[-KEEP:])
    newest = sealed[-1] if sealed else None
    for k, path in files.items():
        if k in keep or newest is None or k > newest:
            continue
        path.unlink(missing_ok=True)
        _seal_path(path).unlink(missing_ok=True)
    return sorted(keep)


def clear(run_dir: Path, *, after: int | None = None) -> None:
    """Remove the restart files (and seals) of a run folder: all of them, or those of steps
    after ``after`` and the unsealed ones (a resumed run writes them again)."""
    for k, path in restart_files(run_dir).items():
        if after is None or k > after or not _seal_path(path).exists():
            path.unlink(missing_ok=True)
            _seal_path(path).unlink(missing_ok=True)
    for seal_file in Path(run_dir).glob(RESTART_PATTERN + SEAL_SUFFIX):
        if not seal_file.with_name(seal_file.name[:-len(SEAL_SUFFIX)]).exists():
            seal_file.unlink(missing_ok=True)


def latest_restart(run_dir: Path, *, at_most: int | None = None,
                   warn: bool = False) -> tuple[str, int] | None:
    """The newest intact restart file (sealed, sha256 matching, step ≤ ``at_most``) and its
    step, or None. A damaged newer one is passed over (with a warning if ``warn``)."""
    for k, path in sorted(restart_files(run_dir).items(), reverse=True):
        if at_most is not None and k > at_most:
            continue
        if is_sealed(path):
            return path.name, k
        if warn and _seal_path(path).exists():
            _logger.warning("warning: %s: its sha256 differs from the one recorded when it was "
                            "written (damaged); an older restart file is used", path)
    return None


def check_restart(out: Path, manifest: dict[str, Any], scene: Scene) -> bool:
    """Whether ``out`` has a restart file to continue from (read-only): False when the run
    stopped before its first one was sealed (it starts again); a one-line :class:`Refused`
    when every sealed one is damaged, when none is sealed although the run reached a step
    beyond 0, or when the dump lacks frames up to the newest intact one
    (:func:`drumgen.lifecycle.folder.check_dumps`)."""
    files = restart_files(out)
    sealed = [k for k, path in files.items() if _seal_path(path).exists()]
    got = latest_restart(out, at_most=scene.run.n_steps)
    if got is None:
        if not sealed and int(manifest.get("steps") or 0) == 0:
            return False
        if not sealed:
            raise Refused(f"--resume: {out} has no sealed restart file ({RESTART_PATTERN} with "
                          f"its {SEAL_SUFFIX}) although the run reached step "
                          f"{manifest.get('steps')}; start again with --force")
        names = ", ".join(files[k].name for k in sorted(sealed))
        raise Refused(f"--resume: {out}: no intact restart file ({names}: the sha256 differs "
                      "from the one recorded when it was written, or beyond the run's "
                      f"{scene.run.n_steps} steps); start again with --force")
    _name, step = got
    every = scene.outputs.dump_every
    check_dumps(out, manifest, (step // every) * every)
    return True
