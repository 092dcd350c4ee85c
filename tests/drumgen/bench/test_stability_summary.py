"""The stability table's short summary (``summary.md``, :func:`summary_markdown`) on small
hand-made tables: one line per case with its rows and passes, the worst row (a failure first,
else the largest figure/limit ratio), and tables without the ratio column (older CSVs); the
``largest_rise`` figure behind the ratio of cases 3 and 6."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from drumgen.bench import stability
from drumgen.bench import stability_figures as fig


def _table(rows: list[tuple]) -> pd.DataFrame:  # type: ignore[type-arg]
    cols = ["case", "engine", "integrator", "outcome", "expected", "figure", "figure_expected",
            "passed", "figure_ratio"]
    return pd.DataFrame(rows, columns=cols)


ROWS = [
    ("1 head-on", "reference", "verlet", "stable", "stable", "err = 1e-3", "<= tol", True, 0.1),
    ("1 head-on", "reference", "gear", "stable", "stable", "err = 5e-3", "<= tol", True, 0.5),
    ("1 head-on", "lammps", "gear", "not_applicable", "not_applicable", "-", "-", True,
     math.nan),
    ("6 bed", "reference", "verlet", "stable", "stable", "12 decades", ">= 10 decades", True,
     0.83),
    ("6 bed", "lammps", "verlet", "unstable", "stable", "watch: step 100: x | y", ">= 10", False,
     math.nan),
    ("6 bed", "liggghts", "verlet", "stable", "stable", "3 decades", ">= 10 decades", False,
     3.3),
]


def test_one_line_per_case_with_the_worst_row() -> None:
    md = stability.summary_markdown(_table(ROWS))
    lines = md.splitlines()
    assert lines[0] == "**Stability: 4/6 rows passed** (2 failed)."
    body = [ln for ln in lines if ln.startswith("| ") and not ln.startswith("| case")]
    assert len(body) == 2
    head_on, bed = body
    # all passed: the row with the largest figure/limit ratio
    assert head_on.startswith("| 1 head-on | 3 | 3 | reference/gear | stable | err = 5e-3 |")
    assert head_on.endswith("| <= tol | 0.5 |")
    # a failure is shown first, even without a ratio; the pass count is marked
    assert bed.startswith("| 6 bed | 3 | **1** | lammps/verlet | unstable |")
    assert "watch: step 100: x \\| y" in bed  # the cell's "|" escaped
    assert bed.endswith("| - |")


def test_all_passed_and_no_ratio_column() -> None:
    table = _table(ROWS[:3]).drop(columns=["figure_ratio"])
    md = stability.summary_markdown(table)
    assert md.splitlines()[0] == "**Stability: 3/3 rows passed**."
    line = next(ln for ln in md.splitlines() if ln.startswith("| 1 head-on"))
    # no ratios: the first row with a figure
    assert "| reference/verlet | stable | err = 1e-3 |" in line


def test_passed_read_back_as_text() -> None:
    table = _table(ROWS).astype({"passed": str})
    assert stability.summary_markdown(table).splitlines()[0].startswith(
        "**Stability: 4/6 rows passed**")


def test_largest_rise() -> None:
    floor = 1e-30
    assert fig.largest_rise(np.array([1.0, 0.5, 0.25]), floor) == 0.5
    assert fig.largest_rise(np.array([1.0, 0.5, 0.6]), floor) == 1.2
    # blocks at round-off do not count
    assert fig.largest_rise(np.array([1.0, 0.5, 1e-31, 5e-31]), floor) == 0.5
    assert fig.largest_rise(np.array([1e-31, 5e-31]), floor) == 0.0
    # consistent with the count of rises
    m = np.array([3.0, 2.0, 2.5, 1.0])
    assert (fig.largest_rise(m, floor) > 1) == (fig.rises(m, floor) > 0)
