"""validation/paper/REPORT.md is the render of its template over the committed tables: a
fresh render gives the same text (the render reads committed CSV/JSON files and formats them
to a few digits; no computation in it depends on the machine beyond float64 arithmetic on
those values, so the text is deterministic by construction)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

PAPER = Path(__file__).resolve().parents[2] / "validation" / "paper"


def _load():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("paper_report", PAPER / "report.py")
    assert spec is not None
    assert spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["paper_report"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_report_is_the_render_of_the_committed_tables() -> None:
    mod = _load()
    assert mod.render() == (PAPER / "REPORT.md").read_text()


def test_number_formats() -> None:
    mod = _load()
    assert mod.sig(3.3e-8, 2) == "3.3·10⁻⁸"
    assert mod.sig(15000.0) == "1.5·10⁴"
    assert mod.sig(1e-4) == "0.0001"
    assert mod.sig(1e-5) == "10⁻⁵"
    assert mod.sig(0.00025) == "0.00025"
    assert mod.sig(-0.5) == "−0.5"
    assert mod.sig(float("nan")) == "n/a"
    assert mod.fixed(-0.0071, 3) == "−0.007"
    assert mod.signed(0.25) == "+0.25"
    assert mod.signed(-0.25) == "−0.25"


def _e3_row(theta: float, half: float, shell: float = 0.97, **surface: float) -> dict:  # type: ignore[type-arg]
    surf = {"s_shape": 0.01, "s_shape_se": 0.004, "cells": 2.0, "cv": 0.3, "events": 4.0,
            "event_size": 0.4} | surface
    return {"ci_low": theta - half, "ci_high": theta + half, "theta_deg": theta,
            "shell_turn_ratio": shell, "surface": surf | {"flat": abs(surf["s_shape"]) < 0.05}}


def test_paper_low_omega_rules() -> None:
    """The rules E3's runs are read by: an interval meeting 8 ± 1° is near the paper's 8°; a
    mean of 1.5 cells is several; a mean slip of 1° is sharp; a run with no slips has none; a
    wall grips from an outer shell at 0.9 of Ω."""
    mod = _load()
    near = mod.paper_low_omega(_e3_row(9.5, 0.6))
    assert near["near_8"]
    assert not near["above_8"]
    assert near["flat"]
    assert near["grips"]
    far = mod.paper_low_omega(_e3_row(12.0, 1.0, shell=0.73, cells=1.2, event_size=1.0))
    assert not far["near_8"]
    assert far["above_8"]
    assert not far["grips"]
    assert far["several_cells"] is False
    assert far["sharp"] is True
    quiet = mod.paper_low_omega(_e3_row(8.0, 0.5, events=0.0, event_size=float("nan")))
    assert quiet["sharp"] is False
    assert mod.paper_low_omega(_e3_row(8.0, 0.5, cells=1.5))["several_cells"] is True


def test_reading_consistency() -> None:
    """A reading agrees with the paper's text when it puts 0.1 s⁻¹ above 2 rpm and 0.002 s⁻¹
    below: 0.1 rad/s is 0.955 rpm (inside the power law's interval), 0.1 rev/s 6 rpm."""
    mod = _load()
    paper = mod.mapping()["models"]["spheres"]["paper"]
    rpm = {row["label"]: row["rpm"] for row in paper}
    assert abs(rpm["0.1 rev/s"] - 6.0) < 1e-12  # 0.1 x 60, float64 round-off
    assert abs(rpm["0.1 rad/s"] - 6.0 / (2.0 * math.pi)) < 1e-12
    assert mod.reading_consistency(paper) == {"rad/s": False, "rev/s": True}
    faster = [dict(row, rpm=row["rpm"] * 30.0) for row in paper]  # a drum 30 times faster
    assert mod.reading_consistency(faster) == {"rad/s": True, "rev/s": False}


def test_fluctuation_rules() -> None:
    """Slips: sharp from a mean ΔΘ of 1°; an emulation keeps the fluctuations when CV and mean
    slip lie within a factor 2 of the direct run's (the committed E2 pair does not)."""
    mod = _load()
    assert mod.sharp_slips({"events": 4, "event_size": 1.3})
    assert not mod.sharp_slips({"events": 21, "event_size": 0.39})
    assert not mod.sharp_slips({"events": 0, "event_size": float("nan")})
    assert mod.within_factor(1.0, 2.0) is True
    assert mod.within_factor(1.0, 2.01) is False
    assert mod.within_factor(float("nan"), 1.0) is None
    reach = mod.context()["similarity"]["emulation"]
    assert reach["scaling"] == 10.0  # E1's and E2's agreeing runs scale the gammas by 1/10
    assert reach["keeps_fluctuations"] is False


def _with_e3(mod, thetas: dict[str, float], moving: tuple[str, ...] = ()) -> str:  # type: ignore[no-untyped-def]
    """The report rendered with E3's runs in the context: copies of the committed E2 emulated
    row with the given angles (half-width 0.2°) and a flat surface, for the names given."""
    ctx = mod.context()
    sim = ctx["similarity"]
    base = sim["by_name"]["e2-fr1e-4-emulated"]
    for name in [n for n in sim["by_name"] if n.startswith("e3-")]:  # only the runs given
        del sim["by_name"][name]
    sim["experiments"]["E3"]["rows"] = []
    for name, theta in thetas.items():
        row = dict(base, name=name, experiment="E3", theta_deg=theta, ci_low=theta - 0.2,
                   ci_high=theta + 0.2)
        row["surface"] = dict(base["surface"], s_shape=0.01, flat=True)
        if name in moving:  # a run that is not stationary
            row.update(stationary=False, stationarity_reason="transient past the spin-up")
        row["paper"] = mod.paper_low_omega(row)
        sim["by_name"][name] = row
        sim["experiments"]["E3"]["rows"].append(row)
    return mod.render(ctx)


def _cells(text: str, claim: str) -> list[str]:
    row = next(line for line in text.splitlines() if line.startswith(f"| {claim} |"))
    return [c.strip() for c in row.strip().strip("|").split(" | ")]


def test_report_renders_e3_verdicts_when_its_runs_are_complete() -> None:
    """With E3's four runs in the context, the E3 paragraph and the low-Ω verdicts of §4 are
    rendered from them, with nothing left undefined (the template's undefined values raise),
    and each branch of the wall rule gives its verdict: 8° between the smooth and the rough
    wall's angles is set by the wall; both walls above 8° is not reproduced; a rough wall near
    8° reproduces it; a rough wall above 8° without the smooth wall's run is open."""
    mod = _load()
    text = _with_e3(mod, {"e3-rad-rough": 10.2, "e3-rev-rough": 12.0, "e3-rad-smooth": 2.0,
                          "e3-rev-smooth": 11.0})
    assert "the rough-wall run is not complete yet" not in text
    assert "not complete yet" not in text.split("## 4.")[0].split("**E3, the paper's")[1]
    rad, rev = _cells(text, "2a")[3:5]
    assert "**not determined** (set by the wall)" in rad
    assert "on the smooth wall 2.0°" in rad
    assert "**not reproduced**: above 8° on both walls" in rev
    near = _with_e3(mod, {"e3-rad-rough": 8.3, "e3-rev-rough": 8.1})
    rad, rev = _cells(near, "2a")[3:5]
    assert "**reproduced** on a wall that grips" in rad
    assert "**reproduced** on a wall that grips" in rev
    # a rough wall above 8° with the smooth wall's run missing and its bound above 8°: open
    alone = _with_e3(mod, {"e3-rev-rough": 12.0})
    assert "**open**: above 8° on a wall that grips" in _cells(alone, "2a")[4]
    assert _cells(alone, "2a")[3] == "**not tested**"
    # a smooth-wall run near 8° that is not stationary leaves the claim open
    creeping = _with_e3(mod, {"e3-rev-rough": 12.0, "e3-rev-smooth": 8.5})
    ctx_row = mod.context()["similarity"]["by_name"]["e2-fr1e-4-emulated"]
    assert ctx_row["stationary"]  # the copies are stationary: "reproduced" on the smooth wall
    assert "**reproduced** on the preset's smooth wall" in _cells(creeping, "2a")[4]
    moving = _with_e3(mod, {"e3-rev-rough": 12.0, "e3-rev-smooth": 8.5}, moving=("e3-rev-smooth",))
    assert "**open**: near 8° on the smooth wall" in _cells(moving, "2a")[4]
    # 1a is read in rpm: the same verdict in both columns, from the lowest Ω run
    one_a = _cells(near, "1a")
    assert one_a[3] == one_a[4]
