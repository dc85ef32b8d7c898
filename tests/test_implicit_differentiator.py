"""Tests of the implicit discretization (IMPLICIT = 2) of the arbitrary-order differentiator.

What is asserted: the implicit equations hold after a step (dead zone and root branch); the
root finder's residual and iteration count; the output weights are Newton's backward
formula; on polynomials of degree <= n (n = 1..7) the error after convergence is at the
round-off of the formula and the top estimate does not switch, where Euler's and Taylor's do;
the sampling law tau^(n+1-i) and the noise law eps^((n+1-i)/(n+1)) for n = 1..5; state
handling and bad input; the controller accepts it for the arbitrary-order differentiator and
rejects it for the cascade.
"""
import math
from fractions import Fraction

import numpy as np
import pytest

from hosm.studies.differentiators import (
    noise_slopes,
    polynomial,
    polynomial_run,
    sampling_slopes,
    steady_polynomial,
    switches,
)
from hosm import models
from hosm_core.differentiators import (
    DEFAULT_GAINS,
    EULER,
    IMPLICIT,
    IMPLICIT_MAX_ITER,
    TAYLOR,
    RobustExactDifferentiator,
    implicit_output_weights,
    implicit_outputs,
    implicit_root,
    implicit_step,
)
from hosm_core.errors import MeasurementError, ParameterError

HosmController = models.component("HosmController")

ULP = 2.0**-52


def _gains_k(n, lip):
    lt = DEFAULT_GAINS[n]
    return [lt[n - i] * lip ** ((i + 1) / (n + 1)) for i in range(n)] + [lt[0] * lip]


# --------------------------------------------------------------------------- equations


@pytest.mark.parametrize("n", [1, 2, 4, 7])
@pytest.mark.parametrize("offset", [0.3, -0.02, 1e-9])
def test_step_satisfies_the_implicit_equations(n, offset):
    """After a step, z(k) solves z_i(k) = z_i(k-1) + h z_{i+1}(k) - h k_i |e|^((n-i)/(n+1)) s,
    z_n(k) = z_n(k-1) - h k_n s, e = z_0(k) - f(k), with s = sign(e) off the sliding set and
    |s| <= 1 on it (e = 0 to round-off). offset = z_0(k-1) - f(k) picks the branch: 0.3 and
    -0.02 give the root branch, 1e-9 the dead zone (lt_0 L h^(n+1) >= 1.1e-8 for h = 0.1)."""
    lip, h, f = 2.0, 0.1, 0.4
    z = [f + offset] + [0.0] * n  # z_j = 0: P = z_0 - f = offset
    new = implicit_step(z, f, h, DEFAULT_GAINS[n], lip)
    k = _gains_k(n, lip)
    e = new[0] - f
    s = (z[n] - new[n]) / (h * k[n])
    dead = abs(offset) <= DEFAULT_GAINS[n][0] * lip * h ** (n + 1)
    if dead:
        assert abs(e) <= 4 * ULP * abs(f) and abs(s) <= 1.0
        # P = (f + offset) - f carries the rounding of f + offset: 4e-8 of offset
        assert s == pytest.approx(offset / (DEFAULT_GAINS[n][0] * lip * h ** (n + 1)), rel=1e-6)
    else:
        assert e != 0.0 and s == math.copysign(1.0, e) == math.copysign(1.0, offset)
    for i in range(n):
        term = abs(e) ** ((n - i) / (n + 1)) * s
        rhs = z[i] + h * new[i + 1] - h * k[i] * term
        assert new[i] == pytest.approx(rhs, rel=1e-12, abs=1e-14 * (1 + abs(z[i])))


