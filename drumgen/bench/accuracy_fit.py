"""Fitting helpers of the work-precision study: observed convergence order and the cheapest way
to reach an accuracy.

The observed order p of a method is the slope of log(error) against log(dt) over the points of
its asymptotic range, fitted by ordinary least squares: log e = log C + p log dt. Its
uncertainty is the standard error of the slope from the residuals,
SE(p) = sqrt(Σ r² / (n − 2) / Σ (log dt − mean)²), which is the right size when the scatter of
the points about the power law is random (entry phases, round-off); a systematic curvature of the
log-log curve (an order that changes along the range) shows up as a large SE, not as a hidden
bias.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from drumgen.core.errors import DrumgenError


@dataclass(frozen=True)
class OrderFit:
    """A fitted power law error = C dt^order over ``n`` points with dt in [dt_min, dt_max] (s).

    ``stderr``: standard error of the order (1 σ, from the residuals; 0 for an exact power law;
    NaN for n = 2); ``residual_rms``: RMS of the residuals in natural log units (ln e)."""

    order: float
    stderr: float
    log_constant: float
    n: int
    dt_min: float
    dt_max: float
    residual_rms: float

    def predict(self, dt: float | np.ndarray) -> float | np.ndarray:
        """The fitted error at ``dt``: exp(log C) dt^order."""
        return np.exp(self.log_constant) * np.asarray(dt, dtype=float) ** self.order

    def consistent_with(self, expected: float, tol: float) -> bool:
        """True when |order − expected| ≤ tol (a stated tolerance, not a statistical test)."""
        return bool(abs(self.order - expected) <= tol)

    def describe(self) -> str:
        se = "n/a" if not math.isfinite(self.stderr) else f"{self.stderr:.2f}"
        return (f"{self.order:.2f} ± {se} ({self.n} points, dt {self.dt_min:.3g} to "
                f"{self.dt_max:.3g} s)")


def fit_order(dt: Sequence[float] | np.ndarray, error: Sequence[float] | np.ndarray) -> OrderFit:
    """Least-squares fit of log(error) = log C + p log(dt) (see the module docstring).

    ``dt`` (s) and ``error`` (any unit) must be positive and finite, at least two distinct dt;
    raises :class:`DrumgenError` otherwise (one line naming the offending value)."""
    x = np.asarray(dt, dtype=float)
    y = np.asarray(error, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise DrumgenError(f"fit_order: dt and error must be 1-D of equal length "
                           f"(got shapes {x.shape} and {y.shape})")
    for name, arr in (("dt", x), ("error", y)):
        bad = ~np.isfinite(arr) | (arr <= 0)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise DrumgenError(
                f"fit_order: {name}[{k}] = {float(arr[k])!r} (allowed: finite and > 0)")
    lx, ly = np.log(x), np.log(y)
    if x.size < 2 or np.ptp(lx) == 0:
        raise DrumgenError(f"fit_order: {x.size} points with {np.unique(x).size} distinct dt "
                           "(allowed: at least 2 distinct dt)")
    xm = lx.mean()
    sxx = float(np.sum((lx - xm) ** 2))
    p = float(np.sum((lx - xm) * (ly - ly.mean())) / sxx)
    c = float(ly.mean() - p * xm)
    res = ly - (c + p * lx)
    n = int(x.size)
    se = math.sqrt(float(np.sum(res**2)) / (n - 2) / sxx) if n > 2 else math.nan
    return OrderFit(order=p, stderr=se, log_constant=c, n=n, dt_min=float(x.min()),
                    dt_max=float(x.max()), residual_rms=float(np.sqrt(np.mean(res**2))))


def fit_range_mask(dt: np.ndarray, error: np.ndarray, *, dt_max: float,
                   floor: float) -> np.ndarray:
    """The points a fit may use: dt ≤ ``dt_max`` (the asymptotic range), error finite and above
    ``floor`` (the round-off floor or the reference's own error, below which the error measures
    the reference, not the method)."""
    dt = np.asarray(dt, dtype=float)
    error = np.asarray(error, dtype=float)
    return (dt <= dt_max * (1 + 1e-12)) & np.isfinite(error) & (error > floor)


@dataclass(frozen=True)
class Choice:
    """The cheapest measured point that reaches an accuracy level."""

    level: float
    method: str
    dt: float
    dt_over_dt_crit: float
    error: float
    cost_model_s: float
    wall_s: float


def cheapest(rows: Iterable[dict], level: float) -> Choice | None:
    """Among ``rows`` (dicts with method, dt, dt_over_dt_crit, error, cost_model_s, wall_s) the
    one with error ≤ ``level`` and the smallest ``cost_model_s``; None when no row reaches it."""
    best: dict | None = None
    for r in rows:
        e = r["error"]
        if not (isinstance(e, float | int) and math.isfinite(e)) or e > level:
            continue
        if best is None or r["cost_model_s"] < best["cost_model_s"]:
            best = r
    if best is None:
        return None
    return Choice(level=level, method=best["method"], dt=best["dt"],
                  dt_over_dt_crit=best["dt_over_dt_crit"], error=best["error"],
                  cost_model_s=best["cost_model_s"], wall_s=best["wall_s"])


def decade_levels(errors: Iterable[float], *, max_levels: int = 8) -> list[float]:
    """Accuracy levels 10^k spanning the finite positive ``errors``: from the decade above the
    smallest error to the decade below the largest, at most ``max_levels`` (the finest kept)."""
    e = np.array([x for x in errors if math.isfinite(x) and x > 0], dtype=float)
    if e.size == 0:
        return []
    lo = math.ceil(math.log10(e.min()))
    hi = math.floor(math.log10(e.max()))
    if hi < lo:
        return [10.0**lo]
    levels = [10.0**k for k in range(hi, lo - 1, -1)]
    return levels[:max_levels] if len(levels) <= max_levels else levels[-max_levels:]
