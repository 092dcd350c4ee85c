"""The scene: the single description of a run (TOML in, typed and validated objects out).

Nothing else in drumgen parses scene files. Every field is SI; ``docs/scene.md`` documents each
one with its unit. Validation is strict: unknown keys, wrong types, strings where numbers are
expected, NaN/inf and out-of-range values are errors of the form
``FILE: FIELD: what is wrong (what is allowed)`` (:class:`drumgen.core.errors.SceneError`).

Library use::

    from drumgen.scene import load_scene
    scene = load_scene("small.toml")
    scene.drum.radius, scene.run.dt
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from drumgen.scene import bounds as scene_bounds

NAME_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"

#: Observables a scene may ask for (drumgen.observables registers exactly these).
OBSERVABLE_NAMES: tuple[str, ...] = (
    "theta",
    "surface_speed",
    "surface_profile",
    "spacetime",
    "snapshot",
    "traces",
    "convection",
    "avalanches",
    "kinetic_energy",
    "coordination",
    "sliding_fraction",
    "normal_forces",
)

#: Dump columns each observable reads beyond ``id type radius mass x y z`` (+ ``mol`` for
#: clumps, always dumped): a scene's dumps carry the union over its ``outputs.observables``.
#: Each observable class declares the same set (``required_columns``; checked when
#: :mod:`drumgen.observables` is imported).
OBSERVABLE_COLUMNS: dict[str, frozenset[str]] = {
    "theta": frozenset(),
    "surface_speed": frozenset({"vx", "vy"}),
    "surface_profile": frozenset(),
    "spacetime": frozenset({"vx", "vy"}),
    "snapshot": frozenset({"vx", "vy"}),
    "traces": frozenset(),
    "convection": frozenset({"vx", "vy"}),
    "avalanches": frozenset({"vx", "vy"}),
    "kinetic_energy": frozenset({"vx", "vy", "omegaz"}),
    "coordination": frozenset(),
    "sliding_fraction": frozenset({"vx", "vy", "omegaz"}),
    "normal_forces": frozenset({"vx", "vy"}),
}

#: Per-atom dump columns a scene may add beyond the always-present ones.
ALWAYS_COLUMNS: tuple[str, ...] = ("id", "type", "radius", "mass", "x", "y", "z")
EXTRA_COLUMNS: tuple[str, ...] = ("vx", "vy", "vz", "omegaz", "fx", "fy", "fz", "tqz")

#: Largest hydrostatic overlap at the bottom of the bed, as a fraction of the mean radius,
#: that a scene may have. Beyond ~10 % the small-overlap assumption of the contact laws
#: (and the Hertz law itself) no longer describes the contacts.
MAX_HYDROSTATIC_OVERLAP = 0.1

#: Largest fraction of the drum's area that the grains' own area may fill. A random dense
#: packing of discs covers about 0.82 of the plane; 0.7 leaves room for the generated
#: lattice, which must sit below a free surface.
MAX_AREA_FRACTION = 0.7

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class ContactParams(_Strict):
    """Parameters of a contact law (SI).

    ``youngs`` is the paper's Y: for the Hertz laws F_el = Y ξ^{3/2} (N/m^{3/2}); for the
    linear law F_el = Y ξ (N/m). ``gamma_n`` (1/s): normal dashpot γ_N m_eff v_n;
    ``gamma_s`` (1/s): shear dashpot γ_S m_eff |v_t|; ``mu``: Coulomb cap μ |F_N|.
    """

    youngs: PositiveFloat
    gamma_n: NonNegativeFloat = 0.0
    gamma_s: NonNegativeFloat = 0.0
    mu: NonNegativeFloat = 0.0


class Drum(_Strict):
    """The rotating cylinder. ``radius`` (m); ``omega`` (rad/s, positive = counter-clockwise
    about +z: the paper's drum turns clockwise, so its Ω is negative here); ``wall``:
    ``smooth`` (a rotating cylinder), ``rough`` (a ring of wall spheres of radius
    ``wall_sphere_radius`` (m), centres ``wall_sphere_spacing`` (m) apart on a circle of radius
    ``radius + wall_sphere_radius``, moving with the drum) or ``none``. ``wall_contact``: the
    wall's own contact parameters (required unless ``wall = "none"``)."""

    radius: PositiveFloat
    omega: float = 0.0
    wall: Literal["smooth", "rough", "none"] = "smooth"
    wall_sphere_radius: PositiveFloat | None = None
    wall_sphere_spacing: PositiveFloat | None = None
    wall_contact: ContactParams | None = None

    @model_validator(mode="after")
    def _wall_fields(self) -> Drum:
        if self.wall != "none" and self.wall_contact is None:
            raise _FieldError(
                "wall_contact",
                f"missing for wall = {self.wall!r} (declare the wall's youngs, gamma_n, "
                "gamma_s, mu; the paper is silent on them)",
            )
        if self.wall == "rough":
            if self.wall_sphere_radius is None:
                raise _FieldError(
                    "wall_sphere_radius", "missing for wall = 'rough' (a radius > 0 in m)"
                )
        elif self.wall_sphere_radius is not None or self.wall_sphere_spacing is not None:
            raise _FieldError(
                "wall_sphere_radius", f"only allowed with wall = 'rough' (wall is {self.wall!r})"
            )
        return self

    @property
    def ring_spacing(self) -> float:
        """Centre distance of neighbouring wall spheres (m); default: the wall sphere radius."""
        assert self.wall_sphere_radius is not None
        return self.wall_sphere_spacing or self.wall_sphere_radius


class ExplicitGrain(_Strict):
    """One grain given by hand: position (m), velocity (m/s), angular velocity (rad/s),
    ``radius`` (m, spheres) or ``side`` (m) and ``angle`` (rad, clumps); ``fixed`` grains keep
    their position and velocity."""

    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0
    radius: PositiveFloat | None = None
    side: PositiveFloat | None = None
    angle: float = 0.0
    fixed: bool = False


class Grains(_Strict):
    """The grains. ``model``: ``spheres`` or ``clumps`` (the paper's five-sphere grains).

    Spheres: ``count``, ``radius_mean`` (m), ``radius_sd`` (m; Gaussian truncated at
    ``radius_truncate_sd`` standard deviations by redrawing), ``density`` (kg/m³).
    Clumps: ``side_mean`` L (m), ``side_sd``, ``side_truncate_sd``, ``side_to_radius`` L/r (> 2),
    ``spoke_damping_mass``: which sphere's mass m_i enters γ_Sp m_i/2 on the spokes
    (``corner`` or ``middle``; edges join two corners); ``clump_body``: ``springs`` (the paper's
    deformable grains) or ``rigid`` (rigid bodies, for comparison).
    ``shape_2d``: ``sphere`` (m = 4/3 π r³ ρ, I = 0.4 m r²) or ``disc`` with ``thickness`` (m)
    (m = π r² t ρ, I = ½ m r²). ``explicit``: grains listed one by one instead of a packing.
    """

    model: Literal["spheres", "clumps"] = "spheres"
    count: Annotated[int, Field(gt=0, le=1_000_000)] | None = None
    radius_mean: PositiveFloat | None = None
    radius_sd: NonNegativeFloat = 0.0
    radius_truncate_sd: PositiveFloat = 2.0
    side_mean: PositiveFloat | None = None
    side_sd: NonNegativeFloat = 0.0
    side_truncate_sd: PositiveFloat = 2.0
    side_to_radius: PositiveFloat | None = None
    spoke_damping_mass: Literal["corner", "middle"] = "corner"
    clump_body: Literal["springs", "rigid"] = "springs"
    density: PositiveFloat
    shape_2d: Literal["sphere", "disc"] = "sphere"
    thickness: PositiveFloat | None = None
    explicit: Annotated[list[ExplicitGrain], Field(min_length=1)] | None = None
    allow_initial_overlap: bool = False

    @model_validator(mode="after")
    def _consistent(self) -> Grains:
        if self.shape_2d == "disc" and self.thickness is None:
            raise _FieldError("thickness", "missing for shape_2d = 'disc' (a length > 0 in m)")
        if self.shape_2d == "sphere" and self.thickness is not None:
            raise _FieldError("thickness", "only allowed with shape_2d = 'disc' (remove it)")
        if self.explicit is not None:
            if self.count is not None:
                raise _FieldError(
                    "count", "given together with explicit grains (allowed: one of them)")
            for k, g in enumerate(self.explicit):
                size = g.radius if self.model == "spheres" else g.side
                key = "radius" if self.model == "spheres" else "side"
                if size is None:
                    raise _FieldError(f"explicit[{k}].{key}",
                                     f"missing for model {self.model!r} (a length > 0 in m)")
            if self.model == "clumps" and self.side_to_radius is None:
                raise _FieldError("side_to_radius", "missing for model 'clumps' (L/r > 2)")
        else:
            if self.count is None:
                raise _FieldError("count", "missing (an integer > 0, or list explicit grains)")
            if self.model == "spheres":
                _need_size(self.radius_mean, self.radius_sd, self.radius_truncate_sd, "radius")
            else:
                _need_size(self.side_mean, self.side_sd, self.side_truncate_sd, "side")
                if self.side_to_radius is None:
                    raise _FieldError("side_to_radius", "missing for model 'clumps' (L/r > 2)")
        if self.model == "clumps":
            assert self.side_to_radius is not None
            if self.side_to_radius <= 2.0:
                raise _FieldError(
                    "side_to_radius",
                    f"{self.side_to_radius} makes corner spheres overlap at rest (allowed: > 2)",
                )
        return self

    def mean_radius(self) -> float:
        """The mean sphere radius R̄ (m): the radius scale of derived quantities."""
        if self.model == "spheres":
            if self.radius_mean is not None:
                return self.radius_mean
            assert self.explicit
            return sum(g.radius or 0.0 for g in self.explicit) / len(self.explicit)
        side = self.side_mean
        if side is None:
            assert self.explicit
            side = sum(g.side or 0.0 for g in self.explicit) / len(self.explicit)
        assert self.side_to_radius is not None
        return side / self.side_to_radius

    def n_grains(self) -> int:
        """Number of grains (clumps count as one)."""
        if self.explicit is not None:
            return len(self.explicit)
        assert self.count is not None
        return self.count


def _need_size(mean: float | None, sd: float, trunc: float, what: str) -> None:
    if mean is None:
        raise _FieldError(f"{what}_mean", "missing (a length > 0 in m)")
    if sd >= mean:
        raise _FieldError(
            f"{what}_sd", f"{sd} is not below {what}_mean = {mean} (allowed: sd < mean)")
    if mean - trunc * sd <= 0:
        raise _FieldError(
            f"{what}_truncate_sd",
            f"{trunc} lets the {what} reach {mean - trunc * sd:.3g} m "
            f"(allowed: mean - truncate_sd * sd > 0)",
        )


class Contact(_Strict):
    """The grain-grain contact law. ``law``: ``paper`` (Hertz + normal dashpot + viscous shear
    capped by Coulomb, as docs/physics.md reads the paper), ``lammps`` / ``liggghts`` (the
    engines' own laws, so the reference can run exactly what an engine runs), ``linear`` (the
    clumps' law Y ξ + γ_N m_eff v_n, no tangential force). ``normal_force_floor``: ``none`` (the
    paper: attractive normal forces allowed) or ``zero`` (clamped at 0). ``radius_levels``: snap
    radii to N levels (one atom type per level, exact per-type-pair coefficients in the
    engines); 0 = off."""

    law: Literal["paper", "lammps", "liggghts", "linear"] = "paper"
    youngs: PositiveFloat
    gamma_n: NonNegativeFloat = 0.0
    gamma_s: NonNegativeFloat = 0.0
    mu: NonNegativeFloat = 0.0
    normal_force_floor: Literal["none", "zero"] = "none"
    radius_levels: Annotated[int, Field(ge=0, le=64)] = 0

    def params(self) -> ContactParams:
        return ContactParams(
            youngs=self.youngs, gamma_n=self.gamma_n, gamma_s=self.gamma_s, mu=self.mu
        )


class Bonds(_Strict):
    """Damped springs of the clumps: α (C − r) + γ_Sp (m_i/2) v_rel along the bond.
    ``alpha`` (N/m), ``gamma_sp`` (1/s)."""

    alpha: PositiveFloat
    gamma_sp: NonNegativeFloat = 0.0


class Run(_Strict):
    """Time integration. ``dt`` (s, required), ``duration`` (s) or ``steps``; ``integrator``:
    ``verlet`` (velocity Verlet in LAMMPS's order) or ``gear`` (predictor-corrector with
    ``gear_values`` stored values for translation, 4–6, default 6 as in the paper, and
    ``gear_rotation_values`` for rotation, default 4). ``skin`` (m): neighbour-list skin,
    default 0.2 R̄. ``checkpoint_every`` (steps): restart files for ``--resume``."""

    dt: PositiveFloat
    duration: PositiveFloat | None = None
    steps: Annotated[int, Field(gt=0)] | None = None
    integrator: Literal["verlet", "gear"] = "verlet"
    gear_values: Literal[4, 5, 6] = 6
    gear_rotation_values: Literal[4, 5, 6] = 4
    skin: PositiveFloat | None = None
    checkpoint_every: Annotated[int, Field(gt=0)] | None = None

    @model_validator(mode="after")
    def _length(self) -> Run:
        if (self.duration is None) == (self.steps is None):
            raise _FieldError("duration", "both or neither of duration and steps given (allowed: "
                              "exactly one)")
        return self

    @property
    def n_steps(self) -> int:
        """Number of steps of the run (duration / dt rounded to the nearest integer)."""
        if self.steps is not None:
            return self.steps
        assert self.duration is not None
        return max(1, round(self.duration / self.dt))


class Settle(_Strict):
    """The settling phase under gravity with the drum at rest, before rotation starts: at most
    ``duration`` (s); it ends early once the mean kinetic energy per grain drops below
    ``ke_per_grain`` (J) if given. ``dt`` (s) defaults to ``run.dt``."""

    duration: PositiveFloat
    ke_per_grain: PositiveFloat | None = None
    dt: PositiveFloat | None = None


class Outputs(_Strict):
    """What a run writes. ``dump_every`` (steps); ``observables``: names from
    :data:`OBSERVABLE_NAMES`; ``columns``: extra per-atom dump columns from
    :data:`EXTRA_COLUMNS` (the observables add what they need; every dump has
    ``id type radius mass x y z`` and ``mol`` for clumps)."""

    dump_every: Annotated[int, Field(gt=0)] = 1000
    observables: list[Literal[OBSERVABLE_NAMES]] = Field(default_factory=list)  # type: ignore[valid-type]
    columns: list[Literal[EXTRA_COLUMNS]] = Field(default_factory=list)  # type: ignore[valid-type]
    thermo_every: Annotated[int, Field(gt=0)] | None = None


class Effects(_Strict):
    """Optional switches; ``None`` (absent) means: follow from the parameters
    (``mu = 0`` means no tangential force and no rotational degrees of freedom, ``gamma_n = 0``
    no normal damping, ``gravity = 0`` no gravity)."""

    friction: bool | None = None
    rotation: bool | None = None
    gravity: bool | None = None
    damping: bool | None = None


class LammpsOptions(_Strict):
    """LAMMPS-specific choices. ``balance``: load balancing on more than one rank."""

    balance: bool = True


class LiggghtsOptions(_Strict):
    """LIGGGHTS-specific choices. ``normal_model``: ``hertz`` (hertz/stiffness, dashpots
    scaled by √(R*ξ)) or ``hooke`` (hooke/stiffness: exact dashpots, linear spring);
    ``wall_style``: ``primitive`` (zcylinder with shear) or ``mesh`` (an STL with
    surface_ang_vel); ``damping_ref_overlap`` (m): ξ_ref of the √(R*ξ) rescaling (default:
    the median overlap of the settled packing); ``clump_model``: the LIGGGHTS clump variant,
    ``bonds`` (harmonic bonds K = α/2, no bond damping: this build has no damped bond) or
    ``rigid`` (rigid bodies, ``fix rigid molecule``); both approximate the paper's grains."""

    normal_model: Literal["hertz", "hooke"] = "hertz"
    wall_style: Literal["primitive", "mesh"] = "primitive"
    damping_ref_overlap: PositiveFloat | None = None
    clump_model: Literal["bonds", "rigid"] = "bonds"


class Engines(_Strict):
    lammps: LammpsOptions = Field(default_factory=LammpsOptions)
    liggghts: LiggghtsOptions = Field(default_factory=LiggghtsOptions)


class Scene(_Strict):
    """A validated scene. See ``docs/scene.md`` for every field and its unit."""

    name: Annotated[str, Field(pattern=NAME_PATTERN)]
    seed: Annotated[int, Field(ge=0, lt=2**63)]
    gravity: NonNegativeFloat = 9.81
    drum: Drum
    grains: Grains
    contact: Contact
    bonds: Bonds | None = None
    run: Run
    settle: Settle | None = None
    outputs: Outputs = Field(default_factory=Outputs)
    effects: Effects = Field(default_factory=Effects)
    engines: Engines = Field(default_factory=Engines)

    @model_validator(mode="after")
    def _cross_checks(self) -> Scene:
        g = self.grains
        if g.model == "clumps":
            if self.bonds is None:
                raise _FieldError("bonds", "missing for model 'clumps' (alpha, gamma_sp)")
            if self.contact.law != "linear":
                raise _FieldError(
                    "contact.law",
                    f"{self.contact.law!r} is not the clumps' law (allowed for clumps: 'linear')",
                )
        elif self.bonds is not None:
            raise _FieldError("bonds", "only allowed with grains.model = 'clumps' (remove it)")
        scene_bounds.check(self)
        if (self.drum.wall == "none" and self.gravity > 0 and self.effects.gravity is not False
                and not any(e.fixed for e in (g.explicit or []))):
            raise _FieldError(
                "gravity",
                f"{self.gravity} with drum.wall = 'none' lets every grain fall out of the box "
                "(allowed: gravity = 0 without a wall, or fixed explicit grains as a floor)")
        if g.explicit is None:
            _check_fits(self)
        else:
            _check_explicit(self)
        return self

    # --- derived helpers -------------------------------------------------------------
    def sha256(self) -> str:
        """Hash of the validated scene (canonical JSON), recorded in every manifest."""
        blob = json.dumps(self.model_dump(mode="json"), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()

    def to_toml(self) -> str:
        """The validated scene as TOML (every field, defaults resolved)."""
        return dump_toml(self.model_dump(mode="json", exclude_none=True))


def _check_fits(scene: Scene) -> None:
    g = scene.grains
    assert g.count is not None
    r_in = scene.drum.radius
    if g.model == "spheres":
        assert g.radius_mean is not None
        mean_area = math.pi * (g.radius_mean**2 + g.radius_sd**2)
        largest = g.radius_mean + g.radius_truncate_sd * g.radius_sd
    else:
        assert g.side_mean is not None
        assert g.side_to_radius is not None
        # A clump covers at most its bounding circle of radius L/sqrt2 + r.
        lmean = g.side_mean
        largest_l = g.side_mean + g.side_truncate_sd * g.side_sd
        mean_area = math.pi * (lmean / math.sqrt(2) + lmean / g.side_to_radius) ** 2
        largest = largest_l / math.sqrt(2) + largest_l / g.side_to_radius
    if largest >= r_in:
        raise _FieldError(
            "drum.radius", f"{r_in:.4g} m is not larger than the largest grain ({largest:.3g} m)"
        )
    fraction = g.count * mean_area / (math.pi * r_in**2)
    if fraction > MAX_AREA_FRACTION:
        raise _FieldError(
            "grains.count",
            f"{g.count} grains cover {fraction:.3g} of the drum's area "
            f"(too many grains for the drum; allowed: at most {MAX_AREA_FRACTION})",
        )
    sites = scene_bounds.lattice_capacity(r_in, largest, g.count)
    if sites < g.count:
        raise _FieldError(
            "grains.count",
            f"{g.count} grains do not fit on the packing lattice ({sites} sites; too many "
            "grains for the drum, or grains too large for it)",
        )


def _check_explicit(scene: Scene) -> None:
    g = scene.grains
    assert g.explicit is not None
    for k, grain in enumerate(g.explicit):
        if g.model == "spheres":
            assert grain.radius is not None
            reach = grain.radius
        else:
            assert grain.side is not None
            assert g.side_to_radius is not None
            reach = grain.side / math.sqrt(2) + grain.side / g.side_to_radius
        if scene.drum.wall != "none":
            dist = math.hypot(grain.x, grain.y)
            if dist + reach > scene.drum.radius and not g.allow_initial_overlap:
                raise _FieldError(
                    f"grains.explicit[{k}]",
                    f"grain at ({grain.x}, {grain.y}) reaches {dist + reach:.6g} m from the "
                    f"centre, outside the drum (allowed: within drum.radius = {scene.drum.radius})",
                )
    if g.model == "spheres" and not g.allow_initial_overlap and len(g.explicit) > 1:
        pair = scene_bounds.first_overlap([(e.x, e.y, e.radius or 0.0) for e in g.explicit])
        if pair is not None:
            i, j = pair
            raise _FieldError(
                f"grains.explicit[{j}]",
                f"overlaps explicit grain {i} (allowed: no initial overlap unless "
                "grains.allow_initial_overlap = true)",
            )


class _FieldError(ValueError):
    """Raised inside validators: carries the field path relative to the model."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


# --------------------------------------------------------------------------------------
# A small TOML writer (tomllib reads only): enough for scenes (tables, arrays of tables,
# strings, numbers, booleans, lists of scalars).
# --------------------------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def dump_toml(data: dict[str, Any], comments: dict[str, str] | None = None) -> str:
    """Serialise a nested dict to TOML. ``comments`` maps a table path ("" for the top) to a
    comment block written above that table."""
    comments = comments or {}
    out: list[str] = []
    _emit_table(out, data, [], comments)
    return "\n".join(out).strip() + "\n"


def _emit_table(out: list[str], table: dict[str, Any], path: list[str], comments: dict) -> None:
    scalars = {k: v for k, v in table.items() if not _is_table(v) and not _is_table_array(v)}
    tables = {k: v for k, v in table.items() if _is_table(v)}
    arrays = {k: v for k, v in table.items() if _is_table_array(v)}
    key = ".".join(path)
    if path:
        out.append("")
        if key in comments:
            out.extend("# " + line if line else "#" for line in comments[key].splitlines())
        if scalars or not (tables or arrays):
            out.append(f"[{key}]")
    elif "" in comments:
        out.extend("# " + line if line else "#" for line in comments[""].splitlines())
    for k, v in scalars.items():
        out.append(f"{_key(k)} = {_value(v)}")
    for k, v in tables.items():
        _emit_table(out, v, [*path, k], comments)
    for k, items in arrays.items():
        for item in items:
            out.append("")
            out.append(f"[[{'.'.join([*path, k])}]]")
            for kk, vv in item.items():
                out.append(f"{_key(kk)} = {_value(vv)}")


def _is_table(v: Any) -> bool:
    return isinstance(v, dict)


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")
