"""The filtering differentiator (hosm_core.filtering, Levant & Livne 2020): its equations, gains,
exactness on smooth signals (slopes as tau halves), the implicit scheme's sliding set, noise
rejection on the square wave, state, messages, and its use in the components.

The figures of the study (``python -m hosm.studies.filtering``) are asserted by the
integration-marked tests at the end, computed by the study's own functions.
"""
import math
import random

import numpy as np
import pytest

from hosm.studies import filtering as study
from hosm_core import filtering as flt
from hosm import models
from hosm_core.differentiators import DEFAULT_GAINS, RobustExactDifferentiator
from hosm_core.errors import ParameterError
from hosm_core.metrics import loglog_slope
from hosm_core.noise import TelegraphNoise, square_wave

HosmController = models.component("HosmController")
RobustDifferentiator = models.component("RobustDifferentiator")

RECURSIVE = (1.1, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0, 12.0, 14.0, 17.0, 20.0)


def test_gains_of_orders_1_to_7_are_the_standard_ones_and_8_to_10_the_recursive_converted():
    for n in range(1, 8):
        assert flt.GAINS[n] == DEFAULT_GAINS[n]
    # lt_n = lambda_n, lt_k = lambda_k lt_(k+1)^(k/(k+1)) (docs/literature.md); the tables
    # keep 3 to 5 digits, some truncated (4.57 for 4.5748): measured within 1.09e-3 relative
    # (n = 4) for n = 2..7 and 1.7e-4 for the rows 8..10 added here
    for n in range(2, 11):
        lt = [0.0] * (n + 1)
        lt[n] = RECURSIVE[n]
        for k in range(n - 1, -1, -1):
            lt[k] = RECURSIVE[k] * lt[k + 1] ** (k / (k + 1))
        assert len(flt.GAINS[n]) == n + 1
        for a, b in zip(flt.GAINS[n], lt):
            assert abs(a - b) <= (1.2e-3 if n <= 7 else 2e-4) * b, (n, a, b)


def reference_euler_step(w, z, f, tau, lip, lt):
    """(F1)-(F3) of hosm_core.filtering, one explicit Euler step, written out directly."""
    nf, nd = len(w), len(z) - 1
    n = nd + nf
    e = w[0]

    def fl(g):
        return abs(e) ** g * math.copysign(1.0, e) if e else 0.0
    dw = [-lt[n + 1 - j] * lip ** (j / (n + 1)) * fl((n + 1 - j) / (n + 1))
          + (w[j] if j < nf else z[0] - f) for j in range(1, nf + 1)]
    dz = [-lt[nd - i] * lip ** ((nf + i + 1) / (n + 1)) * fl((nd - i) / (n + 1)) + z[i + 1]
          for i in range(nd)] + [-lt[0] * lip * fl(0.0)]
    return [a + tau * b for a, b in zip(w, dw)], [a + tau * b for a, b in zip(z, dz)]


@pytest.mark.parametrize("nf", [1, 2, 3])
@pytest.mark.parametrize("nd", [1, 2, 3, 5, 7])
def test_explicit_step_is_the_equations(nd, nf):
    rng = random.Random(10 * nd + nf)
    lt = flt.GAINS[nd + nf]
    for _ in range(20):
        lip, tau = rng.choice([0.5, 3.0, 100.0]), rng.choice([1e-3, 1e-2])
        w = [rng.uniform(-1, 1) * 10.0 ** rng.randint(-8, 0) for _ in range(nf)]
        z = [rng.uniform(-2, 2) for _ in range(nd + 1)]
        f = rng.uniform(-2, 2)
        new = flt.filtering_step(w + z, f, tau, flt.filtering_gains(lt, lip, nd + nf), nf)
        rw, rz = reference_euler_step(w, z, f, tau, lip, lt)
        for a, b in zip(new, rw + rz):
            assert a == pytest.approx(b, rel=1e-12, abs=1e-14)


def test_taylor_terms_act_on_z_only():
    nd, nf, tau, lip = 3, 2, 0.01, 2.0
    k = flt.filtering_gains(flt.GAINS[nd + nf], lip, nd + nf)
    x = [1e-6, -2e-7, 0.3, -0.2, 0.5, 0.7]
    c = [tau ** j / math.factorial(j) for j in range(nd + 1)]
    euler = flt.filtering_step(x, 0.1, tau, k, nf)
    taylor = flt.filtering_step(x, 0.1, tau, k, nf, c)
    assert taylor[:nf] == euler[:nf]                      # w_1, w_2
    z = x[nf:]
    assert taylor[nf] == pytest.approx(euler[nf] + c[2] * z[2] + c[3] * z[3], rel=1e-15)
    assert taylor[nf + 1] == pytest.approx(euler[nf + 1] + c[2] * z[3], rel=1e-15)
    assert taylor[nf + 2:] == euler[nf + 2:]              # z_2 (no term), z_3


