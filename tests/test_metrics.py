"""Tests of hosm_core.metrics."""
import math

import numpy as np
import pytest

from hosm_core.errors import ParameterError
from hosm_core.metrics import (chattering, convergence_time, loglog_slope, saturation_share,
                                sup_abs, total_variation_rate)

T = np.arange(11) * 0.5  # 0.0, 0.5, ..., 5.0


def test_sup_abs_window_is_inclusive():
    x = np.arange(11.0) * (-1.0) ** np.arange(11)  # 0, -1, 2, -3, ...
    assert sup_abs(T, x) == 10.0
    assert sup_abs(T, x, (1.0, 2.5)) == 5.0  # t = 2.5 is the sample -5
    assert sup_abs(T, x, (1.0, 2.4)) == 4.0
    assert sup_abs(T, x, (1.5, 1.5)) == 3.0
    assert isinstance(sup_abs(T, x, (0.0, 1.0)), float)


def test_sup_abs_columns_and_nan():
    x = np.column_stack([np.linspace(-2.0, 1.0, 11), np.full(11, 0.25)])
    np.testing.assert_array_equal(sup_abs(T, x, (0.0, 5.0)), [2.0, 0.25])
    x[3, 1] = np.nan
    assert math.isnan(sup_abs(T, x, (1.0, 2.0))[1])


@pytest.mark.parametrize(
    "t, x, window, match",
    [
        (T, np.zeros(11), (5.1, 6.0), r"window = \(5\.1, 6\.0\): expected at least one sample"),
        (T, np.zeros(11), (2.1, 2.4), r"window"),
        (T, np.zeros(10), None, r"x = \(10,\)"),
        (T.reshape(11, 1), np.zeros(11), None, r"t = \(11, 1\)"),
        (T, np.zeros(11), 3.0, r"window = 3\.0: expected a pair"),
    ],
)
def test_sup_abs_errors(t, x, window, match):
    with pytest.raises(ParameterError, match=match):
        sup_abs(t, x, window)


def test_loglog_slope():
    xs = np.array([1e-3, 2e-3, 4e-3])
    assert loglog_slope(xs, 7.0 * xs**3) == pytest.approx(3.0, abs=1e-9)
    assert loglog_slope([1.0, 10.0], [5.0, 0.5]) == pytest.approx(-1.0)
    # least squares, not the end points: ys = x^2 with the middle point off by 4x
    assert loglog_slope([1.0, 2.0, 4.0], [1.0, 16.0, 16.0]) == pytest.approx(2.0)


@pytest.mark.parametrize(
    "xs, ys, match",
    [
        ([1.0], [1.0], r"xs = \[1\.0\]: expected a 1-D sequence of at least 2"),
        ([1.0, 2.0], [1.0], r"ys = \[1\.0\]: expected 2 values"),
        ([1.0, 2.0], [1.0, 0.0], r"ys = \[1\.0, 0\.0\]: expected finite values > 0"),
        ([1.0, -2.0], [1.0, 1.0], r"xs = "),
        ([1.0, 2.0], [1.0, math.nan], r"ys = "),
        ([3.0, 3.0], [1.0, 2.0], r"xs = \[3\.0, 3\.0\]: expected at least 2 distinct"),
    ],
)
def test_loglog_slope_errors(xs, ys, match):
    with pytest.raises(ParameterError, match=match):
        loglog_slope(xs, ys)


def test_convergence_time():
    x = np.array([5.0, 0.1, 2.0, 0.5, 0.2, -0.1, 0.05, 0.0, 0.0, -0.3, 0.01])
    assert convergence_time(T, x, 0.4) == 2.0  # the 0.5 at t = 1.5 is the last one above
    assert convergence_time(T, x, 0.25) == 5.0  # only the last sample holds
    assert convergence_time(T, x, 0.4, hold_until_end=False) == 0.5
    assert convergence_time(T, x, 10.0) == 0.0
    assert convergence_time(T, x, 0.3) == 5.0  # strictly below: |-0.3| is not < 0.3
    assert convergence_time(T, x, 0.01) is None
    assert convergence_time(T, x, 1e-3, hold_until_end=False) == 3.5  # the exact zero


def test_convergence_time_columns():
    x = np.column_stack([np.linspace(1.0, 0.0, 11), np.where(T < 2.0, 1.0, 0.0)])
    assert convergence_time(T, x, 0.45) == 3.0  # column 1 is below from t = 2, column 0 from 3


def test_convergence_time_errors():
    with pytest.raises(ParameterError, match=r"threshold = 0\.0: expected a finite number > 0"):
        convergence_time(T, np.zeros(11), 0.0)


# --- online: the monitor fed sample by sample equals the offline functions ----------------

from hosm_core.metrics import Exceedance, Monitor  # noqa: E402


