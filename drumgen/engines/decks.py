"""``drumgen deck``: the main deck of an engine and, beside it, the settling deck it starts from.

For a scene with a ``[settle]`` block, every engine's run starts from the shared settled state
(:mod:`drumgen.settle`: LAMMPS settles the generated packing under gravity with the drum at
rest, cached by scene hash). :func:`write_decks` writes

- ``OUT/`` the main deck (``in.drum`` and its data file, which holds the settled state);
- ``OUT/settle/`` the settling deck (``in.settle``, a LAMMPS deck, with the generated packing
  as its data file); run by hand it writes ``settle/settled.dump``, the state that drumgen put
  into the main deck's data file (the same deck drumgen runs to settle);

and says, through :mod:`logging`, whether it settled (and how long that took), reused a state
settled earlier, or (``settle=False``) ran nothing: then the main deck's data file holds the
settled state if one was computed before, else the generated packing, and the log says which.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

from drumgen.engines import get_engine
from drumgen.engines.lammps.deck import SETTLE_ENTRY, render_deck
from drumgen.engines.settle import cached_settled, start_state, wall_types_of
from drumgen.model.packing import Packing, make_packing
from drumgen.scene import Scene

_logger = logging.getLogger(__name__)

SETTLE_DIR = "settle"

#: The command that runs a deck of each engine by hand, in the deck's folder.
COMMANDS = {"lammps": "lmp -in {entry}", "liggghts": "liggghts -in {entry}"}


@dataclass
class Decks:
    """What :func:`write_decks` wrote: the main deck's entry file, the settling deck's (None
    for a scene without settling), where the main deck's start state came from
    (``settled``, ``cached``, ``packing``), the commands to run both by hand, and the fidelity
    table of the main deck."""

    entry: Path
    settle_entry: Path | None
    start: str
    commands: list[str] = field(default_factory=list)
    fidelity_table: str = ""


def _start(scene: Scene, settle: bool) -> tuple[Packing, str]:
    if scene.settle is None:
        return make_packing(scene), "packing"
    if settle:
        cached = cached_settled(scene) is not None
        return start_state(scene), "cached" if cached else "settled"
    path = cached_settled(scene)
    if path is not None:
        _logger.info("--no-settle: the main deck starts from the state settled earlier (%s)",
                     path)
        return Packing.read(path, wall_types_of(scene)), "cached"
    _logger.warning("--no-settle: no settled state of %s exists yet, so the main deck's data "
                    "file holds the generated (unsettled) packing; run the settling deck, or "
                    "drumgen deck without --no-settle, for the settled start", scene.name)
    return make_packing(scene), "packing"


def write_decks(scene: Scene, engine: str, out: Path, *, scene_path: Path | None = None,
                templates: Path | None = None, settle: bool = True) -> Decks:
    """Write the main deck of ``engine`` into ``out`` and the settling deck into
    ``out/settle`` (module docstring); ``settle=False`` runs nothing."""
    out = Path(out)
    packing, start = _start(scene, settle)
    mod = get_engine(engine)
    quiet = {"echo": False} if engine == "lammps" else {"print_fidelity": False}
    deck = mod.render(scene, out, scene_path=scene_path, templates=templates, packing=packing,
                      **quiet)
    entry = Path(deck.entry)
    settle_entry = None
    commands = []
    if scene.settle is not None:
        folder = out / SETTLE_DIR
        render_deck(scene, folder, make_packing(scene), phase="settle", templates=templates)
        settle_entry = folder / SETTLE_ENTRY
        commands.append(f"cd {folder} && {COMMANDS['lammps'].format(entry=SETTLE_ENTRY)}"
                        f"    # settling (LAMMPS): writes {SETTLE_DIR}/settled.dump")
    where = {"settled": "the settled state (settled now)",
             "cached": "the settled state (settled earlier)",
             "packing": "the generated packing"}[start]
    commands.append(f"cd {out} && {COMMANDS[engine].format(entry=entry.name)}"
                    f"    # the main run: starts from {where} in its data file")
    _logger.info("wrote %s%s", entry,
                 f" and the settling deck {settle_entry}" if settle_entry else "")
    return Decks(entry=entry, settle_entry=settle_entry, start=start, commands=commands,
                 fidelity_table=deck.fidelity_table)