OMEGA = 0.5


def sine(t, j):
    return OMEGA ** j * (np.sin(OMEGA * t + j * math.pi / 2) + np.cos(OMEGA * t + j * math.pi / 2))


def sine_sups(nd, nf, disc, tau, window=(10.0, 20.0)):
    t = np.arange(int(round(window[1] / tau))) * tau
    y = study.estimates(flt.FilteringDifferentiator(nd, 1.0, nf, disc), sine(t, 0), tau)
    sel = t >= window[0]
    return [float(np.max(np.abs(y[sel, i] - sine(t[sel], i)))) for i in range(nd + 1)]


# measured slopes (Taylor): (1, 1) 1.99 1.00; (2, 1) 2.95 1.97 0.99; (2, 2) 2.98 1.98 0.94;
# (3, 1) 3.99 3.00 2.00 0.99; (2, 3) 3.00 2.00 1.00; (3, 2) 4.00 2.99 2.00 1.00
SLOPE_CASES = [(1, 1, (4e-3, 2e-3, 1e-3)), (2, 1, (4e-3, 2e-3, 1e-3)), (2, 2, (4e-3, 2e-3, 1e-3)),
               (3, 1, (8e-3, 4e-3, 2e-3)), (2, 3, (8e-3, 4e-3, 2e-3)),
               (3, 2, (1.6e-2, 8e-3, 4e-3))]


@pytest.mark.parametrize("nd,nf,taus", SLOPE_CASES, ids=[f"nd{a}-nf{b}" for a, b, _ in SLOPE_CASES])
def test_exact_on_a_smooth_signal_error_slopes_as_tau_halves(nd, nf, taus):
    # f = sin 0.5t + cos 0.5t, L = 1 >= |f^(nd+1)|, no noise, Taylor: sup |z_i - f^(i)| over
    # [10, 20] goes as tau^(nd+1-i), the law of the standard differentiator of order nd
    sups = np.array([sine_sups(nd, nf, 1, tau) for tau in taus])
    for i in range(nd + 1):
        assert abs(loglog_slope(taus, sups[:, i]) - (nd + 1 - i)) <= 0.2, (i, sups[:, i])


@pytest.mark.parametrize("nf", [1, 2, 3])
def test_implicit_slopes_and_exact_z0(nf):
    # implicit: z_1, z_2 with slopes 2, 1 (measured 2.00, 1.00), z_0 = the sample to round-off
    taus = (4e-3, 2e-3, 1e-3)
    sups = np.array([sine_sups(2, nf, 2, tau) for tau in taus])
    assert np.all(sups[:, 0] < 1e-14)
    for i in (1, 2):
        assert abs(loglog_slope(taus, sups[:, i]) - (3 - i)) <= 0.1


@pytest.mark.parametrize("nf", [1, 2, 3])
def test_implicit_scheme_sits_on_the_sliding_set_of_a_quadratic(nf):
    # the derivation (docs/literature.md): with w = 0 and z_j = nabla^j f / h^j every step
    # lands in the dead zone, so on a polynomial of degree <= nd the outputs are its
    # derivatives (to round-off) with no switching, and the filtering states stay 0
    h, poly = 0.01, (0.3, -1.0, 0.75)  # f = 0.3 - t + 0.75 t^2, f'' = 1.5 <= L
    d = flt.FilteringDifferentiator(2, 5.0, nf, "implicit")
    for k in range(3000):
        t = k * h
        y = d.update(poly[0] + poly[1] * t + poly[2] * t * t, h)
        if k >= 2000:
            assert y[0] == pytest.approx(poly[0] + poly[1] * t + poly[2] * t * t, abs=1e-12)
            assert y[1] == pytest.approx(poly[1] + 2 * poly[2] * t, abs=1e-9)
            assert y[2] == pytest.approx(2 * poly[2], abs=1e-7)
            assert max(abs(w) for w in d.state[3:3 + nf]) < 1e-12


