"""Avalanches (stick-slip) from Θ(t) and v̄(t), their statistics and the intermittency figure.

Events (:func:`detect_avalanches`): an avalanche is a maximal run of frames in which the mean
surface speed v̄ is above the onset threshold v_on, continued while it stays above the release
level v_off = b + ``release`` · (v_on − b), b = median(v̄) the baseline (hysteresis, default
``release`` = 0.5). Default threshold v_on = b + k · 1.4826 · MAD(v̄) (k = 3; 1.4826 MAD is the
standard deviation of a Gaussian, robust to the avalanches themselves); a fixed ``threshold``
(m/s) overrides it.
For an event spanning frames i0..i1:

* onset: t[i0] (the first frame above v_on); end: t[i1 + 1], the first frame back below the
  release level (t[i1] if the series ends inside the event, then ``complete`` is False);
* duration = end − onset (s);
* size ΔΘ = Θ_before − min Θ over i0..i1+1 (deg), Θ_before = max(Θ[i0 − 1], Θ[i0]): the drop
  of the inclination. Only events with ΔΘ > ``min_drop_deg`` (default 0: Θ must drop) are
  kept; a speed excursion while Θ keeps rising is not an avalanche.

Intermittency (:func:`intermittency`): the coefficient of variation CV = std(v̄)/mean(v̄) over
the steady part (after the spin-up rule of :mod:`drumgen.observables.steady`). Steady flow
has CV ≪ 1 (v̄ fluctuates about its mean); stick-slip has CV ≳ 1 (v̄ near 0 between
avalanches, large during them). Also reported: the fraction of time inside avalanches.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from drumgen.observables import plots
from drumgen.observables.base import Context, FrameData, Observable
from drumgen.observables.steady import steady_slice
from drumgen.observables.surface import SurfaceParams, find_surface
from drumgen.observables.theta import MIN_COM_FRACTION, frame_theta_rad

EVENT_COLUMNS = ["onset_s", "end_s", "duration_s", "size_deg", "theta_before_deg",
                 "peak_speed_m_per_s", "onset_step", "complete"]


def default_threshold(v: np.ndarray, k: float = 3.0) -> float:
    """median(v) + k · 1.4826 · MAD(v) over the finite samples (m/s)."""
    f = v[np.isfinite(v)]
    if f.size == 0:
        return math.nan
    med = float(np.median(f))
    mad = float(np.median(np.abs(f - med)))
    return med + k * 1.4826 * mad


def detect_avalanches(
    time_s: np.ndarray,
    theta_deg: np.ndarray,
    speed: np.ndarray,
    *,
    threshold: float | None = None,
    k: float = 3.0,
    release: float = 0.5,
    min_drop_deg: float = 0.0,
    steps: np.ndarray | None = None,
) -> pd.DataFrame:
    """Avalanche events (module docstring) as a DataFrame with :data:`EVENT_COLUMNS`."""
    t = np.asarray(time_s, dtype=float)
    th = np.asarray(theta_deg, dtype=float)
    v = np.asarray(speed, dtype=float)
    if not (t.shape == th.shape == v.shape):
        raise ValueError(f"avalanches: lengths differ (time {t.size}, theta {th.size}, v {v.size})")
    v_on = default_threshold(v, k) if threshold is None else float(threshold)
    rows: list[dict[str, Any]] = []
    n = v.size
    if not math.isfinite(v_on) or n == 0:
        return pd.DataFrame(rows, columns=EVENT_COLUMNS)
    finite = v[np.isfinite(v)]
    base = float(np.median(finite)) if finite.size else 0.0
    v_off = base + release * (v_on - base)
    vf = np.where(np.isfinite(v), v, -np.inf)
    i = 0
    while i < n:
        if vf[i] <= v_on:
            i += 1
            continue
        i0 = i
        while i + 1 < n and vf[i + 1] > v_off:
            i += 1
        i1 = i
        complete = i1 + 1 < n
        i_end = i1 + 1 if complete else i1
        before = np.nanmax(th[max(i0 - 1, 0) : i0 + 1])
        low = np.nanmin(th[i0 : i_end + 1])
        size = float(before - low)
        if size > min_drop_deg:
            rows.append({
                "onset_s": float(t[i0]),
                "end_s": float(t[i_end]),
                "duration_s": float(t[i_end] - t[i0]),
                "size_deg": size,
                "theta_before_deg": float(before),
                "peak_speed_m_per_s": float(np.max(v[i0 : i1 + 1])),
                "onset_step": int(steps[i0]) if steps is not None else i0,
                "complete": bool(complete),
            })
        i = i1 + 1
    return pd.DataFrame(rows, columns=EVENT_COLUMNS)


def intermittency(speed: np.ndarray) -> float:
    """CV = std(v̄)/mean(v̄) (population std) over the finite samples; NaN if mean ≤ 0."""
    f = np.asarray(speed, dtype=float)
    f = f[np.isfinite(f)]
    if f.size < 2 or not np.mean(f) > 0:
        return math.nan
    return float(np.std(f) / np.mean(f))


def avalanche_statistics(events: pd.DataFrame, total_time_s: float) -> dict[str, Any]:
    """Count, rate (1/s), mean/median/max size (deg), mean duration (s), fraction of time in
    avalanches, of the complete events."""
    ev = events[events["complete"]] if len(events) else events
    out: dict[str, Any] = {"n_events": len(ev)}
    if len(ev) == 0:
        out.update(rate_per_s=0.0, size_mean_deg=math.nan, size_median_deg=math.nan,
                   size_max_deg=math.nan, duration_mean_s=math.nan, time_fraction=0.0)
        return out
    out.update(
        rate_per_s=len(ev) / total_time_s if total_time_s > 0 else math.nan,
        size_mean_deg=float(ev["size_deg"].mean()),
        size_median_deg=float(ev["size_deg"].median()),
        size_max_deg=float(ev["size_deg"].max()),
        duration_mean_s=float(ev["duration_s"].mean()),
        time_fraction=float(ev["duration_s"].sum() / total_time_s) if total_time_s > 0
        else math.nan,
    )
    return out


class Avalanches(Observable):
    """Θ(t) and v̄(t) per frame, then events, statistics and the intermittency figure over the
    steady part. ``conclude`` returns the events table (:data:`EVENT_COLUMNS`); the series is
    in :attr:`series_table`. Parameters: ``threshold``, ``k``, ``release``, ``min_drop_deg``
    (see :func:`detect_avalanches`), ``spinup_fraction`` / ``spinup_s``
    (:func:`drumgen.observables.steady.steady_slice`) and the surface parameters."""

    name = "avalanches"
    required_columns = frozenset({"vx", "vy"})
    series = False

    def prepare(self, ctx: Context) -> None:
        super().prepare(ctx)
        self.series_table = pd.DataFrame(columns=["step", "time_s", "theta_deg",
                                                  "surface_speed_m_per_s"])
        self._stats: dict[str, Any] = {}

    def _frame(self, fd: FrameData) -> dict[str, Any]:
        ctx = self._require_ctx()
        p = SurfaceParams.from_params(self.params)
        th = frame_theta_rad(fd, ctx.omega_rad_per_s, ctx.drum_radius_m,
                             min_com_fraction=float(self.params.get("min_com_fraction",
                                                                    MIN_COM_FRACTION)))
        surf = find_surface(fd, ctx, p, theta=th)
        v = math.nan if surf is None or surf.empty else float(np.mean(fd.speed()[surf.grains]))
        return {"step": fd.step, "time_s": fd.time_s, "theta_deg": math.degrees(th),
                "surface_speed_m_per_s": v}

    def conclude(self) -> pd.DataFrame:
        table = pd.DataFrame(self._rows, columns=["step", "time_s", "theta_deg",
                                                  "surface_speed_m_per_s"])
        self.series_table = table
        sl = steady_slice(table["time_s"].to_numpy(float),
                          spinup_fraction=self.params.get("spinup_fraction"),
                          spinup_s=self.params.get("spinup_s"))
        part = table.iloc[sl]
        events = detect_avalanches(
            part["time_s"].to_numpy(float), part["theta_deg"].to_numpy(float),
            part["surface_speed_m_per_s"].to_numpy(float),
            threshold=self.params.get("threshold"), k=float(self.params.get("k", 3.0)),
            release=float(self.params.get("release", 0.5)),
            min_drop_deg=float(self.params.get("min_drop_deg", 0.0)),
            steps=part["step"].to_numpy(np.int64),
        )
        span = float(part["time_s"].iloc[-1] - part["time_s"].iloc[0]) if len(part) > 1 else 0.0
        self._stats = avalanche_statistics(events, span)
        self._stats["intermittency_cv"] = intermittency(
            part["surface_speed_m_per_s"].to_numpy(float))
        self._stats["steady_from_s"] = float(part["time_s"].iloc[0]) if len(part) else math.nan
        self.result = events
        return events

    def summary(self) -> dict[str, Any]:
        return dict(self._stats)

    def plot(self, out_dir: str, *, stem: str | None = None) -> list[str]:
        if self.series_table.empty:
            return []
        path = plots.out_path(out_dir, stem or "theta_speed")
        events = self.result if self.result is not None else pd.DataFrame(columns=EVENT_COLUMNS)
        plots.plot_theta_speed(self.series_table, events, path)
        return [path]
