"""Tests of hosm_core.differentiators: equations, accuracy laws, state handling, bad input.

Every accuracy claim is checked the way it is stated in the literature: the sup of the error
over a window after convergence, at several steps (or noise levels), and the log-log slope.
The signal is f(t) = sin(0.5 t) + cos(0.5 t), so |f^(j)| <= sqrt(2) 0.5^j, and L = 1 bounds
|f^(n+1)| with a margin of 2^(n+1)/sqrt(2) (at least 2.8).
"""
import math

import numpy as np
import pytest

from hosm_core.differentiators import (
    DEFAULT_GAINS,
    EULER,
    TAYLOR,
    CascadeDifferentiator,
    RobustExactDifferentiator,
    first_order_gains,
    first_order_step,
    nonrecursive_step,
)
from hosm_core.errors import MeasurementError, ParameterError
from hosm_core.metrics import convergence_time, loglog_slope, sup_abs

OMEGA = 0.5


def derivative(t, j):
    """f^(j)(t) for f(t) = sin(OMEGA t) + cos(OMEGA t)."""
    phase = j * math.pi / 2
    return OMEGA**j * (np.sin(OMEGA * t + phase) + np.cos(OMEGA * t + phase))


def run(diff, samples, tau):
    """Feed ``samples`` to ``diff`` at step ``tau``; rows are the returned estimates."""
    return np.array([diff.update(x, tau) for x in samples.tolist()])


def estimation_errors(order, tau, horizon, lipschitz=1.0, discretization=TAYLOR, noise=None):
    """(t, errors) with errors[:, i] = z_i(t_k) - f^(i)(t_k), started from reset()."""
    t = np.arange(int(round(horizon / tau))) * tau
    samples = derivative(t, 0) if noise is None else derivative(t, 0) + noise(t)
    z = run(RobustExactDifferentiator(order, lipschitz, discretization), samples, tau)
    return t, z - np.column_stack([derivative(t, i) for i in range(order + 1)])


# --------------------------------------------------------------------------- equations


def test_default_gains_table():
    """The non-recursive table of docs/literature.md, n = 1..7, with lt_0 = 1.1 throughout."""
    assert sorted(DEFAULT_GAINS) == list(range(1, 8))
    for n, lt in DEFAULT_GAINS.items():
        assert len(lt) == n + 1 and lt[0] == 1.1
    assert DEFAULT_GAINS[2] == (1.1, 2.12, 2.0)
    assert DEFAULT_GAINS[5] == (1.1, 6.75, 20.26, 32.24, 23.72, 7.0)
    assert DEFAULT_GAINS[7][-1] == 12.0


def test_first_order_gains():
    lam, mu = first_order_gains(4.0)
    assert (lam, mu) == (3.0, pytest.approx(4.4))
    assert isinstance(lam, float) and isinstance(mu, float)


def _expected_n2(z, f, tau, lip, taylor):
    """n = 2 written out by hand: the z0 equation uses 2, the z1 equation 2.12."""
    e = z[0] - f
    s = math.copysign(1.0, e) if e else 0.0
    v0 = -2.0 * lip ** (1 / 3) * abs(e) ** (2 / 3) * s + z[1]
    v1 = -2.12 * lip ** (2 / 3) * abs(e) ** (1 / 3) * s + z[2]
    v2 = -1.1 * lip * s
    extra = tau**2 / 2 * z[2] if taylor else 0.0
    return [z[0] + tau * v0 + extra, z[1] + tau * v1, z[2] + tau * v2]


@pytest.mark.parametrize("discretization", [EULER, TAYLOR])
@pytest.mark.parametrize("e_sign", [1.0, -1.0])
def test_single_step_matches_the_equations_n2(discretization, e_sign):
    """One step from a set state equals the n = 2 equations written out by hand."""
    lip, tau, f = 3.0, 0.01, 0.25
    z = [f + e_sign * 0.04, -0.7, 1.3]
    d = RobustExactDifferentiator(2, lip, discretization)
    d.set_state(z + [1.0])
    assert d.update(f, tau) == tuple(z)
    expected = _expected_n2(z, f, tau, lip, discretization == TAYLOR)
    np.testing.assert_allclose(d.state[:3], expected, rtol=1e-14, atol=1e-15)


