"""The LinearPlant core (hosm_core/linear.py, components.LinearPlantModel), fast tier.

- the exponential against scipy.linalg.expm and a 40-digit mpmath.expm, random stable,
  unstable and mixed matrices n = 1..8 and a Jordan block against its closed form;
- exactness under the zero-order hold (against a tight continuous integration with u held),
  the disturbance's sine terms integrated exactly (against the same with d(t) continuous);
- the chain: A = shift, B = e_n, C = e_1 reproduces IntegratorChain (n = 1..8, its paper
  reference and cosine disturbance written as sines);
- the relative degree and what sigma_dj means for j < r, j = r, j > r;
- step-size changes (recomputed, independent of the cache), bad parameters and steps (one
  line each), the cross-check reference and the manifest;
- the scenario linear3: sup |sigma^(j)| over the window scales like tau^(3 - j).
"""
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from hosm import models, scenario as sc
from hosm.studies import linear_plant as study
from hosm.toolchains.crosscheck import cross_check_reference
from hosm_core import linear
from hosm_core.errors import MeasurementError, ParameterError, SimulationError
from hosm_core.linear import LinearPlant, expm

MODEL_DIR = Path(__file__).resolve().parent.parent / "fmu_src" / "LinearPlant"
LinearPlantModel = models.component("LinearPlant")
PLANT3 = study.PLANT3

#: ||E - E_ref||_1 / ||E_ref||_1 against scipy.linalg.expm: scipy's own error on these
#: matrices is up to 1.6e-12 against mpmath (``python -m hosm.studies.linear_plant``)
SCIPY_RTOL = 1e-11
#: against mpmath.expm at 40 digits: ours measured up to 5.4e-15
EXACT_RTOL = 1e-13


@pytest.mark.parametrize("kind", study.KINDS)
@pytest.mark.parametrize("n", range(1, 9))
def test_expm_matches_scipy_and_mpmath(n, kind):
    """12 random matrices per (n, kind), of norm 0.1..20, the first also against mpmath."""
    against_scipy, against_mpmath = study.expm_errors(n, kind)
    assert against_scipy <= SCIPY_RTOL
    assert against_mpmath <= EXACT_RTOL


@pytest.mark.parametrize("lam", [-2.0, -0.5, 0.0, 0.5, 2.0])
@pytest.mark.parametrize("t", [0.1, 1.0, 5.0])
def test_expm_of_a_jordan_block(lam, t):
    """e^(J t), J = lam I + N (8 x 8): e^(lam t) t^(j-i) / (j-i)! above the diagonal, 1e-14;
    scipy agrees, and ours stays upper triangular."""
    assert study.jordan_error(lam, t) <= 1e-14
    J = (lam * np.eye(8) + np.eye(8, k=1)) * t
    E = expm(J.tolist())
    assert study.rel_error(E, scipy.linalg.expm(J)) <= SCIPY_RTOL
    assert all(E[i][j] == 0.0 for i in range(8) for j in range(i))


def test_expm_rejects_a_non_finite_norm():
    with pytest.raises(ValueError, match=r"\|\|X\|\|_1 = inf: expected a finite norm"):
        expm([[math.inf]])


# --- exactness under the zero-order hold ----------------------------------------------------

def test_step_is_exact_under_zero_order_hold():
    """The transition rows equal scipy's e^([A, B; 0, 0] tau) to 1e-14, and 40 held steps of
    0.05 s follow the continuous solution with u held (DOP853, rtol 1e-13) to 1e-12 of its
    size (measured 1.3e-15)."""
    A, B = PLANT3["A"], PLANT3["B"]
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3] = A, B
    assert study.rel_error(linear.zoh_rows(A, B, (), 0.05),
                           scipy.linalg.expm(M * 0.05)[:3]) <= 1e-14
    exact, _ = study.zoh_error()
    assert exact <= 1e-12


