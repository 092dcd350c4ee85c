"""The sweep folder: its plan (``sweep.json``), the points' scenes, the shared start state and
the state of each point.

Layout of a sweep folder ``DIR``::

    DIR/sweep.json            the plan (below); written last, so a folder with it is complete
    DIR/base.toml             a copy of the base scene file
    DIR/start.dump            the shared start state (once, by
                              drumgen.engines.settle.start_state(base))
    DIR/starts/NAME.dump      the own start of a point that changes the packing (if any)
    DIR/scenes/NAME.toml      each point's scene (validated by drumgen.scene.scene_from_dict)
    DIR/points/NAME/          each point's run directory (drumgen.engines.rundir:
                              manifest.json, dumps, and after observe: observables.csv,
                              summary.json, PNGs)
    DIR/logs/NAME.log         each point's output when run by ``drumgen sweep``
    DIR/sweep.csv, fit.json, theta_omega.png, sweep_summary.png, theta_series.png
                              written by collect

``sweep.json``: ``kind`` ("drumgen-sweep"), ``format`` (1), ``base_scene``, ``base_sha256``,
``scene_name``, ``engine``, ``ranks``, ``vary`` (the arguments), ``created``, and ``points``: one
object per point with ``index``, ``name``, ``values`` (the varied keys), ``scene``, ``dir``,
``start`` (paths relative to DIR), ``wall_types``, ``particles``, ``steps``, ``dt_s``,
``omega_rad_per_s``, ``froude``, ``sha256`` (of the point's scene).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import re
import shutil
import tomllib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_json, write_text
from drumgen.core.errors import DrumgenError
from drumgen.core.input_files import read_regular
from drumgen.engines import get_engine
from drumgen.engines.settle import start_state as _start_state
from drumgen.lifecycle import lock, supervise
from drumgen.scene import dump_toml, load_scene
from drumgen.scene.derived import froude
from drumgen.sweep import spec as sweep_spec
from drumgen.sweep.schema import check_plan

PLAN = "sweep.json"
BASE = "base.toml"
START = "start.dump"
STARTS = "starts"
SCENES = "scenes"
POINTS = "points"
LOGS = "logs"
KIND = "drumgen-sweep"
FORMAT = 1

#: Point states (:func:`point_state`).
DONE, PARTIAL, NEW = "done", "partial", "new"


@dataclass(frozen=True)
class Plan:
    """A sweep folder and its plan (``data`` is ``sweep.json`` as a dict)."""

    dir: Path
    data: dict[str, Any]

    @property
    def engine(self) -> str:
        return str(self.data["engine"])

    @property
    def ranks(self) -> int:
        return int(self.data["ranks"])

    @property
    def points(self) -> list[dict[str, Any]]:
        return list(self.data["points"])

    def point(self, index: int) -> dict[str, Any]:
        pts = self.points
        if not 0 <= index < len(pts):
            raise DrumgenError(f"--index: {index} (allowed: 0 to {len(pts) - 1}, the sweep's "
                               f"{len(pts)} points)")
        return pts[index]

    def point_dir(self, p: dict[str, Any]) -> Path:
        return self.dir / p["dir"]

    def scene_path(self, p: dict[str, Any]) -> Path:
        return self.dir / p["scene"]

    def start_path(self, p: dict[str, Any]) -> Path:
        return self.dir / p["start"]

    def log_path(self, p: dict[str, Any]) -> Path:
        return self.dir / LOGS / f"{p['name']}.log"

    def progress_path(self, p: dict[str, Any]) -> Path:
        return self.dir / LOGS / f"{p['name']}.progress"

    def lock_path(self, p: dict[str, Any]) -> Path:
        """The point's lock file (held while a process runs the point)."""
        return self.dir / LOGS / f"{p['name']}.lock"


def load(sweep_dir: str | Path) -> Plan:
    """Read ``DIR/sweep.json``; one-line errors for a missing or foreign file."""
    d = Path(sweep_dir)
    path = d / PLAN
    if not path.exists() and not path.is_symlink():
        raise DrumgenError(f"{path}: missing (not a drumgen sweep folder)")
    try:
        data = json.loads(read_regular(path, 256 * 1024**2, "sweep plan (JSON)"))
    except (ValueError, RecursionError) as exc:
        text = str(exc).splitlines()[0] if str(exc) else "nested too deeply"
        raise DrumgenError(f"{path}: unreadable ({text})") from None
    if not isinstance(data, dict) or data.get("kind") != KIND:
        raise DrumgenError(f"{path}: not a drumgen sweep plan (kind {KIND!r} missing)")
    if data.get("format") != FORMAT:
        raise DrumgenError(f"{path}: format {data.get('format')!r} (allowed: {FORMAT})")
    _check_paths(d, data)
    check_plan(data, str(path))
    return Plan(d, data)


