"""The default gains for r >= 5 converge (issue: "Default gains for r >= 5").

Problem for every test: x^(r) = u + d(t), sigma = x, exact derivatives sampled with step tau,
the control held over the step and applied to the same sample (no extra delay), the chain
integrated exactly (:func:`hosm.studies.gain_search.run_case`). beta is the law's default
(:mod:`hosm_core.laws`), alpha is :data:`hosm.studies.gain_search.SUGGESTED_ALPHA` (disturbance
bound C = 1). Initial conditions are points of the homogeneous unit sphere
max_j |x^(j)(0)|^(1/(r-j)) = 1 (:func:`~hosm.studies.gain_search.sphere_points`); by the
dilation symmetry of the loop this covers every initial state up to a time scaling.

Converged means: over the late window (the last quarter of the horizon) the homogeneous
error h = max_j (|sigma^(j)| / (alpha tau^(r-j)))^(1/(r-j)) stays below a small bound, i.e.
sup |sigma^(j)| <= H^(r-j) alpha tau^(r-j), the accuracy law of Theorem 2 of Levant (2001).
A run that has not converged sits at h ~ (size of the state) / tau: the issue's guess
beta = (1, 2, 3, 5) for r = 5 ends with sup |sigma| ~ 1e4 (tested below).
"""
import pytest

from hosm_core import laws
from hosm.studies.gain_search import run_case, sphere_points, suggested_alpha

pytestmark = pytest.mark.slow  # long in-process loops

NESTED, QC = laws.NESTED, laws.QUASI_CONTINUOUS

#: Bound H on h over the late window: the nested law's sampled 5-sliding mode chatters more
#: (h about 6 to 8 at tau = 2e-3) than the quasi-continuous one (h about 2.5).
H_BOUND = {NESTED: 12.0, QC: 4.0}


def _assert_converged(case, r, law, alpha, tau, h_bound):
    assert not case["diverged"], f"diverged from x0 = {case['x0']}"
    assert case["converged"], (f"not converged from x0 = {case['x0']}, d = "
                               f"{case['disturbance']}: h_late = {case['h_late']:.3g}")
    assert case["h_late"] <= h_bound, case["h_late"]
    for j, s in enumerate(case["sup"]):
        bound = h_bound ** (r - j) * alpha * tau ** (r - j)
        assert s <= bound, f"sup|sigma^({j})| = {s:.3g} > {bound:.3g} from x0 = {case['x0']}"


R5_ICS = sphere_points(5, 8)  # +e_4, ..., +e_0, -e_4, -e_3, -e_2


@pytest.mark.parametrize("law", [NESTED, QC], ids=["nested", "qc"])
@pytest.mark.parametrize("x0", R5_ICS, ids=[f"x0_{k}" for k in range(len(R5_ICS))])
def test_r5_default_converges_with_cos_disturbance(law, x0):
    """r = 5, d = cos t, tau = 2e-3, horizon 40 s (window [30, 40]); nested
    beta = (0.3, 0.5, 1.5, 7.5), alpha = 100; quasi-continuous beta = (0.25, 0.5, 1, 2),
    alpha = 50. Measured: h_late 6.2..7.8 (nested), 2.2..2.6 (qc); sup |sigma| <= 1e-7 and
    <= 2e-10 respectively."""
    r, tau = 5, 2e-3
    alpha = suggested_alpha(r, law)
    case = run_case(r, law, None, alpha, x0, disturbance=(1.0, 1.0), tau=tau, horizon=40.0)
    _assert_converged(case, r, law, alpha, tau, H_BOUND[law])
    assert case["sup"][0] < 1e-6


@pytest.mark.parametrize("law", [NESTED, QC], ids=["nested", "qc"])
@pytest.mark.parametrize("disturbance", [(-1.0, 1.0), (1.0, 0.0), (1.0, 4.0)],
                         ids=["-cos_t", "const", "cos_4t"])
def test_r5_default_converges_with_other_disturbances(law, disturbance):
    """r = 5 from x0 = (1, 0, 0, 0, 0) (the slowest sphere point) with d = -cos t, d = 1 and
    d = cos 4t (all |d| <= 1); tau = 2e-3, horizon 40 s, window [30, 40]; alpha as above."""
    r, tau = 5, 2e-3
    alpha = suggested_alpha(r, law)
    case = run_case(r, law, None, alpha, (1.0, 0.0, 0.0, 0.0, 0.0), disturbance=disturbance,
                    tau=tau, horizon=40.0)
    _assert_converged(case, r, law, alpha, tau, H_BOUND[law])


