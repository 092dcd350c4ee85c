"""``drumgen bench throughput`` end to end at a tiny size: its table has one row per method and
size, its ratios are the measured rates' quotients (nothing is a timed assertion: the
benchmark reports, it does not judge), and the frictionless scene computes less."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from drumgen.bench import throughput

pytestmark = [pytest.mark.lammps]

N = 120


@pytest.fixture(scope="module")
def result(tmp_path_factory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("throughput")
    # 120 grains x 1000 steps per measurement: seconds per method, no parallel decks; two
    # interleaved repetitions of LAMMPS and the reference Verlet
    return out, throughput.run(out, sizes=(N,), work=N * 1000, parallel=False, repeats=2)


def test_table_rows_and_ratios(result) -> None:  # type: ignore[no-untyped-def]
    out, summary = result
    df = pd.read_csv(out / "throughput.csv")
    assert sorted(df["method"]) == sorted(["lammps-verlet", "reference-verlet",
                                           "reference-verlet-frictionless", "reference-gear6"])
    lam = float(df.loc[df.method == "lammps-verlet", "particle_steps_per_s"].iloc[0])
    for r in df.itertuples():
        assert r.particle_steps_per_s > 0
        # the ratio is the quotient of two measured rates (float64 round-off)
        assert math.isclose(r.ratio_to_lammps, r.particle_steps_per_s / lam, rel_tol=1e-12)
        assert math.isclose(r.cost_per_particle_step_s, 1.0 / r.particle_steps_per_s,
                            rel_tol=1e-12)
    ref = df[df.method == "reference-verlet"].iloc[0]
    assert math.isclose(summary["ratio_verlet_to_lammps_at_smallest"], ref.ratio_to_lammps,
                        rel_tol=1e-12)
    for name in ("throughput.md", "throughput.png"):
        assert (out / name).stat().st_size > 0


def test_gear6_is_charged_its_smaller_step(result) -> None:  # type: ignore[no-untyped-def]
    """Cost per simulated second uses each method's own dt_crit: Gear-6's is smaller than
    Verlet's (its tangential limit, docs/physics.md), so a simulated second costs more steps."""
    out, _ = result
    df = pd.read_csv(out / "throughput.csv").set_index("method")
    assert df.loc["reference-gear6", "dt_crit_s"] < df.loc["reference-verlet", "dt_crit_s"]


def test_frictionless_has_the_larger_stable_step(result) -> None:  # type: ignore[no-untyped-def]
    """Without friction the tangential damping limit is gone: dt_crit is the normal one."""
    out, _ = result
    df = pd.read_csv(out / "throughput.csv").set_index("method")
    assert (df.loc["reference-verlet-frictionless", "dt_crit_s"]
            > df.loc["reference-verlet", "dt_crit_s"])


def test_interleaved_methods_are_credited_their_fastest_run(result) -> None:  # type: ignore[no-untyped-def]
    """LAMMPS and the reference Verlet ran twice each, alternately: the credited rate is the
    faster repetition, and the ratio's range over the two pairs brackets nothing it cannot."""
    out, summary = result
    df = pd.read_csv(out / "throughput.csv").set_index("method")
    for method in ("lammps-verlet", "reference-verlet"):
        assert df.loc[method, "repeats"] == 2
        assert df.loc[method, "slowest_particle_steps_per_s"] <= df.loc[method,
                                                                         "particle_steps_per_s"]
    ref = df.loc["reference-verlet"]
    assert 0 < ref.pair_ratio_low <= ref.pair_ratio_high
    assert summary["pair_ratio_range_at_smallest"] == [ref.pair_ratio_low, ref.pair_ratio_high]
    for method in ("reference-verlet-frictionless", "reference-gear6"):  # run once
        assert df.loc[method, "repeats"] == 1
        assert math.isnan(df.loc[method, "pair_ratio_low"])


def test_markdown_is_the_render_of_what_was_written(result) -> None:  # type: ignore[no-untyped-def]
    out, _ = result
    summary = json.loads((out / "summary.json").read_text())
    table = pd.read_csv(out / "throughput.csv")
    assert throughput.render_markdown(table, summary) == (out / "throughput.md").read_text()
