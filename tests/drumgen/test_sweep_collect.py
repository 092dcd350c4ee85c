"""``drumgen.sweep.collect``'s per-point Θ(t) panels (theta_series.png): each point's series
against drum turns, in order of |Ω|, with where its steady mean starts and that mean."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from drumgen.sweep.collect import SERIES_PNG, plot_series, series_panels


def _long() -> pd.DataFrame:
    t = np.linspace(2.0, 12.0, 11)  # the record starts at t0 = 2 s (a resumed point's frames)
    fast = pd.DataFrame({"run": "p01", "omega_rad_per_s": -0.5 * math.pi, "time_s": t,
                         "theta_deg": 20.0 + 0.1 * t})
    slow = pd.DataFrame({"run": "p00", "omega_rad_per_s": 0.25 * math.pi, "time_s": t[::-1],
                         "theta_deg": 10.0 - 0.1 * t[::-1]})
    return pd.concat([fast, slow], ignore_index=True)  # the faster point first, the slower
    # one's frames in reverse: the panels sort both


def test_series_panels_put_each_point_on_drum_turns_in_order_of_omega() -> None:
    table = pd.DataFrame({"point": ["p00", "p01"], "froude": [1e-4, 4e-4],
                          "steady_from_s": [4.0, 6.0], "theta_mean_deg": [9.2, 21.0],
                          "theta_ci_low_deg": [9.1, 20.8], "theta_ci_high_deg": [9.3, 21.2]})
    slow, fast = series_panels(_long(), table)
    assert [slow["point"], fast["point"]] == ["p00", "p01"]  # |Ω| π/4 before π/2
    # |Ω| = π/4 rad/s is 1/8 turn per second; π/2 rad/s a quarter turn: exact in binary, so
    # the turns are exact up to float64 round-off of (t − t0)·|Ω|/2π
    t = np.linspace(2.0, 12.0, 11)
    np.testing.assert_allclose(slow["turns"], (t - 2.0) / 8, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(fast["turns"], (t - 2.0) / 4, rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(slow["theta_deg"], 10.0 - 0.1 * t)  # time order restored
    assert slow["steady_from_turns"] == (4.0 - 2.0) / 8
    assert fast["steady_from_turns"] == (6.0 - 2.0) / 4
    assert (fast["froude"], fast["theta_mean_deg"], fast["theta_ci_low_deg"],
            fast["theta_ci_high_deg"]) == (4e-4, 21.0, 20.8, 21.2)


def test_a_point_without_a_steady_row_gets_a_panel_without_a_mean(tmp_path: Path) -> None:
    """A point in the series but not (or not yet) in the table is drawn without mean or
    steady start, not dropped and not an error."""
    panels = series_panels(_long(), pd.DataFrame({"point": ["p01"], "steady_from_s": [6.0]}))
    slow = panels[0]
    assert slow["point"] == "p00"
    assert math.isnan(slow["steady_from_turns"])
    assert math.isnan(slow["theta_mean_deg"])
    assert math.isnan(slow["froude"])
    path = tmp_path / SERIES_PNG
    plot_series(panels, str(path))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    plot_series([], str(tmp_path / "none.png"))  # no point with a series: no figure
    assert not (tmp_path / "none.png").exists()
