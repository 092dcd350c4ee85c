"""A run folder owned by one run: the checks before a run starts or resumes, then the folder
created, locked and held for the whole run (:func:`open_run`).

Ownership: a folder holding a manifest belongs to the run it names. A new run into it is
refused unless ``force`` (``drumgen run ... --force``), which empties it first (only a run
folder or an empty folder is ever emptied). A resume (``drumgen run --resume DIR --engine E``)
is refused, with one line, when

* the folder has no manifest, or holds a run of another engine than E;
* its ``scene.toml`` no longer gives the manifest's ``scene_sha256`` (edited since the run
  began), or the scene given to resume with is another one;
* the engine's checkpoint is unreadable or does not match the run (the engine's own check:
  reference checkpoint, LAMMPS restart files, LIGGGHTS sealed restart files);
* a dump the manifest lists is gone while its frames are not carried in ``segments/``
  (:mod:`drumgen.sweep.carry`), or ends before the checkpoint;
* a process still works in the folder (:func:`drumgen.lifecycle.supervise.live_writers`) or
  holds its lock.

Every check reads only; the folder is created and locked after them, so a refusal writes
nothing. :func:`drumgen.dumps.truncate.truncate_from` then cuts a resumed run's dump before
its restart step (every engine uses it), so that no frame appears twice and no torn frame
stays. Folders written
before these rules (no ``run_id``) resume the same way.
"""

from __future__ import annotations

import contextlib
import json
import re
import shutil
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_text
from drumgen.core.errors import DrumgenError
from drumgen.lifecycle import lock, stop, supervise
from drumgen.scene import load_scene

MANIFEST = "manifest.json"
SCENE_COPY = "scene.toml"
SEGMENTS = "segments"

#: What a folder may hold and still count as empty (the lock file of an earlier holder).
_IGNORED = {lock.LOCK_FILE}


class Refused(DrumgenError):
    """A run or resume refused by the lifecycle's checks (one line)."""


@dataclass
class RunFolder:
    """An open run folder (:func:`open_run`): ``resume`` is whether the run continues from a
    checkpoint (False also for a resumed folder that has nothing to continue from yet: killed
    before its first checkpoint, it starts again); ``manifest`` the folder's manifest when
    resumed; ``stop`` the run's stop requests; ``last_write`` (resumed) when the earlier
    process last wrote in the folder (:func:`last_write`, taken before this one writes: the end
    of a part that was killed)."""

    dir: Path
    resume: bool
    manifest: dict[str, Any] | None
    stop: stop.Stop
    last_write: float | None = None


def last_write(folder: Path) -> float | None:
    """The newest modification time (Unix s) of the files in ``folder`` (its lock file aside):
    when the last process working in it last wrote."""
    times = [p.stat().st_mtime for p in Path(folder).iterdir()
             if p.is_file() and p.name not in _IGNORED]
    return max(times) if times else None


def _entries(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.name not in _IGNORED]


def _read_manifest(folder: Path) -> dict[str, Any]:
    path = folder / MANIFEST
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise Refused(f"--resume: {path}: unreadable ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise Refused(f"--resume: {path}: not a drumgen run manifest")
    return data


def check_new(out: Path, *, force: bool) -> None:
    """A new run may go into ``out`` (read-only; :class:`Refused` otherwise)."""
    if out.exists() and not out.is_dir():
        raise Refused(f"--out: {out} exists and is not a folder")
    if not out.is_dir() or not _entries(out):
        return
    if not (out / MANIFEST).is_file():
        raise Refused(f"--out: {out} exists and is not a drumgen run folder (choose an empty "
                      "or new folder)")
    if force:
        return
    try:
        m = json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError):
        m = {}
    engine = m.get("engine", "?") if isinstance(m, dict) else "?"
    state = "complete" if isinstance(m, dict) and m.get("completed") else "not complete"
    raise Refused(f"--out: {out} holds another run ({engine}, {state}); continue it with "
                  f"drumgen run --resume {out} --engine {engine}, or give --force to empty "
                  "it and start again")


