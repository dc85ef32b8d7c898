"""hosm.studies.implicit_law: the inner-layer finding as assertions of the measured figures.

On x^(r) = u + 0.5 cos t from x = (1, ..., 1), exact derivatives, tau = 1e-2, horizon 20 s,
window [16, 20] (the study's chain):

- the probe (the outer layer implicit, eq. (3)'s inner signs at the predicted state) removes
  the saturation but, for r = 3, u still rings inside (-alpha, alpha): TV(u) / s above 100;
- the shipped law (every inner layer implicit, hosm_core.implicit) follows the equivalent
  control: TV(u) / s within 3 % of 1 / pi = 0.318 (0.5 |sin t| averaged), no saturated step;
- the quasi-continuous law gains from the inner step as well: the outer layer alone leaves
  TV(u) / s above 10 at r = 4, the inner step brings it to 0.318.
"""
import math
from fractions import Fraction

import pytest

from hosm.studies import implicit_chattering as chat
from hosm.studies import implicit_law as st
from hosm_core import implicit, laws
from hosm_core.metrics import loglog_slope


def test_probe_law_solves_the_inclusion():
    """The probe's bisection: u = -alpha where phi(x^(-alpha)) >= 0 etc., else phi changes
    sign within 2^-58 alpha of u."""
    beta, p = laws.default_beta(3), float(laws.default_p(3))
    for d in ((1e-4, -2e-3, 0.05), (0.3, 0.0, 0.0), (-1e-7, 1e-5, -1e-3), (0.0, 0.0, 0.0)):
        u = st.probe_law(d, 1e-2, 5.0, laws.NESTED, beta, p, 1.0)
        base, slope = implicit.prediction(d, 1e-2, 1.0)

        def phi(v, base=base, slope=slope):
            return laws.nested_phi([b + s * v for b, s in zip(base, slope)], beta, p)

        if abs(u) < 5.0:
            h = 2.0 ** -57 * 5.0
            assert phi(u - h) <= 0.0 <= phi(u + h)
        else:
            assert math.copysign(1.0, -phi(u)) == math.copysign(1.0, u) or phi(u) == 0.0


@pytest.mark.parametrize("law, r, probe_tv", [(laws.NESTED, 3, 100.0),
                                              (laws.QUASI_CONTINUOUS, 4, 10.0)])
def test_inner_layers_make_u_continuous(law, r, probe_tv):
    ex = st.chain_figures(r, 1e-2, "explicit", law)
    probe = st.chain_figures(r, 1e-2, "probe", law)
    shipped = st.chain_figures(r, 1e-2, "implicit", law)
    assert probe["sat"] == 0.0 and shipped["sat"] == 0.0
    assert probe["tv"] > probe_tv
    assert shipped["tv"] == pytest.approx(1 / math.pi, rel=0.03)
    assert shipped["sigma"] < ex["sigma"] / 25 and shipped["top"] < probe["top"] / 100


def test_probe_phi_is_not_monotone_but_the_shipped_psi_is():
    """At sigma = sigma' = 0, sigma'' = -2.13e-4 (r = 3, tau = 5.07e-3, alpha = 1.26), eq. (3)'s
    phi at the predicted state falls by 2.7e-6 between two neighbouring u of a 2001-point
    grid (its N shrinks faster than sigma'' grows); the shipped psi (the gains at the sample)
    increases at every step of the same grid."""
    import numpy as np

    d, tau, mag = (0.0, 0.0, -0.0002128791244835735), 0.005066387624605035, 1.2622336009994735
    beta, p = laws.default_beta(3), float(laws.default_p(3))
    base, slope = implicit.prediction(d, tau, 1.0)
    grid = np.linspace(-mag, mag, 2001)
    phi = np.array([laws.nested_phi([b + s * v for b, s in zip(base, slope)], beta, p)
                    for v in grid])
    assert np.diff(phi).min() == pytest.approx(-2.676e-6, rel=1e-3)
    bounds = implicit.nested_bounds(d, beta, p)
    gains = [c / tau for c in implicit.default_reach(3)]
    psi = np.array([implicit.nested_value(base, slope, v, bounds, gains) for v in grid])
    assert np.diff(psi).min() > 0.0


# --- the paper's cases (chain4: 12 s, window [10, 12]; car3: 30 s, window [25, 30]) ------------

