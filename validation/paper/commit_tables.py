"""Copy a collected sweep's small files (no dumps) into validation/paper/<mode>/<model>/.

    python validation/paper/commit_tables.py SWEEP_DIR DEST

Copies ``sweep.csv``, ``fit.json``, ``sweep.json``, ``theta_omega.png``, ``sweep_summary.png``,
``theta_series.png``;
for every point ``points/NAME/{observables.csv, summary.json, manifest.json, scene.toml,
avalanches.csv}`` (what ``drumgen sweep collect`` needs, and the avalanche events); and the
figures of the lowest- and highest-Omega points (snapshot, traces, convection, space-time,
Theta and v(t)) as ``figures/<low|high>_<figure>.png``. ``drumgen sweep collect DEST``
reproduces ``DEST/sweep.csv`` and ``DEST/fit.json`` from these files alone
(tests/drumgen/test_sweep_paper.py).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from drumgen.sweep.carry import DONE_FILES as POINT_FILES
from drumgen.sweep.carry import FIGURES

TOP_FILES = ("sweep.csv", "fit.json", "sweep.json", "theta_omega.png", "sweep_summary.png",
             "theta_series.png")


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        sys.stderr.write("usage: commit_tables.py SWEEP_DIR DEST\n")
        return 2
    src, dest = Path(argv[1]), Path(argv[2])
    plan = json.loads((src / "sweep.json").read_text())
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "points").mkdir(parents=True)
    for name in TOP_FILES:
        if (src / name).is_file():
            shutil.copy2(src / name, dest / name)
    done = []
    for p in plan["points"]:
        d = src / p["dir"]
        if not (d / "summary.json").is_file():
            continue
        out = dest / "points" / p["name"]
        out.mkdir()
        for name in POINT_FILES:
            if (d / name).is_file():
                shutil.copy2(d / name, out / name)
        done.append(p)
    if done:
        fig = dest / "figures"
        fig.mkdir()
        by_omega = sorted(done, key=lambda p: abs(p["omega_rad_per_s"]))
        for tag, p in (("low", by_omega[0]), ("high", by_omega[-1])):
            for name in FIGURES:
                f = src / p["dir"] / name
                if f.is_file():
                    shutil.copy2(f, fig / f"{tag}_{name}")
    print(f"{dest}: {len(done)} points")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
