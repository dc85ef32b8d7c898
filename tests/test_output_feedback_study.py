"""Output feedback at the exact-derivative level (hosm.studies.output_feedback): why the 1.5x goal
is missed, as assertions of the measured reason, and the equivalence of chain4's two options.

In process (the in-process loops equal the FMU runs bit for bit, tests/test_cosim.py)."""
import random

import pytest

from hosm.studies import output_feedback as of
from hosm_core import laws


def test_eq4_with_the_estimated_third_derivative_is_eq3():
    # eq. (4) with tau * sigma''' in place of the change of sigma'' (prev_top = sigma'' -
    # tau sigma''') is tau times eq. (3)'s phi: the same sign, the same control
    rng = random.Random(4)
    beta, p = laws.default_beta(4), laws.default_p(4)
    for _ in range(2000):
        d = [rng.uniform(-1, 1) * 10.0 ** rng.randint(-9, 0) for _ in range(4)]
        tau = rng.choice([1e-4, 1e-2])
        phi4 = laws.nested_discrete_phi(d[:3], d[2] - tau * d[3], tau, beta, p)
        phi3 = laws.nested_phi(d, beta, p)
        assert phi4 == pytest.approx(tau * phi3, rel=1e-9, abs=1e-12 * tau)
        if abs(phi3) > 1e-9:
            assert (phi4 > 0) == (phi3 > 0)


@pytest.mark.slow
def test_car3_the_sigma_second_derivative_estimate_is_what_the_goal_is_missed_by():
    # tau = 1e-3, [25, 30]: the shipped loop (order 2, Euler, L = 935) with sigma'' taken
    # exact from the plant and sigma, sigma' still estimated meets the goal on every j
    # (measured 0.52, 0.52, 1.01 x exact) where the output-feedback loop is at 0.09, 0.83,
    # 3.31: the sigma'' estimate, off by up to 2.66 (4.5x the exact loop's own sigma'', and
    # about tau times the jump of sigma''' at a switch, 2 K_M alpha tau = 0.93), is the cause
    ratios, top = of.exact_top("car3-output", 1e-3)
    assert top == 2 and all(q <= 1.5 for q in ratios), ratios
    errs, exact = of.estimate_errors("car3-output", 1e-3)
    assert errs[1] > 3 * exact[1]           # the sigma'' estimate's error
    assert errs[0] < 0.6 * exact[0]         # the sigma' estimate is good (0.44)


@pytest.mark.slow
def test_chain4_the_highest_estimate_the_law_uses_is_what_the_goal_is_missed_by():
    # tau = 1e-2, [10, 12], eq. (4): sigma'' exact, sigma and sigma' estimated: 0.28, 0.40,
    # 0.76, 0.83 x exact (met); output feedback 9.8, 7.9, 3.9, 1.4. The sigma'' estimate is
    # off by 4.3e-3 only (0.21 of the exact loop's sigma''), but eq. (4) divides its change
    # by tau
    ratios, top = of.exact_top("chain4-output", 1e-2)
    assert top == 2 and all(q <= 1.5 for q in ratios), ratios
    errs, exact = of.estimate_errors("chain4-output", 1e-2)
    assert 0.1 * exact[1] < errs[1] < 0.4 * exact[1]
    assert 2 * errs[1] / 1e-2 > 0.5 * 1.04  # its change over tau: as large as sigma''' (1.04)


@pytest.mark.slow
def test_chain4_options_measured():
    # eq. (3) with the order-3 estimate of sigma''' (= eq. (4) with it), L = 4 L_rule, against
    # the shipped eq. (4): at 1e-2 on [10, 12] 4.05 2.55 2.67 1.58 against 9.81 7.85 3.86 1.39
    # x the shipped exact loop; neither meets 1.5 on every j. Against its own exact loop
    # (eq. (3) fed the plant's derivatives: 4.5e-5 1.3e-3 1.2e-2 0.67, 4.2x better on sigma
    # than eq. (4) fed them) eq. (3) is 17x off on sigma
    table = of.variant_table("chain4-output", of.CHAIN4_VARIANTS[:2], taus=(1e-2,))
    exact, rows, wins = table[1e-2]
    (_, shipped, _), (_, eq3, own) = rows
    r4 = [v / e for v, e in zip(shipped[0], exact[0])]
    r3 = [v / e for v, e in zip(eq3[0], exact[0])]
    assert max(r4) > 5 and max(r3) > 1.5           # the goal is missed by both
    assert r3[0] < 0.6 * r4[0] and r3[1] < 0.6 * r4[1]   # eq. (3): sigma, sigma' closer
    assert r3[3] > r4[3]                           # and sigma''' further
    assert own[0] < 0.4 * exact[0][0]              # eq. (3) exact: a better loop itself
    assert eq3[0][0] / own[0] > 10