def test_dead_zone_boundary_is_continuous():
    """Just inside and just outside |P| = lt_0 L h^(n+1) the steps agree to round-off."""
    n, lip, h = 3, 1.0, 0.1
    edge = DEFAULT_GAINS[n][0] * lip * h ** (n + 1)
    inside = implicit_step([edge * (1 - 1e-12), 0.0, 0.0, 0.0], 0.0, h, DEFAULT_GAINS[n], lip)
    outside = implicit_step([edge * (1 + 1e-12), 0.0, 0.0, 0.0], 0.0, h, DEFAULT_GAINS[n], lip)
    np.testing.assert_allclose(inside, outside, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("n", range(1, 8))
def test_root_residual_and_iteration_count(n):
    """G(rho) = q to a few ulp, and 9 Newton evaluations always suffice (the result with
    max_iter = 9 is the result with the cap), over q = lt_0 (1 + 1e-15 .. 1) and 1 .. 1e40."""
    lt = DEFAULT_GAINS[n]
    rng = np.random.default_rng(n)
    qs = np.concatenate([lt[0] * (1 + 10 ** rng.uniform(-15, 0, 300)),
                         10 ** rng.uniform(0.05, 40, 700)])
    for q in qs.tolist():
        rho = implicit_root(q, lt)
        assert rho > 0.0
        g = rho ** (n + 1) + sum(lt[m] * rho**m for m in range(n + 1))
        assert abs(g - q) <= 8 * ULP * q, (q, rho, g)
        assert implicit_root(q, lt, max_iter=9) == rho
    assert IMPLICIT_MAX_ITER >= 9


def test_output_weights_are_newtons_backward_formula():
    """A_1j = 1/j, A_jj = 1, and sum_j A_ij nabla^j p(k) = h^i p^(i)(t_k) exactly (in
    rationals) for every polynomial of degree <= 7 with integer coefficients tried."""
    a = implicit_output_weights(7)
    assert [a[1][j] for j in range(1, 8)] == [Fraction(1, j) for j in range(1, 8)]
    assert all(a[j][j] == 1 for j in range(8)) and all(a[i][j] == 0 for i in range(8)
                                                       for j in range(i))
    rng = np.random.default_rng(3)
    for _ in range(5):
        coef = [int(c) for c in rng.integers(-9, 10, 8)]
        p = lambda t, coef=coef: sum(Fraction(c) * t**m for m, c in enumerate(coef))  # noqa: E731
        samples = [p(Fraction(-k)) for k in range(8)]  # t_k = 0, h = 1
        diffs = [samples]
        for _ in range(7):
            prev = diffs[-1]
            diffs.append([prev[k] - prev[k + 1] for k in range(len(prev) - 1)])
        nabla = [d[0] for d in diffs]
        for i in range(8):
            exact = math.factorial(i) * coef[i]  # p^(i)(0)
            assert sum(a[i][j] * nabla[j] for j in range(i, 8)) == exact


def test_outputs_combine_the_states():
    z = [1.0, 2.0, 3.0, 4.0]
    h = 0.5
    a = implicit_output_weights(3)
    w = [[float(a[i][j]) * h ** (j - i) for j in range(4)] for i in range(4)]
    y = implicit_outputs(z, w)
    assert y[0] == 1.0 and y[3] == 4.0
    assert y[1] == pytest.approx(2.0 + h * 3.0 / 2 + h**2 * 4.0 / 3, rel=1e-15)
    assert y[2] == pytest.approx(3.0 + h * 4.0, rel=1e-15)


# --------------------------------------------------------------------------- no bias, no chattering


def _roundoff_bound(order, tau, fmax):
    """What 1 ulp of sample error does to Newton's formula: h^-i sum_j A_ij 2^j ulp(max |f|)."""
    a = implicit_output_weights(order)
    return np.array([sum(float(a[i][j]) * 2**j for j in range(i, order + 1)) * ULP * fmax
                     / tau**i for i in range(order + 1)])


@pytest.mark.parametrize("order", range(1, 8))
def test_exact_on_polynomials_of_degree_up_to_n(order):
    """Degree 0..n, f = sum_{j<=deg} ((t-10)/4)^j / j!, L = 1, tau = 0.05, from reset(),
    horizon 20 s: over [10, 20] every |y_i - f^(i)| is below 4 times the round-off bound of
    Newton's formula (measured: 0.1 to 1.14 times it); Taylor's error on the degree-n
    polynomial is above 100 times that bound for some i (measured: at least 380 times)."""
    tau, window = 0.05, 10.0
    for degree in range(order + 1):
        t, y, exact = polynomial_run(order, degree, IMPLICIT, tau)
        keep = t >= window
        bound = _roundoff_bound(order, tau, np.abs(exact[keep, 0]).max())
        err = np.abs(y - exact)[keep].max(axis=0)
        assert np.all(err <= 4 * bound), (degree, err / bound)
    for other in (EULER, TAYLOR):
        t, y, exact = polynomial_run(order, order, other, tau)
        keep = t >= window
        err = np.abs(y - exact)[keep].max(axis=0)
        assert np.max(err / bound) > 100.0, (other, err / bound)


@pytest.mark.parametrize("order", range(1, 8))
def test_no_switching_on_polynomials(order):
    """On the degree-n polynomial (f^(n) constant), after convergence, y_n is constant to
    4 times the round-off bound and makes no switch (no reversal of an increment above half of
    lt_0 L tau, the size of a switch of the top correction); Euler's top state switches at
    least 20 times over the 200 samples of [10, 20] (tau = 0.05, L = 1; measured 49 to 160),
    by the full lt_0 L tau per step."""
    tau = 0.05
    err, sw = steady_polynomial(order, IMPLICIT, tau)
    t, y, exact = polynomial_run(order, order, IMPLICIT, tau)
    keep = t >= 10.0
    top = y[keep, order]
    assert np.ptp(top) <= 4 * _roundoff_bound(order, tau, np.abs(exact[keep, 0]).max())[order]
    assert sw == 0
    err_e, sw_e = steady_polynomial(order, EULER, tau)
    assert sw_e >= 20
    t, y, _ = polynomial_run(order, order, EULER, tau)
    steps = np.abs(np.diff(y[t >= 10.0, order]))
    assert np.max(steps) == pytest.approx(DEFAULT_GAINS[order][0] * tau, rel=1e-9)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_degree_n_plus_one_stays_smooth(order):
    """f = p_{n+1} with |f^(n+1)| = 1/4^(n+1) < lt_0 L (L = 1): after convergence the step
    stays on the sliding set, so y_n moves by exactly h f^(n+1) per step (the second
    differences of y_n are round-off), and the errors are Newton's remainder, O(tau)."""
    tau = 0.05
    t, y, exact = polynomial_run(order, order + 1, IMPLICIT, tau)
    keep = t >= 10.0
    top = y[keep, order]
    d1 = np.diff(top)
    assert switches(top, DEFAULT_GAINS[order][0] * tau) == 0
    fn1 = 1.0 / 4 ** (order + 1)
    bound = _roundoff_bound(order, tau, np.abs(exact[keep, 0]).max())[order]
    np.testing.assert_allclose(d1, tau * fn1, rtol=0, atol=8 * bound)
    err = np.abs(y - exact)[keep].max(axis=0)
    # the backward-difference estimate of f^(n) lags by n tau / 2 on a polynomial of degree n+1,
    # and the output formula removes that lag exactly for f^(n): only rounding is left
    assert err[order] == pytest.approx(order * tau / 2 * fn1, rel=1e-6)


# --------------------------------------------------------------------------- accuracy laws


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_sampling_accuracy_law(order):
    """sup |y_i - f^(i)| ~ tau^(n+1-i) for i >= 1 within 0.2, and y_0 = f(t_k) to 4 ulp.

    f = sin 0.5t + cos 0.5t, L = 1, from reset(), horizon 20 s, sup over [10, 20], every
    error below twice its final sup from t < 4 s. tau = SLOPE_TAUS[n] of
    hosm.studies.differentiators: (4, 2, 1)e-3 for n = 1, 2; (8, 4, 2)e-3 for n = 3;
    (32, 16, 8)e-3 for n = 4; (64, 32, 16)e-3 for n = 5 (at the Taylor test's smaller steps
    the round-off of the samples, amplified 2^n / tau^i by the output formula, flattens the
    slopes of n = 4, 5). Measured: 1.00; 2.00 1.00; 3.00 2.00 1.00; 3.99 2.99 2.00 1.00;
    4.99 3.99 2.99 2.00 1.00. y_0 is z_0 = f(t_k) on the sliding set: no error to fit.
    """
    slopes, sups, t_conv = sampling_slopes(order, IMPLICIT)
    assert t_conv < 4.0
    assert np.all(sups[:, 0] <= 4 * ULP * 2.0)  # |f| <= sqrt(2)
    for i in range(1, order + 1):
        assert abs(slopes[i] - (order + 1 - i)) < 0.2, (i, slopes[i], sups[:, i])


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
@pytest.mark.slow
def test_noise_law_sinusoidal_noise(order):
    """With noise eps sin(2000 t), eps = 1e-2, 1e-3, 1e-4, tau = 2e-4, L = 1, window [10, 20]:
    slopes within 0.1 of (n+1-i)/(n+1) (as for Taylor). Measured deviations <= 0.045."""
    slopes, _ = noise_slopes(order, IMPLICIT)
    for i in range(order + 1):
        assert abs(slopes[i] - (order + 1 - i) / (order + 1)) < 0.1, (i, slopes[i])


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.slow
def test_noise_law_uniform_noise(order):
    """i.i.d. uniform noise on [-eps, eps] (default_rng(1)), else as above: slopes between
    the law - 0.2 and the law + 0.05 (as for Taylor; the law is a worst-case bound)."""
    slopes, _ = noise_slopes(order, IMPLICIT, kind="uniform")
    for i in range(order + 1):
        law = (order + 1 - i) / (order + 1)
        assert law - 0.2 < slopes[i] < law + 0.05, (i, slopes[i])


# --------------------------------------------------------------------------- wrapper and state


def test_first_update_and_the_step_used():
    """The first call returns (f, 0, ..); the step from t_(k-1) to t_k uses the tau given with
    the sample of t_(k-1), so the tau of the current call does not change its output."""
    a = RobustExactDifferentiator(3, 2.0, IMPLICIT)
    b = RobustExactDifferentiator(3, 2.0, "implicit")
    assert a.update(1.5, 0.01) == (1.5, 0.0, 0.0, 0.0)
    b.update(1.5, 0.01)
    ya, yb = a.update(1.6, 0.01), b.update(1.6, 0.7)
    assert ya == yb and ya[1] > 0.0
    assert a.update(1.7, 0.01) != b.update(1.7, 0.01)  # b steps by 0.7 now
    assert a.state[4] == 0.01 and b.state[4] == 0.01


def test_uses_the_sample_of_the_same_instant():
    """A step in f at t_k shows in y_0(t_k) at once (the explicit schemes show it one call
    later): y_0 = z_0 = f(t_k) on the sliding set."""
    d = RobustExactDifferentiator(2, 1.0, IMPLICIT)
    for _ in range(200):
        d.update(0.0, 0.01)
    y = d.update(1e-12, 0.01)  # inside the dead zone: lt_0 L h^3 = 1.1e-6
    assert y[0] == 1e-12


def _drive(diff, k0, k1, tau=1e-3):
    t = np.arange(k0, k1) * tau
    return np.array([diff.update(x, tau) for x in (np.sin(2 * t) + 0.1 * np.cos(7 * t)).tolist()])


def test_state_roundtrip_is_bitwise():
    d = RobustExactDifferentiator(4, 10.0, IMPLICIT)
    _drive(d, 0, 500)
    saved = d.state
    assert saved.shape == (7,) and saved[5] == 1e-3 and saved[6] == 1.0
    first = _drive(d, 500, 1000)
    d.set_state(saved)
    assert _drive(d, 500, 1000).tobytes() == first.tobytes()
    other = RobustExactDifferentiator(4, 10.0, IMPLICIT)
    other.set_state(saved)
    assert _drive(other, 500, 1000).tobytes() == first.tobytes()
    d.reset()
    assert not d.state.any()


@pytest.mark.parametrize(
    "state, match",
    [
        ([0.0, 0.0, 0.0, 1.0], r"state = .*expected 5 finite numbers"),
        ([0.0, 0.0, 0.0, 0.0, 1.0], r"state\[3\] = 0\.0: expected the step tau > 0"),
        ([0.0, 0.0, 0.0, -1e-3, 1.0], r"state\[3\] = -0\.001"),
        ([0.0, 0.0, 0.0, 1e-3, 0.5], r"state\[-1\] = 0\.5"),
    ],
)
def test_bad_state(state, match):
    d = RobustExactDifferentiator(2, 1.0, IMPLICIT)
    _drive(d, 0, 10)
    before = d.state
    with pytest.raises(ParameterError, match=match):
        d.set_state(state)
    assert d.state.tobytes() == before.tobytes()


@pytest.mark.parametrize(
    "f, tau, error, match",
    [
        (math.nan, 0.01, MeasurementError, r"f = nan: expected a finite measurement"),
        (0.5, 0.0, ParameterError, r"tau = 0\.0: expected a finite number > 0"),
        (0.5, math.inf, ParameterError, r"tau = inf"),
        (0.5, 1e-80, ParameterError, r"tau = 1e-80: expected a step with 1e-300 < L tau\^\(n\+1\)"),
        (0.5, 1e100, ParameterError, r"tau = 1e\+100: expected a step"),
    ],
)
def test_failed_update_changes_nothing(f, tau, error, match):
    d = RobustExactDifferentiator(3, 1.0, IMPLICIT)
    _drive(d, 0, 100)
    before = d.state
    with pytest.raises(error, match=match):
        d.update(f, tau)
    assert d.state.tobytes() == before.tobytes()


def test_repr_and_attribute():
    d = RobustExactDifferentiator(2, 1.0, 2)
    assert d.discretization == IMPLICIT and "IMPLICIT" in repr(d)


# --------------------------------------------------------------------------- in the controller


def test_controller_selects_it_for_the_arbitrary_order_differentiator():
    """discretization = 2 with differentiator = 1: the controller's estimates are the
    implicit differentiator's outputs at the same instant."""
    core = HosmController(r=3, alpha=20.0, differentiator=1, discretization=2,
                          differentiator_gain=50.0)
    ref = RobustExactDifferentiator(2, 50.0, IMPLICIT)
    inputs = dict.fromkeys(core.INPUTS, 0.0)
    p = polynomial(2)
    for k in range(300):
        t = k * 0.01
        out = core.do_step(t, 0.01, {**inputs, "sigma": float(p(t))})
        y = ref.update(float(p(t)), 0.01)
        assert (out["sigma_hat_1"], out["sigma_hat_2"]) == y[1:]


def test_controller_rejects_it_for_the_cascade():
    with pytest.raises(ParameterError, match=r"discretization = 2: expected 0 or 1 with "
                                             r"differentiator = 0 \(the cascade\)"):
        HosmController(r=3, alpha=20.0, differentiator=0, discretization=2)
    with pytest.raises(ParameterError, match=r"discretization = 3: expected an integer in 0\.\.2"):
        HosmController(r=3, alpha=20.0, differentiator=1, discretization=3)


@pytest.mark.fmus
def test_controller_fmu_with_the_implicit_differentiator_equals_the_core(fmu_dir):
    """The built HosmController FMU (pythonfmu, run by fmpy's simulate_fmu) with
    differentiator = 1, discretization = 2 gives the in-process core's outputs to 1e-12 over
    256 steps of h = 2^-7 on sigma = sin 3t + 0.2 (held over each step)."""
    from fmpy import simulate_fmu

    from hosm import builder

    path = builder.ensure(fmu_dir)["HosmController"]
    h, count = 2.0**-7, 256
    params = dict(r=3, alpha=2.0, differentiator=1, discretization=2, differentiator_gain=30.0,
                  t_enable=0.05)
    values = [math.sin(3 * k * h) + 0.2 for k in range(count)]
    names = HosmController.INPUTS
    rows = []
    for k, v in enumerate(values):
        row = [v if name == "sigma" else 0.0 for name in names]
        rows += [(k * h, *row), ((k + 1) * h, *row)]
    signal = np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])
    result = simulate_fmu(str(path), start_time=0.0, stop_time=count * h, output_interval=h,
                          start_values=params, input=signal,
                          output=list(HosmController.OUTPUTS))
    core = HosmController(**params)
    expected = [core.outputs()]
    inputs = dict.fromkeys(names, 0.0)
    for k, v in enumerate(values):
        expected.append(dict(core.do_step(k * h, h, {**inputs, "sigma": v})))
    assert len(result) == count + 1
    for name in ("u", "sigma_hat_1", "sigma_hat_2"):
        want = np.array([row[name] for row in expected])
        assert np.max(np.abs(result[name] - want)) <= 1e-12, name
    assert np.any(result["sigma_hat_2"] != 0.0)
