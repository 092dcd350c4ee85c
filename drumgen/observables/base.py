"""The observable base: a :class:`Context` (what a run's scene and manifest say), a per-frame
grain view (:class:`FrameData`) and the :class:`Observable` life cycle
``prepare(ctx)`` → ``per_frame(frame)`` for each frame → ``conclude() -> DataFrame``
(after MDAnalysis's ``AnalysisBase``).

Conventions (SI throughout; column names carry the unit, e.g. ``theta_deg``):

* The drum's centre is the origin, rotation is about +z, Ω > 0 is counter-clockwise.
* Only grain atoms enter an observable: atoms whose ``type`` is one of the run's
  ``wall_types`` (the rough wall's spheres) are dropped.
* A *grain* is one sphere (model ``spheres``) or the five spheres sharing a ``mol`` id
  (model ``clumps``). A grain's position and velocity are the mass-weighted means of its
  spheres' (its centre of mass), its mass the sum.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np
import pandas as pd

from drumgen.core.errors import DrumgenError
from drumgen.scene.derived import inertia_factor

if TYPE_CHECKING:
    from drumgen.scene import Scene

#: Columns every dump has (the run-directory contract); ``mol`` is added for clumps.
BASE_COLUMNS: frozenset[str] = frozenset({"id", "type", "radius", "mass", "x", "y", "z"})


class FrameLike(Protocol):
    """What an observable reads from a frame (the face of :class:`drumgen.dumps.Frame`)."""

    step: int

    def __getitem__(self, name: str) -> np.ndarray: ...

    def __contains__(self, name: object) -> bool: ...


@dataclass(frozen=True)
class Context:
    """What observables need to know about a run beyond the dumps (SI).

    ``drum_radius_m`` R_drum (m); ``omega_rad_per_s`` Ω (rad/s, > 0 counter-clockwise);
    ``dt_s`` the time step (s), used for ``time = step * dt`` when a frame has no time;
    ``wall_types`` atom types of wall spheres (excluded everywhere);
    ``gravity_m_per_s2`` g (m/s², along -y); ``model`` ``"spheres"`` or ``"clumps"``;
    ``contact_law`` ``"paper" | "lammps" | "liggghts" | "linear"``; ``youngs`` Y
    (N/m^{3/2} for the Hertz laws, N/m for ``linear``); ``gamma_n_per_s`` γ_N and
    ``gamma_s_per_s`` γ_S (1/s); ``mu`` μ; ``normal_force_floor`` ``"none" | "zero"``;
    ``inertia_factor`` k in I = k m r² (0.4 sphere rule, 0.5 disc rule; ``None``: unknown,
    rotational energy is then NaN).
    """

    drum_radius_m: float
    omega_rad_per_s: float
    dt_s: float
    wall_types: frozenset[int] = frozenset()
    gravity_m_per_s2: float = 9.81
    model: str = "spheres"
    contact_law: str = "paper"
    youngs: float | None = None
    gamma_n_per_s: float = 0.0
    gamma_s_per_s: float = 0.0
    mu: float = 0.0
    normal_force_floor: str = "none"
    inertia_factor: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.drum_radius_m) and self.drum_radius_m > 0):
            raise DrumgenError(f"context: drum_radius_m = {self.drum_radius_m} (allowed: > 0)")
        if not math.isfinite(self.omega_rad_per_s):
            raise DrumgenError(f"context: omega_rad_per_s = {self.omega_rad_per_s} (finite)")
        if not (math.isfinite(self.dt_s) and self.dt_s > 0):
            raise DrumgenError(f"context: dt_s = {self.dt_s} (allowed: > 0)")
        if self.model not in ("spheres", "clumps"):
            raise DrumgenError(f"context: model = {self.model!r} (allowed: spheres, clumps)")
        if self.contact_law not in ("paper", "lammps", "liggghts", "linear"):
            raise DrumgenError(
                f"context: contact_law = {self.contact_law!r} "
                "(allowed: paper, lammps, liggghts, linear)"
            )
        object.__setattr__(self, "wall_types", frozenset(int(t) for t in self.wall_types))

    @property
    def sense(self) -> float:
        """σ = sign(Ω), with σ = +1 for Ω = 0 (the counter-clockwise convention)."""
        return -1.0 if self.omega_rad_per_s < 0 else 1.0

    @classmethod
    def from_scene(cls, scene: Scene, wall_types: Iterable[int] = ()) -> Context:
        """The context of a validated :class:`drumgen.scene.Scene` and a manifest's
        ``wall_types``."""
        c = scene.contact
        return cls(
            drum_radius_m=float(scene.drum.radius),
            omega_rad_per_s=float(scene.drum.omega),
            dt_s=float(scene.run.dt),
            wall_types=frozenset(int(t) for t in wall_types),
            gravity_m_per_s2=float(scene.gravity),
            model=str(scene.grains.model),
            contact_law=str(c.law),
            youngs=float(c.youngs),
            gamma_n_per_s=float(c.gamma_n),
            gamma_s_per_s=float(c.gamma_s),
            mu=float(c.mu),
            normal_force_floor=str(c.normal_force_floor),
            inertia_factor=float(inertia_factor(scene)),
        )


@dataclass(frozen=True)
class FrameData:
    """The grains of one frame, in atom-id order (wall atoms removed), SI.

    Atom arrays (length N): ``atom_id``, ``x``, ``y``, ``radius``, ``mass``, ``vx``, ``vy``,
    ``vz``, ``omegaz`` (``None`` when the dump lacks the column), ``grain`` (index 0..G-1 of
    the atom's grain). Grain arrays (length G): ``grain_key`` (atom id or mol id), ``gx``,
    ``gy`` (centre of mass, m), ``gvx``, ``gvy`` (centre-of-mass velocity, m/s; ``None``
    without velocities), ``gmass`` (kg), ``gsize`` (outer radius about the centre of mass, m).
    """

    step: int
    time_s: float
    atom_id: np.ndarray
    x: np.ndarray
    y: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    vx: np.ndarray | None
    vy: np.ndarray | None
    vz: np.ndarray | None
    omegaz: np.ndarray | None
    grain: np.ndarray
    grain_key: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    gvx: np.ndarray | None
    gvy: np.ndarray | None
    gmass: np.ndarray
    gsize: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    #: per-frame results shared between observables (surface, contacts), keyed by parameters
    cache: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def natoms(self) -> int:
        return int(self.x.size)

    @property
    def ngrains(self) -> int:
        return int(self.gx.size)

    @property
    def has_velocity(self) -> bool:
        return self.vx is not None and self.vy is not None

    def speed(self) -> np.ndarray:
        """Grain speeds |V| (m/s) of the centre-of-mass velocities (in-plane)."""
        if self.gvx is None or self.gvy is None:
            raise DrumgenError(f"frame at step {self.step}: no vx/vy columns for speeds")
        return np.hypot(self.gvx, self.gvy)

    def mean_grain_diameter(self) -> float:
        """d̄ = 2 × mean grain outer radius (m): the length scale of default bin widths."""
        return 2.0 * float(np.mean(self.gsize)) if self.gsize.size else math.nan

    @classmethod
    def from_frame(cls, frame: FrameLike | FrameData, ctx: Context) -> FrameData:
        """Build the grain view of ``frame`` (a :class:`drumgen.dumps.Frame` or anything with
        its face). Raises :class:`DrumgenError` for missing base columns or a clumps frame
        without ``mol``."""
        if isinstance(frame, FrameData):
            return frame
        step = int(frame.step)
        for name in ("id", "type", "radius", "mass", "x", "y"):
            if name not in frame:
                raise DrumgenError(
                    f"frame at step {step}: column {name!r} missing "
                    f"(every dump has {' '.join(sorted(BASE_COLUMNS))})"
                )
        types = np.asarray(frame["type"]).astype(np.int64)
        keep = (
            ~np.isin(types, np.fromiter(ctx.wall_types, dtype=np.int64))
            if ctx.wall_types
            else np.ones(types.shape, dtype=bool)
        )

        def col(name: str) -> np.ndarray | None:
            if name not in frame:
                return None
            return np.asarray(frame[name], dtype=np.float64)[keep]

        atom_id = np.asarray(frame["id"]).astype(np.int64)[keep]
        x = np.asarray(frame["x"], dtype=np.float64)[keep]
        y = np.asarray(frame["y"], dtype=np.float64)[keep]
        radius = np.asarray(frame["radius"], dtype=np.float64)[keep]
        mass = np.asarray(frame["mass"], dtype=np.float64)[keep]
        vx, vy, vz, omegaz = col("vx"), col("vy"), col("vz"), col("omegaz")
        if ctx.model == "clumps":
            if "mol" not in frame:
                raise DrumgenError(
                    f"frame at step {step}: column 'mol' missing (needed for clumps: the "
                    "spheres of one grain share a mol id)"
                )
            mol = np.asarray(frame["mol"]).astype(np.int64)[keep]
            grain_key, grain = np.unique(mol, return_inverse=True)
        else:
            grain_key = atom_id.copy()
            grain = np.arange(atom_id.size, dtype=np.int64)
        ng = grain_key.size
        gmass = np.bincount(grain, weights=mass, minlength=ng)
        with np.errstate(invalid="ignore", divide="ignore"):
            gx = np.bincount(grain, weights=mass * x, minlength=ng) / gmass
            gy = np.bincount(grain, weights=mass * y, minlength=ng) / gmass
            gvx = gvy = None
            if vx is not None and vy is not None:
                gvx = np.bincount(grain, weights=mass * vx, minlength=ng) / gmass
                gvy = np.bincount(grain, weights=mass * vy, minlength=ng) / gmass
        reach = np.hypot(x - gx[grain], y - gy[grain]) + radius
        gsize = np.zeros(ng)
        np.maximum.at(gsize, grain, reach)
        time = getattr(frame, "time", None)
        time_s = float(time) if time is not None else step * ctx.dt_s
        extra = {}
        for name in ("fx", "fy", "tqz"):
            v = col(name)
            if v is not None:
                extra[name] = v
        return cls(
            step=step,
            time_s=time_s,
            atom_id=atom_id,
            x=x,
            y=y,
            radius=radius,
            mass=mass,
            vx=vx,
            vy=vy,
            vz=vz,
            omegaz=omegaz,
            grain=grain,
            grain_key=grain_key,
            gx=gx,
            gy=gy,
            gvx=gvx,
            gvy=gvy,
            gmass=gmass,
            gsize=gsize,
            extra=extra,
        )


class Observable:
    """Base class: ``prepare(ctx)``, ``per_frame(frame)`` for every frame, ``conclude()``.

    Subclasses set ``name``, ``required_columns`` (dump columns beyond
    ``id type radius mass x y z``), ``series`` (True: ``conclude`` returns one row per frame
    with columns ``step``, ``time_s`` and the observable's columns; these go into
    ``observables.csv``) and implement :meth:`_frame` (return a dict of values, or anything
    the subclass's :meth:`conclude` consumes). :meth:`summary` returns JSON-ready figures
    after :meth:`conclude`; :meth:`plot` writes PNG files and returns their paths.
    """

    name: ClassVar[str] = ""
    required_columns: ClassVar[frozenset[str]] = frozenset()
    series: ClassVar[bool] = True
    #: How a run observed in segments (:mod:`drumgen.observables.segments`: a resumed run
    #: whose earlier dumps are gone) is combined: ``"rows"``, the per-frame rows of every
    #: segment are joined and concluded once (the same result as one pass over all frames);
    #: ``"windows"``, each segment is concluded alone and its rows (time windows) appended;
    #: ``"last"``, the last segment only (a snapshot, the last frames' traces, a histogram).
    carry: ClassVar[str] = "rows"

    def __init__(self, **params: Any) -> None:
        self.params = params
        self.ctx: Context | None = None
        self._rows: list[Any] = []
        self.result: pd.DataFrame | None = None

    # -- life cycle -------------------------------------------------------------------------
    def prepare(self, ctx: Context) -> None:
        self.ctx = ctx
        self._rows = []
        self.result = None

    def per_frame(self, frame: FrameLike | FrameData) -> None:
        if self.ctx is None:
            raise DrumgenError(f"observable {self.name!r}: per_frame called before prepare")
        fd = FrameData.from_frame(frame, self.ctx)
        self._rows.append(self._frame(fd))

    def _frame(self, fd: FrameData) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def conclude(self) -> pd.DataFrame:
        """Default for series observables: one row per frame from the dicts of _frame."""
        self.result = pd.DataFrame(self._rows)
        return self.result

    def summary(self) -> dict[str, Any]:
        return {}

    def plot(self, out_dir: str, *, stem: str | None = None) -> list[str]:
        return []

    # -- segments (carry = "rows") --------------------------------------------------------
    def rows_table(self) -> pd.DataFrame:
        """The per-frame rows gathered so far as one table (a segment's record; rows that are
        dicts of scalars, one per frame)."""
        return pd.DataFrame(list(self._rows))

    def rows_from_table(self, table: pd.DataFrame) -> list[Any]:
        """Inverse of :meth:`rows_table`."""
        return [dict(r) for r in table.to_dict("records")]

    def prepend_rows(self, rows: list[Any]) -> None:
        """Put the rows of earlier segments before this pass's (before :meth:`conclude`)."""
        self._rows = [*rows, *self._rows]

    # -- convenience --------------------------------------------------------------------------
    def run(self, trajectory: Iterable[FrameLike], ctx: Context) -> pd.DataFrame:
        """prepare, per_frame over every frame, conclude."""
        self.prepare(ctx)
        for frame in trajectory:
            self.per_frame(frame)
        return self.conclude()

    def _require_ctx(self) -> Context:
        if self.ctx is None:
            raise DrumgenError(f"observable {self.name!r}: not prepared")
        return self.ctx


def check_columns(name: str, required: frozenset[str], present: Iterable[str]) -> list[str]:
    """The required columns of observable ``name`` missing from ``present`` (sorted)."""
    have = set(present)
    return sorted(c for c in required if c not in have)


def series_frame(rows: list[Mapping[str, Any]], columns: list[str]) -> pd.DataFrame:
    """A DataFrame with ``step``, ``time_s`` then ``columns`` (empty rows allowed)."""
    return pd.DataFrame(list(rows), columns=["step", "time_s", *columns])