def test_single_step_taylor_terms_n4():
    """For n = 4 the Taylor scheme adds sum_{j=2}^{n-i} tau^j/j! z_{i+j} to Euler's z_i."""
    lip, tau, f = 2.0, 0.05, -0.3
    z = [0.1, 0.2, -0.4, 0.8, 1.6]
    lt = DEFAULT_GAINS[4]
    k = [lt[4 - i] * lip ** ((i + 1) / 5) for i in range(4)] + [lt[0] * lip]
    euler = nonrecursive_step(z, f, tau, k)
    c = [tau**j / math.factorial(j) for j in range(5)]
    taylor = nonrecursive_step(z, f, tau, k, c)
    for i in range(5):
        extra = sum(c[j] * z[i + j] for j in range(2, 5 - i))
        assert taylor[i] == pytest.approx(euler[i] + extra, rel=1e-14, abs=1e-15)
    e = z[0] - f
    assert euler[0] == pytest.approx(z[0] + tau * (z[1] - k[0] * abs(e) ** 0.8), rel=1e-14)
    assert euler[4] == pytest.approx(z[4] - tau * k[4], rel=1e-14)


def test_first_update_sets_z0_to_f_and_returns_state_before_absorbing():
    d = RobustExactDifferentiator(3, 1.0)
    assert d.update(2.5, 0.01) == (2.5, 0.0, 0.0, 0.0)
    # e = 0 on the first step, so z0 moves by tau * z1 = 0 and nothing else moves.
    assert d.update(2.0, 0.01) == (2.5, 0.0, 0.0, 0.0)
    z = d.update(2.0, 0.01)
    assert z[0] < 2.5 and z[1] < 0.0 and z[3] < 0.0


def test_order_one_is_the_first_order_differentiator():
    """n = 1 with lt = (1.1, 1.5) and L = C is eq. (5) with first_order_gains(C)."""
    c_lip, tau = 2.0, 1e-3
    t = np.arange(3000) * tau
    samples = np.sin(3 * t) + 0.5
    red = RobustExactDifferentiator(1, c_lip, EULER)
    cascade = CascadeDifferentiator([first_order_gains(c_lip)])
    run(red, samples, tau)
    run(cascade, samples, tau)
    np.testing.assert_allclose(red.state, cascade.state, rtol=1e-9, atol=1e-12)


def test_first_order_step_matches_eq5():
    v, z, z1 = first_order_step(1.0, 0.5, 0.75, 0.1, 2.0, 3.0)
    assert v == pytest.approx(0.5 - 2.0 * 0.5)
    assert z == pytest.approx(1.0 + 0.1 * v)
    assert z1 == pytest.approx(0.5 - 0.1 * 3.0)
    assert first_order_step(1.0, 0.5, 1.0, 0.1, 2.0, 3.0) == (0.5, 1.05, 0.5)


# --------------------------------------------------------------------------- accuracy laws

# Per order, three steps: above the round-off floor (for n = 5, z_0 ~ 5e-15 and z_5 is
# noise-dominated at tau = 1e-3) and inside the asymptotic range.
SLOPE_TAUS = {1: (4e-3, 2e-3, 1e-3), 2: (4e-3, 2e-3, 1e-3), 3: (4e-3, 2e-3, 1e-3),
              4: (4e-3, 2e-3, 1e-3), 5: (1.6e-2, 8e-3, 4e-3)}
