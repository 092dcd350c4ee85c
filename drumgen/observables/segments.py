"""Segments: observing a run whose dumps do not all exist at once.

A long run (a sweep point of hours, :mod:`drumgen.sweep.carry`) may be continued on another
machine, from its restart file alone: the dumps written before are gone (they are too large to
keep), and the resumed run's dump holds only the frames after the restart. Before the dumps
are dropped, :func:`record` observes the frames they hold and keeps what the observables need
of them, small, in ``RUN/segments/<first>-<last>/``:

* ``segment.json``: the segment's first and last step, its frame count, each observable's
  carry mode, the drumgen version;
* ``<name>.rows.csv.gz`` for every observable whose ``carry`` is ``"rows"`` (the per-frame
  rows, written with 17 significant digits: read back they are the same doubles);
* ``<name>.windows.csv`` for ``"windows"`` (convection: the segment's own time windows).

:func:`drumgen.observables.run.observe_run` then reads the segments first
(:func:`load`), skips the dump frames at or before the last recorded step (a resumed run
repeats the steps between its restart and the interruption; the recorded frames are kept) and
concludes every observable once over all frames: for ``"rows"`` observables (Θ, surface speed
and profile, space-time, avalanches, energies, coordination …) the result is the same as one
pass over all the frames; convection gets each segment's windows in turn; ``"last"``
observables (snapshot, traces, the normal-force histogram) see the last segment only.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from drumgen.core.atomic import atomic_dir, write_json
from drumgen.core.version import __version__
from drumgen.observables import make
from drumgen.observables.base import DrumgenError, Observable

SEGMENTS = "segments"
SEGMENT_JSON = "segment.json"
_NAME = re.compile(r"^(\d{12})-(\d{12})$")


def segment_dirs(run_dir: str | Path) -> list[Path]:
    """The recorded segments of ``run_dir``, by first step."""
    root = Path(run_dir) / SEGMENTS
    if not root.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in root.iterdir()
             if p.is_dir() and (m := _NAME.match(p.name)) and (p / SEGMENT_JSON).is_file()]
    return [p for _, p in sorted(found)]


def _info(seg: Path) -> dict[str, Any]:
    try:
        data = json.loads((seg / SEGMENT_JSON).read_text())
    except (OSError, ValueError) as exc:
        raise DrumgenError(f"{seg / SEGMENT_JSON}: unreadable "
                           f"({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict) or "steps" not in data:
        raise DrumgenError(f"{seg / SEGMENT_JSON}: not a segment record (key 'steps' missing)")
    return data


def last_step(run_dir: str | Path) -> int | None:
    """The last step recorded in the segments of ``run_dir`` (None without segments)."""
    dirs = segment_dirs(run_dir)
    return int(_info(dirs[-1])["steps"][1]) if dirs else None


def _read_table(path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return pd.DataFrame()


def load(run_dir: str | Path, names: Iterable[str]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """What the segments of ``run_dir`` carry for the observables ``names``: (per name, the
    rows (``"rows"``) or the list of window tables (``"windows"``); the segments' records).
    An observable that a segment did not record is an error (the segment was observed with
    other observables: observe it again from its dumps, or leave the observable out)."""
    carried: dict[str, Any] = {}
    infos = []
    for seg in segment_dirs(run_dir):
        info = _info(seg)
        infos.append({"segment": seg.name, "steps": info["steps"], "frames": info["frames"]})
        for n in names:
            obs = make(n)
            if obs.carry == "last":
                continue
            suffix = ".rows.csv.gz" if obs.carry == "rows" else ".windows.csv"
            path = seg / f"{n}{suffix}"
            if not path.is_file():
                raise DrumgenError(f"{seg}: observable {n!r} not recorded in this segment "
                                   f"({path.name} missing)")
            table = _read_table(path)
            if obs.carry == "rows":
                carried.setdefault(n, []).extend(obs.rows_from_table(table) if len(table)
                                                 else [])
            else:
                carried.setdefault(n, []).append(table)
    return carried, infos


def record(run_dir: str | Path, observables: Mapping[str, Observable], steps: tuple[int, int],
           frames: int) -> Path:
    """Write one segment of ``run_dir`` from ``observables`` after their pass over the
    segment's frames (unconcluded; ``"windows"`` observables are concluded here). Written to a
    temporary folder moved into place."""
    first, last = int(steps[0]), int(steps[1])
    prev = last_step(run_dir)
    if prev is not None and first <= prev:
        raise DrumgenError(f"{run_dir}: segment from step {first} overlaps the recorded one "
                           f"ending at step {prev}")
    target = Path(run_dir) / SEGMENTS / f"{first:012d}-{last:012d}"
    target.parent.mkdir(parents=True, exist_ok=True)
    modes = {}
    with atomic_dir(target) as tmp:
        for n, obs in observables.items():
            modes[n] = obs.carry
            if obs.carry == "rows":
                obs.rows_table().to_csv(tmp / f"{n}.rows.csv.gz", index=False,
                                        float_format="%.17g")
            elif obs.carry == "windows":
                obs.conclude().to_csv(tmp / f"{n}.windows.csv", index=False,
                                      float_format="%.17g")
        write_json(tmp / SEGMENT_JSON, {"steps": [first, last], "frames": int(frames),
                                        "observables": modes, "drumgen": __version__})
    return target
