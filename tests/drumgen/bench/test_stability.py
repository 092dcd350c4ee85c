"""A fast subset of the stability suite against the real engines (the whole CI-size suite is
``drumgen bench stability``, run by .ci/run): the head-on impact, the tangential limit below,
at the guard and above it, and the rejected overlaps, on the reference (Gear
and Verlet), LAMMPS and LIGGGHTS; the table's files and columns."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest

from drumgen.bench import stability

KEYS = ["01", "04a", "04b", "04c", "07a", "07b"]

pytestmark = [pytest.mark.lammps, pytest.mark.liggghts]


@pytest.fixture(scope="module")
def result(tmp_path_factory):  # type: ignore[no-untyped-def]
    if shutil.which("liggghts") is None:
        pytest.skip("Debian's liggghts is not installed")
    out = tmp_path_factory.mktemp("stability")
    return out, stability.run(out, keys=KEYS, workers=2)


def test_every_row_passes(result) -> None:  # type: ignore[no-untyped-def]
    out, res = result
    df = pd.read_csv(out / stability.TABLE_CSV)
    failed = df[~df["passed"]]
    assert failed.empty, failed[["case", "engine", "integrator", "outcome", "figure"]].to_string()
    assert res["passed"] is True
    assert res["rows"] == len(KEYS) * 6  # 3 engines x 2 integrators


def test_table_columns_and_outcomes(result) -> None:  # type: ignore[no-untyped-def]
    out, _ = result
    df = pd.read_csv(out / stability.TABLE_CSV)
    assert list(df.columns[:8]) == ["case", "engine", "integrator", "outcome", "expected",
                                    "figure", "figure_expected", "passed"]
    assert set(df["outcome"]) == {"stable", "refused", "rejected", "not_applicable"}
    assert set(df["outcome"]) <= set(stability.OUTCOMES)
    # the deck engines have no Gear
    deck_gear = df[(df["engine"] != "reference") & (df["integrator"] == "gear")]
    assert set(deck_gear["outcome"]) <= {"not_applicable", "rejected"}
    md = (out / stability.TABLE_MD).read_text()
    assert md.count("\n| ") == len(df) + 1  # header + one line per row
    assert json.loads((out / stability.RESULT_JSON).read_text())["passed"] is True
    # a passing stable row's figure is within its limit: figure/limit <= 1
    stable = df[df["outcome"] == "stable"]
    assert (stable["figure_ratio"] <= 1).all(), stable[["case", "figure_ratio"]]
    assert df[df["outcome"] != "stable"]["figure_ratio"].isna().all()
    summary = (out / stability.SUMMARY_MD).read_text()
    assert summary == stability.summary_markdown(df)
    assert summary.splitlines()[0] == f"**Stability: {len(df)}/{len(df)} rows passed**."
    assert sum(ln.startswith("| ") for ln in summary.splitlines()) == len(KEYS) + 1


def test_tangential_limit_rows(result) -> None:  # type: ignore[no-untyped-def]
    _, res = result
    rows = {(r["key"], r["engine"], r["integrator"]): r for r in res["rows_detail"]}
    for engine, integ in (("reference", "verlet"), ("reference", "gear"), ("lammps", "verlet"),
                          ("liggghts", "verlet")):
        below = rows[("04a", engine, integ)]["numbers"]["relative"]
        above = rows[("04c", engine, integ)]["numbers"]["relative"]
        assert below <= 1e-9 < 1e-6 <= above
        assert rows[("04b", engine, integ)]["outcome"] == "refused"
        assert rows[("04a", engine, integ)]["numbers"]["binding"] == "tangential_force"
