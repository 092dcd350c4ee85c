"""Which per-atom columns a scene's dumps carry (one rule for every engine).

Always ``id type radius mass x y z`` (plus ``mol`` for clumps), then the columns the scene's
observables need (:data:`drumgen.scene.OBSERVABLE_COLUMNS`), then ``outputs.columns``, in
the canonical order of :data:`CANONICAL_ORDER`. Nothing the scene did not ask for is dumped.
"""

from __future__ import annotations

from drumgen.scene import ALWAYS_COLUMNS, EXTRA_COLUMNS, OBSERVABLE_COLUMNS, Scene

CANONICAL_ORDER: tuple[str, ...] = ("id", "type", "mol", "radius", "mass", "x", "y", "z",
                                    *EXTRA_COLUMNS)


def dump_columns(scene: Scene, extra: tuple[str, ...] = ()) -> list[str]:
    """The dump columns of ``scene`` (plus ``extra``, e.g. forces for cross-validation)."""
    wanted = set(ALWAYS_COLUMNS)
    if scene.grains.model == "clumps":
        wanted.add("mol")
    for name in scene.outputs.observables:
        wanted |= set(OBSERVABLE_COLUMNS[name])
    wanted |= set(scene.outputs.columns)
    wanted |= set(extra)
    unknown = wanted - set(CANONICAL_ORDER)
    if unknown:
        raise ValueError(f"unknown dump columns {sorted(unknown)}")
    return [c for c in CANONICAL_ORDER if c in wanted]
