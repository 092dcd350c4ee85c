"""One check of the cross-validation and the file that holds them (``comparison.json``).

A check compares one measured ``value`` with a ``tolerance`` (same unit, named in ``metric``)
and says where the tolerance comes from (``tolerance_source``). Its ``status``:

- ``passed``: value ≤ tolerance (and, for a statistical check, the test had the power to see
  a real difference: :mod:`drumgen.crossval.tier4`);
- ``failed``: value > tolerance, or the measurement itself could not be made (a run failed);
- ``underpowered``: the test could not have told a wrong engine from a right one (the run was
  too short); not a pass.

``passed`` is true only for ``passed``. ``margin`` = value / tolerance (≤ 1 passes; the
summary table reports the worst margin per engine and tier).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from drumgen.core.atomic import write_text
from drumgen.core.json_ready import json_ready

PASSED, FAILED, UNDERPOWERED = "passed", "failed", "underpowered"
STATUSES = (PASSED, FAILED, UNDERPOWERED)

#: Keys every check in comparison.json has.
REQUIRED_KEYS = ("tier", "name", "engines", "metric", "value", "tolerance", "tolerance_source",
                 "status", "passed")


@dataclass(frozen=True)
class Check:
    """One check (module docstring). ``engines``: the engines compared (``reference`` first when
    it is the baseline); ``details``: extra measured numbers for the report (JSON-ready)."""

    tier: int
    name: str
    engines: tuple[str, ...]
    metric: str
    value: float
    tolerance: float
    tolerance_source: str
    status: str
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.tier not in (1, 2, 3, 4):
            raise ValueError(f"Check.tier = {self.tier!r} (allowed: 1-4)")
        if self.status not in STATUSES:
            raise ValueError(f"Check.status = {self.status!r} (allowed: {', '.join(STATUSES)})")

    @property
    def passed(self) -> bool:
        return self.status == PASSED

    @property
    def engine(self) -> str:
        """The engine under test: the last of ``engines`` (the first is the baseline)."""
        return self.engines[-1]

    @property
    def margin(self) -> float:
        """value / tolerance (inf for a failed measurement or a zero tolerance)."""
        if not math.isfinite(self.value):
            return math.inf
        if self.tolerance == 0.0:
            return 0.0 if self.value <= 0.0 else math.inf
        return self.value / self.tolerance

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["engines"] = list(self.engines)
        d["passed"] = self.passed
        d["margin"] = self.margin
        return json_ready(d)

    def line(self) -> str:
        """One printed line: status, tier, name, value vs tolerance."""
        return (f"{self.status:<12} tier {self.tier} {self.name} [{', '.join(self.engines)}]: "
                f"{self.metric} = {_fmt(self.value)} (tolerance {_fmt(self.tolerance)})")


def bound_check(tier: int, name: str, engines: Sequence[str], metric: str, value: float,
                tolerance: float, source: str, **details: Any) -> Check:
    """``passed`` when value ≤ tolerance, else ``failed`` (a NaN value fails)."""
    ok = math.isfinite(value) and value <= tolerance
    return Check(tier, name, tuple(engines), metric, float(value), float(tolerance), source,
                 PASSED if ok else FAILED, dict(details))


def failed_check(tier: int, name: str, engines: Sequence[str], metric: str, reason: str,
                 tolerance: float = math.nan, source: str = "") -> Check:
    """A check whose measurement could not be made (an engine run failed): ``failed``, value
    NaN, the reason in ``details['error']``."""
    return Check(tier, name, tuple(engines), metric, math.nan, tolerance, source or reason,
                 FAILED, {"error": reason})


def _fmt(v: float) -> str:
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.4g}"


def to_json(checks: Iterable[Check], **extra: Any) -> dict[str, Any]:
    """The ``comparison.json`` document: ``{"checks": [...], **extra}``."""
    doc: dict[str, Any] = {"checks": [c.as_dict() for c in checks]}
    doc.update(json_ready(extra))
    return doc


def write(path: Path, checks: Iterable[Check], **extra: Any) -> None:
    """Write ``comparison.json`` (atomically)."""
    write_text(Path(path), json.dumps(to_json(checks, **extra), indent=2) + "\n")


def validate(doc: dict[str, Any]) -> list[str]:
    """Problems of a ``comparison.json`` document against the schema (empty = valid)."""
    problems = []
    checks = doc.get("checks")
    if not isinstance(checks, list):
        return ["checks: missing or not a list"]
    for k, c in enumerate(checks):
        for key in REQUIRED_KEYS:
            if key not in c:
                problems.append(f"checks[{k}].{key}: missing")
        if c.get("tier") not in (1, 2, 3, 4):
            problems.append(f"checks[{k}].tier = {c.get('tier')!r} (allowed: 1-4)")
        if c.get("status") not in STATUSES:
            problems.append(f"checks[{k}].status = {c.get('status')!r}")
        if c.get("passed") is not (c.get("status") == PASSED):
            problems.append(f"checks[{k}].passed = {c.get('passed')!r} with status "
                            f"{c.get('status')!r}")
        if not isinstance(c.get("engines"), list) or not c.get("engines"):
            problems.append(f"checks[{k}].engines: a non-empty list")
    return problems


def summary(checks: Sequence[Check]) -> dict[tuple[str, int], dict[str, Any]]:
    """Per (engine under test, tier): the status (failed > underpowered > passed), the worst
    margin and the number of checks."""
    out: dict[tuple[str, int], dict[str, Any]] = {}
    rank = {PASSED: 0, UNDERPOWERED: 1, FAILED: 2}
    for c in checks:
        key = (c.engine, c.tier)
        cur = out.setdefault(key, {"status": PASSED, "worst_margin": -math.inf, "n": 0,
                                   "worst": None})
        cur["n"] += 1
        if rank[c.status] > rank[cur["status"]]:
            cur["status"] = c.status
        m = c.margin
        if m > cur["worst_margin"] or (math.isnan(m) and cur["worst"] is None):
            cur["worst_margin"] = m
            cur["worst"] = c.name
    return out
