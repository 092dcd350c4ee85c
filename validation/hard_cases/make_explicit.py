"""Print the [[grains.explicit]] blocks of the hard cases that list many grains (05, 07c, 08,
09a).

Run ``python validation/hard_cases/make_explicit.py CASE`` and paste the output into the scene
file; the scene files are the source of truth (this script only documents how they were made).
"""

from __future__ import annotations

import math
import sys

import numpy as np

R = 1e-3  # grain radius (m)


def block(x: float, y: float, vx: float = 0.0, vy: float = 0.0, radius: float = R) -> str:
    out = [f"[[grains.explicit]]\nx = {x!r}\ny = {y!r}"]
    if vx:
        out.append(f"vx = {vx!r}")
    if vy:
        out.append(f"vy = {vy!r}")
    out.append(f"radius = {radius!r}")
    return "\n".join(out) + "\n"


def oblique(angles_deg: list[float], speed: float = 1.0, gap: float = 2e-5,
            pitch: float = 5e-3, columns: int = 1) -> str:
    """Case 05: per angle a target at rest and a projectile moving along +x with impact
    parameter b = 2R sin(theta), first contact after it moved ``gap``; pairs ``pitch`` apart
    on a grid of ``columns`` columns (filled row by row, centred on the axis)."""
    blocks = []
    n = len(angles_deg)
    rows = -(-n // columns)
    for k, a in enumerate(angles_deg):
        row, col = divmod(k, columns)
        y0 = (row - (rows - 1) / 2) * pitch
        x0 = 0.003 + (col - (columns - 1) / 2) * 2 * pitch
        th = math.radians(a)
        b = 2 * R * math.sin(th)
        d = 2 * R * math.cos(th) + gap
        blocks.append(block(round(x0, 12), round(y0, 12)))
        blocks.append(block(round(x0 - d, 12), round(y0 - b, 12), vx=speed))
    return "\n".join(blocks)


def cluster(n: int = 20, seed: int = 9, radius: float = 6e-3, converge: float = 0.5,
            jitter: float = 0.05) -> str:
    """Case 09a: n grains placed at random without overlap (1e-5 m clearance) within
    ``radius`` of the origin, moving towards it (speed ``converge`` × r/radius) plus a random
    velocity of rms ``jitter`` (m/s)."""
    rng = np.random.default_rng(seed)
    pts: list[tuple[float, float]] = []
    while len(pts) < n:
        r = radius * math.sqrt(rng.uniform())
        a = rng.uniform(0, 2 * math.pi)
        p = (r * math.cos(a), r * math.sin(a))
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) > 2 * R + 1e-5 for q in pts):
            pts.append(p)
    blocks = []
    for x, y in pts:
        vx = -converge * x / radius + jitter * rng.standard_normal()
        vy = -converge * y / radius + jitter * rng.standard_normal()
        blocks.append(block(round(x, 9), round(y, 9), round(vx, 6), round(vy, 6)))
    return "\n".join(blocks)


def overlapping(rd: float = 0.01, frac: float = 0.1) -> str:
    """Case 07c: a hexagon of 7 grains (a centre and 6 neighbours, one straight below) with
    centre distances (2 - frac) R, so every one of its 12 contacts overlaps by frac R, and the
    lowest grain overlapping the wall of a drum of radius ``rd`` by frac R."""
    pitch = (2.0 - frac) * R
    yc = -(rd - R + frac * R) + pitch
    blocks = [block(0.0, round(yc, 12))]
    for k in range(6):
        a = math.radians(-90.0 + 60.0 * k)
        blocks.append(block(round(pitch * math.cos(a), 12), round(yc + pitch * math.sin(a), 12)))
    return "\n".join(blocks)


def ring(n: int = 28, omega: float = 54.43) -> str:
    """Case 08: n grains evenly spaced on a circle whose radius rc makes neighbours 0.1 um
    apart (2 rc sin(pi/n) = 2 R + 1e-7; the drum's wall is at rc + R + 1 um = 9.93285 mm),
    turning rigidly with the drum: v = Omega z x r, omega = Omega."""
    rc = (R + 5e-8) / math.sin(math.pi / n)
    blocks = []
    for k in range(n):
        a = 2 * math.pi * k / n
        x, y = rc * math.cos(a), rc * math.sin(a)
        b = block(round(x, 12), round(y, 12), round(-omega * y, 12), round(omega * x, 12))
        blocks.append(b.replace("radius =", f"omega = {omega!r}\nradius ="))
    return "\n".join(blocks)


if __name__ == "__main__":
    which = sys.argv[1] if len(sys.argv) > 1 else ""
    if which == "05":
        print(oblique([0, 15, 30, 45, 60, 75, 85, 89]))
    elif which == "05full":
        print(oblique([float(a) for a in range(0, 90, 1)], columns=9))
    elif which == "09a":
        print(cluster())
    elif which == "07c":
        print(overlapping())
    elif which == "08":
        print(ring())
    else:
        raise SystemExit("usage: make_explicit.py 05 | 05full | 07c | 08 | 09a")
