"""The scene: the single description of a run (TOML in, typed and validated objects out).

- :mod:`drumgen.scene.schema`: the typed, validated fields (SI units) and the TOML writer;
- :mod:`drumgen.scene.loading`: reading a TOML file or a dict into a validated scene;
- :mod:`drumgen.scene.derived`: quantities computed from a scene (masses, Froude number,
  hydrostatic overlap), pure functions in SI units;
- :mod:`drumgen.scene.presets`: the preset scene files.

Library use::

    from drumgen.scene import load_scene
    scene = load_scene("small.toml")
    scene.drum.radius, scene.run.dt
"""

from drumgen.scene.loading import load_scene, scene_from_dict
from drumgen.scene.schema import (
    ALWAYS_COLUMNS,
    EXTRA_COLUMNS,
    MAX_AREA_FRACTION,
    MAX_HYDROSTATIC_OVERLAP,
    NAME_PATTERN,
    OBSERVABLE_COLUMNS,
    OBSERVABLE_NAMES,
    Bonds,
    Contact,
    ContactParams,
    Drum,
    Effects,
    Engines,
    ExplicitGrain,
    Grains,
    LammpsOptions,
    LiggghtsOptions,
    NonNegativeFloat,
    Outputs,
    PositiveFloat,
    Run,
    Scene,
    Settle,
    dump_toml,
)

__all__ = [
    "ALWAYS_COLUMNS",
    "EXTRA_COLUMNS",
    "MAX_AREA_FRACTION",
    "MAX_HYDROSTATIC_OVERLAP",
    "NAME_PATTERN",
    "OBSERVABLE_COLUMNS",
    "OBSERVABLE_NAMES",
    "Bonds",
    "Contact",
    "ContactParams",
    "Drum",
    "Effects",
    "Engines",
    "ExplicitGrain",
    "Grains",
    "LammpsOptions",
    "LiggghtsOptions",
    "NonNegativeFloat",
    "Outputs",
    "PositiveFloat",
    "Run",
    "Scene",
    "Settle",
    "dump_toml",
    "load_scene",
    "scene_from_dict",
]
