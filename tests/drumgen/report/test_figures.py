"""The comparison report's figures: quantities with units, the signed velocity on a diverging
scale symmetric about 0."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import QuadMesh

from drumgen.observables.plots import CMAP_SIGNED, QUANTITIES
from drumgen.report import figures


def _spacetime(seed: int) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.repeat(np.arange(20) * 0.05, 8)
    s = np.tile((np.arange(8) - 3.5) * 2e-3, 20)
    v = -np.abs(rng.normal(0.1, 0.05, t.size))
    v[3] = np.nan  # an empty bin
    return pd.DataFrame({"step": np.arange(t.size), "time_s": t, "s_m": s,
                         "speed_m_per_s": np.abs(v), "velocity_s_m_per_s": v})


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[plt.Figure]:
    """The figures the report functions hand to save (kept open for inspection)."""
    got: list[plt.Figure] = []
    monkeypatch.setattr(figures, "save", lambda fig, path: got.append(fig))
    return got


def test_the_spacetime_panels_share_one_symmetric_diverging_scale(tmp_path: Path,
                                                                  drawn: list) -> None:
    tables = {"lammps": _spacetime(1), "reference-lammps-law": _spacetime(2)}
    assert figures.spacetime_grid(tables, tmp_path / "s.png") == tmp_path / "s.png"
    (fig,) = drawn
    panels = [ax for ax in fig.axes if ax.get_title(loc="left")]  # not the colour bar
    meshes = [c for ax in panels for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 2
    for mesh in meshes:
        lo, hi = mesh.get_clim()
        assert lo == -hi > -np.inf
        assert mesh.get_cmap().name == CMAP_SIGNED
    assert {m.get_clim() for m in meshes} == {meshes[0].get_clim()}
    labels = {ax.get_xlabel() for ax in fig.axes} | {ax.get_ylabel() for ax in fig.axes}
    assert QUANTITIES["time_s"] in labels
    assert any("m/s" in label for label in labels)
    plt.close(fig)


def test_theta_series_names_its_quantity_and_unit(tmp_path: Path, drawn: list) -> None:
    series = {"lammps": pd.DataFrame({"time_s": [0.0, 1.0, 2.0], "theta_deg": [0.0, 20.0, 22.0]})}
    figures.theta_series(series, tmp_path / "t.png")
    (fig,) = drawn
    ax = fig.axes[0]
    assert ax.get_ylabel() == QUANTITIES["theta_deg"]
    assert ax.get_xlabel() == QUANTITIES["time_s"]
    plt.close(fig)
