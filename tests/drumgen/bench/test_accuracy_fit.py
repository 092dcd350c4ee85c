"""The fitting helpers of the work-precision study on synthetic data with a known order."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from drumgen.bench.accuracy_fit import (
    cheapest,
    decade_levels,
    fit_order,
    fit_range_mask,
)
from drumgen.core.errors import DrumgenError

DT = np.geomspace(1e-4, 1e-6, 9)  # two decades, like the study's grids


def test_exact_power_law_gives_its_order():
    fit = fit_order(DT, 3.7 * DT**2.5)
    # an exact power law: the slope is 2.5 up to float64 round-off in the logs (~1e-15
    # relative per log over a span of ln 100 = 4.6)
    assert fit.order == pytest.approx(2.5, abs=1e-12)
    assert fit.stderr < 1e-12
    assert math.exp(fit.log_constant) == pytest.approx(3.7, rel=1e-10)
    assert fit.predict(1e-5) == pytest.approx(3.7 * 1e-5**2.5, rel=1e-10)
    assert fit.n == 9
    assert (fit.dt_min, fit.dt_max) == (pytest.approx(1e-6), pytest.approx(1e-4))


def test_noisy_data_recovers_the_order_within_its_standard_error():
    rng = np.random.default_rng(7)
    sigma = 0.1  # 10 % log-normal scatter, like the spread of contact-onset phases
    errors = []
    for _ in range(200):
        fit = fit_order(DT, 2e-3 * DT**2 * np.exp(sigma * rng.standard_normal(DT.size)))
        errors.append((fit.order - 2.0) / fit.stderr)
    z = np.array(errors)
    # (p̂ − p)/SE follows Student's t with n − 2 = 7 dof: |t| > 3.5 has probability 1 %,
    # so over 200 seeded draws at most a few, and the spread is close to 1 (t_7 sd = 1.18)
    assert np.mean(np.abs(z) > 3.5) < 0.03
    assert 0.9 < np.std(z) < 1.5
    # the SE itself matches the analytic σ / sqrt(Σ (ln dt − mean)²)
    lx = np.log(DT)
    se_theory = sigma / math.sqrt(np.sum((lx - lx.mean()) ** 2))
    fit = fit_order(DT, DT**2 * np.exp(sigma * rng.standard_normal(DT.size)))
    assert fit.stderr == pytest.approx(se_theory, rel=0.7)  # a 7-dof estimate: ±70 % at 95 %


def test_third_order_data_fails_the_second_order_check():
    """The check the study applies to Verlet (2 ± 0.3) must reject a third-order method."""
    rng = np.random.default_rng(3)
    fit = fit_order(DT, DT**3 * np.exp(0.05 * rng.standard_normal(DT.size)))
    assert not fit.consistent_with(2.0, 0.3)
    assert fit.consistent_with(3.0, 0.3)


def test_first_order_data_fails_the_second_order_check():
    fit = fit_order(DT, 5.0 * DT)
    assert not fit.consistent_with(2.0, 0.3)
    assert fit.order == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    ("dt", "err", "word"),
    [
        ([1e-3, 1e-4], [1e-6, -1e-8], "error[1]"),
        ([1e-3, 0.0], [1e-6, 1e-8], "dt[1]"),
        ([1e-3, 1e-4], [1e-6, math.nan], "error[1]"),
        ([1e-3, 1e-3, 1e-3], [1e-6, 2e-6, 3e-6], "distinct"),
        ([1e-3], [1e-6], "distinct"),
    ],
)
def test_bad_input_is_a_one_line_error(dt, err, word):
    with pytest.raises(DrumgenError, match=re.escape(word)) as exc:
        fit_order(dt, err)
    assert "\n" not in str(exc.value)


def test_two_points_have_no_standard_error():
    fit = fit_order([1e-3, 1e-4], [1e-6, 1e-8])
    assert fit.order == pytest.approx(2.0, abs=1e-12)
    assert math.isnan(fit.stderr)


def test_fit_range_drops_large_steps_and_the_floor():
    dt = np.array([1e-3, 1e-4, 1e-5, 1e-6])
    err = np.array([1e-2, 1e-4, 1e-6, 1e-17])
    mask = fit_range_mask(dt, err, dt_max=1e-4, floor=1e-15)
    assert mask.tolist() == [False, True, True, False]


def test_cheapest_picks_the_lowest_cost_reaching_the_level():
    rows = [
        {"method": "a", "dt": 1e-5, "dt_over_dt_crit": 0.1, "error": 1e-6, "cost_model_s": 2.0,
         "wall_s": 1.0},
        {"method": "b", "dt": 1e-6, "dt_over_dt_crit": 0.5, "error": 1e-7, "cost_model_s": 1.0,
         "wall_s": 1.0},
        {"method": "c", "dt": 1e-4, "dt_over_dt_crit": 0.9, "error": 1e-3, "cost_model_s": 0.1,
         "wall_s": 1.0},
        {"method": "d", "dt": 1e-4, "dt_over_dt_crit": 0.9, "error": math.nan,
         "cost_model_s": 0.01, "wall_s": 1.0},
    ]
    assert cheapest(rows, 1e-6).method == "b"
    assert cheapest(rows, 1e-2).method == "c"
    assert cheapest(rows, 1e-8) is None


def test_decade_levels_span_the_errors():
    assert decade_levels([3e-9, 2e-5, math.nan, 0.0]) == [1e-5, 1e-6, 1e-7, 1e-8]
    assert decade_levels([]) == []
    assert len(decade_levels(np.geomspace(1e-15, 1, 16), max_levels=8)) == 8
