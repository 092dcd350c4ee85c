"""The committed throughput figures (``validation/throughput``) are generated: its
``throughput.md`` is the render of its ``throughput.csv`` and ``summary.json`` (formatting of
committed values only, deterministic by construction), and its headline ratio is the table's."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

from drumgen.bench import throughput

FOLDER = Path(__file__).resolve().parents[3] / "validation" / "throughput"


def test_committed_markdown_is_the_render_of_the_committed_table() -> None:
    table = pd.read_csv(FOLDER / "throughput.csv")
    summary = json.loads((FOLDER / "summary.json").read_text())
    assert throughput.render_markdown(table, summary) == (FOLDER / "throughput.md").read_text()


def test_committed_summary_ratio_is_the_tables() -> None:
    table = pd.read_csv(FOLDER / "throughput.csv")
    summary = json.loads((FOLDER / "summary.json").read_text())
    ref = table[table.method == "reference-verlet"].set_index("n")
    small = int(ref.index.min())
    # the summary's ratio and the table's are the same float, printed by two writers
    assert math.isclose(summary["ratio_verlet_to_lammps_at_smallest"],
                        ref.loc[small, "ratio_to_lammps"], rel_tol=1e-15)