@pytest.mark.slow
@pytest.mark.parametrize("case, tau", [("chain4", 1e-2), ("car3", 1e-3)])
def test_implicit_output_loop_meets_the_10x_goal(case, tau):
    """The implicit output loop as shipped (<case>-implicit-output) against the explicit
    <case>-output: sup |sigma| and TV(u) per second at least 10x below (measured 1.19e3x and
    358x on chain4, 2.9e4x and 6.7e4x on car3) and no step at |u| = alpha. car3's TV goal
    failed with car3-output-known's differentiator of order 2 (1.56x, the period-2 cycle)."""
    s, ex = st.run_loop(case, tau, "output", "explicit")
    _, im = st.run_loop(case, tau, "output", "implicit")
    alpha = 40.0 if case == "chain4" else 20.0
    fe, fi = st.figures_of(s, ex, alpha), st.figures_of(s, im, alpha)
    assert fe["sups"][0] / fi["sups"][0] >= 10.0
    assert fe["u"]["tv_per_s"] / fi["u"]["tv_per_s"] >= 10.0
    assert fi["u"]["saturated_share"] == 0.0


def test_the_period_two_cycle_is_the_euler_plant_under_the_estimates():
    """The r = 3 implicit loop on sigma^(3) = g u (g = g_n = 21.6, alpha = 20, tau = 1e-3;
    the study's cycle_table), the implicit differentiator of order 2 fed g_n u. On the chain
    stepped by one Euler step per tau, u's period-2 part grows by 1.82 per step in the linear
    regime (L = 1e6) and settles at 5.13 with L = 71.12 and at 0.82 with L = 5: the
    differentiator's dead zone, not the law, sets the amplitude. It decays (0.54 per step) on
    the exact ZOH chain, is 0 with exact derivatives on the Euler chain, vanishes with 4 Euler
    steps per tau, and order 4 (L = 5) leaves 1.2e-4."""
    euler = chat.cycle_figures(2, 71.12)
    assert euler["growth"] == pytest.approx(1.82, abs=0.02)
    assert euler["amplitude"] == pytest.approx(5.13, rel=0.02)
    assert chat.cycle_figures(2, 5.0)["amplitude"] == pytest.approx(0.821, rel=0.02)
    zoh = chat.cycle_figures(2, 71.12, plant="zoh")
    assert zoh["growth"] < 0.6 and zoh["amplitude"] < 1e-100
    assert chat.cycle_figures(2, 71.12, measured=True)["amplitude"] == 0.0
    fine = chat.cycle_figures(2, 71.12, substeps=4)
    assert fine["growth"] < 1.0 and fine["amplitude"] < 1e-100
    assert chat.cycle_figures(4, 5.0)["amplitude"] < 1e-3


@pytest.mark.slow
def test_car3_order_two_differentiator_cycles_on_the_euler_car_only():
    """car3-implicit-output at tau = 1e-3 with car3-output-known's differentiator (order 2,
    L = 71.12): TV(u) per second only 1.56x below the explicit car3-output (the period-2
    cycle), on the paper's Euler car; on the RK4 car the same loop's TV is 0.016 per s."""
    rows = chat.output_variants(variants=[v for v in chat.OUTPUT_VARIANTS
                                        if v[2] is chat.OLD_CAR3_DIFF])
    got = {label: (tv_ratio, tv) for _c, _t, label, _w, _s, _r, tv, tv_ratio, _sat in rows}
    assert got["order 2, L = 71.12 (shipped before)"][0] == pytest.approx(1.56, abs=0.05)
    assert got["order 2, L = 71.12, RK4 car"][1] < 0.05
    assert got["order 2, L = 71.12, car in 4 Euler substeps"][1] < 0.05


@pytest.mark.slow
def test_the_old_car_differentiator_fed_the_known_input_is_the_cause():
    """car3-implicit-output with car3-output's differentiator (L = 935.12, Euler, tuned
    without the input, which the controller feeds whenever input_gain != 0): worse than the
    explicit car3-output at tau = 1e-3 (measured 54x worse) and saturated on most steps."""
    old = dict(differentiator_order=2, differentiator_gain=935.12, discretization=0,
               input_gain=22.37)
    s, ex = st.run_loop("car3", 1e-3, "output", "explicit")
    _, im = st.run_loop("car3", 1e-3, "output", "implicit", settings=old)
    fe, fi = st.figures_of(s, ex, 20.0), st.figures_of(s, im, 20.0)
    assert fi["sups"][0] > 10.0 * fe["sups"][0]
    assert fi["u"]["saturated_share"] > 0.5