_SAFE_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


def _check_paths(d: Path, data: dict[str, Any]) -> None:
    """Every point's folders and files resolve inside the sweep folder (its run folder under
    ``points/``), and its name is a plain file name: a plan edited to point elsewhere
    (``"dir": "../X"``) is refused before anything is touched."""
    root = d.resolve()
    points = data.get("points")
    if not isinstance(points, list):
        raise DrumgenError(f"{d / PLAN}: points: not a list")
    for k, p in enumerate(points):
        if not isinstance(p, dict):
            raise DrumgenError(f"{d / PLAN}: points[{k}]: not an object")
        name = p.get("name")
        if not isinstance(name, str) or not _SAFE_NAME.match(name) or name in (".", ".."):
            raise DrumgenError(f"{d / PLAN}: points[{k}].name: {name!r} (allowed: letters, "
                               "digits, '_', '.', '-')")
        for key, under in (("dir", root / POINTS), ("scene", root), ("start", root)):
            rel = p.get(key)
            if not isinstance(rel, str) or not rel:
                raise DrumgenError(f"{d / PLAN}: points[{k}].{key}: missing")
            target = (root / rel).resolve()
            if target == under or under not in target.parents:
                raise DrumgenError(f"{d / PLAN}: points[{k}].{key}: {rel!r} resolves outside "
                                   f"{under} (refused; nothing was touched)")


def point_state(plan: Plan, p: dict[str, Any]) -> str:
    """``done`` (manifest says completed), ``partial`` (a manifest, not completed: interrupted
    or failed) or ``new`` (never started)."""
    path = plan.point_dir(p) / "manifest.json"
    if not path.is_file():
        return NEW
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        return PARTIAL
    return DONE if manifest.get("completed") is True else PARTIAL


def steps_run(plan: Plan, p: dict[str, Any]) -> int:
    """Steps point ``p`` has run so far (its manifest's ``steps``; 0 when never started or
    unreadable)."""
    try:
        return int(json.loads((plan.point_dir(p) / "manifest.json").read_text())["steps"] or 0)
    except (OSError, ValueError, KeyError, TypeError):
        return 0


def run_order(plan: Plan) -> list[dict[str, Any]]:
    """The points not complete, in the order a run takes them: the interrupted ones first,
    the furthest along (largest fraction of their planned steps) first, then the points never
    started in plan order. So a sweep resumed again and again finishes points one by
    one instead of starting new ones beside half-done ones."""
    todo = [p for p in plan.points if point_state(plan, p) != DONE]
    return sorted(todo, key=lambda p: -steps_run(plan, p) / max(int(p["steps"]), 1))


def _check_engine(engine: str, ranks: int) -> None:
    get_engine(engine)
    if isinstance(ranks, bool) or not isinstance(ranks, int) or ranks < 1:
        raise DrumgenError(f"--ranks: {ranks!r} (allowed: an integer >= 1)")
    if engine == "reference" and ranks != 1:
        raise DrumgenError(f"--ranks: {ranks} (the reference engine is serial; allowed: 1)")