def test_disturbance_sines_are_integrated_exactly():
    """d(t) = 0.5 sin(3 t + 0.2) - 0.3 sin(0.7 t) + 0.25 (w = 0, phase pi/2), not held:
    the augmented exponential (N = 3 + 1 + 2 * 3) gives the continuous-d solution to 1e-12
    of its size (measured 6.8e-16); holding d over the step instead is off by 2.3e-2."""
    p = LinearPlant(PLANT3["A"], PLANT3["B"], PLANT3["C"], disturbance=study.DISTURBANCE)
    assert len(p.transition(0.05)[0]) == 3 + 1 + 2 * 3
    exact, held = study.zoh_error(study.DISTURBANCE)
    assert exact <= 1e-12
    assert held > 1e-2


@pytest.mark.parametrize("n", range(1, 9))
def test_shift_matrix_reproduces_the_integrator_chain(n):
    """A = shift, B = e_n, C = e_1 is x^(n) = u + d: sigma..sigma^(n-1) equal IntegratorChain's
    (paper reference z = 2 sin t - sqrt(2) sin(sqrt(2) t) written as two sines, d = 0 and
    0.5 cos 1.3 t = 0.5 sin(1.3 t + pi/2)) to 1e-12 of their size over 2000 steps of 1e-3 s
    (measured up to 1.9e-14); for n = 1 without disturbance the states are equal bit for bit
    (e^(M tau) = [[1, tau], [0, 1]] exactly; from n = 2 on the sums run in another order)."""
    for amplitude in (0.0, 0.5):
        errors, same_x = study.chain_errors(n, amplitude)
        assert np.all(errors <= 1e-12), (amplitude, errors)
        if n == 1 and amplitude == 0.0:
            assert same_x


# --- relative degree, sigma's derivatives -----------------------------------------------------

@pytest.mark.parametrize("C, r", [([1.0, 0.0, 0.0], 3), ([0.0, 1.0, 0.0], 2),
                                  ([1.0, 1.0, 0.0], 2), ([0.0, 0.0, 1.0], 1),
                                  ([0.0, 0.0, 1e-300], 1)])
def test_relative_degree(C, r):
    """r is the least j with C A^(j-1) B != 0, for any scale of C."""
    p = LinearPlant(PLANT3["A"], PLANT3["B"], C)
    assert p.r == r
    assert LinearPlantModel(n=3, **{f"A_{i + 1}_{j + 1}": PLANT3["A"][i][j] for i in range(3)
                                   for j in range(3)}, B_1=0.0, B_2=0.0, B_3=1.0,
                           C_1=C[0], C_2=C[1], C_3=C[2]).outputs()["relative_degree"] == r


def test_relative_degree_ignores_rounding_noise():
    """C = (0.1, 0.2, -0.3, 0), A B = (1, 1, 1, 0): C A B is 0.1 + 0.2 - 0.3 = 5.6e-17 in
    doubles, below 1e-12 |C| |A| |B| = 6e-13, so it counts as zero and r = 3, not 2."""
    A = [[1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0], [0.0] * 4]
    B, C = [0.0, 0.0, 0.0, 1.0], [0.1, 0.2, -0.3, 0.0]
    assert linear.dot(linear.row_times(C, A), B) == pytest.approx(
        5.55e-17, rel=1e-2)
    p = LinearPlant(A, B, C)
    assert (p.r, p.gain) == (3, pytest.approx(0.1))


