"""The stationarity decision of every steady figure (drumgen.observables.stationarity).

The series are seeded (numpy's PCG64 gives the same numbers on every platform) and built so
that each decision is far from its threshold: white noise has N_eff ≈ N ≫ 8, an AR(1) series
with φ = 0.995 has g ≈ (1 + φ)/(1 − φ) ≈ 400 ≫ N, a ramp's equilibration is detected at its
end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.observables.stationarity import MIN_SAMPLES, assess, lag1_bound
from drumgen.observables.steady import steady_mean

OMEGA = 0.5  # rad/s: a turn takes 4 pi s


def _noise(n: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).normal(20.0, 1.0, n)


def test_lag1_bound_is_the_white_noise_quantile() -> None:
    # -1/n + 1.645/sqrt(n) for 8 blocks, by hand: -0.125 + 0.58155 = 0.45655
    assert lag1_bound(8) == pytest.approx(-0.125 + 1.6448536269514722 / math.sqrt(8), rel=1e-15)
    assert lag1_bound(8) == pytest.approx(0.45655, abs=1e-5)
    assert math.isnan(lag1_bound(2))


def test_white_noise_is_stationary_and_its_turns_are_counted() -> None:
    t = np.arange(400) * 0.1
    st = steady_mean(t, _noise(400), omega_rad_per_s=OMEGA)
    assert st["stationary"] is True
    assert st["stationarity_reason"] == "stationary"
    assert st["n_effective"] > 100
    # the last three quarters of 39.9 s kept: (39.9 - 10.0) s * 0.5 rad/s / 2 pi
    assert st["turns_kept"] == pytest.approx((39.9 - 10.0) * OMEGA / (2 * math.pi), rel=1e-12)


def test_a_climbing_series_is_not_stationary() -> None:
    # Theta climbing through the whole run (the short run that reported a steady 1.9 deg
    # while Theta rose from -0.56 to 3.7 deg)
    t = np.arange(200) * 0.0002
    x = np.linspace(-0.56, 3.7, 200) + np.random.default_rng(2).normal(0.0, 0.2, 200)
    st = steady_mean(t, x, omega_rad_per_s=OMEGA)
    assert st["stationary"] is False
    assert st["stationarity_reason"].startswith("transient past the spin-up")
    assert st["equilibrated_from_s"] > st["steady_from_s"]


def test_a_strongly_correlated_series_is_not_stationary() -> None:
    # AR(1) with phi = 0.995 over 300 samples wanders like a random walk: flagged (by its
    # detected transient or its few independent samples, whichever pymbar's estimate meets)
    rng = np.random.default_rng(3)
    x = np.empty(300)
    x[0] = 0.0
    for k in range(1, x.size):
        x[k] = 0.995 * x[k - 1] + rng.normal()
    st = steady_mean(np.arange(x.size) * 0.1, x, omega_rad_per_s=OMEGA)
    assert st["stationary"] is False
    assert st["stationarity_reason"] != "stationary"


def test_few_independent_samples_are_flagged(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # the rule given pymbar's answer: equilibrated from the first sample, g = 50, N_eff = 4
    from drumgen.observables import stationarity

    monkeypatch.setattr(stationarity, "_detect_equilibration", lambda x: (0, 50.0, 4.0))
    t = np.arange(200) * 0.1
    got = assess(t, _noise(200), steady_from_s=5.0, block_lag1_corr=0.0, n_blocks=8,
                 omega_rad_per_s=OMEGA)
    assert got.stationary is False
    assert got.stationarity_reason == "too few independent samples: N_eff 4 (at least 8)"


def test_too_short_to_decide() -> None:
    n = MIN_SAMPLES  # three quarters of them kept: fewer than MIN_SAMPLES
    st = steady_mean(np.arange(n) * 0.1, _noise(n), omega_rad_per_s=OMEGA)
    assert st["stationary"] is False
    assert st["stationarity_reason"].startswith("too short to decide")


def test_correlated_block_means_are_flagged() -> None:
    t = np.arange(400) * 0.1
    got = assess(t, _noise(400), steady_from_s=10.0, block_lag1_corr=0.62, n_blocks=8,
                 omega_rad_per_s=OMEGA)
    assert got.stationary is False
    assert got.stationarity_reason.startswith("block means correlated: lag-1 0.62 > 0.46")
    ok = assess(t, _noise(400), steady_from_s=10.0, block_lag1_corr=0.40, n_blocks=8,
                omega_rad_per_s=OMEGA)
    assert ok.stationary is True


def test_constant_series_and_no_rotation() -> None:
    t = np.arange(100) * 0.1
    st = steady_mean(t, np.full(100, 3.0), omega_rad_per_s=0.0)
    assert st["stationary"] is True
    assert math.isnan(st["turns_kept"])