def create(
    scene_path: str | Path,
    vary: Sequence[str],
    engine: str,
    ranks: int,
    out: str | Path,
    *,
    start_state: Callable[[Any], Any] | None = None,
    check_point: Callable[[Any, str], None] | None = None,
    force: bool = False,
) -> Plan:
    """Make the sweep folder ``out``: validate every point first (nothing is written for a bad
    ``--vary``), settle the base scene once (``start_state``, default
    :func:`drumgen.engines.settle.start_state`), write the scenes, starts and plan in a folder
    beside them under the sweep folder's lock and move them into place, the plan last.
    ``check_point(scene, name)`` is called for every point's scene before anything is written
    (it raises to refuse the sweep). ``force`` (``drumgen sweep ... --force``): a folder that
    holds another sweep is emptied first, unless a process still runs it or one of its points
    (their locks, or a process working in a point's folder); any other non-empty folder is
    refused even so."""
    scene_path, out = Path(scene_path), Path(out)
    _check_out(out, force)
    base_scene = load_scene(scene_path)
    base = tomllib.loads(scene_path.read_text())
    _check_engine(engine, ranks)
    axes = sweep_spec.parse_vary(vary)
    pts = sweep_spec.points(axes)
    scenes = [sweep_spec.point_scene(base, p, label=f"{SCENES}/{p.name}.toml") for p in pts]
    sweep_spec.check_changes(base_scene, axes, pts, [sc for _d, sc in scenes])
    if check_point is not None:  # e.g. the resources of each point, before anything is written
        for p, (_data, scene) in zip(pts, scenes, strict=True):
            check_point(scene, p.name)
    if start_state is None:
        start_state = _start_state
    entries = []
    out.mkdir(parents=True, exist_ok=True)
    with lock.hold(out, "the sweep folder"), _building(out) as tmp:
        _check_out(out, force, locked=True)  # again, under the lock: another creation may have won
        if force and (out / PLAN).exists():
            _empty(out)
        shutil.copyfile(scene_path, tmp / BASE)
        (tmp / SCENES).mkdir()
        (tmp / POINTS).mkdir()
        (tmp / LOGS).mkdir()
        shared = None
        for p, (data, scene) in zip(pts, scenes, strict=True):
            header = (f"drumgen sweep point {p.name} of scene {base_scene.name!r}: "
                      + ", ".join(f"{k} = {v!r}" for k, v in p.values.items()))
            text = dump_toml(data, {"": header})
            rel_scene = f"{SCENES}/{p.name}.toml"
            write_text(tmp / rel_scene, text)
            if load_scene(tmp / rel_scene).sha256() != scene.sha256():
                raise AssertionError(f"{rel_scene}: does not round-trip")
            if sweep_spec.needs_own_start(p):
                (tmp / STARTS).mkdir(exist_ok=True)
                packing = start_state(scene)
                rel_start = f"{STARTS}/{p.name}.dump"
                packing.write(tmp / rel_start)
            else:
                if shared is None:
                    shared = start_state(base_scene)
                    shared.write(tmp / START)
                packing, rel_start = shared, START
            entries.append({
                "index": p.index, "name": p.name, "values": p.values, "scene": rel_scene,
                "dir": f"{POINTS}/{p.name}", "start": rel_start,
                "wall_types": [int(t) for t in packing.wall_types],
                "particles": int(packing.n), "steps": int(scene.run.n_steps),
                "dt_s": scene.run.dt, "omega_rad_per_s": scene.drum.omega,
                "froude": froude(scene), "sha256": scene.sha256(),
            })
        plan = {
            "kind": KIND, "format": FORMAT, "base_scene": BASE,
            "base_sha256": base_scene.sha256(), "scene_name": base_scene.name,
            "engine": engine, "ranks": ranks, "vary": list(vary),
            "axes": [{"keys": list(a.keys), "values": [list(v) for v in a.values]}
                     for a in axes],
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "points": entries,
        }
        write_json(tmp / PLAN, plan)
    return load(out)


def _check_out(out: Path, force: bool = False, *, locked: bool = False) -> None:
    if (out / PLAN).exists():
        if force:
            _check_idle(out, locked)
            return
        raise DrumgenError(f"--out: {out} already holds a sweep (continue it with "
                           f"--resume {out}, give --force to empty it and start this one, "
                           "or choose a new folder)")
    if out.exists() and (not out.is_dir() or any(
            p.name not in (lock.LOCK_FILE, _BUILDING) for p in out.iterdir())):
        raise DrumgenError(f"--out: {out} exists and is not an empty folder (choose a new one)")


def _check_idle(out: Path, locked: bool) -> None:
    """No process runs the sweep in ``out`` or one of its points (read-only): the sweep's lock
    (unless this process holds it: ``locked``), each point's lock and run-folder lock, and the
    processes working in a point's folder."""
    held = [out] if not locked and lock.is_held(out) else []
    held += [p for p in sorted((out / LOGS).glob("*.lock")) if lock.is_held(out, path=p)]
    points = out / POINTS
    for folder in sorted(points.iterdir()) if points.is_dir() else []:
        if folder.is_dir() and (lock.is_held(folder) or supervise.live_writers(folder)):
            held.append(folder)
    if held:
        raise lock.Busy(f"--force: {held[0]} is in use by another drumgen process; the sweep "
                        f"in {out} is not emptied (wait for it to end or stop it first)")


def _empty(out: Path) -> None:
    """Remove everything of the sweep in ``out`` but its lock file (held by this process)."""
    for entry in out.iterdir():
        if entry.name in (lock.LOCK_FILE, _BUILDING):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


_BUILDING = ".building"


@contextlib.contextmanager
def _building(out: Path) -> Iterator[Path]:
    """A folder ``out/.building`` to write the sweep into; on success its entries move into
    ``out`` with the plan last (a folder with ``sweep.json`` is complete), on error it goes."""
    tmp = out / _BUILDING
    if tmp.exists():
        shutil.rmtree(tmp)  # left by a creation that was killed (we hold the lock)
    tmp.mkdir()
    try:
        yield tmp
        for entry in sorted(tmp.iterdir(), key=lambda e: e.name == PLAN):
            entry.replace(out / entry.name)
        tmp.rmdir()
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
