"""drumgen.bench.dumps: the ingest benchmark against MDAnalysis's LAMMPSDUMP reader."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from drumgen import dumps
from drumgen.bench import dumps as bench

pytest.importorskip("MDAnalysis")

DATA = Path(__file__).resolve().parents[2] / "data" / "dumps"


def test_bench_small_run(tmp_path: Path) -> None:
    r = bench.run(tmp_path, n_grains=200, n_frames=3, repeats=2)
    assert r["n_grains"] == 200
    assert r["n_frames"] == 3
    assert r["ratio"] == pytest.approx(r["ours_MB_per_s"] / r["mdanalysis_MB_per_s"], rel=1e-12)
    assert r["ours_MB_per_s"] > 0
    assert r["mdanalysis_MB_per_s"] > 0
    # both readers read the same numbers: float32 rounding of MDAnalysis, 2**-24 of the box
    assert r["max_dx_over_box"] < 1e-7
    assert r["passed"] is True
    assert r["meets_target"] == (r["ratio"] >= bench.TARGET_RATIO)
    assert "Ratio" in (tmp_path / "dumps.md").read_text()
    assert not list(tmp_path.glob("bench_dumps_*.dump"))  # the synthetic dump is removed
    table = pd.read_csv(tmp_path / "dumps.csv")
    assert sorted(table["reader"]) == ["mdanalysis", "mdanalysis", "ours", "ours"]
    assert set(table.columns) >= {"reader", "repeat", "seconds", "file_MB", "frames",
                                  "MB_per_s", "frames_per_s", "grains"}
    best = table[table.reader == "ours"]["MB_per_s"].max()
    assert r["ours_MB_per_s"] == pytest.approx(best, rel=1e-12)  # best of the repeats


def test_synthetic_dump_has_the_contract_columns(tmp_path: Path) -> None:
    path = bench.synthetic_dump(tmp_path / "s.dump", n_grains=50, n_frames=2)
    with dumps.read(path) as traj:
        assert traj.columns == bench.COLUMNS
        assert {"id", "type", "radius", "mass", "x", "y", "z"} <= set(traj.columns)
        frame = traj[-1]
        r = (frame["x"] ** 2 + frame["y"] ** 2) ** 0.5
        assert r.max() < 0.05  # inside the drum


def test_bench_reuses_a_given_dump(tmp_path: Path) -> None:
    given = DATA / "lammps_sorted_17g.dump"
    r = bench.run(tmp_path, dump=given, repeats=1)
    assert r["n_frames"] == 6
    assert r["n_grains"] == 6
    assert r["passed"] is True
    assert given.exists()  # a given dump is never removed


def test_bench_keeps_the_dump_when_asked(tmp_path: Path) -> None:
    r = bench.run(tmp_path, n_grains=20, n_frames=2, repeats=1, keep_dump=True)
    assert Path(r["dump"]).exists()
