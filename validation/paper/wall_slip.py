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
the shell turns with the drum (ratio >= STUCK_RATIO). Also the mean ratio over all grain
spheres (the mean flow: the bed turning with the drum and the surface layer flowing back).
Rows written before the median and stuck fraction were added (points whose dumps are gone)
leave those two columns empty. Needs the dumps, so
it runs where the sweep ran (run_sweeps.sh calls it before anything is deleted); the table
is committed beside sweep.csv. A point whose dumps are gone (a sweep carried across
sessions, drumgen sweep carry) keeps its row from DEST/wall_slip.csv; a point resumed in a new
session has only that session's dump, whose frames (step_first .. step_last) are used.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from drumgen.atomic import atomic_path

MAX_FRAMES = 40
SHELL_RADII = 4.0
#: a frame's shell "turns with the drum" when its ratio is at least this: within 10 % of
#: rigid rotation, a convention (not a physical threshold), printed in the table's column name
STUCK_RATIO = 0.9
#: the table's columns, written as a header even when no point is complete yet (a carried
#: sweep's first chunks), so that the next chunk reads the table back
COLUMNS = ("point", "froude", "omega_rad_per_s", "shell_turn_ratio", "shell_turn_ratio_sd",
           "shell_turn_ratio_median", f"shell_stuck_fraction_ge{STUCK_RATIO:g}",
           "bulk_turn_ratio", "frames", "step_first", "step_last")


def point_slip(run_dir: Path) -> dict[str, float]:
    from drumgen import dumps
    from drumgen.scene import load_scene

    scene = load_scene(run_dir / "scene.toml")
    manifest = json.loads((run_dir / "manifest.json").read_text())
    big_r, omega = scene.drum.radius, scene.drum.omega
    r_bar = scene.grains.mean_radius()
    walls = list(manifest["wall_types"])
    shell, bulk, steps = [], [], []
    with dumps.read(run_dir / manifest["dumps"][0]) as traj:
        n = len(traj)
        start = n // 4
        for k in np.unique(np.linspace(start, n - 1, MAX_FRAMES).astype(int)):
            f = traj[int(k)]
            steps.append(int(f.step))
            g = ~np.isin(np.asarray(f["type"]), walls)
            x, y = np.asarray(f["x"])[g], np.asarray(f["y"])[g]
            vx, vy = np.asarray(f["vx"])[g], np.asarray(f["vy"])[g]
            r2 = x * x + y * y
            w = (x * vy - y * vx) / r2
            outer = np.sqrt(r2) > big_r - SHELL_RADII * r_bar
            shell.append(float(np.mean(w[outer])) / omega)
            bulk.append(float(np.mean(w)) / omega)
    return {"shell_turn_ratio": float(np.mean(shell)), "shell_turn_ratio_sd": float(np.std(shell)),
            "shell_turn_ratio_median": float(np.median(shell)),
            f"shell_stuck_fraction_ge{STUCK_RATIO:g}": float(np.mean(np.asarray(shell)
                                                                    >= STUCK_RATIO)),
            "bulk_turn_ratio": float(np.mean(bulk)), "frames": len(shell),
            "step_first": min(steps), "step_last": max(steps)}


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