SLOPE_TOL = 0.2  # stricter than the 0.5 asked for; the largest measured deviation is 0.09


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_taylor_sampling_accuracy_law(order):
    """TAYLOR: sup |z_i - f^(i)| ~ tau^(n+1-i) for every i (Levant 2003; Livne-Levant 2014).

    f = sin 0.5t + cos 0.5t, L = 1, started from reset() (z_0 = f(0), z_i = 0), horizon
    20 s, sup over t in [10, 20]; every error is below twice its final sup from t < 4 s.
    tau = 4e-3, 2e-3, 1e-3 for n = 1..4 and 1.6e-2, 8e-3, 4e-3 for n = 5. Measured slopes:
    n=1: 1.97 0.98; n=2: 2.97 1.97 0.98; n=3: 3.95 2.97 1.94 0.91;
    n=4: 4.94 3.95 2.98 1.99 0.98; n=5: 5.99 5.00 4.00 2.99 1.99 0.96.
    """
    taus = SLOPE_TAUS[order]
    sups = []
    for tau in taus:
        t, err = estimation_errors(order, tau, horizon=20.0)
        sup = sup_abs(t, err, window=(10.0, 20.0))
        assert convergence_time(t, err, 2.0 * sup.max()) < 10.0
        sups.append(sup)
    sups = np.array(sups)
    for i in range(order + 1):
        slope = loglog_slope(taus, sups[:, i])
        assert abs(slope - (order + 1 - i)) < SLOPE_TOL, (i, slope, sups[:, i])


def test_euler_bias_n2():
    """EULER: z_1, z_2 errors are O(tau); z_1's is the half-sample secant bias f'' tau / 2.

    n = 2, L = 1, f = sin 0.5t + cos 0.5t, from reset(), horizon 20 s, window [10, 20],
    tau = 2e-3, 1e-3, 5e-4. Measured: z_1 sup error 3.68e-4, 1.80e-4, 8.93e-5 (slope 1.02),
    i.e. 1.04, 1.02, 1.01 times sup|f''| tau/2, and pointwise z_1 - f' = f'' tau/2 to within
    3% at tau = 1e-3; z_2 5.6e-3, 2.8e-3, 1.4e-3 (slope 0.99; that is the tau^1 law of the top
    derivative, which TAYLOR shares). TAYLOR's z_1 at tau = 1e-3 is 4.6e-6, 39 times smaller.
    """
    taus = (2e-3, 1e-3, 5e-4)
    sups, ratios = [], []
    for tau in taus:
        t, err = estimation_errors(2, tau, horizon=20.0, discretization=EULER)
        window = (10.0, 20.0)
        sups.append(sup_abs(t, err[:, 1:], window))
        f2 = derivative(t, 2)
        half_step = sup_abs(t, f2, window) * tau / 2
        ratios.append(sups[-1][0] / half_step)
        assert sup_abs(t, err[:, 1] - f2 * tau / 2, window) < 0.1 * half_step
    sups = np.array(sups)
    assert abs(loglog_slope(taus, sups[:, 0]) - 1.0) < 0.3
    assert abs(loglog_slope(taus, sups[:, 1]) - 1.0) < 0.3
    assert all(0.9 < r < 1.15 for r in ratios), ratios
    t, err = estimation_errors(2, 1e-3, horizon=20.0, discretization=TAYLOR)
    assert sup_abs(t, err[:, 1], (10.0, 20.0)) < sups[1, 0] / 10


def test_euler_bias_grows_with_index_n3():
    """EULER, n = 3, tau = 1e-3 (else as above): z_i - f^(i) = i f^(i+1) tau/2 for i = 1, 2.

    Measured: z_1 1.000 and z_2 2.05 times sup|f^(i+1)| tau/2; pointwise residual after
    removing i f^(i+1) tau/2 below 4% of it. (So "about |f^(i+1)| tau/2" holds for i = 1.)
    """
    tau, window = 1e-3, (10.0, 20.0)
    t, err = estimation_errors(3, tau, horizon=20.0, discretization=EULER)
    for i in (1, 2):
        bias = i * derivative(t, i + 1) * tau / 2
        assert sup_abs(t, err[:, i] - bias, window) < 0.1 * sup_abs(t, bias, window)


