"""The registry: names agree with the scene schema, and REQUIRED_COLUMNS is minimal (each
observable runs on dumps with exactly the base columns plus its own) and exact (dropping
any one of its columns breaks it: an error or a NaN where there was a number)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.core.errors import DrumgenError
from drumgen.dumps import Frame
from drumgen.observables import NAMES, REQUIRED_COLUMNS, compute, make, required_columns
from drumgen.scene import schema as scene_mod

BASE = ("id", "type", "radius", "mass", "x", "y", "z")


def test_names_match_the_scene_schema():
    assert NAMES == scene_mod.OBSERVABLE_NAMES
    assert tuple(REQUIRED_COLUMNS) == NAMES
    assert REQUIRED_COLUMNS == scene_mod.OBSERVABLE_COLUMNS  # the table the decks read
    extra = set(scene_mod.EXTRA_COLUMNS)
    for name, cols in REQUIRED_COLUMNS.items():
        assert isinstance(cols, frozenset)
        assert cols <= extra, name


def test_unknown_name_is_a_one_line_error():
    with pytest.raises(DrumgenError, match="'thetta' unknown"):
        make("thetta")
    with pytest.raises(DrumgenError):
        required_columns(["theta", "nope"])
    assert required_columns(["theta", "kinetic_energy"]) == {"vx", "vy", "omegaz"}


def bed_frames(synth, columns):
    """Six frames of a tilted, rigidly rotating bed with overlapping contacts, restricted to
    ``columns``."""
    omega = 0.5
    x, y = synth.hex_bed(-0.006, spacing=2 * synth.R_GRAIN * (1 - 1e-3))
    frames = []
    for k in range(6):
        xr, yr = synth.rotate(x, y, math.radians(20.0 + 0.5 * k))
        f = synth.make_frame(100 * k, xr, yr, vx=-omega * yr, vy=omega * xr,
                             omegaz=np.full(x.size, omega))
        frames.append(Frame(f.step, {c: f[c] for c in f.columns if c in columns}, f.box))
    return frames


def numbers(obs):
    """The observable's numeric output columns -> whether each has a finite value (for
    avalanches: its Θ/v̄ series, the events table of a bed without avalanches is empty)."""
    df = getattr(obs, "series_table", obs.result)
    out = {}
    for c in df.columns:
        if c in ("step", "time_s") or df[c].dtype == bool:
            continue
        vals = np.asarray(df[c], dtype=float)
        out[c] = bool(np.isfinite(vals).any())
    return out


@pytest.mark.parametrize("name", NAMES)
def test_required_columns_are_minimal_and_exact(synth, name):
    ctx = synth.context(0.5)
    cols = set(BASE) | REQUIRED_COLUMNS[name]
    obs = compute(bed_frames(synth, cols), ctx, [name])[name]
    have = numbers(obs)
    assert any(have.values()), f"{name}: no finite output with its required columns"
    for drop in sorted(REQUIRED_COLUMNS[name]):
        less, error = without(synth, ctx, cols - {drop}, name)
        if less is None:
            assert drop in error  # the error names the missing column
            continue
        lost = [c for c, ok in numbers(less).items() if have.get(c) and not ok]
        assert lost, f"{name} still works without {drop!r}: not required"


def without(synth, ctx, cols, name):
    """(observable, "") when it runs on frames with ``cols``, else (None, the error)."""
    try:
        return compute(bed_frames(synth, cols), ctx, [name])[name], ""
    except DrumgenError as exc:
        return None, str(exc)
