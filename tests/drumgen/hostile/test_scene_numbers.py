"""Hostile numbers and sizes in a scene: each is refused by `drumgen scene validate` with exit 2,
one line naming the file and the field, and nothing written; the same scenes are refused by
`run`, `deck`, `explain` and `sweep` (which would otherwise overflow, divide by zero, never end
or write absurd decks)."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers.cli import DELETE, assert_refused, folder_state, scene_with, write_scene

NO_SETTLE = {"settle": DELETE}

#: (changes to the preset, the field the message names, preset)
CASES: list[tuple[dict, str, str]] = [
    ({"drum.radius": 1e308}, "drum.radius", "small"),
    ({"drum.radius": 1e-300}, "drum.radius", "small"),
    ({"drum.radius": 5e-5}, "drum.radius", "small"),
    ({"drum.radius": 1000.0}, "drum.radius", "small"),
    ({"drum.radius": 5e-324}, "drum.radius", "small"),
    ({"drum.omega": 1e200}, "drum.omega", "small"),
    ({"drum.omega": -1e200}, "drum.omega", "small"),
    ({"drum.omega": 1e3}, "drum.omega", "small"),
    ({"drum.omega": 1e308}, "drum.omega", "small"),
    ({"run.duration": 1e308}, "run.duration", "small"),
    ({"run.duration": 1e4}, "run.duration", "small"),
    ({"run.dt": 1e-300}, "run.dt", "small"),
    ({"run.dt": 5e-324}, "run.dt", "small"),
    ({"run.dt": 1e-13}, "run.dt", "small"),
    ({"run.dt": 2.0}, "run.dt", "small"),
    ({"run.duration": DELETE, "run.steps": 2**31}, "run.steps", "small"),
    ({"run.duration": DELETE, "run.steps": 2**62}, "run.steps", "small"),
    ({"run.checkpoint_every": 2**40}, "run.checkpoint_every", "small"),
    ({"run.skin": 1.0}, "run.skin", "small"),
    ({"run.skin": 1e308}, "run.skin", "small"),
    ({"grains.radius_mean": 1e-300}, "grains.radius", "small"),
    ({"grains.radius_mean": 10.0}, "grains.radius_mean", "small"),
    ({"grains.radius_sd": 0.000999}, "grains.radius", "small"),
    ({"grains.radius_truncate_sd": 1e300}, "grains.radius_truncate_sd", "small"),
    ({"grains.radius_truncate_sd": 9.9, "grains.radius_sd": 0.0001}, "grains.radius_sd",
     "small"),
    ({"grains.density": 1e308}, "grains.density", "small"),
    ({"grains.density": 1e-300}, "grains.density", "small"),
    ({"grains.count": 100_000}, "grains.count", "small"),
    ({"grains.count": 10**7}, "grains.count", "small"),
    ({"grains.count": 2**62}, "grains.count", "small"),
    ({"grains.count": 850}, "grains.count", "small"),
    ({"grains.count": 200, "grains.radius_sd": 0.0002}, "grains.count", "small"),
    ({"contact.youngs": 1e308}, "contact.youngs", "small"),
    ({"contact.youngs": 1e14}, "contact.youngs", "small"),
    ({"contact.youngs": 1e-300}, "contact.youngs", "small"),
    ({"contact.gamma_n": 1e308}, "contact.gamma_n", "small"),
    ({"contact.gamma_n": 1e11}, "contact.gamma_n", "small"),
    ({"contact.gamma_s": 1e308}, "contact.gamma_s", "small"),
    ({"contact.mu": 1e308}, "contact.mu", "small"),
    ({"drum.wall_contact.youngs": 1e308}, "drum.wall_contact.youngs", "small"),
    ({"drum.wall_contact.gamma_n": 1e308}, "drum.wall_contact.gamma_n", "small"),
    ({"drum.wall_contact.gamma_s": 1e300}, "drum.wall_contact.gamma_s", "small"),
    ({"drum.wall_contact.mu": 1e300}, "drum.wall_contact.mu", "small"),
    ({"gravity": 1e5}, "gravity", "small"),
    ({"gravity": 1e308}, "gravity", "small"),
    ({"settle.dt": 1e-300}, "settle.dt", "small"),
    ({"settle.duration": 1e308}, "settle.duration", "small"),
    ({"settle.duration": 1e5}, "settle.duration", "small"),
    ({"outputs.dump_every": 2**40}, "outputs.dump_every", "small"),
    ({"outputs.thermo_every": 2**40}, "outputs.thermo_every", "small"),
    ({"engines.liggghts.damping_ref_overlap": 5e-324}, "damping_ref_overlap", "small"),
    ({"engines.liggghts.damping_ref_overlap": 1.0}, "damping_ref_overlap", "small"),
    ({"seed": 2**64}, "seed", "small"),
    ({"drum.radius": float("nan")}, "drum.radius", "small"),
    ({"drum.radius": float("inf")}, "drum.radius", "small"),
    ({"contact.youngs": float("-inf")}, "contact.youngs", "small"),
    ({"run.dt": "2e-6"}, "run.dt", "small"),
    ({"grains.count": 200.5}, "grains.count", "small"),
    ({"grains.count": True}, "grains.count", "small"),
    ({"grains.explicit": [], "grains.count": DELETE}, "grains.explicit", "small"),
    ({"grains.count": DELETE, "grains.explicit": [{"x": 1e308, "y": 0.0, "radius": 0.001}]},
     "grains.explicit[0]", "small"),
    ({"grains.count": DELETE, "grains.explicit": [{"x": 0.0, "y": -0.02, "radius": 1e-300}]},
     "grains.explicit[0].radius", "small"),
    ({"grains.count": DELETE, "grains.explicit": [{"x": 0.0, "y": -0.02, "radius": 0.001,
                                                   "vx": 1e308}]},
     "grains.explicit[0].vx", "small"),
    ({"grains.count": DELETE, "grains.explicit": [{"x": 0.0, "y": -0.02, "radius": 0.001,
                                                   "omega": 1e308}]},
     "grains.explicit[0].omega", "small"),
    ({"grains.count": DELETE, "grains.explicit": [{"x": 0.0, "y": -0.02, "radius": 0.001,
                                                   "angle": 1e300}]},
     "grains.explicit[0].angle", "small"),
    ({"grains.count": DELETE, "grains.explicit": [{"x": 0.0, "y": -0.02, "radius": 0.001},
                                                  {"x": 0.0, "y": -0.02, "radius": 1e-5}]},
     "grains.explicit", "small"),
    ({"drum.wall_sphere_radius": 1e-300}, "drum.wall_sphere_radius", "poeschel1995-clumps"),
    ({"drum.wall_sphere_radius": 1e308}, "drum.wall_sphere_radius", "poeschel1995-clumps"),
    ({"drum.wall_sphere_spacing": 1e-300}, "drum.wall_sphere_spacing", "poeschel1995-clumps"),
    ({"drum.wall_sphere_spacing": 0.01}, "drum.wall_sphere_spacing", "poeschel1995-clumps"),
    ({"grains.side_mean": 1e308}, "grains.side_mean", "poeschel1995-clumps"),
    ({"grains.side_mean": 1e-300}, "grains.side", "poeschel1995-clumps"),
    ({"grains.side_to_radius": 1e308}, "grains.side_to_radius", "poeschel1995-clumps"),
    ({"grains.side_truncate_sd": 1e300}, "grains.side_truncate_sd", "poeschel1995-clumps"),
    ({"bonds.alpha": 1e308}, "bonds.alpha", "poeschel1995-clumps"),
    ({"bonds.gamma_sp": 1e308}, "bonds.gamma_sp", "poeschel1995-clumps"),
    ({"grains.count": 10**6}, "grains.count", "poeschel1995-clumps"),
    ({"grains.shape_2d": "disc", "grains.thickness": 1e308}, "grains.thickness", "small"),
    ({"grains.shape_2d": "disc", "grains.thickness": 1e-300}, "grains.thickness", "small"),
    ({"drum.omega": -250.0}, "drum.omega", "small"),
]


def _ids() -> list[str]:
    out = []
    for changes, _field, preset in CASES:
        text = ",".join(f"{k}={v!r}"[:40] for k, v in changes.items() if v is not DELETE)
        out.append(f"{preset}:{text}")
    return out


@pytest.mark.parametrize(("changes", "field", "preset"), CASES, ids=_ids())
def test_validate_refuses(changes: dict, field: str, preset: str, cli, work: Path) -> None:
    path = write_scene(work / "hostile.toml", scene_with(changes, preset))
    before = folder_state(work.parent)
    res = cli("scene", "validate", path.name)
    assert_refused(res, "hostile.toml:", field)
    assert "<scene>" not in res.err
    assert folder_state(work.parent) == before


#: Cases each verb must refuse just as `validate` does (before any output exists).
VERBS = {
    "explain": lambda p: ["scene", "explain", p],
    "deck-lammps": lambda p: ["deck", p, "--engine", "lammps", "--out", "deck"],
    "deck-liggghts": lambda p: ["deck", p, "--engine", "liggghts", "--out", "deck"],
    "deck-job": lambda p: ["deck", p, "--engine", "lammps", "--out", "deck", "--job", "slurm"],
    "run-reference": lambda p: ["run", p, "--engine", "reference", "--out", "run"],
    "run-lammps": lambda p: ["run", p, "--engine", "lammps", "--out", "run"],
    "sweep": lambda p: ["sweep", p, "--vary", "drum.omega=-1,-2", "--out", "sw"],
}
VERB_CASES = [
    ({"drum.radius": 1e308}, "drum.radius"),
    ({"drum.omega": 1e200}, "drum.omega"),
    ({"run.duration": 1e308}, "run.duration"),
    ({"grains.radius_mean": 1e-300}, "grains.radius"),
    ({"engines.liggghts.damping_ref_overlap": 5e-324}, "damping_ref_overlap"),
    ({"contact.youngs": 1e308}, "contact.youngs"),
    ({"contact.gamma_n": 1e308}, "contact.gamma_n"),
    ({"grains.count": 200, "grains.radius_sd": 0.0002}, "grains.count"),
]


@pytest.mark.parametrize("verb", list(VERBS))
@pytest.mark.parametrize(("changes", "field"), VERB_CASES,
                         ids=[next(iter(c)) for c, _ in VERB_CASES])
def test_every_verb_refuses_what_validate_refuses(verb: str, changes: dict, field: str, cli,
                                                  work: Path) -> None:
    path = write_scene(work / "hostile.toml", scene_with({**changes, **NO_SETTLE}))
    before = folder_state(work.parent)
    res = cli(*VERBS[verb](path.name))
    assert_refused(res, "hostile.toml:", field)
    assert folder_state(work.parent) == before


def test_sweep_vary_refuses_an_overflowing_value(cli, work: Path) -> None:
    path = write_scene(work / "s.toml", scene_with(NO_SETTLE))
    before = folder_state(work.parent)
    res = cli("sweep", path.name, "--vary", "drum.radius=1e308", "--out", "sw")
    assert_refused(res, "drum.radius")
    assert folder_state(work.parent) == before
