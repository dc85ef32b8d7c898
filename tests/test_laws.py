"""The control laws: the paper's explicit formulas, homogeneity, bad input."""
import math

import numpy as np
import pytest

from hosm_core import laws
from hosm_core.controller import SlidingController
from hosm_core.errors import HosmError, MeasurementError, ParameterError


def sgn(x):
    return float(np.sign(x))


# The paper's tested controllers 1)-4), transcribed independently of hosm_core.laws
# (Levant 2001, list after Theorem 1, with the r = 4 OCR slip corrected).
def paper_u(d, alpha):
    r = len(d)
    if r == 1:
        s, = d
        return -alpha * sgn(s)
    if r == 2:
        s, s1 = d
        return -alpha * sgn(s1 + abs(s) ** 0.5 * sgn(s))
    if r == 3:
        s, s1, s2 = d
        return -alpha * sgn(s2 + 2 * (abs(s1) ** 3 + s ** 2) ** (1 / 6)
                            * sgn(s1 + abs(s) ** (2 / 3) * sgn(s)))
    s, s1, s2, s3 = d
    inner = s1 + 0.5 * abs(s) ** 0.75 * sgn(s)
    mid = s2 + (s1 ** 4 + abs(s) ** 3) ** (1 / 6) * sgn(inner)
    return -alpha * sgn(s3 + 3 * (s2 ** 6 + s1 ** 4 + abs(s) ** 3) ** (1 / 12) * sgn(mid))


def paper_qc(d, alpha):
    """docs/literature.md, quasi-continuous r <= 4 explicit forms."""
    r = len(d)
    if r == 1:
        return -alpha * sgn(d[0])
    if r == 2:
        s, s1 = d
        den = abs(s1) + abs(s) ** 0.5
        return 0.0 if den == 0 else -alpha * (s1 + abs(s) ** 0.5 * sgn(s)) / den
    if r == 3:
        s, s1, s2 = d
        m = abs(s1) + abs(s) ** (2 / 3)
        if m == 0:
            return 0.0 if s2 == 0 else -alpha * sgn(s2)
        num = s2 + 2 * m ** -0.5 * (s1 + abs(s) ** (2 / 3) * sgn(s))
        return -alpha * num / (abs(s2) + 2 * m ** 0.5)
    s, s1, s2, s3 = d
    m1 = abs(s1) + 0.5 * abs(s) ** 0.75
    if m1 == 0:
        inner = s2
        m2 = abs(s2)
    else:
        inner = s2 + m1 ** (-1 / 3) * (s1 + 0.5 * abs(s) ** 0.75 * sgn(s))
        m2 = abs(s2) + m1 ** (2 / 3)
    if m2 == 0:
        return 0.0 if s3 == 0 else -alpha * sgn(s3)
    phi = s3 + 3 * inner * m2 ** -0.5
    return -alpha * phi / (abs(s3) + 3 * m2 ** 0.5)


def random_points(r, n, seed):
    """n random derivative vectors with many zeros, exact ties and sign-boundary points."""
    rng = np.random.default_rng(seed)
    pts = rng.standard_normal((n, r)) * 10.0 ** rng.uniform(-3, 2, (n, r))
    pts[rng.random((n, r)) < 0.15] = 0.0                      # zeros
    ties = rng.random(n) < 0.1                                  # |sigma'| = |sigma| etc.
    if r >= 2:
        pts[ties, 1] = -pts[ties, 0]
    return [tuple(float(v) for v in p) for p in pts]


@pytest.mark.parametrize("r", [1, 2, 3, 4])
def test_nested_equals_paper_formulas(r):
    beta, p = laws.default_beta(r), laws.default_p(r)
    pts = random_points(r, 10_000, seed=r)
    mism = [d for d in pts if laws.nested_control(d, 7.0, beta, p) != paper_u(d, 7.0)]
    # a disagreement can only be a rounding difference exactly at a switching surface:
    # then |phi| is at round-off level relative to its terms
    for d in mism:
        scale = sum(abs(v) for v in d) + 1.0
        assert abs(laws.nested_phi(d, beta, p)) < 1e-12 * scale, d
    assert len(mism) <= 10


@pytest.mark.parametrize("r", [1, 2, 3, 4])
def test_quasi_continuous_equals_literature_formulas(r):
    beta = laws.default_beta(r, laws.QUASI_CONTINUOUS)
    for d in random_points(r, 10_000, seed=10 + r):
        assert laws.quasi_continuous_control(d, 3.0, beta) == pytest.approx(
            paper_qc(d, 3.0), rel=1e-12, abs=1e-12)


def test_nested_r_equals_1_is_the_relay_and_zero_is_zero():
    assert laws.nested_control((2.0,), 5.0, (), 1) == -5.0
    assert laws.nested_control((0.0, 0.0, 0.0), 5.0, (1.0, 2.0), 6) == 0.0


def test_p_is_lcm_and_configurable():
    assert [laws.default_p(r) for r in range(1, 9)] == [1, 2, 6, 12, 60, 60, 420, 840]
    d = (0.3, -0.2, 0.1)
    # p = r! and p = 1 are admissible too: same law on the points away from the surfaces
    assert laws.nested_control(d, 1.0, (1.0, 2.0), 6) == laws.nested_control(d, 1.0, (1.0, 2.0), 1)


