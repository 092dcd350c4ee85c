"""The report's figure of Θ against Π_S (validation/paper/rate_group_figure.py): it draws the
committed runs and sweeps it says it draws, each at its own rate group."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pandas as pd

PAPER = Path(__file__).resolve().parents[2] / "validation" / "paper"
#: float64 round-off of a product of four numbers and a quotient (a few ulps, with margin)
ROUND_OFF = 1e-14


def _load(name: str):  # type: ignore[no-untyped-def]
    sys.path.insert(0, str(PAPER))
    spec = importlib.util.spec_from_file_location(name, PAPER / f"{name}.py")
    assert spec is not None
    assert spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_labelled_points_are_the_complete_runs_with_friction() -> None:
    fig = _load("rate_group_figure")
    table = pd.read_csv(fig.TABLE)
    pts = fig.labelled_points(table)
    expected = table[(table["mu"] > 0) & table["theta_deg"].notna()]
    assert list(pts["label"]) == list(expected["name"])
    # E1 and E2 run the pilot drum, E3 the full-size one (the study file's sizes)
    for label, size in zip(pts["label"], pts["size"], strict=True):
        assert size == ("full" if label.startswith("e3-") else "pilot"), label
    rough = expected["wall"].str.startswith("rough")
    assert list(pts["wall"]) == ["rough" if r else "smooth" for r in rough]


def test_sweep_points_stand_at_their_own_pi_s() -> None:
    fig = _load("rate_group_figure")
    for label, folder in fig.SWEEPS:
        pts = fig.sweep_points(label, folder)
        table = pd.read_csv(folder / "sweep.csv")
        assert len(pts) == len(table)
        scene = fig.load_scene(next((folder / "points").glob("*/scene.toml")))
        # Π_S = γ_S |Ω| R_drum / g from the table's own Ω and the preset's γ_S
        pi_s = (scene.contact.gamma_s * table["omega_rad_per_s"].abs() * scene.drum.radius
                / scene.gravity)
        for got, want in zip(pts["pi_s"], pi_s, strict=True):
            assert math.isclose(got, want, rel_tol=1e-9), (got, want)  # the table's %.10g Ω
        assert set(pts["size"]) == {label}


def test_paper_ranges_and_the_drawn_file(tmp_path: Path) -> None:
    report = _load("report")
    fig = _load("rate_group_figure")
    ranges = report.paper_pi_s_ranges(report.mapping()["models"]["spheres"])
    rad, rev = ranges["rad/s"], ranges["rev/s"]
    # the paper's Ω spans 0.002 … 0.1 (a factor 50); rev/s is 2π times rad/s (Π_S ∝ |Ω|)
    assert math.isclose(rad[1] / rad[0], 50.0, rel_tol=ROUND_OFF)
    assert math.isclose(rev[0] / rad[0], 2.0 * math.pi, rel_tol=ROUND_OFF)
    out = fig.draw(ranges, tmp_path / "theta_pi_s.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
