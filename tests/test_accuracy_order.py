"""Acceptance: the accuracy order sup |sigma^(j)| ~ tau^(r-j) (Levant 2001, Theorem 2).

For r = 1..5 and 7 (nested), 1..5, 7 and 8 (quasi-continuous) on x^(r) = u + d(t) with
d(t) = cos t (smooth, |d| <= 1), the least-squares slope of log sup |sigma^(j)| against
log tau is within 0.5 of r - j, for the nested law (eq. (3)), the quasi-continuous law
(Levant 2005) and, for r = 2..5, the nested law's discrete-measurement modification
(eq. (4)). Derivatives are measured exactly
(``derivative_source = 1``), through the FMUs' components and the in-process loop
(:func:`hosm.studies.accuracy.run_chain`). The figures are those of
:func:`hosm.studies.accuracy.accuracy_table` with the settings of
:data:`hosm.studies.accuracy.ACCURACY_CASES`, which ``python -m hosm.studies.accuracy --r R --law L
[--discrete]`` prints.

Settings common to every case: x0 = (1, 0, ..., 0), d(t) = cos t, default beta, window the
second half of the horizon, a factor-2 ladder of tau:

    r   taus                                  horizon  window      alpha (nested, qc)
    1   8e-3, 4e-3, 2e-3, 1e-3                4 s      [2, 4]      2, 2
    2   8e-3, 4e-3, 2e-3, 1e-3                10 s     [5, 10]     5, 5
    3   8e-3, 4e-3, 2e-3, 1e-3                20 s     [10, 20]    20, 10
    4   1.6e-2, 8e-3, 4e-3, 2e-3              30 s     [15, 30]    40, 20
    5   1.6e-2, 1.2e-2, 8e-3, 6e-3, 4e-3,     120 s    [30, 120]   100, 50
        3e-3, 2e-3, 1.5e-3, 1e-3
    7   4e-3, 2e-3, 1e-3 (nested)             300 s    [150, 300]  1.2e5, -
    7   1.6e-2, 8e-3, 4e-3 (qc)               150 s    [75, 150]   -, 300
    8   1.6e-2, 8e-3, 4e-3 (qc)               300 s    [100, 300]  -, 3000

r = 6 and the nested r = 8 have no case (r = 6: its convergence is tested in
tests/test_convergence_high_order.py; nested r = 8: no converging gains were found, see
hosm.studies.gain_search). Wall time of the r = 7, 8 cases: 15 to 60 s each on the shared
2-core machine.

Eq. (4) uses the nested alphas. The sup over a window is a noisy figure (bursts of the
sampled mode, the phase of d): over x0 = 1 +- 1e-4 the nested r = 5 sigma slope ranges
4.56..4.84 (eq. (3)) and 4.58..4.92 (eq. (4)); see ``hosm.studies.accuracy.ACCURACY_CASES``.
"""
import pytest

from hosm_core import laws
from hosm.studies.accuracy import ACCURACY_CASES, accuracy_case, accuracy_table

pytestmark = pytest.mark.slow  # long in-process loops

TOLERANCE = 0.5

#: Floor of a meaningful sup: far above round-off (a sup near 1e-15 would flatten a slope).
ROUNDOFF_FLOOR = 1e-13


def _check(r, law, discrete):
    case = accuracy_case(r, law, discrete)
    table = accuracy_table(r, law, discrete=discrete, **case)
    assert (table["sup"] > ROUNDOFF_FLOOR).all(), table["sup"]
    bad = [(j, s) for j, s in enumerate(table["slopes"]) if abs(s - (r - j)) > TOLERANCE]
    assert not bad, (f"slopes {[round(s, 2) for s in table['slopes']]} against "
                     f"{table['expected']}: off by more than {TOLERANCE} at j = "
                     f"{[j for j, _ in bad]}")


@pytest.mark.parametrize("r", sorted(ACCURACY_CASES[(laws.NESTED, False)]))
def test_nested_eq3_accuracy_order(r):
    """Nested law, eq. (3) (sigma^(r-1) measured), r = 1..5 and 7, settings of the module
    table (alpha = 2, 5, 20, 40, 100, 1.2e5)."""
    _check(r, laws.NESTED, False)


@pytest.mark.parametrize("r", sorted(ACCURACY_CASES[(laws.QUASI_CONTINUOUS, False)]))
def test_quasi_continuous_accuracy_order(r):
    """Quasi-continuous law, r = 1..5, 7, 8, settings of the module table (alpha = 2, 5, 10,
    20, 50, 300, 3000). With alpha = 20 at r = 5 the sigma slope over 1.6e-2..5e-4 (factor 2) was 4.46 (the
    constant a_0 grows slowly as tau shrinks at alpha / C = 20); at 50 and 100 it was 4.9."""
    _check(r, laws.QUASI_CONTINUOUS, False)


@pytest.mark.parametrize("r", sorted(ACCURACY_CASES[(laws.NESTED, True)]))
def test_nested_eq4_accuracy_order(r):
    """Nested law, discrete-measurement modification eq. (4) (sigma^(r-1) replaced by the
    backward difference of sigma^(r-2)), r = 2..5, settings of the module table
    (alpha = 5, 20, 40, 100)."""
    _check(r, laws.NESTED, True)
