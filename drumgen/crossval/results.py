"""Everything one ``drumgen compare`` produced, for the report and ``comparison.json``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drumgen.crossval.checks import Check
from drumgen.scene import Scene


@dataclass
class Results:
    """``checks`` of every tier; per-tier data for the plots (``tier1``: force comparisons,
    ``tier2``: :class:`~drumgen.crossval.tier2.Tier2Data`, ``tier3``:
    :class:`~drumgen.crossval.tier3.Tier3Data`, ``tier4``:
    :class:`~drumgen.crossval.tier4.Tier4Data`); ``fidelity`` (engine -> the deck's verdict
    rows), ``law_differences`` (engine -> measured term differences), ``accuracy`` (the small
    accuracy study's dict, or None with ``accuracy_note``), ``timings_s`` (phase -> wall s),
    ``cpu_s`` (phase -> CPU s, the engines' processes included), ``versions`` (engine ->
    version)."""

    scene: Scene
    scene_path: Path
    out: Path
    engines: list[str]
    tiers: list[int]
    checks: list[Check] = field(default_factory=list)
    tier1: list[Any] = field(default_factory=list)
    tier2: Any = None
    tier3: Any = None
    tier4: Any = None
    fidelity: dict[str, list[Any]] = field(default_factory=dict)
    law_differences: dict[str, list[Any]] = field(default_factory=dict)
    accuracy: dict[str, Any] | None = None
    accuracy_note: str = ""
    timings_s: dict[str, float] = field(default_factory=dict)
    cpu_s: dict[str, float] = field(default_factory=dict)
    #: clump scenes (drumgen.crossval.compare_clumps): rows (tier, engine, applies, why)
    applicability: list[list[str]] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)
