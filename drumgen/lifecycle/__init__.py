"""One run lifecycle under every engine (reference, LAMMPS, LIGGGHTS).

A run folder belongs to one run, and the rules that keep it so hold by construction:

* :mod:`.lock`: an exclusive lock per run folder and per sweep folder (``.drumgen.lock``, a
  ``flock`` through the ``filelock`` library), held for the whole run and released by the
  operating system when its holder dies;
* :mod:`.folder`: a folder is owned by the run its manifest names. Another run into it is
  refused unless ``--force`` (which empties it first); a resume checks the engine, the folder's
  ``scene.toml`` against the manifest's ``scene_sha256``, the checkpoint (reference checkpoint,
  LAMMPS or LIGGGHTS restart file) and the dump, and that no process still writes the folder.
  Every check runs before the folder is created or locked, so a refusal writes nothing;
* :mod:`.supervise`: an engine subprocess runs in its own process group, recorded in
  ``DIR/.engine.json``, watched by a small watchdog that kills the group when drumgen dies by
  any signal (and the direct child also gets ``PR_SET_PDEATHSIG``);
* :mod:`.stop`: SIGINT, SIGTERM and SIGHUP all stop a run at a step boundary after a
  checkpoint: the manifest says ``completed: false`` and ``interrupted``, and ``drumgen run``
  exits with :data:`INTERRUPTED_EXIT`.
"""

from __future__ import annotations

from drumgen.lifecycle.stop import INTERRUPTED_EXIT, Interrupted

__all__ = ["INTERRUPTED_EXIT", "Interrupted"]
