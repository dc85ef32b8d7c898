"""The gain search's native backend (the native FMUs under hosm/cmaster/cmaster.c) gives the
figures of its Python loop: the same dict, bit for bit, for converging, non-converging and
diverging cases of both laws."""
import pytest

from hosm.studies.gain_search import run_case

pytestmark = pytest.mark.fmus

CASES = [
    # r, law, beta, alpha, x0, disturbance, tau, horizon
    (5, 0, None, 100.0, (1.0, 0.0, 0.0, 0.0, 0.0), (1.0, 1.0), 2e-3, 20.0),   # converges
    (3, 1, None, 10.0, (0.3, -1.0, 0.5), (-1.0, 4.0), 1e-3, 5.0),             # qc, converges
    (7, 0, (0.1, 0.2, 0.3, 0.5, 2.5, 15.0), 1000.0, (1.0,) + (0.0,) * 6, (1.0, 1.0), 2e-3,
     30.0),                                                                    # does not
    (5, 0, (1.0, 2.0, 3.0, 5.0), 20.0, (1.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.0), 2e-3, 40.0),
    (4, 0, (0.1, 0.1, 0.1), 2.0, (0.0, 0.0, 0.0, 1.0), (1.0, 0.0), 1e-2, 300.0),
    (3, 0, None, 0.5, (1.0, 0.0, 0.0), (1.0, 0.0), 1e-2, 100.0),  # alpha < |d|: diverges
]


@pytest.mark.parametrize("case", CASES, ids=[f"r{c[0]}_law{c[1]}_{k}" for k, c in
                                             enumerate(CASES)])
def test_native_backend_equals_the_python_loop(case):
    r, law, beta, alpha, x0, d, tau, horizon = case
    py = run_case(r, law, beta, alpha, x0, d, tau, horizon)
    nat = run_case(r, law, beta, alpha, x0, d, tau, horizon, backend="native")
    assert nat == py
    assert type(nat["converged"]) is bool and type(nat["h_late"]) is float


def test_the_cases_cover_converged_not_converged_and_diverged():
    seen = {(c["converged"], c["diverged"]) for c in (run_case(*case[:8]) for case in CASES)}
    assert seen == {(True, False), (False, False), (False, True)}
