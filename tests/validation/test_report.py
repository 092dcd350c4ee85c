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