NOISE_EPS = (1e-2, 1e-3, 1e-4)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
@pytest.mark.slow
def test_noise_law_sinusoidal_noise(order):
    """With |noise| <= eps, sup |z_i - f^(i)| ~ eps^((n+1-i)/(n+1)) (Levant 1998, 2003).

    Noise eps sin(2000 t), eps = 1e-2, 1e-3, 1e-4; tau = 2e-4 (sampling error of z_n about
    6e-4, against at least 2e-2 from the noise), L = 1, TAYLOR, from reset(), horizon 20 s,
    window [10, 20]. Tolerance 0.1; measured deviations from the law <= 0.04 for n = 1..5
    (n=1: 0.96 0.47; n=3: 0.98 0.73 0.49 0.24; n=5: 0.96 0.81 0.66 0.50 0.33 0.15).
    """
    sups = []
    for eps in NOISE_EPS:
        t, err = estimation_errors(order, 2e-4, 20.0, noise=lambda t, eps=eps: eps * np.sin(2000.0 * t))
        sups.append(sup_abs(t, err, (10.0, 20.0)))
    sups = np.array(sups)
    for i in range(order + 1):
        slope = loglog_slope(NOISE_EPS, sups[:, i])
        assert abs(slope - (order + 1 - i) / (order + 1)) < 0.1, (i, slope)


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.slow
def test_noise_law_uniform_noise(order):
    """As above with i.i.d. uniform noise on [-eps, eps] (numpy default_rng(1)).

    The law is a worst-case bound; i.i.d. noise is partly averaged out, more so for larger
    eps at a fixed tau, so the measured slopes fall below it: n=1: 0.87 0.41; n=2: 0.92 0.60
    0.28; n=3: 0.89 0.67 0.45 0.22 (deviation <= 0.13). Tolerance 0.2, and never steeper
    than the law by more than 0.05.
    """
    sups = []
    for eps in NOISE_EPS:
        noise = eps * np.random.default_rng(1).uniform(-1.0, 1.0, 100_000)
        t, err = estimation_errors(order, 2e-4, 20.0, noise=lambda t, noise=noise: noise[: t.size])
        sups.append(sup_abs(t, err, (10.0, 20.0)))
    sups = np.array(sups)
    for i in range(order + 1):
        law = (order + 1 - i) / (order + 1)
        slope = loglog_slope(NOISE_EPS, sups[:, i])
        assert law - 0.2 < slope < law + 0.05, (i, slope)


def test_paper_cascade_on_sine():
    """The car's differentiators, gains (7, 15) then (15, 50), EULER, on sigma = sin t.

    From reset(), horizon 10 s, window [5, 10]. Measured at tau = 1e-4: |v1 - cos t| <=
    2.7e-3, |v2 + sin t| <= 0.80 (both within twice that from t = 0.1 s); at tau = 1e-3:
    2.6e-2 and 2.47, so v1 ~ tau and v2 ~ tau^(1/2) (slope 0.49): the second stage sees v1's
    O(tau) chattering as noise, the eps^(1/2) law of eq. (5).
    """
    sups = {}
    for tau in (1e-3, 1e-4):
        t = np.arange(int(round(10.0 / tau))) * tau
        out = run(CascadeDifferentiator([(7.0, 15.0), (15.0, 50.0)]), np.sin(t), tau)
        np.testing.assert_array_equal(out[:, 0], np.sin(t))
        err = np.column_stack([out[:, 1] - np.cos(t), out[:, 2] + np.sin(t)])
        sups[tau] = sup_abs(t, err, (5.0, 10.0))
        assert convergence_time(t, err, 2.0 * sups[tau].max()) < 1.0
    assert sups[1e-4][0] < 4e-3
    assert sups[1e-4][1] < 1.0
    assert abs(loglog_slope((1e-3, 1e-4), [sups[1e-3][0], sups[1e-4][0]]) - 1.0) < 0.15
    assert abs(loglog_slope((1e-3, 1e-4), [sups[1e-3][1], sups[1e-4][1]]) - 0.5) < 0.15


