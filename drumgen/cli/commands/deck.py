"""``drumgen deck SCENE --engine E --out DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from drumgen.cli.exits import fail
from drumgen.core.staging import check_out_folder, staged_dir
from drumgen.engines import get_engine
from drumgen.engines.decks import write_decks
from drumgen.scene import load_scene


def main(args: argparse.Namespace) -> int:
    """Write the main deck and the settling deck (or a job script with ``--job``)."""
    out = Path(args.out)
    check_out_folder(out)
    if not isinstance(args.ranks, int) or args.ranks < 1:
        return fail(f"--ranks: {args.ranks!r} (allowed: an integer >= 1)")
    scene = load_scene(args.scene)
    engine = get_engine(args.engine)
    if args.job:
        with staged_dir(out) as tmp:
            path = engine.write_job(scene, Path(args.scene), tmp, scheduler=args.job,
                                    ranks=args.ranks, templates=args.templates)
        print(f"wrote {out / path.name}")
        return 0
    with staged_dir(out) as tmp:
        decks = write_decks(scene, args.engine, tmp, scene_path=Path(args.scene),
                            templates=Path(args.templates) if args.templates else None,
                            settle=not args.no_settle)

    def shown(path: object) -> str:  # the staging folder's paths as they are now in --out
        return str(path).replace(str(tmp), str(out))

    print(f"fidelity of the {args.engine} deck ({scene.contact.law} law):\n"
          f"{decks.fidelity_table}")
    print(f"wrote {shown(decks.entry)}" + (f" and the settling deck {shown(decks.settle_entry)}"
                                           if decks.settle_entry else ""))
    print("run by hand:")
    for line in decks.commands:
        print(f"  {shown(line)}")
    return 0
