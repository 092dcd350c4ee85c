"""Avalanches planted in Θ(t) and v̄(t): found with their onset, size and duration, directly
and through frames of a tilted bed; the intermittency figure on signals with a known CV."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.observables import make
from drumgen.observables.avalanches import detect_avalanches, intermittency

DT = 0.1  # s between frames
# planted events: (onset sample, duration in samples, drop in degrees)
EVENTS = [(30, 4, 2.5), (95, 7, 5.0), (170, 2, 0.8), (240, 5, 3.2)]
V_STICK, V_SLIP = 1e-4, 2e-2  # m/s
RISE = 0.05  # deg per sample while the bed sticks (rotates with the drum)


def planted(n: int = 300, noise: float = 1e-5, seed: int = 3):
    """Θ(t) rising at RISE per sample between events and falling linearly by the event's drop
    over its duration; v̄ = V_STICK + Gaussian noise between events, V_SLIP during them."""
    rng = np.random.default_rng(seed)
    theta = np.empty(n)
    v = V_STICK + noise * rng.standard_normal(n)
    starts = {i0: (d, drop) for i0, d, drop in EVENTS}
    th = 20.0
    i = 0
    while i < n:
        if i in starts:
            d, drop = starts[i]
            peak = th
            for j in range(d):
                theta[i + j] = peak - drop * (j + 1) / d
                v[i + j] = V_SLIP
            th = theta[i + d - 1]
            i += d
            continue
        th += RISE
        theta[i] = th
        i += 1
    return DT * np.arange(n), theta, v


def check_events(ev, t):
    assert len(ev) == len(EVENTS)
    for (_, row), (i0, d, drop) in zip(ev.iterrows(), EVENTS, strict=True):
        assert row["onset_s"] == pytest.approx(t[i0], abs=1e-12)  # s, float64 products
        assert row["duration_s"] == pytest.approx(d * DT, abs=1e-12)
        # size = peak - bottom, both sums of the same float64 numbers: 1e-9 deg
        assert row["size_deg"] == pytest.approx(drop, abs=1e-9)
        assert row["complete"]


def test_planted_avalanches_are_found():
    t, theta, v = planted()
    ev = detect_avalanches(t, theta, v)
    check_events(ev, t)
    assert ev["peak_speed_m_per_s"].tolist() == [V_SLIP] * len(EVENTS)


def test_min_drop_and_fixed_threshold():
    t, theta, v = planted()
    ev = detect_avalanches(t, theta, v, min_drop_deg=1.0)
    assert sorted(ev["size_deg"].round(6)) == sorted(round(e[2], 6) for e in EVENTS if e[2] >= 1)
    # a threshold above the slip speed finds nothing
    assert detect_avalanches(t, theta, v, threshold=2 * V_SLIP).empty


def test_event_running_at_the_end_is_incomplete():
    t, theta, v = planted()
    n = 243  # the last event starts at sample 240 and lasts 5 samples: cut inside it
    ev = detect_avalanches(t[:n], theta[:n], v[:n])
    assert ev["complete"].tolist() == [True, True, True, False]


def test_avalanches_through_frames_of_a_tilting_bed(synth):
    # the bed tilts by Θ(t) (mirror-symmetric lattice: Θ_cm = tilt to round-off) and every
    # grain moves with speed v̄(t): the observable must recover the planted events
    t, theta, v = planted(n=260)
    x, y = synth.hex_bed(-0.008, r=0.0015)
    frames = []
    for k in range(t.size):
        xr, yr = synth.rotate(x, y, math.radians(theta[k]))
        frames.append(synth.make_frame(k * 10, xr, yr, 0.0015, vx=np.full(x.size, v[k]),
                                       vy=np.zeros(x.size), time=t[k]))
    obs = make("avalanches", spinup_fraction=0.0)
    ev = obs.run(synth.trajectory(frames), synth.context(0.3))
    check_events(ev, t)
    s = obs.summary()
    assert s["n_events"] == len(EVENTS)
    assert s["size_max_deg"] == pytest.approx(5.0, abs=1e-9)
    assert s["intermittency_cv"] > 1.0
    # the series kept for the figure is Θ and v̄ per frame
    np.testing.assert_allclose(obs.series_table["theta_deg"], theta, atol=1e-9)
    np.testing.assert_allclose(obs.series_table["surface_speed_m_per_s"], v, rtol=1e-12)


def test_intermittency_two_level_signal_exact():
    # fraction p of the time at v1, else v0: CV = sqrt(p(1-p)) (v1 - v0) / (p v1 + (1-p) v0)
    n, p, v0, v1 = 1000, 0.1, 1e-4, 2e-2
    sig = np.full(n, v0)
    sig[: int(p * n)] = v1
    want = math.sqrt(p * (1 - p)) * (v1 - v0) / (p * v1 + (1 - p) * v0)
    assert intermittency(sig) == pytest.approx(want, rel=1e-12)


def test_intermittency_separates_steady_from_stick_slip():
    rng = np.random.default_rng(11)
    steady = 0.01 * (1 + 0.05 * rng.standard_normal(2000))
    _, _, stick = planted()
    cv_steady, cv_stick = intermittency(steady), intermittency(stick)
    # steady: CV = 0.05 within its sampling error (SE ≈ 0.05/sqrt(2 n) = 8e-4; 5 SE bound)
    assert cv_steady == pytest.approx(0.05, abs=0.004)
    assert cv_stick > 1.0 > 10 * cv_steady
