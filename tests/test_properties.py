"""Property tests (hypothesis): the laws' homogeneity and the differentiator's exactness.

- Homogeneity (Levant 2001, Sec. II; Levant 2005): with the dilation
  d_j -> kappa^(r-j) d_j, the nested law's phi_{r-1,r} scales by kappa and its control is
  unchanged; the quasi-continuous control is unchanged. For every r = 1..8, any sample and any
  kappa in [1e-2, 1e2].
- Polynomials: a polynomial of degree <= n has a constant n-th derivative, and the
  Taylor-corrected step (Livne & Levant 2014) advances the exact derivatives by their exact
  Taylor expansion. Started on them, the explicit order-n differentiator still does not stay
  on them: the round-off left in e = z_0 - f switches sign(e), and z_n jumps by lt_0 L tau at
  each sample (discretization chattering, which the implicit scheme removes). What holds is the
  sampled accuracy law |z_i - f^(i)| <= nu_i L tau^(n+1-i): asserted with nu_i <= 100 for
  n = 1..4 (300 seeded runs of 300 steps gave at most 66, for n = 4, i = 1; 2.2 = 2 lt_0 for
  i = n).
"""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hosm_core import laws
from hosm_core.differentiators import DEFAULT_GAINS, nonrecursive_step

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


def sample(r):
    return st.lists(finite, min_size=r, max_size=r)


@settings(max_examples=60, deadline=None)
@given(r=st.integers(1, 8), data=st.data(), kappa=st.floats(1e-2, 1e2))
def test_nested_law_is_homogeneous(r, data, kappa):
    d = data.draw(sample(r))
    beta, p = laws.default_beta(r, laws.NESTED), laws.default_p(r)
    dk = [kappa ** (r - j) * d[j] for j in range(r)]
    phi, phik = laws.nested_phi(d, beta, p), laws.nested_phi(dk, beta, p)
    scale = max(abs(kappa ** (1 - (r - j) / r)) * abs(v) ** (1 / (r - j)) if v else 0.0
                for j, v in enumerate(d)) if r > 1 else abs(d[0])
    assert phik == pytest.approx(kappa * phi, rel=1e-8, abs=1e-9 * kappa * (1 + scale))
    if abs(phi) > 1e-6 * (1 + scale):
        assert laws.nested_control(dk, 2.0, beta, p) == laws.nested_control(d, 2.0, beta, p)


@settings(max_examples=60, deadline=None)
@given(r=st.integers(1, 8), data=st.data(), kappa=st.floats(1e-2, 1e2))
def test_quasi_continuous_law_is_homogeneous(r, data, kappa):
    d = data.draw(sample(r))
    beta = laws.default_beta(r, laws.QUASI_CONTINUOUS)
    dk = [kappa ** (r - j) * d[j] for j in range(r)]
    u, uk = (laws.quasi_continuous_control(x, 2.0, beta) for x in (d, dk))
    assert uk == pytest.approx(u, rel=1e-8, abs=1e-9)
    assert abs(u) <= 2.0 * (1 + 1e-12)


def poly_derivatives(coeffs, t, n):
    """f(t), f'(t), ..., f^(n)(t) of sum_k coeffs[k] t^k."""
    out = []
    c = list(coeffs)
    for _ in range(n + 1):
        out.append(sum(a * t ** k for k, a in enumerate(c)))
        c = [k * a for k, a in enumerate(c)][1:] or [0.0]
    return out


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 4), data=st.data(), tau=st.sampled_from([1e-3, 1e-2]),
       lip=st.floats(0.5, 50.0))
def test_taylor_differentiator_on_polynomials_keeps_the_sampling_accuracy_law(n, data, tau,
                                                                              lip):
    coeffs = data.draw(st.lists(st.floats(-2.0, 2.0), min_size=n + 1, max_size=n + 1))
    lt = DEFAULT_GAINS[n]
    k = [lt[n - i] * lip ** ((i + 1) / (n + 1)) for i in range(n)] + [lt[0] * lip]
    c = [tau ** j / math.factorial(j) for j in range(n + 1)] if n >= 2 else None
    z = poly_derivatives(coeffs, 0.0, n)
    worst = 0.0
    for step in range(1, 101):
        f_prev = poly_derivatives(coeffs, (step - 1) * tau, 0)[0]
        z = nonrecursive_step(z, f_prev, tau, k, c)
        exact = poly_derivatives(coeffs, step * tau, n)
        worst = max(worst, max(abs(z[i] - exact[i]) / (lip * tau ** (n + 1 - i))
                               for i in range(n + 1)))
    assert worst <= 100.0
