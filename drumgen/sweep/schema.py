"""The schema of a sweep's plan (``sweep.json``), with pydantic like the scenes' schema, so a
damaged or hand-edited plan is one line naming the key instead of a traceback in ``status``,
``--resume`` or ``collect``.

Keys beyond these are kept (later versions add some); the ones here must have their types.
Paths inside the plan are relative to the sweep folder and may not leave it.
"""

from __future__ import annotations

import math
from pathlib import PurePosixPath
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from drumgen.core.errors import DrumgenError
from drumgen.core.messages import escape

#: Names of points: they become file names.
POINT_NAME = r"^[A-Za-z0-9_.+-]{1,200}$"

Count = Annotated[int, Field(ge=0, lt=2**63)]


def _inside(path: str) -> str:
    p = PurePosixPath(path)
    if not path or p.is_absolute() or ".." in p.parts or "\\" in path or "\x00" in path:
        raise ValueError(f"{path!r} is not a path inside the sweep folder")
    return path


class _Model(BaseModel):
    model_config = ConfigDict(extra="allow", strict=True, frozen=True)


class PlanPoint(_Model):
    """One point of the plan."""

    index: Count
    name: Annotated[str, Field(pattern=POINT_NAME)]
    values: dict[str, float | int | bool | str]
    scene: str
    dir: str
    start: str
    wall_types: list[Annotated[int, Field(ge=0, lt=2**31)]]
    particles: Count
    steps: Annotated[int, Field(gt=0, lt=2**63)]
    dt_s: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    omega_rad_per_s: Annotated[float, Field(allow_inf_nan=False)]
    froude: float | None = None
    sha256: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]

    @field_validator("scene", "dir", "start")
    @classmethod
    def _relative(cls, v: str) -> str:
        return _inside(v)

    @field_validator("froude")
    @classmethod
    def _froude(cls, v: float | None) -> float | None:
        if v is not None and (math.isnan(v) or v < 0):
            raise ValueError(f"{v} (allowed: a number >= 0, inf without gravity)")
        return v


class SweepPlan(_Model):
    """``sweep.json`` (see :mod:`drumgen.sweep_plan`)."""

    kind: str
    format: int
    base_scene: str
    base_sha256: str
    scene_name: str
    engine: str
    ranks: Annotated[int, Field(ge=1, le=1_000_000)]
    vary: list[str]
    created: str
    points: Annotated[list[PlanPoint], Field(min_length=1)]

    @field_validator("base_scene")
    @classmethod
    def _relative(cls, v: str) -> str:
        return _inside(v)

    @field_validator("points")
    @classmethod
    def _unique(cls, v: list[PlanPoint]) -> list[PlanPoint]:
        names = [p.name for p in v]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise ValueError(f"point name {dup!r} appears twice")
        return v


def check_plan(data: Any, label: str) -> None:
    """Validate ``data`` (the parsed ``sweep.json``) or raise :class:`DrumgenError`:
    ``FILE: KEY: what is wrong``."""
    try:
        SweepPlan.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err["loc"])
        loc = loc.lstrip(".") or "(plan)"
        msg = err["msg"].removeprefix("Value error, ")
        given = err.get("input")
        shown = repr(given) if not isinstance(given, dict | list) else type(given).__name__
        if len(shown) > 60:
            shown = shown[:57] + "..."
        problem = msg if err["type"] == "missing" else f"{msg} (got {shown})"
        raise DrumgenError(f"{label}: {escape(loc)}: {escape(problem)}") from None
    except RecursionError:
        raise DrumgenError(f"{label}: nested too deeply") from None