def test_sigma_derivatives_below_at_and_beyond_the_relative_degree():
    """For r = 2 (C = e_2 on the third-order plant): sigma_d1 is the derivative of sigma
    (central difference, 1e-8), sigma_d2 is the derivative of sigma_d1 with the held u, and
    sigma_d3.. are 0."""
    params = dict(n=3, A_1_2=1.0, A_2_1=0.0, A_2_2=0.0, A_2_3=1.0, A_3_1=2.0, A_3_2=-3.9,
                  A_3_3=0.3, B_2=0.0, B_3=1.0, C_1=0.0, C_2=1.0, x0_1=0.2, x0_2=-0.1,
                  x0_3=0.4, d_amplitude_1=0.5, d_frequency_1=3.0, ref_amplitude_1=1.0,
                  ref_frequency_1=1.0, ref_phase_1=0.3)
    h, u = 1e-4, 0.7

    def run(steps):
        c = LinearPlantModel(**params)
        out = c.outputs()
        for k in range(steps):
            out = c.do_step(k * h, h, {"u": u})
        return out
    assert run(0)["relative_degree"] == 2.0
    before, mid, after = run(999), run(1000), run(1001)
    for lo, hi in (("sigma", "sigma_d1"), ("sigma_d1", "sigma_d2")):
        assert (after[lo] - before[lo]) / (2 * h) == pytest.approx(mid[hi], abs=1e-7), hi
    assert all(mid[f"sigma_d{j}"] == 0.0 for j in range(3, 9))
    assert mid["x_1"] != 0.0 and all(mid[f"x_{i}"] == 0.0 for i in range(4, 9))
    assert mid["y"] == mid["x_2"] and mid["sigma"] == mid["y"] - math.sin(0.1 + 0.3)


# --- step sizes -------------------------------------------------------------------------------

def test_a_changed_step_size_gets_its_own_exact_transition():
    """Steps of 12 different sizes (more than the 8 cached): each step equals a fresh plant's
    step of that size from the same state, bit for bit, and the closed form e^(M h) z."""
    p = LinearPlant(PLANT3["A"], PLANT3["B"], PLANT3["C"], [0.1, 0.2, 0.3],
                    disturbance=[(0.4, 2.0, 0.1)])
    taus = [1e-3 * (1 + k % 12) for k in range(40)]
    t = 0.0
    for k, tau in enumerate(taus):
        x, u = p.x, math.sin(k)
        fresh = LinearPlant(PLANT3["A"], PLANT3["B"], PLANT3["C"], x,
                            disturbance=[(0.4, 2.0, 0.1)])
        assert p.advance(u, tau, t) == fresh.advance(u, tau, t)
        t += tau
    assert len(p._cache) == linear.CACHED_STEPS


# --- bad parameters and steps: one line each ------------------------------------------------------

BAD = [
    (dict(n=0), "n = 0: expected an integer in 1..8"),
    (dict(n=9), "n = 9: expected an integer in 1..8"),
    (dict(A_2_1=math.nan), "A_2_1 = nan: expected a finite number"),
    (dict(A_1_1=math.inf), "A_1_1 = inf: expected a finite number"),
    (dict(B_1=-math.inf), "B_1 = -inf: expected a finite number"),
    (dict(C_2=math.nan), "C_2 = nan: expected a finite number"),
    (dict(x0_2=math.inf), "x0_2 = inf: expected a finite number"),
    (dict(d_amplitude_2=math.nan), "d_amplitude_2 = nan: expected a finite number"),
    (dict(d_frequency_1=-1.0), "d_frequency_1 = -1.0: expected a finite nonnegative number"),
    (dict(ref_phase_3=math.inf), "ref_phase_3 = inf: expected a finite number"),
    (dict(ref_frequency_2=math.nan), "ref_frequency_2 = nan: expected a finite nonnegative number"),
    (dict(B_2=0.0), "B = 0 (B_1..B_2 all zero, n = 2): expected a nonzero input vector B"),
    (dict(C_1=0.0), "C = 0 (C_1..C_2 all zero, n = 2): expected a nonzero output row C"),
    (dict(A_1_2=0.0), "C A^(j-1) B = 0 for j = 1..2: u does not reach y"),
    (dict(n=3, A_1_2=1e300, A_2_3=1e300, B_2=0.0, B_3=1.0),
     "C A^2 B = inf (|C| |A|^2 |B| = inf): expected finite numbers"),
    (dict(ref_amplitude_1=1e300, ref_frequency_1=1e10),
     "output sigma_d1 = -inf at t = 0.0: expected a finite value"),
    (dict(A_1_1=1e300), "output sigma_d2 = nan at t = 0.0: expected a finite value"),
]


