"""The simulated time of a dump frame, kept where every reader understands it.

drumgen's dumps (reference, LAMMPS, LIGGGHTS) carry no ``ITEM: TIME`` section: MDAnalysis's
``LAMMPSDUMP`` reader (2.11) assumes the nine-line header that starts with ``ITEM: TIMESTEP``
and fails on anything before it ("No id column found in dump file"). Every reader does read the
timestep, and with a constant step size counted from the start of the run (t = 0 at step 0,
also across a ``--resume``) a frame's time is::

    time_s = step * dt_s

The run manifest says so: ``"frame_time": "step * dt_s"`` next to ``"dt_s"``. The readers:

- :func:`drumgen.dumps.read` gives ``frame.time`` / ``traj.times`` from the manifest beside the
  dump (or from ``read(path, dt=...)``);
- MDAnalysis: ``Universe(dump, format="LAMMPSDUMP", dt=manifest["dt_s"])`` gives
  ``ts.time == step * dt_s`` (MDAnalysis calls the unit ps; nothing is converted);
- OVITO: the ``Timestep`` attribute times ``dt_s``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

#: The manifest value that says a frame's time is its timestep times ``dt_s``.
FRAME_TIME_RULE = "step * dt_s"

#: The manifest is looked for this many folders up from the dump (the dump's own folder first).
_LEVELS = 2


def manifest_dt(path: str | os.PathLike[str]) -> float | None:
    """``dt_s`` of the run manifest that lists the dump at ``path`` and states
    :data:`FRAME_TIME_RULE`; None when there is no such manifest (any unreadable or foreign
    manifest counts as none)."""
    p = Path(path)
    try:
        target = p.resolve()
    except OSError:
        return None
    folder = target.parent
    for _ in range(_LEVELS):
        manifest = folder / "manifest.json"
        if manifest.is_file():
            try:
                data = json.loads(manifest.read_text())
            except (OSError, ValueError):
                return None
            if not isinstance(data, dict) or data.get("frame_time") != FRAME_TIME_RULE:
                return None
            listed = data.get("dumps")
            dt = data.get("dt_s")
            if not isinstance(listed, list) or not isinstance(dt, int | float):
                return None
            if isinstance(dt, bool) or not dt > 0:
                return None
            for rel in listed:
                if isinstance(rel, str) and (folder / rel).resolve() == target:
                    return float(dt)
            return None
        folder = folder.parent
    return None
