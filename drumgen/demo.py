"""``drumgen demo --out DIR``: the whole pipeline on the ``small`` preset in a few minutes.

1. the scene (``DIR/scene.toml``: the preset with a short run, :data:`DURATION_S`) and its
   explanation (``DIR/explain.txt``);
2. the decks: LAMMPS and LIGGGHTS (``DIR/deck/<engine>/``, with the commands to run them by
   hand);
3. one settled start (LAMMPS, cached by scene hash: :func:`drumgen.engines.settle.start_state`);
4. short runs of the reference, LAMMPS and LIGGGHTS from that start (``DIR/runs/<engine>/``,
   two at a time), and their observables (``drumgen observe``: Θ(t), surface speed, kinetic
   energy, the space-time table, a snapshot);
5. the checks that can decide at this length (``drumgen compare --tiers 1,2,3``: forces,
   few-body cases against closed forms, the first 1000 steps step by step; ``DIR/checks/``).
   Tier 4 compares steady ensembles and needs runs of many turns: it is ``drumgen compare``'s;
6. one page, ``DIR/index.html`` (Jinja template ``templates/html/demo.html.j2``): the snapshot
   coloured by speed, Θ(t) per engine, the space-time plot of the signed surface velocity and
   the table of the checks.

Returns 0 when every step ran and every check passed, 1 otherwise.
"""

from __future__ import annotations

import logging
import time
import tomllib
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_text
from drumgen.crossval.compare import run_compare
from drumgen.crossval.runs import run
from drumgen.engines import ENGINES, get_engine
from drumgen.engines.settle import start_state
from drumgen.model.explain import explain_text
from drumgen.observables.run import observe_run
from drumgen.report.demo import write_page
from drumgen.scene import dump_toml, load_scene
from drumgen.scene.presets import preset_text

log = logging.getLogger(__name__)

#: Simulated time of each demo run (s): 0.16 of a turn of the `small` drum at Fr = 0.01, long
#: enough for Θ(t) to leave the settled angle, short enough for the reference engine.
DURATION_S = 0.5
#: Frames per run: one every DUMP_EVERY steps (100 frames at dt = 2e-6 s).
DUMP_EVERY = 2500
#: The tiers that decide at the demo's length (module docstring).
TIERS = "1,2,3"
OBSERVABLES = ("theta", "surface_speed", "kinetic_energy", "spacetime", "snapshot")


def demo_scene_text() -> str:
    """The `small` preset with the demo's run length and dump interval, as TOML."""
    data = tomllib.loads(preset_text("small"))
    data["run"]["duration"] = DURATION_S
    data["outputs"]["dump_every"] = DUMP_EVERY
    data["outputs"]["observables"] = list(OBSERVABLES)
    head = ("# drumgen demo: the `small` preset (drumgen scene new --preset small) with a "
            f"{DURATION_S} s run\n# and a frame every {DUMP_EVERY} steps.\n")
    return head + dump_toml(data)


def _run_one(engine: str, scene_path: str, out: str, packing: Any) -> dict[str, Any]:
    """One engine's run and its observables (in a worker process)."""
    t0 = time.perf_counter()
    scene = load_scene(scene_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # the demo's folder is its own: a second demo into it runs its engines again
        manifest = run(engine, scene, Path(out), packing, force=True)
        t_run = time.perf_counter() - t0
        observe_run(Path(out), names=list(OBSERVABLES))
    return {"engine": engine, "manifest": manifest, "run_s": t_run,
            "observe_s": time.perf_counter() - t0 - t_run}


def _decks(scene: Any, scene_path: Path, packing: Any, out: Path,
           engines: list[str]) -> list[dict[str, Any]]:
    decks = []
    for engine in engines:
        if engine == "reference":
            continue
        folder = out / "deck" / engine
        mod = get_engine(engine)
        quiet = {"echo": False} if engine == "lammps" else {"print_fidelity": False}
        deck = mod.render(scene, folder, scene_path=scene_path, packing=packing, **quiet)
        entry = Path(deck.entry)
        command = ("lmp -in in.drum" if engine == "lammps"
                   else "mpirun.openmpi -np 1 liggghts -in in.drum")
        decks.append({"engine": engine, "folder": folder.relative_to(out).as_posix(),
                      "files": sorted(p.name for p in folder.iterdir() if p.is_file()),
                      "command": f"cd {folder.relative_to(out).as_posix()} && {command}",
                      "text": entry.read_text()})
    return decks


def run_demo(out: Path, *, engines: str = ",".join(ENGINES)) -> int:
    """Run the demo into ``out`` (module docstring); 0 when every step ran and every check
    passed."""

    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    names = [e.strip() for e in engines.split(",") if e.strip()]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene_path = out / "scene.toml"
    write_text(scene_path, demo_scene_text())
    scene = load_scene(scene_path)
    explanation = explain_text(scene)
    write_text(out / "explain.txt", explanation + "\n")
    log.info("demo: scene %s, %d grains, %.2f s of rotation (%d steps), engines %s",
             scene_path, scene.grains.n_grains(), scene.run.n_steps * scene.run.dt,
             scene.run.n_steps, ", ".join(names))

    t0 = time.perf_counter()
    packing = start_state(scene)
    timings["settle (LAMMPS, cached by scene hash)"] = time.perf_counter() - t0
    log.info("demo: settled start of %d grains (%.1f s)", packing.n,
             timings["settle (LAMMPS, cached by scene hash)"])
    decks = _decks(scene, scene_path, packing, out, names)
    log.info("demo: decks in %s", ", ".join(d["folder"] for d in decks))

    # the runs, two at a time (the reference, the slowest, first), while the checks run here
    t0 = time.perf_counter()
    order = sorted(names, key=lambda e: e != "reference")
    runs: dict[str, dict[str, Any]] = {}
    errors: dict[str, str] = {}
    with ProcessPoolExecutor(max_workers=min(2, len(order))) as pool:
        futures = {e: pool.submit(_run_one, e, str(scene_path), str(out / "runs" / e), packing)
                   for e in order}
        t1 = time.perf_counter()
        passed = run_compare(scene_path, names, out / "checks", tiers=TIERS)
        timings[f"checks (tiers {TIERS})"] = time.perf_counter() - t1
        for e, fut in futures.items():
            try:
                runs[e] = fut.result()
                log.info("demo: %s run %.1f s, observables %.1f s", e, runs[e]["run_s"],
                         runs[e]["observe_s"])
            except Exception as exc:  # reported on the page and in the exit code
                errors[e] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                log.error("demo: %s run failed: %s", e, errors[e])
    timings["runs and observables (in parallel with the checks)"] = time.perf_counter() - t0

    timings["total"] = time.perf_counter() - t_start
    page = write_page(out, scene=scene, explanation=explanation, decks=decks, runs=runs,
                      errors=errors, checks_dir=out / "checks", timings=timings)
    ok = passed and not errors
    verdict = ("every run finished and every check passed" if ok
               else "something did not pass (see the page)")
    log.info("demo: %s; %s (%.0f s)", verdict, page, timings["total"])
    return 0 if ok else 1