@pytest.mark.parametrize("params, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_parameters_fail_with_one_line(params, message):
    with pytest.raises((ParameterError, SimulationError)) as e:
        LinearPlantModel(**params)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_entries_beyond_n_are_not_used_but_must_be_finite():
    """n = 2 reads A_1_1..A_2_2, B_1, B_2, C_1, C_2, x0_1, x0_2 only: other values change
    nothing; a NaN or an infinity is refused wherever it is (the table's check, finite)."""
    a = LinearPlantModel()
    b = LinearPlantModel(A_3_3=7.0, B_5=-2.0, C_8=1e300, x0_3=4.0)
    for k in range(5):
        assert a.do_step(k * 0.1, 0.1, {"u": 1.0}) == b.do_step(k * 0.1, 0.1, {"u": 1.0})
    with pytest.raises(ParameterError, match=r"^A_3_3 = nan: expected a finite number$"):
        LinearPlantModel(A_3_3=math.nan)


@pytest.mark.parametrize("params, tau, u, error, message", [
    ({}, 1e-3, math.nan, MeasurementError, "u = nan at t = 0.0: expected a finite measurement"),
    ({}, 0.0, 1.0, ParameterError, "tau = 0.0: expected a finite number > 0"),
    (dict(A_2_2=0.2), 1e4, 1.0, SimulationError, "tau = 10000.0: e^(A tau) overflows (the "
     "plant grows by more than 1e308 over one step): expected a smaller step"),
    (dict(A_1_1=1e300, C_1=0.0, C_2=1.0), 1e10, 1.0, SimulationError,
     "tau = 10000000000.0: ||[A, B; 0, 0]|| tau = inf: expected a finite norm (a smaller step)"),
    (dict(A_1_1=300.0), 1.0, 1.0, SimulationError, "state x became non-finite at t = 3.0 "
     "(u = 1.0): the plant left the doubles"),
])
def test_bad_steps_fail_with_one_line(params, tau, u, error, message):
    c = LinearPlantModel(**params)
    with pytest.raises(error) as e:
        for k in range(10):
            c.do_step(k * tau, tau, {"u": u})
    assert str(e.value) == message


# --- the cross-check reference, the manifest, the FMU start values -------------------------------

def test_reference_csv_is_the_cross_check_reference():
    ref, _, opts = cross_check_reference("LinearPlant")
    table = np.genfromtxt(MODEL_DIR / "LinearPlant_ref.csv", delimiter=",", names=True)
    assert table.dtype.names == ("time", "y", "sigma", "sigma_d1")
    for name in table.dtype.names:
        assert np.array_equal(table[name], ref[name]), name
    assert (opts["stop"], opts["step"]) == (10.0, 1e-2)
    assert table["y"][-1] == pytest.approx(-1.78079, abs=5e-6)


def test_linear3_accuracy_scales_like_tau_to_the_r_minus_j():
    """linear3 (r = 3, alpha = 40, measured derivatives, window [10, 20] s): sup |sigma^(j)|
    at tau = 4e-3, 2e-3, 1e-3, fitted slopes within 0.5 of 3, 2, 1 (measured 2.84, 1.95,
    0.97), and converged (sup |sigma| < 1e-5) at the scenario's tau."""
    sups, slopes = study.linear3_sups()
    assert all(abs(slope - (3 - j)) <= 0.5 for j, slope in enumerate(slopes)), slopes
    assert sups[-1, 0] < 1e-5 and sups[-1, 1] < 1e-3 and sups[-1, 2] < 0.1, sups[-1]


def test_a_plant_at_rest_converges_at_time_zero():
    """linear3 with no reference and no disturbance from x(0) = 0: sigma is exactly 0 at every
    step, so the default band (10x the window's sup, here 0) falls back to the smallest
    normal double and the convergence time is 0, not an error about threshold = 0."""
    s = sc.load("linear3").with_overrides(stop=2.0, sets=[
        "plant.ref_amplitude_1=0", "plant.d_amplitude_1=0", "window=1:2"])
    mon = sc.monitor(s)
    sc.run_in_process(s, monitor=mon)
    assert sc.accuracy(mon, s)[0] == 0.0
    assert sc.sigma_convergence_time(mon, s) == 0.0