@pytest.mark.parametrize("r", range(1, 9))
@pytest.mark.parametrize("law", [laws.NESTED, laws.QUASI_CONTINUOUS])
def test_homogeneity(r, law):
    """u(kappa^r s, kappa^(r-1) s', ..., kappa s^(r-1)) = u(s, ..., s^(r-1)) for kappa > 0."""
    rng = np.random.default_rng(100 + r)
    beta, p = laws.default_beta(r, law), laws.default_p(r)
    checked = 0
    for _ in range(500):
        d = tuple(float(v) for v in rng.standard_normal(r))
        kappa = float(10.0 ** rng.uniform(-2, 2))
        dk = tuple(kappa ** (r - j) * d[j] for j in range(r))
        if law == laws.NESTED:
            phi, phik = laws.nested_phi(d, beta, p), laws.nested_phi(dk, beta, p)
            # phi is homogeneous of degree 1 (weight r - (r-1)): phi(dk) = kappa phi(d)
            assert phik == pytest.approx(kappa * phi, rel=1e-9, abs=1e-12 * kappa)
            if abs(phi) > 1e-9:
                assert laws.nested_control(dk, 2.0, beta, p) == laws.nested_control(d, 2.0, beta, p)
                checked += 1
        else:
            u = laws.quasi_continuous_control(d, 2.0, beta)
            assert laws.quasi_continuous_control(dk, 2.0, beta) == pytest.approx(u, rel=1e-9,
                                                                                abs=1e-12)
            checked += 1
    assert checked > 450


def test_discrete_modification_matches_eq4_r4():
    """Eq. (4) for r = 4 as written out in the paper's car example."""
    tau, prev = 1e-3, 0.37
    beta, p = laws.default_beta(4), laws.default_p(4)
    for d in random_points(3, 2000, seed=7):
        s, s1, s2 = d
        inner = s1 + 0.5 * abs(s) ** 0.75 * sgn(s)
        mid = s2 + (s1 ** 4 + abs(s) ** 3) ** (1 / 6) * sgn(inner)
        expected = (s2 - prev) + 3 * tau * (s2 ** 6 + s1 ** 4 + abs(s) ** 3) ** (1 / 12) * sgn(mid)
        assert laws.nested_discrete_phi(d, prev, tau, beta, p) == pytest.approx(
            expected, rel=1e-12, abs=1e-15)


def test_time_scaling_is_the_papers_substitution():
    """lambda: sigma^(j) -> lambda^-j sigma^(j), alpha -> lambda^r alpha."""
    lam, r = 2.5, 3
    c = SlidingController(r, 1.5, time_scale=lam)
    d = (0.2, -0.7, 0.4)
    u, _ = c.update(d, 1e-3)
    ds = tuple(d[j] * lam ** -j for j in range(r))
    assert u == -lam ** r * 1.5 * sgn(laws.nested_phi(ds, laws.default_beta(3), 6))


def test_negative_alpha_flips_the_control():
    a = SlidingController(3, 4.0).update((0.1, 0.2, 0.3), 1e-3)[0]
    b = SlidingController(3, -4.0).update((0.1, 0.2, 0.3), 1e-3)[0]
    assert a == -b != 0


def test_control_integrators_are_exact_under_zoh():
    """k = 2 integrators with w held: u follows the exact polynomial; applied u is the mean."""
    c = SlidingController(3, 1.0, control_integrators=2)
    tau = 0.1
    u1, _ = c.update((1.0, 0.0, 0.0), tau)  # law gives w = -1
    assert u1 == pytest.approx(-tau ** 2 / 6)  # mean of -s^2/2 over [0, tau]
    assert c.state[1:] == pytest.approx([-tau ** 2 / 2, -tau])


@pytest.mark.parametrize("kwargs, match", [
    (dict(r=0, alpha=1.0), r"r = 0: expected an integer in 1\.\.8"),
    (dict(r=9, alpha=1.0), r"r = 9"),
    (dict(r=2.5, alpha=1.0), r"r = 2\.5: expected an integer"),
    (dict(r=3, alpha=0.0), r"alpha = 0\.0: expected a finite nonzero"),
    (dict(r=3, alpha=math.nan), r"alpha = nan"),
    (dict(r=3, alpha=1.0, beta=(1.0,)), r"beta = \(1\.0,\): expected 2 values, got 1"),
    (dict(r=3, alpha=1.0, beta=(1.0, -2.0)), r"beta\[1\] = -2\.0: expected a finite number > 0"),
    (dict(r=3, alpha=1.0, p=0.0), r"p = 0\.0"),
    (dict(r=3, alpha=1.0, time_scale=-1.0), r"lambda_time = -1\.0"),
    (dict(r=1, alpha=1.0, discrete=True), r"discrete_delta = True with r = 1"),
    (dict(r=3, alpha=1.0, control_integrators=3), r"control_integrators = 3: expected an integer in 0\.\.2"),
    (dict(r=3, alpha=1.0, law=5), r"law = 5"),
])
def test_bad_parameters_raise_our_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match) as info:
        SlidingController(**kwargs)
    assert isinstance(info.value, ValueError) and isinstance(info.value, HosmError)


def test_bad_samples_raise_and_change_nothing():
    c = SlidingController(4, 1.0, discrete=True, control_integrators=1)
    c.update((0.1, 0.2, 0.3), 1e-3)
    before = c.state.copy()
    with pytest.raises(ParameterError, match=r"tau = 0\.0: expected a finite number > 0"):
        c.update((0.1, 0.2, 0.3), 0.0)
    with pytest.raises(MeasurementError, match=r"sigma_hat\[1\] = nan: expected a finite"):
        c.update((0.1, math.nan, 0.3), 1e-3)
    with pytest.raises(MeasurementError, match=r"sigma_hat\[0\] = inf"):
        c.update((math.inf, 0.0, 0.3), 1e-3)
    np.testing.assert_array_equal(c.state, before)
