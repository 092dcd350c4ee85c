"""How fast does Theta rise between avalanches, and how fast does it fall in them? REPORT.md's
stick-slip numbers, from the committed tables (no dumps needed).

    python validation/paper/sawtooth.py POINTS_PARENT...   # writes PARENT/sawtooth.csv

POINTS_PARENT is a sweep folder as committed (validation/paper/full/clumps, .../spheres, the
pilot's): its points/*/ hold observables.csv (Theta(t), degrees, every dump frame),
avalanches.csv (the observables' avalanche detector, steady part only) and scene.toml.

For every point with both tables, a *rising phase* is the stretch between the end of one
avalanche and the onset of the next (end_s < t < onset_s, open on both sides so that neither
event's own frames enter it); its rate is the least-squares slope of Theta(t) over its frames
(at least MIN_FRAMES of them). The table reports the median rate over the phases, in units
of the drum's |Omega|: 1 means the bed is carried with the drum as a rigid block (Theta grows
exactly as the drum turns), 0 a steadily flowing surface (Theta stays put). For the events
it reports their mean fall rate size_deg / duration_s, also over |Omega| (how much faster the
bed slips back than the drum turns), and the fraction of the steady span spent in events.
A point without events (the spheres' steady flow) gets zero phases and empty rates.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from drumgen.core.atomic import atomic_path

#: a phase's slope needs at least this many frames: two frames give a slope with no
#: redundancy at all, three the smallest least-squares fit that averages anything
MIN_FRAMES = 3
COLUMNS = ("point", "froude", "omega_rad_per_s", "events", "rising_phases",
           "rise_rate_over_omega_median", "rise_rate_over_omega_q25",
           "rise_rate_over_omega_q75", "fall_rate_over_omega_mean", "event_time_fraction")


def phase_rates(time_s: np.ndarray, theta_deg: np.ndarray,
                events: pd.DataFrame) -> np.ndarray:
    """Slopes dTheta/dt (rad/s) of the rising phases between consecutive events (see the
    module docstring); events sorted by onset, columns onset_s and end_s."""
    onset = events["onset_s"].to_numpy(float)
    end = events["end_s"].to_numpy(float)
    rates = []
    for k in range(len(onset) - 1):
        inside = (time_s > end[k]) & (time_s < onset[k + 1])
        if np.count_nonzero(inside) < MIN_FRAMES:
            continue
        slope = np.polyfit(time_s[inside], theta_deg[inside], 1)[0]
        rates.append(math.radians(slope))
    return np.asarray(rates)


def point_sawtooth(point_dir: Path) -> dict[str, float]:
    """The sawtooth row of one committed point, all columns but its name (module docstring)."""
    from drumgen.observables.steady import steady_slice
    from drumgen.scene import load_scene
    from drumgen.scene.derived import froude

    scene = load_scene(point_dir / "scene.toml")
    omega = abs(scene.drum.omega)
    obs = pd.read_csv(point_dir / "observables.csv")
    try:
        events = pd.read_csv(point_dir / "avalanches.csv").sort_values("onset_s")
    except pd.errors.EmptyDataError:
        events = pd.DataFrame(columns=["onset_s", "end_s", "duration_s", "size_deg"])
    t = obs["time_s"].to_numpy(float)
    rates = phase_rates(t, obs["theta_deg"].to_numpy(float), events) / omega
    steady = t[steady_slice(t)]  # the detector's steady span (drumgen.observables.steady)
    steady_s = float(steady[-1] - steady[0]) if steady.size > 1 else 0.0
    fall = (np.radians(events["size_deg"].to_numpy(float))
            / events["duration_s"].to_numpy(float)) if len(events) else np.zeros(0)
    quart = np.percentile(rates, [25, 50, 75]) if len(rates) else [np.nan] * 3
    return {"froude": froude(scene), "omega_rad_per_s": scene.drum.omega,
            "events": len(events), "rising_phases": len(rates),
            "rise_rate_over_omega_median": float(quart[1]),
            "rise_rate_over_omega_q25": float(quart[0]),
            "rise_rate_over_omega_q75": float(quart[2]),
            "fall_rate_over_omega_mean": float(np.mean(fall)) / omega if len(fall) else np.nan,
            "event_time_fraction": (float(events["duration_s"].sum()) / steady_s
                                    if steady_s > 0 else np.nan)}


def sweep_sawtooth(parent: Path) -> pd.DataFrame:
    """One row per point of PARENT/points/ that has observables.csv and avalanches.csv."""
    rows = [{"point": d.name, **point_sawtooth(d)}
            for d in sorted((parent / "points").glob("*/"))
            if (d / "observables.csv").is_file() and (d / "avalanches.csv").is_file()]
    return pd.DataFrame(rows, columns=list(COLUMNS))


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        sys.stderr.write("usage: sawtooth.py POINTS_PARENT...\n")
        return 2
    for arg in argv[1:]:
        parent = Path(arg)
        if not (parent / "points").is_dir():
            sys.stderr.write(f"sawtooth.py: {parent}: no points/ folder (a committed sweep)\n")
            return 2
        table = sweep_sawtooth(parent)
        with atomic_path(parent / "sawtooth.csv") as tmp:
            table.to_csv(tmp, index=False, float_format="%.10g")
        print(f"{parent / 'sawtooth.csv'}: {len(table)} points")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
