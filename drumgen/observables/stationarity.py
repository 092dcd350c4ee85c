"""Is a steady mean the mean of a steady series? The stationarity decision attached to every
steady figure (docs/steadiness.md).

A series is ``stationary`` when all of these hold, each checked in this order and the first
that fails named in ``stationarity_reason``:

1. **Enough samples**: at least :data:`MIN_SAMPLES` finite samples after the spin-up cut
   (the steady rule of :mod:`drumgen.observables.steady`). Fewer: too short to decide, and so
   not stationary.
2. **The transient ends inside the discarded part**: automatic equilibration detection by
   ``pymbar.timeseries.detect_equilibration`` (Chodera, J. Chem. Theory Comput. 12, 1799,
   2016: the start t_eq that maximises the number of effectively uncorrelated samples after
   it) on the whole series; t_eq must not lie after the spin-up cut (plus one sample).
3. **Enough independent samples**: the effective sample count N_eff = N/g after t_eq (g the
   statistical inefficiency pymbar estimates) is at least :data:`MIN_EFFECTIVE`, the number
   of blocks of the block average, so that each block can hold one correlation time.
4. **Uncorrelated block means**: the lag-1 autocorrelation r₁ of the n block means is at most
   the one-sided 95 % bound for independent blocks, −1/n + 1.645/√n (the large-sample
   distribution of a serial correlation of white noise, mean −1/n and standard deviation
   1/√n; 0.46 for 8 blocks). Above it the block means are correlated and the interval is too
   narrow.

Also reported: the turns of the drum kept after the spin-up cut (``turns_kept``; NaN without
rotation). Pure functions of the series; no I/O.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

#: Least finite samples after the spin-up cut to decide at all.
MIN_SAMPLES = 16
#: Least effectively independent samples after the detected equilibration (= the blocks).
MIN_EFFECTIVE = 8.0
#: One-sided 95 % normal quantile for the block means' lag-1 bound.
Z_95_ONE_SIDED = 1.6448536269514722
#: The method, as recorded beside each decision.
METHOD = ("pymbar.timeseries.detect_equilibration (Chodera 2016); N_eff >= blocks; block "
          "lag-1 <= -1/n + 1.645/sqrt(n)")


@dataclass(frozen=True)
class Stationarity:
    """The decision and the figures it was made from (times in s)."""

    stationary: bool
    stationarity_reason: str
    equilibrated_from_s: float
    statistical_inefficiency: float
    n_effective: float
    turns_kept: float
    block_lag1_bound: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def lag1_bound(n_blocks: int) -> float:
    """The one-sided 95 % bound of the lag-1 autocorrelation of ``n_blocks`` independent
    block means, −1/n + 1.645/√n (module docstring); NaN below 3 blocks."""
    if n_blocks < 3:
        return math.nan
    return -1.0 / n_blocks + Z_95_ONE_SIDED / math.sqrt(n_blocks)


def _detect_equilibration(x: np.ndarray) -> tuple[int, float, float]:
    """pymbar's (t0 index, g, N_eff), its banner and warnings silenced."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from pymbar import timeseries  # prints a banner on import: silenced here

        t0, g, neff = timeseries.detect_equilibration(np.asarray(x, dtype=float))
    return int(t0), float(g), float(neff)


def assess(time_s: np.ndarray, values: np.ndarray, *, steady_from_s: float,
           block_lag1_corr: float, n_blocks: int, omega_rad_per_s: float) -> Stationarity:
    """The stationarity of ``values`` (sampled at ``time_s``, ascending) whose steady mean was
    taken from ``steady_from_s`` over ``n_blocks`` blocks with lag-1 ``block_lag1_corr``."""
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(values, dtype=float)
    ok = np.isfinite(x) & np.isfinite(t)
    t, x = t[ok], x[ok]
    bound = lag1_bound(n_blocks)
    kept = t >= steady_from_s if math.isfinite(steady_from_s) else np.zeros(t.size, bool)
    period = 2.0 * math.pi / abs(omega_rad_per_s) if omega_rad_per_s else math.inf
    turns = ((float(t[-1]) - steady_from_s) / period
             if kept.any() and math.isfinite(period) else math.nan)
    n_kept = int(kept.sum())
    if n_kept < MIN_SAMPLES:
        return Stationarity(False, f"too short to decide: {n_kept} finite samples after the "
                            f"spin-up (at least {MIN_SAMPLES})", math.nan, math.nan, math.nan,
                            turns, bound)
    if np.ptp(x) == 0.0:
        # a constant series: stationary by definition (pymbar's g is undefined)
        return Stationarity(True, "constant series", float(t[0]), 1.0, float(x.size), turns,
                            bound)
    t0, g, neff = _detect_equilibration(x)
    t_eq = float(t[t0])
    cut = int(np.argmax(kept))
    if t0 > cut + 1:
        return Stationarity(False, f"transient past the spin-up: equilibrated from "
                            f"{t_eq:.4g} s, averaged from {steady_from_s:.4g} s", t_eq, g,
                            neff, turns, bound)
    if neff < MIN_EFFECTIVE:
        return Stationarity(False, f"too few independent samples: N_eff {neff:.3g} "
                            f"(at least {MIN_EFFECTIVE:g})", t_eq, g, neff, turns, bound)
    if math.isfinite(block_lag1_corr) and math.isfinite(bound) and block_lag1_corr > bound:
        return Stationarity(False, f"block means correlated: lag-1 {block_lag1_corr:.2f} > "
                            f"{bound:.2f} (95 % bound for {n_blocks} independent blocks)",
                            t_eq, g, neff, turns, bound)
    return Stationarity(True, "stationary", t_eq, g, neff, turns, bound)
