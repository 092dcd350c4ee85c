"""validation/paper/REPORT.md is the render of its template over the committed tables: a
fresh render gives the same text (the render reads committed CSV/JSON files and formats them
to a few digits; no computation in it depends on the machine beyond float64 arithmetic on
those values, so the text is deterministic by construction)."""

from __future__ import annotations

import importlib.util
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


def _e3_row(theta: float, half: float, **surface: float) -> dict:  # type: ignore[type-arg]
    surf = {"s_shape": 0.01, "s_shape_se": 0.004, "cells": 2.0, "cv": 0.3, "events": 4.0,
            "event_size": 0.4} | surface
    return {"ci_low": theta - half, "ci_high": theta + half, "theta_deg": theta,
            "surface": surf | {"flat": abs(surf["s_shape"]) < 0.05}}


def test_paper_low_omega_rules() -> None:
    """The rules E3's runs are read by: an interval meeting 8 ± 1° is near the paper's 8°; a
    mean of 1.5 cells is several; a mean slip of 1° is sharp; a run with no slips has none."""
    mod = _load()
    near = mod.paper_low_omega(_e3_row(9.5, 0.6))
    assert near["near_8"]
    assert not near["above_8"]
    assert near["flat"]
    far = mod.paper_low_omega(_e3_row(12.0, 1.0, cells=1.2, event_size=1.0))
    assert not far["near_8"]
    assert far["above_8"]
    assert far["several_cells"] is False
    assert far["sharp"] is True
    quiet = mod.paper_low_omega(_e3_row(8.0, 0.5, events=0.0, event_size=float("nan")))
    assert quiet["sharp"] is False
    assert mod.paper_low_omega(_e3_row(8.0, 0.5, cells=1.5))["several_cells"] is True


def test_report_renders_e3_verdicts_when_its_runs_are_complete() -> None:
    """With E3's four runs in the context (copies of a committed E2 row standing in for them),
    the E3 paragraph and the low-Ω verdicts of §4 are rendered from them, with nothing left
    undefined (the template's undefined values raise)."""
    mod = _load()
    ctx = mod.context()
    sim = ctx["similarity"]
    base = sim["by_name"]["e2-fr1e-4-emulated"]
    for name in ("e3-rad-rough", "e3-rev-rough", "e3-rad-smooth", "e3-rev-smooth"):
        row = dict(base, name=name, experiment="E3")
        row["paper"] = mod.paper_low_omega(row)
        sim["by_name"][name] = row
        sim["experiments"]["E3"]["rows"].append(row)
    text = mod.render(ctx)
    assert "the rough-wall run is not complete yet" not in text
    theta = f"{base['theta_deg']:.1f}°"
    assert f"E3 at the paper's 0.002 s⁻¹, rough wall: Θ = {theta}" in text
    verdict = "**reproduced**" if base["paper"]["near_8"] and base["paper"]["flat"] \
        else "**not reproduced**"
    row_2a = next(line for line in text.splitlines() if line.startswith("| 2a |"))
    assert verdict in row_2a
