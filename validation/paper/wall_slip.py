"""Does the bed turn with the drum? The wall-slip diagnostic of REPORT.md, from the dumps.

    python validation/paper/wall_slip.py SWEEP_DIR DEST     # writes DEST/wall_slip.csv

For every completed point: over up to 40 frames evenly spread over the steady part (the last
three quarters of the run, the steady rule of drumgen.observables.steady), the mean angular
velocity about the drum centre, w = (x v_y - y v_x) / r^2, of the grain spheres in the outer
shell r > R_drum - 4 R (R the mean sphere radius; wall spheres excluded), divided by the
drum's Omega: 1 = the shell turns with the drum (no slip at the wall), 0 = the bed stands
still while the wall slides past it. In stick-slip the shell alternates between the two, so
the mean alone can read "half slipping" for a bed that is stuck most of the time and slips
fast in between: the table also has the frames' median and the fraction of frames in which
the shell turns with the drum (ratio >= STUCK_RATIO). For the bed as a whole, the ratio of its
angular momentum about the drum's axis to that of the bed turning rigidly with the drum,
bed_turn_ratio = L / (I Omega), with L = sum m (x v_y - y v_x) + sum I_s omega_z and
I = sum m r^2 + sum I_s (I_s the spheres' own moments of inertia, by the scene's mass rule;
without an omegaz column the spins are left out of both): 1 = the bed turns with the drum,
0 = it stands still (a flowing surface layer lowers it in proportion to the mass it carries).
Unlike a mean of w over the grains, it weighs each grain by its share of the moment of
inertia, so the few grains near the axis (small r, large w for a small velocity) do not
decide it.
To tell the two kinds of event apart, the same ratios are also taken over every frame of
the dump inside an event of the point's ``avalanches.csv`` (onset_s .. end_s: the
observables' avalanche detector, steady part only) and their medians reported (empty without
events in the dump's span): a surface avalanche leaves the outer shell
turning with the drum (events' shell median near 1), a bed slipping back on the wall stops
or reverses it (near or below 0). Rows written before a column was added (points whose
dumps are gone) leave it empty. Needs the dumps, so
it runs where the sweep ran (study.py's collect calls it before anything is deleted); the table
is committed beside sweep.csv. A point whose dumps are gone (a sweep continued elsewhere from
its committed resumable state, drumgen sweep carry) keeps its row from DEST/wall_slip.csv; a
point resumed in another folder has only that folder's dump, whose frames (step_first ..
step_last) are used.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from drumgen.core.atomic import atomic_path

MAX_FRAMES = 40
SHELL_RADII = 4.0
#: a frame's shell "turns with the drum" when its ratio is at least this: within 10 % of
#: rigid rotation, a convention (not a physical threshold), printed in the table's column name
STUCK_RATIO = 0.9
#: the table's columns, written as a header even when no point is complete yet, so that the
#: next collection reads the table back
COLUMNS = ("point", "froude", "omega_rad_per_s", "shell_turn_ratio", "shell_turn_ratio_sd",
           "shell_turn_ratio_median", f"shell_stuck_fraction_ge{STUCK_RATIO:g}",
           "bed_turn_ratio", "frames", "step_first", "step_last",
           "shell_turn_ratio_events_median", "bed_turn_ratio_events_median", "event_frames")


def _ratios(frame, walls: list[int], big_r: float, r_bar: float,  # type: ignore[no-untyped-def]
            omega: float, inertia_factor: float) -> tuple[float, float]:
    """(outer shell: mean of w = (x v_y - y v_x) / r^2 over Omega; the bed: L / (I Omega))."""
    g = ~np.isin(np.asarray(frame["type"]), walls)
    x, y = np.asarray(frame["x"])[g], np.asarray(frame["y"])[g]
    vx, vy = np.asarray(frame["vx"])[g], np.asarray(frame["vy"])[g]
    m = np.asarray(frame["mass"])[g]
    r2 = x * x + y * y
    w = (x * vy - y * vx) / r2
    outer = np.sqrt(r2) > big_r - SHELL_RADII * r_bar
    momentum = float(np.sum(m * (x * vy - y * vx)))
    inertia = float(np.sum(m * r2))
    if "omegaz" in frame:
        spin_inertia = inertia_factor * m * np.asarray(frame["radius"])[g] ** 2
        momentum += float(np.sum(spin_inertia * np.asarray(frame["omegaz"])[g]))
        inertia += float(np.sum(spin_inertia))
    return float(np.mean(w[outer])) / omega, momentum / (inertia * omega)


def _event_intervals(run_dir: Path) -> np.ndarray:
    """(k, 2) onset and end times (s) of the point's avalanches (none without the table)."""
    try:
        table = pd.read_csv(run_dir / "avalanches.csv")
    except (FileNotFoundError, pd.errors.EmptyDataError):
        return np.zeros((0, 2))
    return table[["onset_s", "end_s"]].to_numpy(float).reshape(-1, 2)


