"""A scene resolved once into what every engine, tier and observable needs: :func:`resolve`.

The :class:`Model` holds the active effects with their parameters, the drum's rotation (ω and
the period a deck is given), the atom types, the neighbour-list skin, the dump columns, the
settling stage (drum at rest, its dt and step count) and, computed on first use, the time-step
guard's report. It is immutable; consumers read it instead of re-deriving these from the scene.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from drumgen.model import effects as physics
from drumgen.model.atom_types import AtomTypes, atom_types
from drumgen.model.outputs import dump_columns, thermo_every
from drumgen.model.packing import Packing
from drumgen.scene import Scene, derived

#: Default neighbour-list skin as a fraction of the mean grain radius R̄ (``run.skin`` unset).
SKIN_FRACTION = 0.2


@dataclass(frozen=True)
class DrumRotation:
    """The drum turning at ``omega`` (rad/s, positive counter-clockwise), given to a deck as
    the ``period`` 2π/|ω| (s); ``omega_from_period`` = ±2π/period (rad/s, the sign of ω) is
    the rate a drive that takes a period turns at (``fix move rotate``), ω up to rounding."""

    omega: float
    period: float
    omega_from_period: float


def drum_rotation(omega: float) -> DrumRotation | None:
    """The :class:`DrumRotation` of a drum turning at ``omega`` (rad/s); None at rest."""
    if omega == 0.0:
        return None
    period = 2.0 * math.pi / abs(omega)
    return DrumRotation(omega=omega, period=period,
                        omega_from_period=math.copysign(2.0 * math.pi / period, omega))


def omega_from_period(omega: float) -> float:
    """The rate (rad/s) a drive given the period 2π/|``omega``| turns at; 0 at rest."""
    rot = drum_rotation(omega)
    return 0.0 if rot is None else rot.omega_from_period


def skin(scene: Scene) -> float:
    """The neighbour-list skin (m): ``run.skin``, or :data:`SKIN_FRACTION` R̄."""
    if scene.run.skin is not None:
        return scene.run.skin
    return SKIN_FRACTION * scene.grains.mean_radius()


@dataclass(frozen=True)
class SettlingStage:
    """The settling stage: ``scene`` with the drum at rest, its time step ``dt`` (s:
    ``settle.dt``, else ``run.dt``), at most ``steps`` = round(duration/dt) (≥ 1) steps, and
    the kinetic energy per grain ``ke_per_grain`` (J) below which it stops early (None: never)."""

    scene: Scene
    dt: float
    steps: int
    ke_per_grain: float | None


def settling_stage(scene: Scene) -> SettlingStage | None:
    """The :class:`SettlingStage` of ``scene``; None without a ``[settle]`` block."""
    block = scene.settle
    if block is None:
        return None
    dt = block.dt or scene.run.dt
    still = scene.model_copy(update={"drum": scene.drum.model_copy(update={"omega": 0.0})})
    return SettlingStage(scene=still, dt=dt, steps=max(1, round(block.duration / dt)),
                         ke_per_grain=block.ke_per_grain)


@dataclass(frozen=True)
class Model:
    """A scene resolved (SI units throughout).

    ``effects``: the active effects with their parameters; ``rotation``: the drum's rotation
    (None when it is at rest or has no wall); ``types``: the atom types; ``skin`` (m);
    ``dump_columns``: the per-atom columns of the run's dumps; ``inertia_factor``: I/(m r²);
    ``settling``: the settling stage (None without one); ``packing``: the start state the
    model was resolved for (None: the guard uses pair rates)."""

    scene: Scene
    packing: Packing | None
    effects: physics.Effects
    rotation: DrumRotation | None
    types: AtomTypes
    skin: float
    dump_columns: tuple[str, ...]
    inertia_factor: float
    settling: SettlingStage | None

    def has(self, effect: str) -> bool:
        """Whether ``effect`` is active."""
        return self.effects.has(effect)

    @property
    def wall_omega(self) -> float:
        """The rate (rad/s) the wall's spheres are turned at: ``rotation.omega_from_period``,
        0 at rest."""
        return 0.0 if self.rotation is None else self.rotation.omega_from_period

    def thermo_every(self, steps: int, most: int) -> int:
        """Steps between thermo rows of a stage of ``steps`` steps, at most ``most``."""
        return thermo_every(self.scene, steps, most)

    @functools.cached_property
    def time_step(self) -> physics.TimeStepReport:
        """The time-step guard's report for the scene's integrator on the guard's packing
        (:func:`drumgen.model.effects.guard_packing`; computed once)."""
        return physics.critical_time_step(self.scene,
                                          physics.guard_packing(self.scene, self.packing),
                                          effects=self.effects)

    def check_time_step(self, *, allow_unstable: bool = False
                        ) -> tuple[physics.TimeStepReport, str | None]:
        """The guard's verdict: raises :class:`~drumgen.core.errors.DtGuardError` when
        ``run.dt`` exceeds dt_crit (unless ``allow_unstable``); the report and a warning text
        when dt is above :data:`~drumgen.model.effects.WARN_FRACTION` dt_crit."""
        verdict = physics.time_step_verdict(self.scene, report=self.time_step)
        return physics.apply_time_step_guard(self.scene, verdict, allow_unstable=allow_unstable)


def resolve(scene: Scene, packing: Packing | None = None) -> Model:
    """The :class:`Model` of ``scene`` (started from ``packing``, if given)."""
    eff = physics.active_effects(scene)
    rotation = (drum_rotation(eff["drum_rotation"].params["omega"]) if eff.has("drum_rotation")
                else None)
    return Model(
        scene=scene, packing=packing, effects=eff, rotation=rotation, types=atom_types(scene),
        skin=skin(scene), dump_columns=tuple(dump_columns(scene)),
        inertia_factor=derived.inertia_factor(scene), settling=settling_stage(scene),
    )