def test_r5_guessed_gains_do_not_converge():
    """The issue's trial: nested r = 5, beta = (1, 2, 3, 5), d = cos t, x0 = (1, 0, 0, 0, 0),
    tau = 2e-3, horizon 40 s; with alpha = 20 and also with the default's alpha = 100 it
    oscillates with a growing amplitude (sup |sigma| over [30, 40] ~ 1e4), so the criterion
    above separates converged from diverging runs by many orders of magnitude."""
    for alpha in (20.0, 100.0):
        case = run_case(5, NESTED, (1.0, 2.0, 3.0, 5.0), alpha, (1.0, 0.0, 0.0, 0.0, 0.0),
                        tau=2e-3, horizon=40.0)
        assert not case["converged"]
        assert case["sup"][0] > 1.0


# r = 6, 7, 8: the quasi-continuous defaults converge (two sphere points each); horizons
# grow with r (the convergence time from the unit sphere does).
QC_HIGH = [
    (6, (1.0, 0.0, 0.0, 0.0, 0.0, 0.0), 2e-3, 80.0),
    (6, (0.0, 0.0, 0.0, 1.0, 0.0, 0.0), 2e-3, 80.0),
    (7, (1.0,) + (0.0,) * 6, 2e-3, 100.0),
    (8, (1.0,) + (0.0,) * 7, 4e-3, 160.0),
]


@pytest.mark.parametrize("r,x0,tau,horizon", QC_HIGH,
                         ids=[f"r{c[0]}_x0_{k}" for k, c in enumerate(QC_HIGH)])
def test_quasi_continuous_default_converges_r6_to_r8(r, x0, tau, horizon):
    """Quasi-continuous law, default beta, alpha = SUGGESTED_ALPHA (100, 300, 1000 for
    r = 6, 7, 8), d = cos t, window the last quarter of the horizon (80, 100, 160 s),
    tau = 2e-3 (r = 8: 4e-3)."""
    alpha = suggested_alpha(r, QC)
    case = run_case(r, QC, None, alpha, x0, disturbance=(1.0, 1.0), tau=tau, horizon=horizon)
    _assert_converged(case, r, QC, alpha, tau, 2 * H_BOUND[QC])


@pytest.mark.parametrize("x0", [(1.0, 0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)],
                         ids=["x0_e0", "x0_e2"])
def test_nested_default_converges_r6(x0):
    """Nested law, r = 6, default beta = (0.2, 0.3, 0.5, 2, 10), alpha = 1000, d = cos t,
    tau = 2e-3, horizon 120 s, window [90, 120]. The nested 6-sliding mode chatters more
    (h_late about 30 over 32 tested cases), hence the wider bound."""
    r, tau = 6, 2e-3
    alpha = suggested_alpha(r, NESTED)
    case = run_case(r, NESTED, None, alpha, x0, disturbance=(1.0, 1.0), tau=tau,
                    horizon=120.0)
    _assert_converged(case, r, NESTED, alpha, tau, 45.0)
    assert case["sup"][0] < 1e-4


@pytest.mark.parametrize("disturbance", [(1.0, 1.0), (1.0, 0.0)], ids=["cos_t", "const"])
def test_nested_default_converges_r7(disturbance):
    """Nested law, r = 7, default beta = (0.05, 0.075, 0.225, 1.35, 16.2, 388.8) (ratios 1.5,
    3, 6, 12, 24), alpha = SUGGESTED_ALPHA = 1.2e5, x0 = (1, 0, ..., 0) (converged by 96 s
    and 85 s), d = cos t and the constant d = 1, tau = 1e-3, horizon 250 s, window
    [187.5, 250]. Measured h_late 30.7 and 31.8, sup |sigma| 3.1e-6 and 4.0e-6 (32 sphere
    points x 4 disturbances over 300 s: h_late at most 38.3, hosm.studies.gain_search)."""
    r, tau = 7, 1e-3
    alpha = suggested_alpha(r, NESTED)
    case = run_case(r, NESTED, None, alpha, (1.0,) + (0.0,) * (r - 1),
                    disturbance=disturbance, tau=tau, horizon=250.0)
    _assert_converged(case, r, NESTED, alpha, tau, 45.0)
    assert case["sup"][0] < 1e-4


def test_nested_default_r8_does_not_converge():
    """Nested law, r = 8, the placeholder beta, alpha = SUGGESTED_ALPHA (3000), d = cos t,
    x0 = (1, 0, ..., 0), tau = 2e-3, horizon 150 s: records that it does NOT converge
    (docs/design/accuracy.md, "Gains for r >= 5": no tested nested r = 8 gain converged at a usable alpha;
    use the quasi-continuous law). A default that converges makes this fail, so that the
    defaults and the docs get updated."""
    r = 8
    alpha = suggested_alpha(r, NESTED)
    case = run_case(r, NESTED, None, alpha, (1.0,) + (0.0,) * (r - 1),
                    disturbance=(1.0, 1.0), tau=2e-3, horizon=150.0)
    assert not case["converged"]
