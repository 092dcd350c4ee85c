"""Dump ingest benchmark: :func:`drumgen.dumps.read` against MDAnalysis's LAMMPSDUMP reader.

Both readers ingest the same multi-frame dump of a 2400-grain drum in the same process:
ours is ``read(path)`` plus every frame's ``x``, ``y``, ``vx``, ``vy`` (float64); MDAnalysis's is
``Universe(path, format="LAMMPSDUMP")`` plus every frame's positions and velocities (float32).
Both timings include opening the file (our header scan; MDAnalysis's topology and frame
count). Rates are file bytes (10^6 bytes = 1 MB) and frames per second of wall time; the runs
alternate between the readers and the best of ``repeats`` is reported for each, so a busy
shared machine penalises both alike.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from drumgen import dumps
from drumgen.core.atomic import write_text

#: Columns of the synthetic dump: the run-directory contract (id type radius mass x y z) and
#: what the observables and the cross-validation ask for (velocities, forces, spin, torque).
COLUMNS = ("id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz",
           "fx", "fy", "fz", "omegaz", "tqz")


def synthetic_dump(path: Path, n_grains: int = 2400, n_frames: int = 40, seed: int = 0,
                   drum_radius_m: float = 0.05) -> Path:
    """Write a dump of ``n_grains`` discs in a drum of radius ``drum_radius_m`` (m) with
    ``n_frames`` frames of random, full-precision values of realistic size (positions inside
    the drum, speeds ~0.1 m/s, forces ~1e-3 N, spins ~50 rad/s), z, vz, fz = 0 as in a 2D run.
    Written by :class:`drumgen.dumps.DumpWriter` (``%.17g``)."""
    rng = np.random.default_rng(seed)
    n = n_grains
    radius = rng.uniform(0.9e-3, 1.1e-3, n)
    mass = np.pi * radius**2 * 2500.0
    box = [[-drum_radius_m, drum_radius_m], [-drum_radius_m, drum_radius_m], [-1e-3, 1e-3]]
    zero = np.zeros(n)
    with dumps.DumpWriter(path, COLUMNS) as w:
        for k in range(n_frames):
            r = drum_radius_m * 0.95 * np.sqrt(rng.random(n))
            phi = rng.uniform(0.0, 2.0 * np.pi, n)
            arrays = {
                "id": np.arange(1, n + 1), "type": np.ones(n, dtype=np.int64),
                "radius": radius, "mass": mass,
                "x": r * np.cos(phi), "y": r * np.sin(phi), "z": zero,
                "vx": rng.normal(0, 0.1, n), "vy": rng.normal(0, 0.1, n), "vz": zero,
                "fx": rng.normal(0, 1e-3, n), "fy": rng.normal(-0.077, 1e-2, n), "fz": zero,
                "omegaz": rng.normal(0, 50.0, n), "tqz": rng.normal(0, 1e-6, n),
            }
            w.write_frame(k * 1000, box, arrays)
    return path


def _time_ours(path: Path) -> tuple[float, int, np.ndarray]:
    t0 = time.perf_counter()
    acc = 0.0
    with dumps.read(path) as traj:
        for frame in traj:
            x, y, vx, vy = frame["x"], frame["y"], frame["vx"], frame["vy"]
            acc += x[0] + y[-1] + vx[0] + vy[-1]
        n = len(traj)
        last = np.stack([x, y], axis=1)
    return time.perf_counter() - t0, n, last


def _time_mdanalysis(path: Path) -> tuple[float, int, np.ndarray]:
    import MDAnalysis as mda

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no dt information", mass guessing
        t0 = time.perf_counter()
        u = mda.Universe(str(path), format="LAMMPSDUMP")
        acc = 0.0
        for ts in u.trajectory:
            p, v = ts.positions, ts.velocities
            acc += p[0, 0] + p[-1, 1] + v[0, 0] + v[-1, 1]
        n = len(u.trajectory)
        last = np.array(p[:, :2], dtype=np.float64)
        dt = time.perf_counter() - t0
        u.trajectory.close()
    return dt, n, last


#: The target: ours >= 5x MDAnalysis's LAMMPSDUMP ingest rate, float64 kept.
TARGET_RATIO = 5.0
#: float32 rounding of MDAnalysis's positions: 2**-24 of the box size, rounded up.
AGREEMENT = 1e-7


def run(out_dir: Path, n_grains: int = 2400, n_frames: int = 40, *, dump: Path | None = None,
        repeats: int = 3, seed: int = 0, keep_dump: bool = False) -> dict[str, Any]:
    """Time both readers on one dump; write ``out_dir/dumps.csv`` (one row per reader and
    repeat) and ``out_dir/dumps.md`` (the summary).

    ``dump`` reuses an existing dump instead of the synthetic one
    (``out_dir/bench_dumps_<n_grains>.dump``, removed afterwards unless ``keep_dump``).
    Returns ``ours_MB_per_s``, ``mdanalysis_MB_per_s``, ``ratio`` (ours / MDAnalysis), the
    frames/s of both, file size, frame and grain counts, ``meets_target`` (ratio >=
    :data:`TARGET_RATIO`), ``max_dx_over_box``: the largest difference of the last frame's x, y
    between the readers (after undoing MDAnalysis's shift to the box origin) over the box
    size, and ``passed``: the readers agree (same frame count, ``max_dx_over_box`` below
    :data:`AGREEMENT`). The speed is reported, not checked: ``passed`` does not depend on it.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    synthetic = dump is None
    if dump is None:
        path = synthetic_dump(out_dir / f"bench_dumps_{n_grains}.dump", n_grains, n_frames, seed)
    else:
        path = Path(dump)
    try:
        return _run(out_dir, path, repeats)
    finally:
        if synthetic and not keep_dump:
            path.unlink(missing_ok=True)


def _run(out_dir: Path, path: Path, repeats: int) -> dict[str, Any]:
    size_mb = path.stat().st_size / 1e6
    rows = []
    best = {"ours": np.inf, "mdanalysis": np.inf}
    frames = {}
    last = {}
    for rep in range(repeats):
        for name, fn in (("ours", _time_ours), ("mdanalysis", _time_mdanalysis)):
            seconds, nf, last[name] = fn(path)
            frames[name] = nf
            best[name] = min(best[name], seconds)
            rows.append({"reader": name, "repeat": rep, "seconds": seconds, "file_MB": size_mb,
                         "frames": nf, "MB_per_s": size_mb / seconds,
                         "frames_per_s": nf / seconds})
    with dumps.read(path) as traj:
        box = traj[-1].box
        n_atoms = int(traj.natoms[-1])
    lengths = box[:2, 1] - box[:2, 0]
    if last["mdanalysis"].shape == last["ours"].shape:
        dx = float((np.abs(last["mdanalysis"] + box[:2, 0] - last["ours"]) / lengths).max())
    else:
        dx = float("inf")
    table = pd.DataFrame(rows)
    table["grains"] = n_atoms
    write_text(out_dir / "dumps.csv", table.to_csv(index=False))
    ours = size_mb / best["ours"]
    theirs = size_mb / best["mdanalysis"]
    ratio = ours / theirs
    agree = frames["ours"] == frames["mdanalysis"] and dx < AGREEMENT
    write_text(out_dir / "dumps.md", "\n".join([
        "# Dump ingest: drumgen.dumps.read vs MDAnalysis LAMMPSDUMP",
        "",
        f"File: {path.name}, {size_mb:.2f} MB, {frames['ours']} frames of {n_atoms} grains; "
        f"best of {repeats} alternating runs each.",
        "",
        "| reader | MB/s | frames/s | values |",
        "|---|---|---|---|",
        f"| drumgen.dumps.read | {ours:.1f} | {frames['ours'] / best['ours']:.1f} | "
        "float64, every column |",
        f"| MDAnalysis LAMMPSDUMP | {theirs:.1f} | "
        f"{frames['mdanalysis'] / best['mdanalysis']:.1f} | float32 positions, velocities |",
        "",
        f"Ratio {ratio:.2f} (target >= {TARGET_RATIO:g}: "
        f"{'met' if ratio >= TARGET_RATIO else 'not met'}). Readers agree on the last frame to "
        f"{dx:.1e} of the box size (float32: 2**-24 = 6.0e-08).",
        "",
    ]))
    return {
        "ours_MB_per_s": ours,
        "mdanalysis_MB_per_s": theirs,
        "ratio": ratio,
        "meets_target": ratio >= TARGET_RATIO,
        "ours_frames_per_s": frames["ours"] / best["ours"],
        "mdanalysis_frames_per_s": frames["mdanalysis"] / best["mdanalysis"],
        "file_MB": size_mb,
        "n_frames": frames["ours"],
        "n_grains": n_atoms,
        "repeats": repeats,
        "max_dx_over_box": dx,
        "passed": agree,
        "dump": str(path),
        "csv": str(out_dir / "dumps.csv"),
    }