@pytest.mark.slow
def test_the_car_euler_step_caps_the_implicit_law():
    """car3, exact derivatives, tau = 2e-3 and 1e-3: on the paper's Euler car the implicit
    sup |sigma| falls as tau^1.5 (1.25e-4, 4.42e-5); on the RK4 car as tau^3 (3.3e-8,
    4.1e-9), at least 1e3x below Euler's; the explicit law's is the plant's integrator's
    within 10 % (1.39e-3 and 1.36e-3 at 1e-3)."""
    taus = (2e-3, 1e-3)
    sl = st.car_slopes(taus)
    assert loglog_slope(taus, sl[("Euler", "implicit")]) == pytest.approx(1.5, abs=0.1)
    assert loglog_slope(taus, sl[("RK4", "implicit")]) == pytest.approx(3.0, abs=0.2)
    assert sl[("RK4", "implicit")][1] < sl[("Euler", "implicit")][1] / 1e3
    assert sl[("RK4", "explicit")] == pytest.approx(sl[("Euler", "explicit")], rel=0.1)


@pytest.mark.slow
def test_implicit_law_converges_wherever_the_explicit_one_does():
    """chain4 (1e-2) and car3 (1e-3), exact derivatives, g / g_n in {0.5, 0.7, 1.5, 2}: the
    implicit law converges (hosm run's rule) wherever the explicit one does, and its
    sup |sigma| is below the explicit one's at every ratio."""
    rows = st.robustness((0.5, 0.7, 1.5, 2.0))
    assert len(rows) == 8
    for case, _tau, ratio, got in rows:
        (a, ca), (b, cb) = got["explicit"], got["implicit"]
        assert cb or not ca, (case, ratio)
        assert b < a, (case, ratio)


@pytest.mark.slow
def test_the_shipped_output_loops_converge_wherever_the_explicit_one_does():
    """The output loops at g / g_n in {0.5, 0.7, 1.5, 2} (chain4 1e-2, car3 1e-3; the
    differentiator still fed g_n u): the shipped implicit scenarios converge (hosm run's rule)
    wherever the explicit chain4-output and car3-output do (all eight), which chain4 with
    L = 20 (0.19 at 0.5) and car3 with order 4, L = 5 (9.6 at 0.5) did not; car3's
    sup |sigma| stays below 2e-7 at every ratio (measured 1.1e-7 at 2)."""
    rows = chat.output_robustness()
    assert len(rows) == 8
    for case, ratio, got in rows:
        by = {label: (sup, ok) for label, sup, _tv, ok in got}
        assert by["explicit"][1], (case, ratio)
        assert by["implicit, shipped"][1], (case, ratio)
        if case == "car3":
            assert by["implicit, shipped"][0] < 2e-7, ratio
        if ratio == 0.5:
            assert not by["implicit, car3 order 4 L = 5 / chain4 L = 20"][1], case


def test_the_plant_gain_above_g_n_rings_past_the_critical_ratio():
    """The shipped nested law's linear regime on x^(r) = g u: at g = g_n its poles are 1/2
    (r - 1 times) and 0; for r = 4 a real pole passes -1 at g / g_n = 1.267 (1.463 with
    kappa = 0.5) and sits at -1.655 at 1.5, whatever tau. The study's chain (r = 4,
    tau = 1e-2, 20 s, window [16, 20]) follows it: TV(u) 0.27 per s at g / g_n = 1.25 and
    2.3e3 at 1.3, where u alternates sign at every step."""
    poles = sorted(chat.linear_regime_poles(4, 1.0).real)
    assert poles == pytest.approx([0.0, 0.5, 0.5, 0.5], abs=1e-4)
    assert chat.critical_gain_ratio(4) == pytest.approx(1.267, abs=1e-3)
    assert chat.critical_gain_ratio(4, 0.5) == pytest.approx(1.463, abs=1e-3)
    for tau in (1e-2, 1e-3):
        assert min(chat.linear_regime_poles(4, 1.5, tau=tau).real) == pytest.approx(-1.655,
                                                                                   abs=1e-3)
    below = st.chain_figures(4, 1e-2, "implicit", ratio=1.25)
    above = st.chain_figures(4, 1e-2, "implicit", ratio=1.3)
    assert below["tv"] < 1.0
    assert above["tv"] > 1e3
    u = above["u"][-100:]
    assert (u[1:] * u[:-1] < 0).all()


