"""Outputs that appear only when a command succeeds: a folder staged beside its target and moved
into place, so that a refused or failed command leaves ``--out`` as it found it (and creates no
folder on the way)."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from drumgen.core.errors import DrumgenError
from drumgen.core.messages import escape


def nearest_existing(path: Path) -> Path:
    """``path`` or its nearest existing ancestor (absolute)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_out_folder(out: Path, flag: str = "--out") -> None:
    """Refuse an ``--out`` that must be a folder but names a file (or another non-folder); the
    nearest existing ancestor must be a folder too."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DrumgenError(f"{flag}: {escape(str(out))} is a file, not a folder (give a folder)")
    anc = nearest_existing(out)
    if anc != out.absolute() and not anc.is_dir():
        raise DrumgenError(f"{flag}: {escape(str(anc))} is a file, so {escape(str(out))} "
                           "cannot be a folder")


def check_out_file(out: Path | str, flag: str = "--out") -> None:
    """Refuse an ``--out`` that must be a file but names a folder (or ends in a separator)."""
    text = str(out)
    if Path(out).is_dir() or text.endswith(os.sep):
        raise DrumgenError(f"{flag}: {escape(text)} is a folder (give a file name)")
    if Path(out).exists() and not Path(out).is_file():
        raise DrumgenError(f"{flag}: {escape(text)} is not a regular file")
    anc = nearest_existing(Path(out).parent)
    if not anc.is_dir():
        raise DrumgenError(f"{flag}: {escape(str(anc))} is a file, so {escape(text)} cannot be "
                           "written")


def _umask_mode(path: Path, mode: int = 0o777) -> None:
    mask = os.umask(0)
    os.umask(mask)
    path.chmod(mode & ~mask)


@contextlib.contextmanager
def staged_dir(out: Path) -> Iterator[Path]:
    """Yield an empty staging folder; on success its files move into ``out`` (created with its
    parents only then; files of the same name in ``out`` are replaced, others kept), on error
    it is removed and ``out`` is untouched."""
    out = Path(out)
    check_out_folder(out)
    base = nearest_existing(out.parent if not out.exists() else out)
    tmp = Path(tempfile.mkdtemp(prefix=".drumgen-stage-", dir=base))
    try:
        yield tmp
        _umask_mode(tmp)
        if not out.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp, out)
            return
        for item in sorted(tmp.iterdir()):
            target = out / item.name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            os.replace(item, target)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