def test_the_implicit_filtering_and_standard_schemes_agree_without_noise():
    # on the sliding set both are the polynomial through the last nd + 1 samples: the same
    # outputs on a smooth signal once there, to the round-off of the backward differences
    # (about 1e-16 / h^i; measured after t = 5: 2.2e-16, 5.0e-13, 3.0e-9 for i = 0, 1, 2)
    h = 1e-3
    t = np.arange(10000) * h
    f = sine(t, 0)
    a = study.estimates(flt.FilteringDifferentiator(2, 2.0, 2, "implicit"), f, h)
    b = study.estimates(RobustExactDifferentiator(2, 2.0, "implicit"), f, h)
    for i in range(3):
        assert np.max(np.abs(a[5000:, i] - b[5000:, i])) < 1e-14 / h ** i


def test_filtering_order_zero_is_the_standard_differentiator():
    d = flt.make_differentiator(3, 2.0, 0, 1)
    assert isinstance(d, RobustExactDifferentiator) and d.order == 3
    a = RobustDifferentiator(order=3, L=2.0, discretization=1, filtering_order=0)
    b = RobustDifferentiator(order=3, L=2.0, discretization=1)
    for k in range(200):
        x = {"f": math.sin(0.01 * k), "w": 0.0}
        assert a.do_step(0.01 * k, 0.01, x) == b.do_step(0.01 * k, 0.01, x)


@pytest.mark.parametrize("disc", [0, 1, 2])
def test_state_round_trip_continues_bit_for_bit(disc):
    d = flt.FilteringDifferentiator(3, 4.0, 2, disc)
    for k in range(300):
        d.update(math.sin(0.01 * k) + square_wave(0.01 * k, 0.01, 30.0), 0.01)
    saved = d.state
    assert saved.shape == (4 + 2 + (2 if disc == 2 else 1),)
    first = [d.update(math.sin(0.01 * k), 0.01) for k in range(300, 400)]
    e = flt.FilteringDifferentiator(3, 4.0, 2, disc)
    e.set_state(saved)
    assert [e.update(math.sin(0.01 * k), 0.01) for k in range(300, 400)] == first
    with pytest.raises(ParameterError, match="7 finite numbers|8 finite numbers"):
        e.set_state(saved[:-2])


BAD = [
    (dict(order=8), "order = 8: expected an integer in 1..7"),
    (dict(filtering_order=4), "filtering_order = 4: expected an integer in 1..3"),
    (dict(filtering_order=0), "filtering_order = 0: expected an integer in 1..3"),
    (dict(lipschitz=0.0), "lipschitz = 0.0: expected a finite number > 0"),
    (dict(discretization=3), "discretization = 3: expected one of"),
    (dict(gains=(1.0, 2.0)), "gains = .*expected 4 values, got 2"),
]


@pytest.mark.parametrize("kw,message", BAD, ids=[str(k) for k, _ in BAD])
def test_bad_parameters_name_themselves(kw, message):
    args = dict(order=2, lipschitz=1.0, filtering_order=1, discretization=1) | kw
    with pytest.raises(ParameterError, match=message):
        flt.FilteringDifferentiator(**args)


def test_implicit_step_size_check_names_the_total_order():
    d = flt.FilteringDifferentiator(7, 1.0, 3, "implicit")
    with pytest.raises(ParameterError, match=r"tau = 1e-40: expected a step with 1e-300 < L "
                                             r"tau\^\(n\+1\) < 1e300 .*n = n_d \+ n_f = 10"):
        d.update(0.0, 1e-40)


def test_components_take_the_filtering_differentiator():
    c = HosmController(r=3, alpha=20.0, differentiator=2, filtering_order=2,
                       differentiator_gain=50.0, discretization=1)
    assert isinstance(c.differentiator, flt.FilteringDifferentiator)
    assert (c.differentiator.order, c.differentiator.filtering_order) == (2, 2)
    outs = [c.do_step(0.01 * k, 0.01, {"sigma": 1.0 + 0.05 * (-1) ** k}) for k in range(50)]
    # the law is fed the filtered z_0, not the measured sigma
    assert outs[-1]["sigma_hat_0"] != 1.0 + 0.05 * (-1) ** 49
    assert abs(outs[-1]["sigma_hat_0"] - 1.0) < 0.05
    # filtering_order = 0 with differentiator = 2: the arbitrary-order differentiator
    c0 = HosmController(r=3, alpha=20.0, differentiator=2, filtering_order=0)
    assert isinstance(c0.differentiator, RobustExactDifferentiator)
    with pytest.raises(ParameterError, match="filtering_order = 4: expected an integer in 0..3"):
        HosmController(r=3, differentiator=2, filtering_order=4)
    with pytest.raises(ParameterError, match="differentiator = 3: expected an integer in 0..2"):
        HosmController(r=3, differentiator=3)
    with pytest.raises(ParameterError, match="filtering_order = -1: expected an integer in 0..3"):
        RobustDifferentiator(order=2, filtering_order=-1)


