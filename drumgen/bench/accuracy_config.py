"""The size of the accuracy study (:class:`StudyConfig`): which measures and integrators, how
many time steps and phases, the drum window, the worker count. Read by the study's driver
(:mod:`drumgen.bench.accuracy`) and by its findings (:mod:`drumgen.bench.accuracy_findings`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from drumgen.bench import accuracy_cases as cases
from drumgen.bench import accuracy_drum as drum
from drumgen.core.errors import DrumgenError

MEASURES = ("impact_position", "impact_extrema", "restitution", "drum_window", "energy_balance")
METHODS = cases.METHODS


@dataclass(frozen=True)
class StudyConfig:
    """Size of the study. ``points``: steps per method on the two-body cases (log-spaced from
    dt_crit down ``decades`` decades); ``phases``: contact-onset phases per two-body run;
    ``drum``: the drum window (None: no drum measures); ``workers``: processes."""

    size: str = "default"
    measures: tuple[str, ...] = MEASURES
    methods: tuple[str, ...] = METHODS
    points: int = 13
    phases: int = 6
    decades: float = 2.0
    drum: drum.DrumCase | None = field(default_factory=drum.DrumCase)
    workers: int = 2
    cost_steps: int = 40
    lammps_cost_steps: int = 2000

    @classmethod
    def default(cls) -> StudyConfig:
        return cls()

    @classmethod
    def full(cls) -> StudyConfig:
        """Finer dt grids, more phases, a 2 ms drum window of 60 grains."""
        return cls(size="full", points=19, phases=8,
                   drum=drum.DrumCase(grains=60, window=2e-3, points=10))

    @classmethod
    def small(cls) -> StudyConfig:
        """The version in ``drumgen compare`` reports: impact_position, 5 dt, 4 phases."""
        return cls(size="small", measures=("impact_position",),
                   methods=("verlet", "gear6", "lammps-verlet"), points=5, phases=4,
                   drum=None, workers=1, cost_steps=20, lammps_cost_steps=1000)

    def __post_init__(self) -> None:
        bad = [m for m in self.measures if m not in MEASURES]
        if bad:
            raise DrumgenError(f"accuracy measures: {bad} (allowed: {', '.join(MEASURES)})")
        bad = [m for m in self.methods if m not in METHODS]
        if bad:
            raise DrumgenError(f"accuracy methods: {bad} (allowed: {', '.join(METHODS)})")
        if self.points < 2:
            raise DrumgenError(f"accuracy points: {self.points} (allowed: >= 2)")
