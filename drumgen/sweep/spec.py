"""What a sweep varies: the ``--vary`` grammar, the points it spans, and each point's scene.

Grammar (one ``--vary`` argument is one axis; several axes span their Cartesian product)::

    KEY=V1,V2,...                 one key, a list of numbers
    KEY1+KEY2=A1:B1,A2:B2,...     keys varied together (zipped): point k sets KEY1=Ak, KEY2=Bk

``KEY`` is a dotted path of a numeric scene field (``drum.omega``, ``contact.mu``,
``grains.count``, ``run.duration``, ...; see docs/scene.md) or one of the derived keys

* ``froude``: Fr = Ω² R_drum / g; sets ``drum.omega`` = s · √(Fr g / R_drum) with the sense of
  rotation s of the base scene (+1 if the base Ω is 0), R_drum the point's drum radius;
* ``revolutions``: N drum turns; sets ``run.duration`` = N · 2π / |Ω| (s) with the point's Ω
  (and removes ``run.steps``). Applied last.

Values are numbers (Python float syntax, e.g. ``1e-4``); integer fields take integral values.
Every point's scene is validated by :func:`drumgen.scene.scene_from_dict`; every error is one
line naming the ``--vary`` argument, the key or value and what is allowed
(:class:`drumgen.core.errors.DrumgenError`).

Points that change what the packing is made of (``seed``, ``grains.*``, ``drum.radius``,
``drum.wall*``: :data:`GEOMETRY_KEYS`) cannot start from the base scene's settled state; each
of them settles its own (:func:`needs_own_start`). All other points share the base start.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
import types
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel

from drumgen.core.errors import DrumgenError, SceneError
from drumgen.model.effects import active_effects
from drumgen.scene import Scene, scene_from_dict

#: Derived keys, in the order they are applied (after every scene field).
DERIVED_KEYS: tuple[str, ...] = ("froude", "revolutions")

#: Key prefixes that change the packing itself (a point varying them settles its own start;
#: ``settle.*`` changes how the start state settles, so it too).
GEOMETRY_KEYS: tuple[str, ...] = ("seed", "grains.", "drum.radius", "drum.wall", "settle.")

#: Tables of a scene that are optional: varying a key in one the base scene lacks would add
#: the table with that one key set (a settling stage the scene never asked for).
OPTIONAL_TABLES: tuple[str, ...] = ("settle", "bonds")

_NAME_SAFE = re.compile(r"[^A-Za-z0-9.-]")


class VaryError(DrumgenError):
    """A bad ``--vary`` argument."""


@dataclass(frozen=True)
class Axis:
    """One ``--vary`` argument: ``keys`` varied together over ``values`` (one tuple per
    position along the axis, in the order given)."""

    spec: str
    keys: tuple[str, ...]
    values: tuple[tuple[float | int, ...], ...]


@dataclass(frozen=True)
class Point:
    """One sweep point: its index, directory-safe ``name`` and the values it sets."""

    index: int
    name: str
    values: dict[str, float | int] = field(default_factory=dict)


# --------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------


def _numeric_kind(annotation: Any) -> str | None:
    """``"float"``, ``"int"`` or None (not a number) for a pydantic field annotation."""
    kinds: set[type] = set()

    def walk(ann: Any) -> None:
        origin = typing.get_origin(ann)
        if origin is typing.Annotated:
            walk(typing.get_args(ann)[0])
        elif origin in (typing.Union, types.UnionType):
            for a in typing.get_args(ann):
                walk(a)
        elif isinstance(ann, type):
            kinds.add(ann)

    walk(annotation)
    if float in kinds:
        return "float"
    if int in kinds:
        return "int"
    return None


def _submodel(annotation: Any) -> type[BaseModel] | None:
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _submodel(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        for a in typing.get_args(annotation):
            found = _submodel(a)
            if found is not None:
                return found
        return None
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def field_kind(key: str, spec: str = "") -> str:
    """The kind (``"float"`` or ``"int"``) of the numeric scene field ``key`` (a dotted path)
    or of a derived key; raises :class:`VaryError` for unknown or non-numeric keys."""
    where = f"--vary {spec}: " if spec else "--vary: "
    if key in DERIVED_KEYS:
        return "float"
    model: type[BaseModel] = Scene
    parts = key.split(".")
    for depth, part in enumerate(parts):
        fields = model.model_fields
        if part not in fields:
            prefix = ".".join(parts[:depth])
            allowed = ", ".join(fields)
            if depth == 0:
                allowed += ", " + ", ".join(DERIVED_KEYS)
            under = f" under {prefix}" if prefix else ""
            raise VaryError(f"{where}unknown scene key {key!r} (allowed{under}: {allowed})")
        ann = fields[part].annotation
        if depth < len(parts) - 1:
            sub = _submodel(ann)
            if sub is None:
                raise VaryError(f"{where}{'.'.join(parts[:depth + 1])!r} is not a table "
                                f"(cannot vary {key!r})")
            model = sub
        else:
            if _submodel(ann) is not None:
                raise VaryError(f"{where}{key!r} is a table (allowed: a numeric field in it)")
            kind = _numeric_kind(ann)
            if kind is None:
                raise VaryError(f"{where}{key!r} is not a numeric field (only numbers can be "
                                "varied)")
            return kind
    raise AssertionError("unreachable")


def _number(text: str, kind: str, spec: str, key: str) -> float | int:
    t = text.strip()
    try:
        value = float(t)
    except ValueError:
        raise VaryError(f"--vary {spec}: value {t!r} for {key} is not a number") from None
    if not math.isfinite(value):
        raise VaryError(f"--vary {spec}: value {t!r} for {key} is not finite")
    if kind == "int":
        if value != int(value):
            raise VaryError(f"--vary {spec}: value {t!r} for {key} is not an integer "
                            "(an integer field)")
        return int(value)
    return value


def parse_axis(spec: str) -> Axis:
    """One ``--vary`` argument (module docstring) as an :class:`Axis`."""
    if not isinstance(spec, str) or "=" not in spec:
        raise VaryError(f"--vary {spec!r}: expected KEY=V1,V2,... (or KEY1+KEY2=A1:B1,...)")
    lhs, rhs = spec.split("=", 1)
    keys = tuple(k.strip() for k in lhs.split("+"))
    if not all(keys):
        raise VaryError(f"--vary {spec}: empty key (expected KEY=V1,V2,...)")
    if len(set(keys)) != len(keys):
        raise VaryError(f"--vary {spec}: a key appears twice")
    kinds = [field_kind(k, spec) for k in keys]
    items = [v for v in rhs.split(",")]
    if not rhs.strip() or any(not v.strip() for v in items):
        raise VaryError(f"--vary {spec}: empty value (expected a comma-separated list of numbers)")
    values = []
    for item in items:
        parts = item.split(":")
        if len(parts) != len(keys):
            raise VaryError(f"--vary {spec}: {item.strip()!r} has {len(parts)} value(s) for "
                            f"{len(keys)} key(s) (allowed: one value per key, joined by ':')")
        values.append(tuple(_number(p, kind, spec, key)
                            for p, kind, key in zip(parts, kinds, keys, strict=True)))
    if len(set(values)) != len(values):
        raise VaryError(f"--vary {spec}: a value appears twice")
    return Axis(spec=spec, keys=keys, values=tuple(values))


def parse_vary(specs: Sequence[str]) -> list[Axis]:
    """Every ``--vary`` argument; a key may appear on one axis only."""
    if not specs:
        raise VaryError("--vary: missing (give at least one KEY=V1,V2,...)")
    axes = [parse_axis(s) for s in specs]
    seen: dict[str, str] = {}
    for ax in axes:
        for k in ax.keys:
            if k in seen:
                raise VaryError(f"--vary {ax.spec}: key {k!r} is already varied by "
                                f"--vary {seen[k]}")
            seen[k] = ax.spec
    if "froude" in seen and "drum.omega" in seen:
        raise VaryError("--vary: froude and drum.omega both set Omega (allowed: one of them)")
    if "revolutions" in seen and ("run.duration" in seen or "run.steps" in seen):
        raise VaryError("--vary: revolutions and run.duration/run.steps both set the run length "
                        "(allowed: one of them)")
    return axes


# --------------------------------------------------------------------------------------
# Points and their scenes
# --------------------------------------------------------------------------------------


def _fmt(value: float | int) -> str:
    text = str(value) if isinstance(value, int) else f"{value:.4g}"
    return _NAME_SAFE.sub("_", text.replace("+", ""))


def point_name(index: int, values: dict[str, float | int]) -> str:
    """``pNN_<short key><value>_...`` with only ``[A-Za-z0-9_.-]``, e.g.
    ``p00_froude0.0001_revolutions1.5``."""
    parts = [f"p{index:02d}"]
    for k, v in values.items():
        parts.append(k.split(".")[-1].replace("_", "") + _fmt(v))
    return "_".join(parts)[:120]


def points(axes: Sequence[Axis]) -> list[Point]:
    """The Cartesian product of the axes (the first axis varies slowest)."""
    out = []
    for k, combo in enumerate(itertools.product(*(ax.values for ax in axes))):
        values: dict[str, float | int] = {}
        for ax, vals in zip(axes, combo, strict=True):
            values.update(zip(ax.keys, vals, strict=True))
        out.append(Point(index=k, name=point_name(k, values), values=values))
    return out


def _set(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise VaryError(f"--vary: {key!r}: {part!r} is not a table in the scene")
        node = nxt
    node[parts[-1]] = value


def point_data(base: dict[str, Any], values: dict[str, float | int]) -> dict[str, Any]:
    """The scene dict of a point: ``base`` (as parsed from the base TOML) with ``values`` set
    (scene fields first, then ``froude``, then ``revolutions``; module docstring)."""
    data = copy.deepcopy(base)
    for key, value in values.items():
        if key not in DERIVED_KEYS:
            _set(data, key, float(value) if field_kind(key) == "float" else value)
    if "froude" in values:
        fr = float(values["froude"])
        if fr < 0:
            raise VaryError(f"--vary: froude = {fr} (allowed: >= 0)")
        drum = data.get("drum") or {}
        radius, gravity = drum.get("radius"), data.get("gravity", 9.81)
        if not isinstance(radius, int | float) or radius <= 0:
            raise VaryError("--vary froude: the scene has no drum.radius > 0")
        if not isinstance(gravity, int | float) or gravity <= 0:
            raise VaryError("--vary froude: needs gravity > 0 (Fr = Omega^2 R / g)")
        base_omega = float(drum.get("omega", 0.0))
        sign = -1.0 if base_omega < 0 else 1.0
        _set(data, "drum.omega", sign * math.sqrt(fr * gravity / radius))
    if "revolutions" in values:
        turns = float(values["revolutions"])
        omega = float((data.get("drum") or {}).get("omega", 0.0))
        if turns <= 0:
            raise VaryError(f"--vary: revolutions = {turns} (allowed: > 0)")
        if omega == 0.0:
            raise VaryError("--vary revolutions: the drum does not turn (drum.omega = 0)")
        run = data.setdefault("run", {})
        run.pop("steps", None)
        run["duration"] = turns * 2.0 * math.pi / abs(omega)
    return data


def point_scene(base: dict[str, Any], point: Point, label: str) -> tuple[dict[str, Any], Scene]:
    """The point's scene dict and validated :class:`Scene`; an invalid point is a one-line
    :class:`VaryError` naming the point and the field."""
    data = point_data(base, point.values)
    try:
        scene = scene_from_dict(data, label=label)
    except SceneError as exc:
        shown = ", ".join(f"{k}={v}" for k, v in point.values.items())
        raise VaryError(f"--vary: point {point.name} ({shown}): {exc.field}: "
                        f"{exc.problem}") from None
    return data, scene


def _wall_off(scene: Scene) -> tuple[str, str] | None:
    if scene.drum.wall == "none":
        return "drum.wall = 'none': the drum has no wall", "drum.wall = 'smooth' or 'rough'"
    return None


def _damping_off(scene: Scene) -> tuple[str, str] | None:
    if scene.effects.damping is False:
        return "effects.damping = false switches damping off", "effects.damping = true"
    return None


def _normal_damping_off(scene: Scene) -> tuple[str, str] | None:
    if (off := _damping_off(scene)) is not None:
        return off
    if scene.contact.gamma_n == 0:
        return ("contact.gamma_n = 0: the normal dashpot is off, at the wall too",
                "contact.gamma_n > 0")
    return None


def _friction_off(scene: Scene, gamma_s: float, mu: float, table: str
                  ) -> tuple[str, str] | None:
    if scene.contact.law == "linear":
        return ("contact.law = 'linear' has no tangential force",
                "contact.law = 'paper', 'lammps' or 'liggghts'")
    if scene.effects.friction is False:
        return "effects.friction = false switches friction off", "effects.friction = true"
    if mu == 0:
        return f"{table}.mu = 0: no tangential force", f"{table}.mu > 0"
    if gamma_s == 0:
        return f"{table}.gamma_s = 0: no tangential force", f"{table}.gamma_s > 0"
    return None


def _grain_friction_off(scene: Scene) -> tuple[str, str] | None:
    c = scene.contact
    return _friction_off(scene, c.gamma_s, c.mu, "contact")


def _wall_friction_off(scene: Scene) -> tuple[str, str] | None:
    if (off := _wall_off(scene)) is not None:
        return off
    wc = scene.drum.wall_contact
    assert wc is not None
    return _friction_off(scene, wc.gamma_s, wc.mu, "drum.wall_contact")


def _bonds_off(scene: Scene) -> tuple[str, str] | None:
    if scene.grains.model == "clumps" and scene.grains.clump_body == "rigid":
        return ("grains.clump_body = 'rigid': rigid grains have no springs",
                "grains.clump_body = 'springs'")
    return None


def _bond_damping_off(scene: Scene) -> tuple[str, str] | None:
    return _bonds_off(scene) or _damping_off(scene)


def _gravity_off(scene: Scene) -> tuple[str, str] | None:
    if scene.effects.gravity is False:
        return "effects.gravity = false switches gravity off", "effects.gravity = true"
    return None


def _rotation_off(scene: Scene) -> tuple[str, str] | None:
    if scene.drum.wall == "none":
        return "drum.wall = 'none': there is no wall to turn", "drum.wall = 'smooth' or 'rough'"
    return None


def _wall(e: Any) -> bool:
    return bool(e.has("smooth_wall") or e.has("rough_wall"))


#: The scene fields that are parameters of one effect (:func:`drumgen.model.effects.
#: active_effects`): whether the effect is on for a scene (its effects, the scene), and, for a
#: scene without it, why it is off and which field switches it on.
EFFECT_KEYS: dict[str, tuple[Any, Any]] = {
    "gravity": (lambda e, s: e.has("gravity"), _gravity_off),
    "drum.omega": (lambda e, s: e.has("drum_rotation"), _rotation_off),
    "froude": (lambda e, s: e.has("drum_rotation"), _rotation_off),
    "contact.gamma_n": (lambda e, s: e.has("normal_damping"), _damping_off),
    "contact.gamma_s": (lambda e, s: e.has("tangential_force"), _grain_friction_off),
    "contact.mu": (lambda e, s: e.has("tangential_force"), _grain_friction_off),
    "drum.wall_contact.youngs": (lambda e, s: _wall(e), _wall_off),
    "drum.wall_contact.gamma_n": (lambda e, s: _wall(e) and e.has("normal_damping"),
                                  lambda s: _wall_off(s) or _normal_damping_off(s)),
    "drum.wall_contact.gamma_s": (lambda e, s: e.has("wall_tangential_force"),
                                  _wall_friction_off),
    "drum.wall_contact.mu": (lambda e, s: e.has("wall_tangential_force"), _wall_friction_off),
    "bonds.alpha": (lambda e, s: e.has("bonds"), _bonds_off),
    "bonds.gamma_sp": (lambda e, s: e.has("bond_damping"), _bond_damping_off),
}


def switched_off(key: str, scene: Scene) -> tuple[str, str] | None:
    """Why ``key`` changes nothing simulated in ``scene`` (the effect it is a parameter of is
    switched off) and which scene field switches that effect on; None if it acts (or is no
    effect's parameter)."""
    entry = EFFECT_KEYS.get(key)
    if entry is None:
        return None
    acts, why_off = entry
    if acts(active_effects(scene), scene):
        return None
    return why_off(scene)


def check_changes(base: Scene, axes: Sequence[Axis], pts: Sequence[Point],
                  scenes: Sequence[Scene]) -> None:
    """Refuse a ``--vary`` key that changes nothing for this scene: one in an optional table
    the base scene lacks (``settle.duration`` without ``[settle]``), a parameter of an effect
    that no point's scene has on (:func:`switched_off`: ``contact.mu`` with ``contact.gamma_s
    = 0``, ``bonds.alpha`` of rigid clumps, ``drum.wall_contact.mu`` without a wall, ...), or
    values that give two points the same scene."""
    varied = {k for ax in axes for k in ax.keys}
    for ax in axes:
        for key in ax.keys:
            table = key.split(".", 1)[0]
            if table in OPTIONAL_TABLES and "." in key and getattr(base, table, None) is None:
                raise VaryError(f"--vary {ax.spec}: {key!r} changes nothing for this scene (it "
                                f"has no [{table}] table; add one to the scene to vary it)")
            if key == "gravity" and "froude" in varied:
                continue  # g turns Fr into the drum's rate
            if key == "drum.omega" and "revolutions" in varied:
                continue  # the rate sets the run's duration
            offs = [switched_off(key, sc) for sc in scenes]
            if offs and all(o is not None for o in offs):
                why, switch = offs[0]  # type: ignore[misc]
                raise VaryError(f"--vary {ax.spec}: {key!r} changes nothing simulated for this "
                                f"scene ({why}; {switch} switches it on)")
    seen: dict[str, Point] = {}
    for p, sc in zip(pts, scenes, strict=True):
        sha = sc.sha256()
        if sha in seen:
            raise VaryError(f"--vary: points {seen[sha].name} and {p.name} are the same scene "
                            "(the values varied change nothing for it)")
        seen[sha] = p


def needs_own_start(point: Point) -> bool:
    """Whether the point changes the packing (:data:`GEOMETRY_KEYS`) and so cannot share the
    base scene's settled start."""
    return any(k == g or k.startswith(g) for k in point.values for g in GEOMETRY_KEYS)