def test_square_wave_and_telegraph_noise():
    # 10 samples a period at 1 kHz and tau = 1e-4: 5 up, 5 down, none on a switch
    samples = [square_wave(k * 1e-4, 0.1, 1000.0) for k in range(10000)]
    assert set(samples) == {0.1, -0.1}
    assert all(sum(samples[j:j + 10]) == pytest.approx(0.0, abs=1e-15)
               for j in range(0, 10000, 10))
    a, b = TelegraphNoise(1.0, 1e-3, 7), TelegraphNoise(1.0, 1e-3, 7)
    va = [a.value(k * 1e-4) for k in range(200000)]
    assert va == [b.value(k * 1e-4) for k in range(200000)]      # seeded
    a.reset()
    assert [a.value(k * 1e-4) for k in range(1000)] == va[:1000]
    # a Poisson process of rate 1000/s over 20 s: 20000 +- 3 sqrt(20000) switches, of which
    # the sampled signal shows those not cancelled within one sample (about 95 %)
    switches = sum(1 for x, y in zip(va, va[1:]) if x != y)
    assert 0.9 * 20000 - 450 <= switches <= 20000 + 450
    assert abs(np.mean(va)) < 0.05
    with pytest.raises(ParameterError, match="mean_dwell = 0.0: expected a time > 0"):
        TelegraphNoise(1.0, 0.0)


def test_square_wave_rejection_short_run():
    # the study's signal on a shorter run (tau = 1e-4, horizon 12 s, sup over [10, 12]),
    # Taylor, n = 2, L = 1.5: the filtering z_1, z_2 errors (n_f = 2) at least 10x below the
    # standard's (measured: 0.50 -> 3.1e-3, 1.17 -> 7.9e-2, i.e. 160x and 15x)
    std = study.sup_errors(*study.signal_run("square", 0, 1, horizon=12.0), window=(10.0, 12.0))
    flt2 = study.sup_errors(*study.signal_run("square", 2, 1, horizon=12.0), window=(10.0, 12.0))
    assert flt2[1] * 10 <= std[1] and flt2[2] * 10 <= std[2], (std, flt2)


# --- the study's figures (integration: 36 runs of 2e5 samples, the Kalman floor, loops) --------

@pytest.fixture(scope="module")
def table():
    return study.noise_table()


@pytest.mark.slow
@pytest.mark.xdist_group("noise_table")  # one worker: the table once
def test_study_goals_on_the_three_noises(table):
    # measured, [10, 20], every discretization: square n_f = 2: z_1 164-166x, z_2 14.7-14.8x;
    # n_f = 3: 400-419x, 23.4-23.7x; n_f = 1 meets z_1 (34x) but not z_2 (6.3x). Uniform:
    # the filtering errors are 0.45x (z_1) and 0.74x (z_2) the standard's
    for disc in (0, 1, 2):
        for nf in (2, 3):
            assert study.goal_met(table, "square", disc, nf, 1)
            assert study.goal_met(table, "square", disc, nf, 2)
        assert not study.goal_met(table, "square", disc, 1, 2)
        for nf in (1, 2, 3):
            assert study.goal_met(table, "uniform", disc, nf, 1)
            assert study.goal_met(table, "uniform", disc, nf, 2)
            # the telegraph goal is missed (z_1 1.5-1.8x, z_2 0.9-1.0x): see the next test
            assert not study.goal_met(table, "telegraph", disc, nf, 1)


@pytest.mark.slow
@pytest.mark.xdist_group("noise_table")
def test_telegraph_goal_is_below_the_linear_floor(table):
    # the best-tuned steady-state Kalman filter, tuned on this realization, reaches only
    # 0.78 (z_1) and 1.13 (z_2); 10x below the standard (1.46, 1.22) would be 0.146, 0.122:
    # 5x and 9x below what the linear filter gets. The filtering differentiator (n_f = 1,
    # 0.82, 1.21) is within 6 % / 7 % of that floor
    (kf1, _), (kf2, _) = study.kalman_floor("telegraph")
    std = table[("telegraph", 1, 0)]
    assert kf1 > 3 * std[1] / 10 and kf2 > 5 * std[2] / 10
    best = table[("telegraph", 1, 1)]
    assert best[1] <= 1.15 * kf1 and best[2] <= 1.15 * kf2