@pytest.mark.parametrize("chunk", [1, 7, 1024])
def test_monitor_fed_per_sample_equals_the_offline_figures(chunk):
    """A decaying, chattering signal with NaN-free samples: the sups over a window and the
    convergence times at many thresholds are the same floats online (in blocks of any size)
    and offline."""
    rng = np.random.default_rng(3)
    t = np.arange(5000) * 1e-3
    x = np.column_stack([np.exp(-t) * np.sin(40 * t) + 1e-3 * rng.standard_normal(t.size),
                         rng.standard_normal(t.size) * np.exp(-2 * t)])
    m = Monitor(["a", "b"], window=(2.0, 4.0), chunk=chunk, first_below=True)
    for k in range(t.size):
        m.push(t[k], x[k])
    np.testing.assert_array_equal(m.sups(), sup_abs(t, x, (2.0, 4.0)))
    for col, name in enumerate("ab"):
        for thr in np.geomspace(1e-4, 2.0, 40):
            for hold in (True, False):
                assert m.convergence_time(name, thr, hold) == convergence_time(
                    t, x[:, col], thr, hold), (name, thr, hold)


def test_exceedance_keeps_only_the_staircase():
    """After the transient, a bounded band adds no lasting entries: the suffix maxima kept
    are those of the transient plus the band's few records."""
    e = Exceedance(first_below=False)
    t = np.arange(200_000) * 1e-3
    a = np.abs(np.where(t < 5.0, 5.0 - t, 0.01 * np.sin(7 * t)))
    for k in range(0, t.size, 1000):
        e.add(t[k:k + 1000], a[k:k + 1000])
    assert e.top.size < 5200  # 5000 decreasing transient samples + the band's records
    assert e.hold_time(0.02) == convergence_time(t, a, 0.02)


def test_monitor_errors_name_the_value():
    m = Monitor(["a"], window=(5.0, 6.0))
    m.push(0.0, [1.0])
    with pytest.raises(ParameterError, match=r"window = \(5\.0, 6\.0\): expected at least one"):
        m.sups()
    with pytest.raises(ParameterError, match=r"threshold = -1\.0"):
        m.convergence_time("a", -1.0)
    with pytest.raises(ParameterError, match=r"hold_until_end = False"):
        m.convergence_time("a", 1.0, hold_until_end=False)


def test_total_variation_rate_of_sampling_rate_switching():
    """u switching between +alpha and -alpha every step tau: TV / s = 2 alpha / tau; the
    window restricts both the sum and the span."""
    tau, alpha = 1e-2, 3.0
    t = np.arange(201) * tau
    u = alpha * (-1.0) ** np.arange(201)
    assert total_variation_rate(t, u) == pytest.approx(2 * alpha / tau, rel=1e-12)
    # a ramp of slope 0.5 then constant: TV / s over [0, 1] is 0.5, over [1, 2] it is 0
    ramp = np.minimum(t, 1.0) * 0.5
    assert total_variation_rate(t, ramp, (0.0, 1.0)) == pytest.approx(0.5, rel=1e-12)
    assert total_variation_rate(t, ramp, (1.0, 2.0)) == 0.0


def test_saturation_share_and_chattering():
    t = np.arange(10) * 0.1
    u = np.array([2.0, -2.0, 1.0, 2.0 * (1 - 1e-12), 0.0, -2.0, 0.5, np.nan, 2.0, 1.9])
    # saturated: 2, -2, 2(1 - 1e-12), -2, 2 -> 5 of 10 (NaN is not)
    assert saturation_share(t, u, -2.0) == 0.5
    assert saturation_share(t, u, 2.0, (0.15, 0.45)) == pytest.approx(1 / 3)  # 1, 2(1-1e-12), 0
    c = chattering(t[:7], u[:7], 2.0)
    assert c == {"tv_per_s": pytest.approx((4 + 3 + 1 + 2 + 2 + 2.5) / 0.6),
                 "saturated_share": pytest.approx(4 / 7)}


@pytest.mark.parametrize("call, match", [
    (lambda: total_variation_rate([0.0], [1.0]), r"window = None: expected at least 2 samples"),
    (lambda: total_variation_rate([0.0, 1.0], [1.0, 2.0], (2.0, 3.0)),
     r"window = \(2\.0, 3\.0\): expected at least 2 samples; it holds 0"),
    (lambda: total_variation_rate([0.0, 1.0], [[1.0], [2.0]]), r"u = \(2, 1\): expected"),
    (lambda: saturation_share([0.0, 1.0], [1.0, 2.0], 0.0), r"alpha = 0\.0: expected a finite"),
    (lambda: saturation_share([0.0, 1.0], [1.0, 2.0], 1.0, rtol=1.0), r"rtol = 1\.0"),
])
def test_chattering_errors(call, match):
    with pytest.raises(ParameterError, match=match):
        call()
