"""Reading a scene: TOML in, a validated :class:`~drumgen.scene.schema.Scene` out, or one
:class:`~drumgen.core.errors.SceneError` of the form ``FILE: FIELD: what is wrong (what is
allowed)``.

The physics checks (the hydrostatic overlap at the bottom of the bed) need the derived
quantities of :mod:`drumgen.scene.derived`, which in turn read the schema: they run here, after
pydantic's field validation.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from drumgen.core.errors import SceneError
from drumgen.core.input_files import (
    MAX_KEY_PARTS,
    MAX_SCENE_BYTES,
    InputFileError,
    long_dotted_key,
    read_regular,
)
from drumgen.core.messages import escape, fmt
from drumgen.scene.bounds import BoundError
from drumgen.scene.derived import hydrostatic_overlap_ratio
from drumgen.scene.schema import MAX_HYDROSTATIC_OVERLAP, Scene, _FieldError


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file. Raises :class:`SceneError` with a one-line message."""
    path = Path(path)
    label = escape(str(path))
    try:
        raw = read_regular(path, MAX_SCENE_BYTES, "TOML scene file")
    except InputFileError as exc:
        problem = str(exc).removeprefix(f"{label}: ")
        raise SceneError(label, "(file)", problem) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SceneError(label, "(file)", "not UTF-8 text (a TOML scene file)") from None
    line = long_dotted_key(text)
    if line is not None:
        raise SceneError(label, "(file)", f"line {line}: a dotted key of more than "
                         f"{MAX_KEY_PARTS} parts (a scene's keys have at most 3)")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = escape(str(exc).splitlines()[0])
        raise SceneError(label, "(file)", f"not valid TOML: {msg}") from None
    except RecursionError:
        raise SceneError(label, "(file)", "nested too deeply (arrays or tables inside each "
                         "other beyond the parser's limit)") from None
    return scene_from_dict(data, label=label)


def scene_from_dict(data: dict[str, Any], *, label: str = "<scene>") -> Scene:
    """Validate a scene given as a dict (as parsed from TOML)."""
    try:
        scene = Scene.model_validate(data)
    except ValidationError as exc:
        field, problem = _first_problem(exc, data)
        field = escape(field)
        if len(field) > 120:  # a hostile key of any length: its start names it
            field = field[:117] + "..."
        raise SceneError(label, field, escape(problem)) from None
    except RecursionError:
        raise SceneError(label, "(scene)", "nested too deeply") from None
    _physics_checks(scene, label)
    return scene


def _physics_checks(scene: Scene, label: str) -> None:
    """Checks that need derived quantities (after pydantic's field validation)."""
    ratio = hydrostatic_overlap_ratio(scene)
    if ratio > MAX_HYDROSTATIC_OVERLAP:
        raise SceneError(
            label,
            "contact.youngs",
            f"{scene.contact.youngs:g} is too soft: the hydrostatic overlap at the bottom of the "
            f"bed is {ratio:.3f} R (allowed: at most {MAX_HYDROSTATIC_OVERLAP} R)",
        )


def _first_problem(exc: ValidationError, data: dict[str, Any]) -> tuple[str, str]:
    err = exc.errors(include_url=False)[0]
    loc = [str(p) if not isinstance(p, int) else f"[{p}]" for p in err["loc"]]
    # pydantic puts the tag of a Literal/union into the location; drop non-field parts.
    loc = [p for p in loc if not p.startswith(("literal[", "function-after", "constrained"))]
    field = ".".join(loc).replace(".[", "[")
    etype = err["type"]
    ctx = err.get("ctx") or {}
    given = err.get("input")
    if etype == "value_error":
        inner = ctx.get("error")
        if isinstance(inner, _FieldError | BoundError):
            prefix = field + "." if field else ""
            return prefix + inner.field, inner.problem
        return field or "(scene)", str(inner)
    if etype == "extra_forbidden":
        parent = _model_at(loc[:-1])
        allowed = ", ".join(parent.model_fields) if parent else "see docs/scene.md"
        return field, f"unknown key (allowed: {allowed})"
    if etype == "missing":
        return field, "missing (required; see docs/scene.md)"
    msg = err["msg"]
    shown = _show(given)
    return field, f"{msg.lower().rstrip('.')} (got {shown})"


def _show(value: Any) -> str:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return fmt(value)
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _model_at(loc: list[str]) -> type[BaseModel] | None:
    model: type[BaseModel] = Scene
    for part in loc:
        if part.startswith("["):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        ann = field.annotation
        found = _find_model(ann)
        if found is None:
            return None
        model = found
    return model


def _find_model(ann: Any) -> type[BaseModel] | None:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for arg in getattr(ann, "__args__", ()) or ():
        found = _find_model(arg)
        if found is not None:
            return found
    return None