def point_slip(run_dir: Path) -> dict[str, float]:
    from drumgen import dumps
    from drumgen.scene import derived, load_scene

    scene = load_scene(run_dir / "scene.toml")
    manifest = json.loads((run_dir / "manifest.json").read_text())
    big_r, omega = scene.drum.radius, scene.drum.omega
    r_bar = scene.grains.mean_radius()
    walls = list(manifest["wall_types"])
    events = _event_intervals(run_dir)
    spin = derived.inertia_factor(scene)
    shell, bed, steps, ev_shell, ev_bed = [], [], [], [], []
    with dumps.read(run_dir / manifest["dumps"][0]) as traj:
        n = len(traj)
        start = n // 4
        for k in np.unique(np.linspace(start, n - 1, MAX_FRAMES).astype(int)):
            f = traj[int(k)]
            steps.append(int(f.step))
            a, b = _ratios(f, walls, big_r, r_bar, omega, spin)
            shell.append(a)
            bed.append(b)
        t = np.asarray(traj.steps, dtype=float) * scene.run.dt
        inside = ((t[:, None] >= events[:, 0]) & (t[:, None] <= events[:, 1])).any(axis=1)
        for k in np.flatnonzero(inside):  # the detector finds events in the steady part only
            a, b = _ratios(traj[int(k)], walls, big_r, r_bar, omega, spin)
            ev_shell.append(a)
            ev_bed.append(b)
    return {"shell_turn_ratio": float(np.mean(shell)), "shell_turn_ratio_sd": float(np.std(shell)),
            "shell_turn_ratio_median": float(np.median(shell)),
            f"shell_stuck_fraction_ge{STUCK_RATIO:g}": float(np.mean(np.asarray(shell)
                                                                    >= STUCK_RATIO)),
            "bed_turn_ratio": float(np.mean(bed)), "frames": len(shell),
            "step_first": min(steps), "step_last": max(steps),
            "shell_turn_ratio_events_median": float(np.median(ev_shell)) if ev_shell else np.nan,
            "bed_turn_ratio_events_median": float(np.median(ev_bed)) if ev_bed else np.nan,
            "event_frames": len(ev_shell)}


def read_table(path: Path) -> pd.DataFrame:
    """The rows of an earlier wall_slip.csv; none if it is missing or empty (the versions
    before COLUMNS wrote a file without a header when no point was complete)."""
    try:
        return pd.read_csv(path)
    except (FileNotFoundError, pd.errors.EmptyDataError):
        return pd.DataFrame(columns=list(COLUMNS))


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        sys.stderr.write("usage: wall_slip.py SWEEP_DIR DEST\n")
        return 2
    src, dest = Path(argv[1]), Path(argv[2])
    plan = json.loads((src / "sweep.json").read_text())
    before = dest / "wall_slip.csv"
    kept = {r["point"]: r for r in read_table(before).to_dict("records")}
    rows = []
    for p in plan["points"]:
        d = src / p["dir"]
        m = d / "manifest.json"
        if not m.is_file() or not (manifest := json.loads(m.read_text())).get("completed"):
            continue
        if not (d / manifest["dumps"][0]).is_file():
            if p["name"] in kept:
                rows.append(kept[p["name"]])
            continue
        rows.append({"point": p["name"], "froude": p["froude"],
                     "omega_rad_per_s": p["omega_rad_per_s"], **point_slip(d)})
    dest.mkdir(parents=True, exist_ok=True)
    with atomic_path(dest / "wall_slip.csv") as tmp:
        pd.DataFrame(rows, columns=list(COLUMNS)).to_csv(tmp, index=False, float_format="%.6g")
    print(f"{dest / 'wall_slip.csv'}: {len(rows)} points")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