def check_resume(out: Path, engine: str, scene: Any) -> dict[str, Any]:
    """The folder's manifest, after the engine and scene checks (read-only)."""
    if not out.is_dir() or not (out / MANIFEST).is_file():
        raise Refused(f"--resume: {out} has no {MANIFEST} (not a run folder)")
    m = _read_manifest(out)
    have = m.get("engine")
    if have != engine:
        raise Refused(f"--resume: {out} holds a {have} run, not a {engine} one (resume it "
                      f"with --engine {have})")
    copy = out / SCENE_COPY
    if not copy.is_file():
        raise Refused(f"--resume: {copy} is missing (the run's scene)")
    want = m.get("scene_sha256")
    folder_sha = load_scene(copy).sha256()
    if folder_sha != want:
        raise Refused(f"--resume: {copy} was changed since the run began (scene sha256 "
                      f"{folder_sha[:12]}, the run's {str(want)[:12]}); restore it, or start "
                      "a new run")
    if scene is not None and scene.sha256() != want:
        raise Refused(f"--resume: the scene given is not the run's (sha256 "
                      f"{scene.sha256()[:12]}, the run's {str(want)[:12]})")
    return m


_TIMESTEP = re.compile(rb"ITEM: TIMESTEP\n(\d+)\n")


def last_frame_step(path: Path, block: int = 1 << 20) -> int | None:
    """The step of the last frame header of a dump (None: no frame), read from its end."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        end = size
        while end > 0:
            start = max(0, end - block)
            f.seek(start)
            buf = f.read(min(size, end + 64) - start)
            found = list(_TIMESTEP.finditer(buf))
            if found:
                return int(found[-1].group(1))
            end = start
    return None


def check_dumps(out: Path, manifest: dict[str, Any], frames_to: int) -> None:
    """Every dump the manifest lists holds its frames up to step ``frames_to`` (the last
    frame at or before the checkpoint), unless the folder carries them in ``segments/``."""
    carried = (out / SEGMENTS).is_dir()
    for name in manifest.get("dumps") or []:
        path = out / str(name)
        if not path.is_file():
            if carried:
                continue
            raise Refused(f"--resume: {path} is missing (the run's frames before its "
                          "checkpoint are gone); start again with --force")
        last = last_frame_step(path)
        if not carried and (last is None or last < frames_to):
            raise Refused(f"--resume: {path} ends at step {last}, before the checkpoint's "
                          f"last frame at step {frames_to} (frames are missing); start "
                          "again with --force")


def _empty(folder: Path) -> None:
    for p in _entries(folder):
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


def _copy_scene(out: Path, scene: Any, scene_path: Path | None) -> None:
    copy = out / SCENE_COPY
    if scene_path is not None and Path(scene_path).resolve() != copy.resolve():
        tmp = copy.with_name(".scene.toml.tmp")
        shutil.copyfile(scene_path, tmp)
        tmp.replace(copy)
    elif scene_path is None:
        write_text(copy, scene.to_toml())


@contextlib.contextmanager
def open_run(out: Path, scene: Any, scene_path: Path | None, *, engine: str, resume: bool,
             force: bool = False,
             checkpoint: Callable[[Path, dict[str, Any]], bool] | None = None
             ) -> Iterator[RunFolder]:
    """Check, create, lock and hold the run folder ``out`` (module docstring) while the run
    goes on; SIGINT, SIGTERM and SIGHUP are stop requests meanwhile (:mod:`.stop`).

    ``checkpoint(out, manifest)`` (resume only) checks the engine's checkpoint and returns
    whether there is one to continue from; it raises :class:`DrumgenError` when it is
    damaged or does not match the run."""
    out = Path(out)
    manifest = None
    cont = False
    if resume:
        manifest = check_resume(out, engine, scene)
        if not manifest.get("completed") and checkpoint is not None:
            cont = checkpoint(out, manifest)
    else:
        check_new(out, force=force)
    out.mkdir(parents=True, exist_ok=True)
    with lock.hold(out, "the run folder"):
        writers = supervise.live_writers(out)
        if writers:
            raise Refused(f"{out}: process {writers[0]} still works in this folder (an engine "
                          f"left running?); stop it first (kill {writers[0]})")
        written = None
        if resume:
            again = check_resume(out, engine, scene)  # under the lock: what another left
            if again.get("completed") != manifest.get("completed"):
                manifest = again
            written = last_write(out)
        else:
            check_new(out, force=force)
            if force:
                _empty(out)
            _copy_scene(out, scene, scene_path)
        with stop.Stop() as requests:
            yield RunFolder(out, cont, manifest, requests, written)