def test_first_order_exact_on_parabola():
    """eq. (5) with first_order_gains(C), C = 1, on f = (t - 3)^2 / 2 (f'' = 1 = C).

    From reset() (z = f(0) = 4.5, z1 = 0, so z1 starts 3 away from f'(0) = -3), horizon 20 s,
    tau = 1e-3 and 1e-4. With mu = 1.1 C only 10% above |f''| the transient is long: the
    error first stays below 0.01 at t = 9.72 s and 9.66 s (a finite time that does not
    depend on tau), and over [12, 20] |v - f'| <= 1.81 tau and 1.73 tau (exact as tau -> 0).
    """
    times = []
    for tau in (1e-3, 1e-4):
        t = np.arange(int(round(20.0 / tau))) * tau
        out = run(CascadeDifferentiator([first_order_gains(1.0)]), (t - 3.0) ** 2 / 2, tau)
        err = out[:, 1] - (t - 3.0)
        assert sup_abs(t, err, (12.0, 20.0)) < 2.5 * tau
        times.append(convergence_time(t, err, 0.01))
        assert 9.0 < times[-1] < 10.5
    assert abs(times[0] - times[1]) < 0.2


# --------------------------------------------------------------------------- state


def _drive(diff, k0, k1, tau=1e-3):
    t = np.arange(k0, k1) * tau
    return run(diff, np.sin(2 * t) + 0.1 * np.cos(7 * t), tau)


@pytest.mark.parametrize(
    "make",
    [
        lambda: RobustExactDifferentiator(4, 10.0, TAYLOR),
        lambda: RobustExactDifferentiator(2, 3.0, "euler"),
        lambda: CascadeDifferentiator([(7, 15), (15, 50)]),
    ],
    ids=["red4-taylor", "red2-euler", "cascade"],
)
def test_state_roundtrip_is_bitwise(make):
    d = make()
    _drive(d, 0, 500)
    saved = d.state
    d.state[:] = 99.0  # the property is a copy: editing it does not touch the object
    assert d.state.tobytes() == saved.tobytes()
    first = _drive(d, 500, 1000)
    d.set_state(saved)
    again = _drive(d, 500, 1000)
    assert first.tobytes() == again.tobytes()
    other = make()
    other.set_state(saved)
    assert _drive(other, 500, 1000).tobytes() == first.tobytes()


@pytest.mark.parametrize(
    "make",
    [lambda: RobustExactDifferentiator(3, 1.0), lambda: CascadeDifferentiator([(2, 1.1)] * 3)],
    ids=["red", "cascade"],
)
def test_reset_restarts_from_scratch(make):
    d = make()
    fresh = _drive(d, 0, 300)
    assert d.state[-1] == 1.0
    d.reset()
    assert not d.state.any()
    assert _drive(d, 0, 300).tobytes() == fresh.tobytes()


def test_uninitialised_saved_state_reinitialises():
    d = RobustExactDifferentiator(2, 1.0)
    d.set_state([5.0, 6.0, 7.0, 0.0])
    assert d.update(1.0, 0.1) == (1.0, 0.0, 0.0)


def test_state_layout_and_order():
    d = RobustExactDifferentiator(5, 1.0)
    assert d.order == 5 and d.state.shape == (7,) and d.state.dtype == np.float64
    c = CascadeDifferentiator([(1, 1)] * 3, TAYLOR)
    assert c.order == 3 and c.state.shape == (7,)
    assert len(c.update(0.0, 0.1)) == 4 and len(d.update(0.0, 0.1)) == 6


def test_accepts_numpy_and_int_inputs():
    a, b = RobustExactDifferentiator(2, 1), RobustExactDifferentiator(2, 1)
    for k in range(50):
        x = math.sin(0.1 * k)
        assert a.update(x, 0.01) == b.update(np.float64(x), np.float64(0.01))
    assert a.update(1, 1) == b.update(1.0, 1.0)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"order": 0, "lipschitz": 1.0}, r"order = 0: expected an integer in 1\.\.7"),
        ({"order": 8, "lipschitz": 1.0}, r"order = 8"),
        ({"order": 2.5, "lipschitz": 1.0}, r"order = 2\.5: expected an integer"),
        ({"order": 2, "lipschitz": 0.0}, r"lipschitz = 0\.0: expected a finite number > 0"),
        ({"order": 2, "lipschitz": -1.0}, r"lipschitz = -1\.0"),
        ({"order": 2, "lipschitz": math.inf}, r"lipschitz = inf"),
        ({"order": 2, "lipschitz": math.nan}, r"lipschitz = nan"),
        ({"order": 2, "lipschitz": 1.0, "gains": (1.1, 2.0)}, r"gains = .*: expected 3 values, got 2"),
        ({"order": 2, "lipschitz": 1.0, "gains": (1.1, 0.0, 2.0)}, r"gains\[1\] = 0\.0"),
        ({"order": 2, "lipschitz": 1.0, "gains": (1.1, 2.0, -2.0)}, r"gains\[2\] = -2\.0"),
        ({"order": 2, "lipschitz": 1.0, "discretization": 3}, r"discretization = 3: expected one of"),
        ({"order": 2, "lipschitz": 1.0, "discretization": "rk4"}, r"discretization = 'rk4'"),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        RobustExactDifferentiator(**kwargs)


