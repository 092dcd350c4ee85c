"""``drumgen observe DIR``: the observables of a run directory.

Reads ``DIR/scene.toml`` (:func:`drumgen.scene.load_scene`), ``DIR/manifest.json`` (``dumps``,
``wall_types``, ``completed``, ``engine``) and the dumps, computes the observables the scene's
``outputs.observables`` name (or ``names``, or every one with ``all_``) in one pass over the
frames, and writes, each to a temporary path moved into place:

* ``DIR/observables.csv``: one row per dumped frame; ``step``, ``time_s``, then the columns of
  every per-frame observable (units in the names: ``theta_deg``, ``surface_speed_m_per_s``,
  ``ke_trans_J`` …);
* tables of the other observables: ``spacetime.csv``, ``convection.csv``, ``avalanches.csv``,
  ``normal_forces_distribution.csv``, ``snapshot.csv``;
* PNG plots: ``series.png`` (every per-frame column against time), and ``snapshot.png``,
  ``traces.png``, ``spacetime.png``, ``convection.png``, ``theta_speed.png``,
  ``normal_forces.png`` for the observables that make them;
* ``DIR/summary.json``: the run (engine, completed, Ω, Froude number, frames), the
  observables computed and skipped (with the reason), the steady mean with its 95 %
  confidence interval of every per-frame column (:func:`drumgen.observables.steady.steady_mean`),
  each observable's own summary, and the files written.

Frames are taken from the dumps in the manifest's order; a frame whose step is not above the
previous one (a restart that rewrote steps) is dropped and counted in the summary, as are
dumps whose truncated last frame (a killed run) the reader skipped. An
observable named explicitly whose dump columns are missing is an error; with ``all_`` it is
skipped and the reason recorded.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from drumgen import dumps
from drumgen.core.atomic import atomic_path, write_text
from drumgen.core.json_ready import json_ready
from drumgen.core.progress import Progress
from drumgen.observables import NAMES, REQUIRED_COLUMNS, compute, plots, segments
from drumgen.observables.base import Context, DrumgenError, check_columns
from drumgen.observables.stationarity import METHOD as STATIONARITY_METHOD
from drumgen.observables.steady import STATIONARITY_COLS, steady_mean
from drumgen.scene import load_scene
from drumgen.scene.derived import froude

OBSERVABLES_CSV = "observables.csv"
SUMMARY_JSON = "summary.json"

#: Tables written for non-series observables: name -> file.
TABLE_FILES = {
    "spacetime": "spacetime.csv",
    "convection": "convection.csv",
    "avalanches": "avalanches.csv",
    "snapshot": "snapshot.csv",
}


def _read_manifest(run_dir: Path) -> dict[str, Any]:
    path = run_dir / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise DrumgenError(f"{path}: missing (not a drumgen run directory)") from None
    except (OSError, ValueError) as exc:
        raise DrumgenError(f"{path}: unreadable ({str(exc).splitlines()[0]})") from None
    if not isinstance(manifest, dict):
        raise DrumgenError(f"{path}: not a JSON object")
    for key in ("dumps", "wall_types"):
        if key not in manifest:
            raise DrumgenError(f"{path}: key {key!r} missing (the run-directory contract)")
    if not isinstance(manifest["dumps"], list) or not manifest["dumps"]:
        raise DrumgenError(f"{path}: dumps = {manifest['dumps']!r} (a non-empty list of paths)")
    return manifest


def _frames(paths: Sequence[Path], counter: dict[str, int], *, after: int | None = None
            ) -> Iterator[Any]:
    """The frames of the dumps in order; those at or before step ``after`` (recorded in a
    segment) are skipped and counted in ``counter["before"]``."""
    last = after
    for p in paths:
        traj = dumps.read(p, warn=False)
        if getattr(traj, "truncated", None):
            counter["truncated"] += 1
        try:
            for frame in traj:
                if last is not None and frame.step <= last:
                    counter["before" if after is not None and frame.step <= after
                            else "dropped"] += 1
                    continue
                last = frame.step
                counter["frames"] += 1
                _check_finite(p, counter["frames"] - 1, frame)
                yield frame
        finally:
            close = getattr(traj, "close", None)
            if close is not None:
                close()


def _check_finite(path: Path, index: int, frame: Any) -> None:
    """Refuse a frame with a NaN or infinite position or velocity, naming the frame and the
    grain (a blown-up run: its observables would be NaN or silently empty)."""
    import numpy as np

    for col in ("x", "y", "z", "vx", "vy", "vz"):
        if col not in frame:
            continue
        values = np.asarray(frame[col])
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            atom = int(frame["id"][k]) if "id" in frame else k + 1
            grain = f"atom id {atom}"
            if "mol" in frame and int(frame["mol"][k]) > 0:
                grain += f" (clump {int(frame['mol'][k])})"
            raise DrumgenError(
                f"{path}: frame {index} (step {frame.step}): {grain} has {col} = "
                f"{float(values[k])} and {bad.size - 1} more atoms too (not finite: the run blew "
                "up there; observables need finite positions)")


def _choose(names: Iterable[str] | None, all_: bool, scene_names: Sequence[str]) -> list[str]:
    if all_:
        return list(NAMES)
    chosen = list(scene_names) if names is None else list(names)
    for n in chosen:
        if n not in NAMES:
            raise DrumgenError(f"observable {n!r} unknown (allowed: {', '.join(NAMES)})")
    return list(dict.fromkeys(chosen))


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.10g")


def _plot_series(table: pd.DataFrame, path: Path) -> bool:
    """Every per-frame column against time: one panel each, quantity and unit on its axis, in
    one column up to four panels and in two columns beyond (``observe --all``)."""
    cols = [c for c in table.columns
            if c not in ("step", "time_s") and not c.startswith("n_")
            and pd.api.types.is_numeric_dtype(table[c]) and table[c].notna().any()]
    if not cols or table.empty:
        return False
    import matplotlib.pyplot as plt

    ncols = 1 if len(cols) <= 4 else 2
    nrows = -(-len(cols) // ncols)
    fig, axes = plt.subplots(nrows, ncols, sharex=True, squeeze=False, layout="constrained",
                             figsize=(7.0 if ncols == 1 else 12.0, 2.3 * nrows + 0.6))
    t = table["time_s"].to_numpy(float)
    for k, ax in enumerate(axes.flat):
        if k >= len(cols):
            ax.set_visible(False)
            continue
        c = cols[k]
        ax.plot(t, table[c].to_numpy(float), lw=1.0)
        ax.set_ylabel(plots.axis_label(c))
        ax.yaxis.set_major_locator(plt.MaxNLocator(4))
    for ax in axes[-1]:
        ax.set_xlabel(plots.QUANTITIES["time_s"])
    if ncols == 2 and len(cols) % 2:
        axes[-2, 1].set_xlabel(plots.QUANTITIES["time_s"])
        axes[-2, 1].xaxis.set_tick_params(labelbottom=True)
    plots.save(fig, path)
    return True


def _prepare(run_dir: Path, names: Iterable[str] | None, all_: bool
             ) -> tuple[Any, dict[str, Any], Context, list[str], dict[str, str], list[Path]]:
    """(scene, manifest, context, the observables to run, those skipped with the reason, the
    dump paths) of ``run_dir``; the first dump must hold a complete frame."""
    scene = load_scene(run_dir / "scene.toml")
    manifest = _read_manifest(run_dir)
    ctx = Context.from_scene(scene, manifest["wall_types"])
    chosen = _choose(names, all_, list(scene.outputs.observables))

    dump_paths = [run_dir / str(p) for p in manifest["dumps"]]
    for p in dump_paths:
        if not p.is_file():
            raise DrumgenError(f"{run_dir / 'manifest.json'}: dump {p} listed but missing")

    first = dumps.read(dump_paths[0])
    try:
        if len(first) == 0:
            raise DrumgenError(f"{dump_paths[0]}: no complete frame")
        columns = set(first.columns)
    finally:
        if hasattr(first, "close"):
            first.close()
    skipped: dict[str, str] = {}
    run_names = []
    for n in chosen:
        missing = check_columns(n, REQUIRED_COLUMNS[n], columns)
        if missing:
            reason = f"dump columns missing: {' '.join(missing)}"
            if not all_:
                raise DrumgenError(f"{dump_paths[0]}: observable {n!r} needs {reason}")
            skipped[n] = reason
        else:
            run_names.append(n)
    return scene, manifest, ctx, run_names, skipped, dump_paths


def record_segment(
    run_dir: str | Path,
    names: Iterable[str] | None = None,
    all_: bool = False,
    params: dict[str, dict[str, Any]] | None = None,
) -> Path | None:
    """Record the frames of ``run_dir``'s dumps after its last recorded segment as a new
    segment (:mod:`drumgen.observables.segments`), so that the dumps may be dropped and the run
    continued elsewhere; returns the segment's folder (None: no new frame)."""
    run_dir = Path(run_dir)
    _scene, _manifest, ctx, run_names, _skipped, dump_paths = _prepare(run_dir, names, all_)
    after = segments.last_step(run_dir)
    counter = {"frames": 0, "dropped": 0, "truncated": 0, "before": 0}
    steps: list[int] = []

    def frames() -> Iterator[Any]:
        for f in _frames(dump_paths, counter, after=after):
            steps.append(int(f.step))
            yield f

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        done = compute(frames(), ctx, run_names, params, conclude=False)
    if not steps:
        return None
    return segments.record(run_dir, done, (steps[0], steps[-1]), len(steps))