@pytest.mark.slow
def test_chain4_at_1e4_a_slower_pole_meets_both_goals():
    """chain4, exact derivatives, tau = 1e-4 (12 s, window [10, 12]): the shipped poles 1/2
    miss the TV(u) goal (8.6x below explicit; sup |sigma| 147x); poles 11/20 meet both
    (sup |sigma| 124x, TV(u) 10.7x), and slower poles trade sigma for TV(u) monotonically
    (9/10: 2.5x on sigma, 1.3e3x on TV). No variant puts |u| at alpha."""
    fe, got = chat.rounding_variants(variants=((Fraction(1, 2), 1.0), (Fraction(11, 20), 1.0),
                                               (Fraction(9, 10), 1.0)))
    assert fe["u"]["saturated_share"] == pytest.approx(1.0)
    (_, _, _, s_half, _, tv_half, _), (_, _, _, s_11, _, tv_11, _), \
        (_, _, _, s_9, _, tv_9, _) = got
    assert s_half >= 100 and tv_half < 10
    assert s_11 >= 100 and tv_11 >= 10
    assert s_9 < s_11 < s_half and tv_half < tv_11 < tv_9
    assert all(sat == 0.0 for *_, sat in got)


def _car4_rk4_sups(name, tau):
    """sup |sigma^(j)| of the scenario ``name`` on the RK4 car at ``tau``, in process, over
    40 s with the window [35, 40] (the loop is steady from about 16 s on)."""
    from hosm import scenario as sc
    s = sc.load(name).with_overrides(tau=tau, stop=40.0,
                                     sets=("plant.solver=1", "window=35:40"))
    mon = sc.monitor(s)
    sc.run_in_process(s, monitor=mon)
    return sc.accuracy(mon, s)


@pytest.mark.slow
def test_car4_on_the_rk4_car_is_steady_after_16_s_and_the_implicit_law_far_below():
    """car4 and car4-implicit on the RK4 car, tau = 4e-4, window [35, 40] of 40 s: the
    explicit eq. (4) gives sup |sigma| 3.41e-5, the implicit law 4.22e-13 (below 1e-11, at
    least 1e6x less); each sigma^(j) is no worse. Over [15, 20] both sups are set by the
    tail of the transient in [15, 15.2] (measured at 1e-4: 6.97e-7 and 1.68e-6)."""
    ex = _car4_rk4_sups("car4", 4e-4)
    im = _car4_rk4_sups("car4-implicit", 4e-4)
    assert ex[0] == pytest.approx(3.41e-5, rel=0.1)
    assert im[0] < 1e-11 and ex[0] / im[0] >= 1e6
    assert all(b <= a for a, b in zip(ex, im)), (ex, im)


def test_chain4_output_loop_at_half_the_gain_converges_later_to_the_same_floor():
    """chain4 at tau = 1e-2, g = g_n / 2, over 40 s: in the scenario's window [10, 12] the
    implicit output loop's sup |sigma| is more than 5x the explicit one's (5.9e-3 against
    7.8e-4), but over [20, 40] it is within 1.5x (1.4e-3 against 1.1e-3): it enters the band
    |sigma| < 2e-3 later (12.25 s against 8.43 s), it does not settle higher. With exact
    derivatives the implicit law stays below the explicit one at both ratios and both
    windows."""
    rows = {(ratio, d, law): (window, late, times)
            for ratio, d, law, window, late, times in chat.late_window()}
    ex, im = rows[(0.5, "output", "explicit")], rows[(0.5, "output", "implicit")]
    assert im[0] > 5.0 * ex[0]
    assert im[1] < 1.5 * ex[1]
    assert im[2][1] > ex[2][1] + 2.0
    for ratio in (0.5, 2.0):
        ex, im = rows[(ratio, "exact", "explicit")], rows[(ratio, "exact", "implicit")]
        assert im[0] < ex[0] and im[1] < ex[1], ratio
