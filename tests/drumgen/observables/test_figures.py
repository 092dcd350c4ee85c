"""Snapshot and traces on a rigidly rotating bed: speeds Ω r per sphere's grain, paths on
circles about the drum centre; the PNGs are written."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumgen.observables import compute


def turning_frames(synth, omega=0.5, n=12, dt_frame=0.05):
    """A bed turning rigidly with the drum, one frame per dt_frame seconds."""
    x, y = synth.hex_bed(-0.01)
    frames = []
    for k in range(n):
        xr, yr = synth.rotate(x, y, omega * k * dt_frame)
        frames.append(synth.make_frame(k, xr, yr, vx=-omega * yr, vy=omega * xr,
                                       time=k * dt_frame))
    return frames, x, y


def test_snapshot_and_traces(synth, tmp_path):
    omega = 0.5
    frames, *_ = turning_frames(synth, omega)
    done = compute(frames, synth.context(omega), ["snapshot", "traces"],
                   params={"traces": {"window_frames": 5}, "snapshot": {"step": 3}})
    snap = done["snapshot"].result
    assert done["snapshot"].summary()["step"] == 3
    np.testing.assert_allclose(snap["speed_m_per_s"], omega * np.hypot(snap["x_m"], snap["y_m"]),
                               rtol=1e-12)
    tr = done["traces"].result
    assert sorted(set(tr["step"])) == [7, 8, 9, 10, 11]  # the last 5 frames
    # every path keeps its distance from the centre (rigid rotation), to round-off
    radius = np.hypot(tr["x_m"], tr["y_m"]).groupby(tr["grain"])
    assert float((radius.max() - radius.min()).max()) < 1e-15  # m
    for name in ("snapshot", "traces"):
        (path,) = done[name].plot(str(tmp_path))
        assert path.endswith(f"{name}.png")
        assert (tmp_path / f"{name}.png").stat().st_size > 1000


def test_snapshot_of_a_missing_step_is_empty(synth, tmp_path):
    frames, *_ = turning_frames(synth, n=2)
    done = compute(frames, synth.context(), ["snapshot"], params={"snapshot": {"step": 99}})
    assert done["snapshot"].result.empty
    assert done["snapshot"].plot(str(tmp_path)) == []


def test_theta_omega_plot(tmp_path):
    import pandas as pd

    from drumgen.observables import plots
    from drumgen.observables.steady import fit_power_law

    w = np.array([0.01, 0.03, 0.1, 0.3, 1.0])
    th = 8 + 20 * w**0.8
    table = pd.DataFrame({"omega_rad_per_s": w, "theta_mean_deg": th,
                          "theta_ci_low_deg": th - 0.5, "theta_ci_high_deg": th + 0.5})
    fit = fit_power_law(w, th, np.full(w.size, 0.25))
    assert fit["m"] == pytest.approx(0.8, rel=1e-6)  # noise-free: optimiser tolerance
    plots.plot_theta_omega(table, fit, str(tmp_path / "theta_omega.png"))
    assert (tmp_path / "theta_omega.png").stat().st_size > 1000
    assert math.isfinite(fit["m_err"])


@pytest.mark.parametrize("status", ["ok", "at_bound"])
def test_theta_omega_plot_has_a_linear_and_a_log_panel(monkeypatch, tmp_path, status):
    import pandas as pd

    from drumgen.observables import plots

    drawn = []
    monkeypatch.setattr(plots, "save", lambda fig, path: drawn.append(fig))
    w = np.array([0.1, 0.25, 0.63])
    th = 10 + 5 * w**0.5
    table = pd.DataFrame({"omega_rad_per_s": w, "theta_mean_deg": th,
                          "theta_ci_low_deg": th - 0.5, "theta_ci_high_deg": th + 0.5})
    fit = {"status": status, "theta_c_deg": 10.0, "A_deg": 5.0, "m": 0.5,
           "theta_c_deg_err": 0.1, "m_err": 0.01}
    plots.plot_theta_omega(table, fit, str(tmp_path / "t.png"))
    (fig,) = drawn
    lin, log = fig.axes
    assert (lin.get_xscale(), log.get_xscale()) == ("linear", "log")
    assert lin.get_xlim()[0] == 0.0  # the linear panel starts at Ω = 0, where Θ_c sits
    # the fitted curve is drawn on both panels only when the fit is usable
    curves = [sum(line.get_label().startswith("Θ_c") for line in ax.get_lines())
              for ax in (lin, log)]
    assert curves == ([1, 1] if status == "ok" else [0, 0])
    # each panel with a fitted curve names it in a legend (no log-linear fit given here)
    assert [ax.get_legend() is not None for ax in (lin, log)] == [status == "ok"] * 2


@pytest.mark.parametrize("lin_status", ["ok", "underdetermined"])
def test_theta_omega_plot_draws_the_log_linear_fit_on_the_log_panel(monkeypatch, tmp_path,
                                                                     lin_status):
    import pandas as pd

    from drumgen.observables import plots
    from drumgen.observables.steady import fit_log_linear

    drawn = []
    monkeypatch.setattr(plots, "save", lambda fig, path: drawn.append(fig))
    w = np.array([0.1, 0.25, 0.63, 1.0])
    th = 20 + 3 * np.log10(w)
    table = pd.DataFrame({"omega_rad_per_s": w, "theta_mean_deg": th,
                          "theta_ci_low_deg": th - 0.5, "theta_ci_high_deg": th + 0.5})
    lin = fit_log_linear(w if lin_status == "ok" else w[:2], th if lin_status == "ok" else th[:2])
    assert lin["status"] == lin_status
    plots.plot_theta_omega(table, {"status": "at_bound", "log_linear": lin},
                           str(tmp_path / "t.png"))
    (fig,) = drawn
    lin_ax, log_ax = fig.axes
    dashed = [[line for line in ax.get_lines() if line.get_label().startswith("a + b")]
              for ax in (lin_ax, log_ax)]
    assert [len(d) for d in dashed] == ([0, 1] if lin_status == "ok" else [0, 0])
    if lin_status == "ok":  # the line is the fit: Θ(1 rad/s) = a = 20 (float64 round-off)
        x, y = dashed[1][0].get_data()
        np.testing.assert_allclose(y, 20 + 3 * np.log10(x), rtol=1e-12)


def _capture(monkeypatch):  # type: ignore[no-untyped-def]
    from drumgen.observables import plots

    drawn = []
    monkeypatch.setattr(plots, "save", lambda fig, path: drawn.append(fig))
    return drawn


def test_theta_omega_legend_quotes_the_reports_error_and_no_status_word(monkeypatch, tmp_path):
    """The log-linear slope's error as validation/paper/REPORT.md quotes it: scaled by
    √χ²_red when a weighted fit has χ²_red > 1 (REPORT: ± 0.08 as given, ± 0.23 scaled, at
    χ²_red = 7.7); a failed power-law fit is explained in words, its status never shown."""
    import pandas as pd

    from drumgen.observables import plots

    drawn = _capture(monkeypatch)
    w = np.array([0.1, 0.25, 0.63, 1.0])
    th = 20 + 3 * np.log10(w)
    table = pd.DataFrame({"omega_rad_per_s": w, "theta_mean_deg": th,
                          "theta_ci_low_deg": th - 0.5, "theta_ci_high_deg": th + 0.5})
    lin = {"status": "ok", "intercept_deg": 20.0, "slope_deg_per_decade": 4.70,
           "slope_deg_per_decade_err": 0.08, "chi2_red": 7.7, "dof": 4, "weighted": True}
    assert plots.log_linear_slope_error(lin) == (pytest.approx(0.08 * math.sqrt(7.7)), True)
    assert plots.log_linear_slope_error({**lin, "chi2_red": 0.5}) == (0.08, False)
    plots.plot_theta_omega(table, {"status": "at_bound", "log_linear": lin},
                           str(tmp_path / "t.png"))
    (fig,) = drawn
    texts = [t.get_text() for t in fig.texts] + [fig.get_suptitle()] + [
        ax.get_title() for ax in fig.axes]
    labels = [line.get_label() for ax in fig.axes for line in ax.get_lines()]
    everything = " ".join(texts + labels)
    assert "4.70 ± 0.22° per decade (error × √χ²_red)" in everything
    assert "at_bound" not in everything
    assert "ran to the bound" in everything


def test_series_panels_name_quantities_with_units(monkeypatch, tmp_path):
    """observe's series.png: one panel per column, its axis a quantity with a unit (never the
    raw column name), in two columns when there are many (observe --all), legible type."""
    import pandas as pd

    from drumgen.observables import plots
    from drumgen.observables.run import _plot_series

    drawn = _capture(monkeypatch)
    cols = ["theta_deg", "surface_speed_m_per_s", "ke_trans_J", "ke_rot_J", "surface_angle_deg",
            "surface_rms_m", "com_x_m"]
    table = pd.DataFrame({"step": range(5), "time_s": np.arange(5) * 0.1,
                          **{c: np.arange(5.0) for c in cols}})
    assert _plot_series(table, tmp_path / "series.png")
    (fig,) = drawn
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == len(cols)
    ylabels = [ax.get_ylabel() for ax in axes]
    assert ylabels[0] == "inclination Θ (deg)"
    assert ylabels[1] == "mean surface speed v̄ (m/s)"
    assert ylabels[-1] == "com x (m)"
    for label in ylabels:
        assert label.endswith(")")
        assert "_" not in label
    assert len({round(ax.get_position().x0, 2) for ax in axes}) == 2
    for ax in axes:
        assert ax.yaxis.label.get_fontsize() >= 10
    assert plots.axis_label("omega_rad_per_s") == "omega (rad/s)"


def test_maps_are_perceptual_and_signed_velocity_diverging(monkeypatch, tmp_path):
    import pandas as pd

    from drumgen.observables import plots

    drawn = _capture(monkeypatch)
    snap = pd.DataFrame({"x_m": [0.0, 0.003], "y_m": [-0.01, -0.01], "radius_m": [0.001] * 2,
                         "speed_m_per_s": [0.0, 0.1]})
    plots.plot_snapshot(snap, 0.0231, str(tmp_path / "s.png"))
    t = np.linspace(0, 1, 30)
    s = np.linspace(-0.02, 0.02, 8)
    v = np.outer(np.sin(6 * t), np.ones(8))
    plots.plot_spacetime(t, s, v, str(tmp_path / "st.png"))
    snap_fig, st_fig = drawn
    assert snap_fig.axes[0].collections[0].get_cmap().name == "viridis"
    mesh = st_fig.axes[0].collections[0]
    assert mesh.get_cmap().name == "RdBu_r"
    lo, hi = mesh.get_clim()
    assert lo == -hi  # symmetric about 0
    assert hi > 0
    ax = st_fig.axes[0]
    assert ax.get_xlabel() == "time t (s)"  # time on the long axis
    assert "uphill positive" in ax.get_ylabel()
    assert st_fig.get_size_inches()[0] > st_fig.get_size_inches()[1]