def _counted(frames: Iterable[Any], paths: Sequence[Path], desc: str, enabled: bool
             ) -> Iterator[Any]:
    """``frames``, with progress (frames done of the dumps' frames, rate, time left: a bar on a
    terminal, log lines otherwise) when ``enabled``."""
    if not enabled:
        yield from frames
        return
    total = 0
    for p in paths:
        with dumps.read(p, warn=False) as traj:
            total += len(traj)
    with Progress(total, desc, unit="frame") as bar:
        for k, frame in enumerate(frames, start=1):
            yield frame
            bar.update_to(k)


def observe_run(
    run_dir: str | Path,
    names: Iterable[str] | None = None,
    all_: bool = False,
    params: dict[str, dict[str, Any]] | None = None,
    *,
    progress: bool = False,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Compute and write the observables of ``run_dir`` (module docstring). ``params``: per
    observable keyword parameters (e.g. ``{"convection": {"window_frames": 10}}``). Returns
    (the ``observables.csv`` table, the summary dict). A run with recorded segments
    (:func:`record_segment`) is observed over the segments' frames, then the dumps' later
    ones. ``progress``: frames done, rate and time left (a bar on a terminal, else log lines).
    Files an earlier observe of the folder wrote and this one does not (the plot of an
    observable no longer asked for) are removed."""
    run_dir = Path(run_dir)
    scene, manifest, ctx, run_names, skipped, dump_paths = _prepare(run_dir, names, all_)
    carried, seg_infos = segments.load(run_dir, run_names)
    after = int(seg_infos[-1]["steps"][1]) if seg_infos else None  # the last recorded step

    counter = {"frames": 0, "dropped": 0, "truncated": 0, "before": 0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices of empty frames
        frames = _counted(_frames(dump_paths, counter, after=after), dump_paths,
                          f"observe {run_dir.name}", progress)
        done = compute(frames, ctx, run_names, params, carried=carried)
    if counter["frames"] == 0 and not seg_infos:
        raise DrumgenError(f"{run_dir}: the dumps hold no frame")

    # -- the per-frame table --------------------------------------------------------------
    table: pd.DataFrame | None = None
    for n in run_names:
        obs = done[n]
        if not obs.series:
            continue
        df = obs.result
        assert df is not None
        if table is None:
            table = df.copy()
        else:
            extra = df.drop(columns=["time_s"])
            table = table.merge(extra, on="step", how="outer", validate="one_to_one")
    if table is None:
        # no per-frame observable: still one row per frame
        steps, times = [], []
        for f in _frames(dump_paths, {"frames": 0, "dropped": 0, "truncated": 0, "before": 0},
                         after=after):
            steps.append(f.step)
            times.append(f.time if getattr(f, "time", None) is not None else f.step * ctx.dt_s)
        table = pd.DataFrame({"step": steps, "time_s": times})
    table = table.sort_values("step").reset_index(drop=True)

    files: list[str] = []
    written_before = _files_written_before(run_dir)
    _write_csv(table, run_dir / OBSERVABLES_CSV)
    files.append(OBSERVABLES_CSV)
    summaries: dict[str, Any] = {}
    for n in run_names:
        obs = done[n]
        summaries[n] = obs.summary()
        if n in TABLE_FILES and obs.result is not None:
            _write_csv(obs.result, run_dir / TABLE_FILES[n])
            files.append(TABLE_FILES[n])
        if n == "normal_forces":
            _write_csv(obs.distribution(), run_dir / "normal_forces_distribution.csv")  # type: ignore[attr-defined]
            files.append("normal_forces_distribution.csv")
        for path in obs.plot(str(run_dir)):
            files.append(Path(path).name)
    if _plot_series(table, run_dir / "series.png"):
        files.append("series.png")

    t = table["time_s"].to_numpy(float)
    steady = {}
    for c in table.columns:
        if c in ("step", "time_s") or not pd.api.types.is_numeric_dtype(table[c]):
            continue
        st = steady_mean(t, table[c].to_numpy(float), omega_rad_per_s=scene.drum.omega)
        steady[c] = {k: st[k] for k in ("mean", "se", "ci_low", "ci_high", "n_samples",
                                         "n_blocks", "block_lag1_corr", "steady_from_s",
                                         *STATIONARITY_COLS)}
    summary = {
        "run_dir": str(run_dir),
        "engine": manifest.get("engine"),
        "completed": manifest.get("completed"),
        "scene": {"name": scene.name, "model": scene.grains.model,
                  "omega_rad_per_s": scene.drum.omega, "drum_radius_m": scene.drum.radius,
                  "froude": froude(scene), "contact_law": scene.contact.law},
        "n_frames": len(table),
        "frames_dropped": counter["dropped"],
        # frames recorded in segments before their dumps were dropped
        # (drumgen.observables.segments), and the dumps' frames at or before the last of them
        # (a resume repeats those steps)
        "segments": seg_infos,
        "frames_skipped_as_recorded": counter["before"],
        "dumps_truncated": counter["truncated"],
        "steps": [int(table["step"].iloc[0]), int(table["step"].iloc[-1])],
        "observables": run_names,
        "skipped": skipped,
        "steady": steady,
        "steady_rule": "first quarter of the recorded time span discarded; 8 blocks, "
                       "Student-t 95 % interval",
        "stationarity_rule": STATIONARITY_METHOD,
        "results": summaries,
        "files": [*files, SUMMARY_JSON],
    }
    summary = json_ready(summary)

    write_text(run_dir / SUMMARY_JSON, json.dumps(summary, indent=2) + "\n")
    _remove_stale(run_dir, written_before, set(summary["files"]))
    return table, summary


def _files_written_before(run_dir: Path) -> list[str]:
    """The files the folder's previous ``summary.json`` says observe wrote (none if absent)."""
    try:
        old = json.loads((run_dir / SUMMARY_JSON).read_text())
    except (OSError, ValueError):
        return []
    files = old.get("files") if isinstance(old, dict) else None
    return [f for f in files if isinstance(f, str)] if isinstance(files, list) else []


def _remove_stale(run_dir: Path, before: Iterable[str], now: set[str]) -> None:
    """Remove what an earlier observe of this folder wrote and this one did not (a plot of an
    observable no longer asked for); only plain file names directly in the folder."""
    for name in before:
        if name in now or Path(name).name != name or name.startswith("."):
            continue
        path = run_dir / name
        if path.is_file():
            path.unlink()
