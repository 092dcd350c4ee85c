"""The check record and comparison.json's schema (drumgen.crossval.checks)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from drumgen.crossval import checks as C


def test_bound_check_statuses_and_margin() -> None:
    """value <= tolerance passes, above fails, NaN fails; margin = value / tolerance."""
    ok = C.bound_check(1, "a", ("reference", "lammps"), "m", 2.0, 8.0, "src")
    bad = C.bound_check(1, "a", ("reference", "lammps"), "m", 9.0, 8.0, "src")
    nan = C.bound_check(2, "a", ("lammps",), "m", math.nan, 8.0, "src")
    assert (ok.status, ok.passed, ok.margin) == ("passed", True, 0.25)
    assert (bad.status, bad.passed) == ("failed", False)
    assert (nan.status, nan.passed, nan.margin) == ("failed", False, math.inf)
    assert ok.engine == "lammps"


def test_underpowered_is_not_passed() -> None:
    c = C.Check(4, "theta", ("reference", "lammps"), "t", 0.5, 3.0, "welch", C.UNDERPOWERED)
    assert not c.passed
    assert c.as_dict()["passed"] is False


def test_bad_status_and_tier_are_refused() -> None:
    with pytest.raises(ValueError, match="status"):
        C.Check(1, "x", ("lammps",), "m", 0.0, 1.0, "s", "ok")
    with pytest.raises(ValueError, match="tier"):
        C.Check(5, "x", ("lammps",), "m", 0.0, 1.0, "s", "passed")


def test_comparison_json_schema(tmp_path: Path) -> None:
    """Every check has tier, name, engines, metric, value, tolerance, tolerance_source, status,
    passed; NaN becomes null; validate() accepts it and catches a forged ``passed``."""
    checks = [C.bound_check(1, "forces", ("reference", "lammps"), "m", 0.5, 8.0, "round-off bound"),
              C.failed_check(3, "trajectory", ("reference", "liggghts"), "m", "run failed"),
              C.Check(4, "theta", ("reference", "lammps"), "t", 1.0, 3.0, "w", C.UNDERPOWERED)]
    path = tmp_path / "comparison.json"
    C.write(path, checks, scene="x")
    doc = json.loads(path.read_text())
    assert C.validate(doc) == []
    assert [c["status"] for c in doc["checks"]] == ["passed", "failed", "underpowered"]
    assert [c["passed"] for c in doc["checks"]] == [True, False, False]
    assert doc["checks"][1]["value"] is None  # NaN -> null
    for c in doc["checks"]:
        assert set(C.REQUIRED_KEYS) <= set(c)
    doc["checks"][2]["passed"] = True
    assert any("passed" in p for p in C.validate(doc))
    assert C.validate({}) == ["checks: missing or not a list"]


def test_summary_takes_the_worst_status_and_margin() -> None:
    checks = [C.bound_check(1, "a", ("reference", "lammps"), "m", 1.0, 8.0, "s"),
              C.bound_check(1, "b", ("reference", "lammps"), "m", 4.0, 8.0, "s"),
              C.Check(4, "c", ("reference", "lammps"), "t", 1.0, 3.0, "w", C.UNDERPOWERED),
              C.bound_check(4, "d", ("reference", "lammps"), "m", 9.0, 3.0, "s")]
    s = C.summary(checks)
    assert s[("lammps", 1)]["status"] == "passed"
    assert s[("lammps", 1)]["worst_margin"] == 0.5
    assert s[("lammps", 1)]["worst"] == "b"
    assert s[("lammps", 4)]["status"] == "failed"
    assert s[("lammps", 4)]["worst_margin"] == 3.0
