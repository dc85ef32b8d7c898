"""Tests of hosm_core.implicit: the implicit nested and quasi-continuous laws.

- Existence and uniqueness (docs/design/implicit-law.md): psi(x^(v)) is continuous, piecewise
  affine and strictly increasing in v, so u in -alpha Sign(psi(x^(u))) has exactly one
  solution. Asserted across the state space (hypothesis, states at every scale around the
  sampling scale tau^(r-j) and far from it, r = 1..8, any tau, g_n, alpha, reach, kappa): the
  answer satisfies the inclusion to rounding, psi is nondecreasing on a grid of v, it agrees
  with an independent bisection, and the walk ends within 2 r - 1 evaluations (its budget is
  2 r + 1).
- The quasi-continuous law's closed form solves u = -alpha sat(Psi(x^(u))).
- The reach factors put the linear regime's poles at 1/2 (characteristic polynomial).
- On x^(r) = u + 0.5 cos t (exact derivatives), the implicit law is far more accurate than
  the explicit one, never saturates, and its TV(u) per second is that of the equivalent
  control (0.5 |sin t| averaged: 1/pi = 0.318 over whole periods).
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hosm_core import implicit, laws
from hosm_core.controller import SlidingController
from hosm_core.errors import ParameterError
from hosm_core.metrics import chattering, loglog_slope
from hosm_core.plants import IntegratorChain


@st.composite
def cases(draw, max_r=8):
    r = draw(st.integers(1, max_r))
    tau = 10.0 ** draw(st.floats(-5, -1))
    gain = 10.0 ** draw(st.floats(-1, 2))
    mag = 10.0 ** draw(st.floats(-1, 4))
    alpha = mag if draw(st.booleans()) else -mag
    d = []
    for j in range(r):
        kind = draw(st.integers(0, 5))
        if kind == 0:
            d.append(0.0)
        else:  # around the sampling scale g alpha tau^(r-j), 1e-4 .. 1e4 times it
            scale = gain * mag * tau ** (r - j) * 10.0 ** draw(st.floats(-4, 4))
            d.append(draw(st.floats(-1.0, 1.0)) * scale)
    if draw(st.booleans()):
        reach = None
    else:
        reach = tuple(draw(st.floats(0.05, 3.0)) for _ in range(r - 1))
    kappa = 1.0 if draw(st.booleans()) else draw(st.floats(0.1, 1.0))
    return r, tuple(d), tau, gain, alpha, reach, kappa


def _setup(r, d, tau, gain, reach):
    beta, p = laws.default_beta(r), float(laws.default_p(r))
    reach = implicit.default_reach(r) if reach is None else reach
    base, slope = implicit.prediction(d, tau, gain)
    bounds = implicit.nested_bounds(d, beta, p)
    gains = [c / tau for c in reach]
    return beta, p, reach, base, slope, bounds, gains


@settings(max_examples=400, deadline=None)
@given(cases())
def test_nested_solution_exists_is_unique_and_found(case):
    r, d, tau, gain, alpha, reach, kappa = case
    beta, p, reach_, base, slope, bounds, gains = _setup(r, d, tau, gain, reach)
    u, phi, n = implicit.implicit_nested_solve(d, tau, alpha, beta, p, gain, reach, kappa)
    mag = abs(alpha)
    v = u if alpha > 0 else -u
    offset = (1.0 - kappa) * implicit.nested_value(d, (0.0,) * r, 0.0, bounds, gains) \
        if kappa != 1.0 else 0.0

    def f(x):
        return implicit.nested_value(base, slope, x, bounds, gains) - offset

    # the size of the terms psi is made of, for the rounding tolerance
    scale = sum(abs(b) for b in base) * max(gains + [1.0]) ** (r - 1) + \
        sum(bounds) * max(gains + [1.0]) ** (r - 1) + slope[-1] * mag + abs(offset)
    tol = 1e-12 * scale
    assert -mag <= v <= mag
    assert n <= 2 * r - 1
    if v == mag:
        assert f(mag) <= tol
    elif v == -mag:
        assert f(-mag) >= -tol
    else:
        assert abs(f(v)) <= tol
    assert abs(phi - offset - f(v)) <= tol
    # uniqueness: F nondecreasing on a grid (strictly increasing by slope_{r-1} > 0)
    grid = np.linspace(-mag, mag, 41)
    vals = [f(x) for x in grid]
    assert all(b - a >= -tol for a, b in zip(vals, vals[1:]))
    # an independent bisection agrees
    lo, hi = -mag, mag
    if f(lo) >= 0:
        ref = lo
    elif f(hi) <= 0:
        ref = hi
    else:
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            if f(mid) > 0:
                hi = mid
            else:
                lo = mid
        ref = 0.5 * (lo + hi)
    slope_min = slope[-1]
    assert abs(v - ref) <= 4 * tol / slope_min + 1e-13 * mag


@settings(max_examples=300, deadline=None)
@given(cases())
def test_quasi_continuous_fixed_point(case):
    r, d, tau, gain, alpha, reach, kappa = case
    beta = laws.default_beta(r, laws.QUASI_CONTINUOUS)
    reach_ = implicit.default_reach(r) if reach is None else reach
    u, phi = implicit.implicit_qc_law(d, tau, alpha, beta, gain, reach, kappa)
    mag = abs(alpha)
    v = u if alpha > 0 else -u
    base, slope = implicit.prediction(d, tau, gain)
    big_p, big_q, n, now = implicit.qc_affine(d, base, slope, beta, [c / tau for c in reach_])
    assert big_q >= slope[-1] > 0.0 and n >= 0.0
    offset = (1.0 - kappa) * now if kappa != 1.0 else 0.0
    assert -mag <= v <= mag
    arg = big_p + big_q * v - offset
    scale = abs(big_p) + big_q * mag + abs(offset) + n
    if abs(v) < mag:  # v = -mag arg / N exactly (the landing where N = 0)
        assert abs(v * n + mag * arg) <= 1e-12 * mag * scale
    elif v == mag:
        assert arg <= -n + 1e-12 * scale
    else:
        assert arg >= n - 1e-12 * scale
    assert phi == big_p + big_q * v


@pytest.mark.parametrize("r", range(2, 9))
def test_reach_puts_the_linear_poles_at_one_half(r):
    """With every clamp inside, psi_{r-1} = sum_j a_j x_j / tau^(r-1-j); landing it on zero
    from the exact ZOH chain gives the closed loop z (z - 1/2)^(r-1) (tau = 1)."""
    c = implicit.default_reach(r)
    a = [math.prod(c[j:]) for j in range(r)]  # a_j = c_{j+1} ... c_{r-1}
    assert a[-1] == 1.0
    A = np.array([[1.0 / math.factorial(m - j) if m >= j else 0.0 for m in range(r)]
                  for j in range(r)])
    B = np.array([1.0 / math.factorial(r - j) for j in range(r)])
    K = (np.array(a) @ A) / (np.array(a) @ B)
    char = np.poly(A - np.outer(B, K))
    want = np.poly([0.0] + [0.5] * (r - 1))
    np.testing.assert_allclose(char, want, atol=1e-10)
    assert implicit.surface_coefficients(r)[-1] == 1
    assert implicit.reach_factors(r) == tuple(float(x / y) for x, y in zip(
        implicit.surface_coefficients(r)[:-1], implicit.surface_coefficients(r)[1:]))


def test_reach_of_a_pole_is_the_exact_reach_to_rounding():
    """implicit.reach_of_pole (floating point, the FMU's implicit_pole) is within 4e-14
    (relative) of the exact reach_factors at every pole k / 1000 in [0, 1), r = 1..8; at 1/2
    it is default_reach itself; and its poles are those asked (characteristic polynomial of
    the closed loop z (z - pole)^(r - 1), r = 4, pole 11/20)."""
    from fractions import Fraction
    worst = 0.0
    for r in range(1, 9):
        assert implicit.reach_of_pole(r, 0.5) == implicit.default_reach(r)
        for k in range(1000):
            got, want = implicit.reach_of_pole(r, k / 1000), implicit.reach_factors(
                r, Fraction(k / 1000))
            assert len(got) == r - 1 and all(c > 0.0 for c in got)
            worst = max([worst] + [abs(x - y) / y for x, y in zip(got, want)])
    assert worst < 4e-14, worst
    c = implicit.reach_of_pole(4, 0.55)
    a = [math.prod(c[j:]) for j in range(4)]
    A = np.array([[1.0 / math.factorial(m - j) if m >= j else 0.0 for m in range(4)]
                  for j in range(4)])
    B = np.array([1.0 / math.factorial(4 - j) for j in range(4)])
    K = (np.array(a) @ A) / (np.array(a) @ B)
    np.testing.assert_allclose(np.poly(A - np.outer(B, K)), np.poly([0.0] + [0.55] * 3),
                               atol=1e-10)


def test_r_1_is_the_implicit_first_order_law_and_r_2_reach():
    assert implicit.default_reach(1) == ()
    assert implicit.default_reach(2) == (2.0 / 3.0,)
    # r = 1: u = sat(-x_0 / (g tau)) (Acary & Brogliato 2010)
    for x0, want in ((0.1, -0.1 / (2.0 * 0.1)), (5.0, -1.0), (-5.0, 1.0), (0.0, 0.0)):
        u, phi = implicit.implicit_nested_law((x0,), 0.1, 1.0, (), 1.0, 2.0)
        assert u == pytest.approx(want, rel=1e-15)


@pytest.mark.parametrize("bad, match", [
    (dict(input_gain=0.0), r"^input_gain = 0\.0: the implicit law \(law_discretization = 1\) "
                           r"needs the nominal gain g_n > 0$"),
    (dict(input_gain=-1.0), r"input_gain = -1\.0: the implicit law"),
    (dict(input_gain=float("nan")), r"input_gain = nan"),
    (dict(law_discretization=2), r"law_discretization = 2: expected 0 \(explicit\) or 1"),
    (dict(law_discretization="backward"), r"law_discretization = 'backward'"),
    (dict(relaxation=0.0), r"relaxation = 0\.0: expected a number in \(0, 1\]"),
    (dict(relaxation=1.5), r"relaxation = 1\.5"),
    (dict(reach=(1.0,)), r"reach"),
    (dict(reach=(1.0, -1.0, 1.0)), r"reach"),
    (dict(pole=1.0), r"^implicit_pole = 1\.0: expected a number in \[0, 1\) \(the pole of the "
                     r"implicit law's linear regime\)$"),
    (dict(pole=-0.1), r"implicit_pole = -0\.1: expected a number in \[0, 1\)"),
    (dict(pole=float("nan")), r"implicit_pole = nan"),
    (dict(pole=0.6, reach=(1.0, 1.0, 1.0)), r"^reach = \(1\.0, 1\.0, 1\.0\) and pole = 0\.6: "
                                            r"expected one of them$"),
])
def test_controller_checks_implicit_parameters(bad, match):
    with pytest.raises(ParameterError, match=match):
        SlidingController(4, 40.0, **{"law_discretization": 1, "input_gain": 1.0, **bad})


def test_explicit_law_takes_input_gain_zero_or_more():
    assert SlidingController(4, 40.0).input_gain == 0.0
    assert SlidingController(4, 40.0, input_gain=2.5).input_gain == 2.5
    with pytest.raises(ParameterError, match=r"^input_gain = -1\.0: expected g_n >= 0 "
                                             r"\(0: not given\)$"):
        SlidingController(4, 40.0, input_gain=-1.0)


def test_explicit_path_unchanged_and_state_shape():
    """law_discretization = 0 gives the doubles of the laws themselves; the implicit state
    has the previous output appended and restores."""
    d = (0.1, -0.2, 0.05, 0.3)
    c = SlidingController(4, 40.0, discrete=True, control_integrators=1)
    c0 = SlidingController(4, 40.0, discrete=True, control_integrators=1,
                           law_discretization=0, input_gain=5.0)
    for k in range(5):
        x = [v * (k + 1) for v in d]
        assert c.step(x, 1e-2) == c0.step(x, 1e-2)
    assert c0.state.shape == (2,)
    ci = SlidingController(4, 40.0, discrete=True, control_integrators=1, law_discretization=1,
                           input_gain=1.0)
    ci.step(d, 1e-2)
    s = ci.state
    assert s.shape == (3,) and s[-1] == ci._prev_w
    cj = SlidingController(4, 40.0, discrete=True, control_integrators=1, law_discretization=1,
                           input_gain=1.0)
    cj.set_state(s)
    assert cj.step(d, 1e-2) == ci.step(d, 1e-2)
    with pytest.raises(ParameterError, match=r"expected \(3,\)"):
        cj.set_state([0.0, 0.0])


def test_reconstructed_top_is_exact_on_the_nominal_chain():
    """eq. (4)'s implicit form: sigma^(r-1) rebuilt from two samples of sigma^(r-2) and the
    held control equals the chain's own, for sigma^(r) = g w."""
    x = (0.3, -1.2, 0.7, 2.0)
    tau, g, w = 1e-2, 3.0, -0.4
    from hosm_core.zoh import chain_step
    y = chain_step(x, g * w, tau)
    top = implicit.reconstructed_top(y[:3], x[2], w, tau, g)
    assert top == pytest.approx(y[3], rel=1e-12)


def _chain_run(r, alpha, tau, discretization, law=laws.NESTED, stop=20.0, window=(16.0, 20.0)):
    chain = IntegratorChain(r, [1.0] * r, disturbance_amplitude=0.5, disturbance_frequency=1.0)
    ctrl = SlidingController(r, alpha, law=law, law_discretization=discretization,
                             input_gain=1.0)
    n = round(stop / tau)
    t = np.arange(1, n + 1) * tau
    us, sig = np.empty(n), np.empty((n, r))
    for k in range(n):
        u, _ = ctrl.step(chain.sigma(), tau)
        chain.advance(u, tau)
        us[k] = u
        sig[k] = chain.sigma()
    mask = (t >= window[0]) & (t <= window[1])
    return np.max(np.abs(sig[mask]), axis=0), chattering(t, us, alpha, window)


@pytest.mark.parametrize("r, alpha, law", [(2, 2.0, laws.NESTED), (3, 5.0, laws.NESTED),
                                           (4, 40.0, laws.NESTED),
                                           (4, 40.0, laws.QUASI_CONTINUOUS)])
def test_implicit_law_on_a_disturbed_chain(r, alpha, law):
    """x^(r) = u + 0.5 cos t from x = (1, ..., 1), tau = 1e-2, window [16, 20]: the implicit
    law lands the disturbance's one-step miss only: sup |sigma| below the explicit law's (4x
    for r = 2, 300x for nested r = 4, 20x for the quasi-continuous r = 4, whose explicit form
    is already 50x better), every sigma^(j) below the explicit one, no saturated step, TV(u) /
    s within 3 % of the equivalent control's (0.5 sin t over the window: 0.318)."""
    ex, ex_ch = _chain_run(r, alpha, 1e-2, implicit.EXPLICIT, law)
    im, im_ch = _chain_run(r, alpha, 1e-2, implicit.IMPLICIT, law)
    assert np.all(im < ex)
    assert im[0] <= ex[0] / {(2, 0): 4, (3, 0): 50, (4, 0): 300, (4, 1): 20}[r, law]
    assert im_ch["saturated_share"] == 0.0
    assert im_ch["tv_per_s"] == pytest.approx(0.318, rel=0.03)
    assert im_ch["tv_per_s"] <= ex_ch["tv_per_s"] / 100


@pytest.mark.slow
def test_implicit_accuracy_slope():
    """sup |sigma| of the implicit nested law on x''' = u + 0.5 cos t falls as tau^3 (the
    steady offset h tau^r C of the linear regime): slope within 0.15 of 3 over tau = 2e-2 ..
    2.5e-3; every sigma^(j) at least as fast as the explicit law's tau^(3-j)."""
    taus = [2e-2, 1e-2, 5e-3, 2.5e-3]
    sups = np.array([_chain_run(3, 5.0, tau, implicit.IMPLICIT)[0] for tau in taus])
    assert loglog_slope(taus, sups[:, 0]) == pytest.approx(3.0, abs=0.15)
    for j in range(3):
        assert loglog_slope(taus, sups[:, j]) >= 3 - j - 0.2
