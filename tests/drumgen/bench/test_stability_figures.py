"""The stability suite's figure functions on hand-made frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.bench import stability_figures as fig

EPS = np.finfo(float).eps


def _series(**cols) -> fig.Series:  # type: ignore[no-untyped-def]
    arrays = {k: np.atleast_2d(np.asarray(v, dtype=float)) for k, v in cols.items()}
    n = next(iter(arrays.values())).shape[0]
    return fig.Series(np.arange(n), np.arange(n) * 1e-6, arrays)


def test_block_maxima_and_rises() -> None:
    v = np.array([5.0, 4, 3, 4.5, 2, 1, 1e-40, 2e-40, 0, 3e-40])
    m = fig.block_maxima(v, 5)
    np.testing.assert_array_equal(m, [5.0, 4.5, 2, 2e-40, 3e-40])
    assert fig.rises(m, floor=1e-30) == 0  # the rise from 2e-40 to 3e-40 is at round-off
    assert fig.rises(np.array([1.0, 2.0]), floor=0.0) == 1


def test_pocket_reach_touches_both_wall_spheres() -> None:
    """A grain at distance D on the bisector of two wall spheres touches both."""
    rd, rw, n, r = 0.01, 5e-4, 60, 1e-3
    d = float(fig.pocket_reach(np.array(r), rd, rw, n))
    ring = rd + rw
    a = math.pi / n
    wall = np.array([ring * math.cos(a), ring * math.sin(a)])
    assert math.hypot(wall[0] - d, wall[1]) == pytest.approx(r + rw, rel=1e-12)
    assert rd - r < d < rd - r + rw  # deeper than the drum circle, less than a wall sphere


def test_wall_slip_is_zero_in_each_engines_steady_state() -> None:
    """Steady spin on the drum bottom: ω = Ω R_drum / R (surface convention) and
    ω = Ω |x| / (R − ξ/2) (LIGGGHTS primitive) give zero slip to round-off."""
    om, rd, r, xi = -2.0, 0.02, 1e-3, 1e-6
    y = -(rd - r + xi)
    s1 = _series(x=[[0.0]], y=[[y]], vx=[[0.0]], vy=[[0.0]], omegaz=[[om * rd / r]],
                 radius=[[r]])
    assert abs(fig.wall_slip(s1, 0, om, rd)[0]) <= 4 * EPS * abs(om * rd)
    s2 = _series(x=[[0.0]], y=[[y]], vx=[[0.0]], vy=[[0.0]], omegaz=[[om * -y / (r - xi / 2)]],
                 radius=[[r]])
    assert abs(fig.wall_slip(s2, 0, om, rd, "liggghts_primitive")[0]) <= 4 * EPS * abs(om * rd)
    # the other convention sees the difference: Ω (R_drum − R (R_drum − R + ξ) / (R − ξ/2))
    expect = abs(om * (rd - r * (rd - r + xi) / (r - xi / 2)))
    assert abs(fig.wall_slip(s2, 0, om, rd)[0]) == pytest.approx(expect, rel=1e-9)


def test_single_file_overlaps_from_the_top() -> None:
    r, rd = 1e-3, 0.01
    xi = [1e-7, 2e-7, 3e-7]  # pair contacts from the top, then the wall
    y_bottom = -(rd - r + xi[2])
    y_mid = y_bottom + 2 * r - xi[1]
    y_top = y_mid + 2 * r - xi[0]
    s = _series(x=[[0.0, 0.0, 0.0]], y=[[y_mid, y_top, y_bottom]], radius=[[r, r, r]])
    np.testing.assert_allclose(fig.single_file_overlaps(s, 0, rd), xi, rtol=1e-9)


def test_momentum_drift_and_corotation() -> None:
    s = _series(mass=[[1.0, 2.0], [1.0, 2.0]], vx=[[1.0, -0.5], [1.0 + 1e-9, -0.5]],
                vy=[[0.0, 0.0], [0.0, 0.0]])
    assert fig.momentum_drift(s) == pytest.approx(1e-9 / 2.0, rel=1e-6)
    om = 3.0
    x, y = np.array([0.01, 0.0]), np.array([0.0, -0.01])
    ring = _series(x=[x], y=[y], vx=[-om * y * np.array([1.0, 1.06])],
                   vy=[om * x * np.array([1.0, 1.06])])
    assert fig.corotating_fraction(ring, om, 0) == 0.5  # the second grain is 6 % fast