@pytest.mark.parametrize(
    "gains, match",
    [
        ([], r"gains = \[\]: expected 1\.\.7 \(lam, mu\) pairs, got 0"),
        ([(1, 1)] * 8, r"gains = .*got 8"),
        ([(7, 15), (15,)], r"gains\[1\] = .*expected 2 values, got 1"),
        ([(7, 15), (15, -50)], r"gains\[1\]\[1\] = -50\.0"),
        (5, r"gains = 5: expected a sequence"),
    ],
)
def test_bad_cascade_gains(gains, match):
    with pytest.raises(ParameterError, match=match):
        CascadeDifferentiator(gains)


def test_cascade_rejects_implicit():
    for value in (2, "implicit"):
        with pytest.raises(ParameterError, match=rf"discretization = {value!r}: expected one of"):
            CascadeDifferentiator([(7, 15)], value)


def test_first_order_gains_rejects_bad_lipschitz():
    with pytest.raises(ParameterError, match=r"lipschitz = -2\.0"):
        first_order_gains(-2.0)


@pytest.mark.parametrize(
    "make",
    [lambda: RobustExactDifferentiator(3, 1.0), lambda: CascadeDifferentiator([(7, 15), (15, 50)])],
    ids=["red", "cascade"],
)
@pytest.mark.parametrize(
    "f, tau, error, match",
    [
        (math.nan, 0.01, MeasurementError, r"f = nan: expected a finite measurement"),
        (math.inf, 0.01, MeasurementError, r"f = inf"),
        (np.float64(-np.inf), 0.01, MeasurementError, r"f = -inf"),
        ("abc", 0.01, MeasurementError, r"f = 'abc': expected a finite measurement"),
        (None, 0.01, MeasurementError, r"f = None"),
        (0.5, 0.0, ParameterError, r"tau = 0\.0: expected a finite number > 0"),
        (0.5, -1e-3, ParameterError, r"tau = -0\.001"),
        (0.5, math.inf, ParameterError, r"tau = inf"),
        (0.5, math.nan, ParameterError, r"tau = nan"),
        (0.5, "0.01", ParameterError, r"tau = '0\.01'"),
    ],
)
def test_failed_update_changes_nothing(make, f, tau, error, match):
    for initialised in (False, True):
        d = make()
        if initialised:
            _drive(d, 0, 100)
        before = d.state
        with pytest.raises(error, match=match):
            d.update(f, tau)
        assert d.state.tobytes() == before.tobytes()
        assert _drive(d, 100, 150).tobytes() == _drive(_restored(make, before), 100, 150).tobytes()


def _restored(make, state):
    d = make()
    d.set_state(state)
    return d


@pytest.mark.parametrize(
    "state, match",
    [
        ([0.0, 0.0, 1.0], r"state = .*expected 4 finite numbers"),
        ([0.0, math.nan, 0.0, 1.0], r"state = .*finite"),
        ([0.0, 0.0, 0.0, 0.5], r"state\[-1\] = 0\.5: expected 0\.0 or 1\.0"),
        ("abc", r"state = 'abc'"),
    ],
)
def test_bad_state(state, match):
    d = RobustExactDifferentiator(2, 1.0)
    _drive(d, 0, 10)
    before = d.state
    with pytest.raises(ParameterError, match=match):
        d.set_state(state)
    assert d.state.tobytes() == before.tobytes()
