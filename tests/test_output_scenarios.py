"""car3-output and chain4-output: sigma alone fed back, beside the paper and the exact-derivative
loop (hosm.report.exact_variant), and the JSON record of ``hosm reproduce``.

The rows of the "beyond the paper" table run in process here (equal to the FMUs bit for bit,
tests/test_cosim.py). Each figure is asserted against the issue's goal (sup |sigma| <= paper /
10, sup |sigma^(j)| <= 1.5 x exact for j >= 1) where it is met, and against the measured figure
(with about 30 % slack, the reason in a comment) where it is missed. car3-output at tau = 2e-5
(1.5 M steps, twice) is left to ``hosm reproduce``.
"""
import pytest

from hosm import scenario as sc
from hosm.report import exact_variant, format_output_table, output_record
from hosm_core.metrics import sup_abs

WINDOWS = [(25.0, 30.0), (40.0, 50.0), (90.0, 100.0)]


def test_output_scenarios_feed_sigma_alone_and_the_exact_variant_feeds_derivatives():
    for name, r in (("car3-output", 3), ("chain4-output", 4)):
        s = sc.load(name)
        into = [c for c in s.connections if c[2] == "controller"]
        assert into == [("plant", "sigma_measured", "controller", "sigma")]
        ctrl = s.parameters["controller"]
        assert ctrl["derivative_source"] == 0 and ctrl["differentiator"] == 1
        assert ctrl["differentiator_order"] == r - 1
        ex = exact_variant(s)
        assert ex.parameters["controller"]["derivative_source"] == 1
        assert {c[3] for c in ex.connections if c[2] == "controller"} == \
            {"sigma"} | {f"sigma_d{j}" for j in range(1, r)}
        assert s.parameters["controller"]["derivative_source"] == 0  # the original is untouched


def test_output_record_fields_and_goals():
    s = sc.load("car3-output")
    rec = output_record(s, [1e-4, 2e-2, 1.0], [1e-3, 1e-2, 0.9], 1.0, (True, 5.0))
    for key in ("case", "tau", "horizon", "window", "ordering", "signals", "ours", "paper",
                "ratio", "within_factor", "ok", "converged", "converged_below",
                "convergence_time", "seconds", "exact"):
        assert key in rec
    assert rec["converged"] and rec["convergence_time"] == 5.0
    assert rec["case"] == "car3-output" and rec["exact"] == [1e-3, 1e-2, 0.9]
    assert rec["goals"] == {"sigma_10x_below_paper": True, "sigma_within_1_5x_of_exact": True,
                            "derivatives_within_1_5x_of_exact": False}  # 2e-2 / 1e-2 = 2
    assert rec["sigma_goal"] == "paper"
    table = format_output_table([rec])
    assert "MISSED" in table and "met (<= paper/10)" in table
    # chain4's sigma row is held to its exact-derivative loop (itself 1.5x to 1.8x the paper)
    c = output_record(sc.load("chain4-output"), [1e-4, 1e-3, 2e-2, 1.0],
                      [1e-4, 1e-3, 2e-2, 1.0], 1.0, (False, 11.0))
    assert not c["converged"] and c["convergence_time"] is None  # null when not converged
    assert c["sigma_goal"] == "exact" and c["goals"]["sigma_within_1_5x_of_exact"]
    assert not c["goals"]["sigma_10x_below_paper"]
    assert format_output_table([c]).splitlines()[1].endswith("met (<= 1.5 exact)")


def row(name, tau):
    """(ours, exact, paper): sup |sigma^(j)| over the scenario's window, in process."""
    s = sc.load(name).with_overrides(tau=tau)
    return (sc.accuracy(sc.run_in_process(s), s),
            sc.accuracy(sc.run_in_process(exact_variant(s)), s), s.paper_values())


@pytest.mark.slow
def test_car3_output_at_1e_3():
    # Euler, L = 935, [25, 30]: measured 1.20e-4, 8.67e-3, 1.95 (exact 1.39e-3, 1.05e-2, 0.589)
    ours, exact, paper = row("car3-output", 1e-3)
    assert ours[0] <= paper[0] / 10                 # goal met (0.033 x the paper)
    assert ours[1] <= 1.5 * exact[1]                # goal met (0.83 x exact)
    # missed, 3.31 x exact: L must bound |sigma'''| (C + K_M alpha = 468; below 0.85 of that
    # the loop is lost), and the Euler estimate of sigma'' is then off by up to 2.7 on [25, 30]
    # (its last integrator switches by lt_0 L tau = 1.0 per sample), more than the exact loop's
    # own sigma'' (0.59). The implicit scheme's estimate is off by 0.9 and its sigma'' is
    # 2.5 x exact, but its sigma is 9x coarser (1.1e-3, missing the first goal)
    assert ours[2] <= 4.3 * exact[2]


@pytest.mark.slow
def test_chain4_output_at_1e_2():
    # implicit, eq. (4), order 3, L = 95.3, [10, 12]: measured 1.86e-3, 1.05e-2, 7.95e-2, 1.44
    # (exact 1.89e-4, 1.33e-3, 2.06e-2, 1.04; the paper 1.3e-4, 1.7e-3, 3.0e-2, 0.95)
    ours, exact, paper = row("chain4-output", 1e-2)
    # sigma missed (14 x the paper, 9.8 x exact; the goal, 0.1 x the paper, is missed by the
    # exact loop too, at 1.46 x): the converged loop is a steady sampled regime of 1.4e-3 to
    # 2.2e-3 on [12, 40] whatever L (the implicit dead zone). The estimates of sigma' and
    # sigma'' are off by 1.2e-5 and 4.3e-3 only, but eq. (4) divides the change of the
    # sigma'' estimate by tau: up to 2 x 4.3e-3 / 1e-2 = 0.9 of error on its sigma''' proxy,
    # as large as sigma''' itself (1.0 in the exact loop)
    assert ours[0] <= 2.5e-3
    assert ours[1] <= 10 * exact[1]                 # missed, 7.9 x exact
    assert ours[2] <= 5 * exact[2]                  # missed, 3.9 x exact
    assert ours[3] <= 1.5 * exact[3]                # goal met (1.39 x exact)


@pytest.mark.slow
def test_chain4_output_at_1e_4():
    # implicit, eq. (4), order 3, L = 95.31, [10, 12]: measured 8.35e-11, 2.27e-8, 1.24e-5,
    # 1.96e-2 since the power functions replaced pow (9.41e-11, 2.71e-8, 1.38e-5, 2.02e-2
    # before; this loop is sensitive to the last bits) (exact 2.74e-12, 1.99e-9, 3.39e-6, 1.12e-2; the paper 1.5e-12, 1.1e-9, 2.4e-6,
    # 0.01), converged by t = 10 (3.0e-11 to 9.4e-11 on each 2-s window of [10, 20]; with
    # L = 95.3137 the transient differs and [10, 12] gives 1.21e-10, 2.91e-8, 1.66e-5, 2.24e-2)
    ours, exact, paper = row("chain4-output", 1e-4)
    # sigma missed: 56 x the paper, 30 x exact (63 x and 34 x before the power functions) (the exact loop is itself at 1.8 x the paper,
    # so 0.1 x is out of reach for it too): as at 1e-2, the sigma'' estimate's error (1.9e-6)
    # divided by tau in eq. (4) (up to 0.04) exceeds sigma''' (0.011 in the exact loop)
    assert ours[0] <= 1.6e-10
    assert ours[1] <= 20 * exact[1]                 # missed, 11.4 x exact (13.6 before)
    assert ours[2] <= 6.5 * exact[2]                # missed, 3.7 x exact (4.1 before)
    assert ours[3] <= 2.6 * exact[3]                # missed, 1.8 x exact


@pytest.mark.slow
def test_car3_output_holds_over_100_s():
    # tau = 1e-3, in process (equal to the FMUs bit for bit, tests/test_cosim.py)
    s = sc.load("car3-output").with_overrides(stop=100.0)
    ex = exact_variant(s)
    res, ref = sc.run_in_process(s), sc.run_in_process(ex)
    paper = s.paper_values()
    sups = [[sup_abs(res["time"], res[m], w) for m in s.metrics] for w in WINDOWS]
    exact = [[sup_abs(ref["time"], ref[m], w) for m in s.metrics] for w in WINDOWS]
    for got, want in zip(sups, exact):
        assert got[0] <= paper[0] / 10          # sigma: at least 10x below the paper
        assert got[1] <= 1.5 * want[1]          # sigma': within 1.5x of exact derivatives
        # sigma'': the 1.5x goal is missed (measured 3.3x to 3.6x): the order-2 estimate of
        # sigma'' chatters by about lt_0 L tau = 1.0 at L = 935 (test_car3_output_at_1e_3)
        assert got[2] <= 4.3 * want[2]
    for j in range(3):                          # the same figures on every window
        col = [row[j] for row in sups]
        assert max(col) <= 1.5 * min(col), (j, col)


def test_known_scenarios_are_their_base_with_the_known_input():
    """car3-output-known and chain4-output-known: the base output scenario with input_gain
    (chain4: 1 = g; the car: 21.6, the centre of [K_m, K_M] = [19.9, 23.3]) and the study's
    chosen differentiator (hosm.studies.known_input.CHOSEN); their exact-derivative twin is
    the base's (the differentiator is unused there)."""
    from hosm.studies.known_input import CHOSEN
    from hosm.tuning import PLANTS
    car = PLANTS["car3"]
    for name, gn, kind, nf, order, L in (
            ("car3-output-known", 0.5 * (car["Km"] + car["KM"]), 1, 0, 2, 71.12),
            ("chain4-output-known", 1.0, 2, 1, 4, 1000.0)):
        s, base = sc.load(name), sc.load(name.removesuffix("-known"))
        ctrl = s.parameters["controller"]
        assert ctrl["input_gain"] == pytest.approx(gn, abs=1e-12)
        assert (ctrl["differentiator"], ctrl.get("filtering_order", 0),
                ctrl["differentiator_order"], ctrl["differentiator_gain"],
                ctrl["discretization"]) == (kind, nf, order, L, 2)
        chosen = CHOSEN[name.removesuffix("-known")]
        assert (chosen.filtering_order, chosen.gain(name.removesuffix("-known"))) == \
            pytest.approx((nf, L), rel=1e-4)
        assert s.connections == base.connections and s.metrics == base.metrics
        assert (s.tau, s.stop, s.window, s.paper) == (base.tau, base.stop, base.window,
                                                       base.paper)
        assert exact_variant(s).connections == exact_variant(base).connections


@pytest.mark.slow
def test_chain4_output_known_at_1e_2():
    # eq. (4), order 4, filtering n_f = 1, implicit, L = 1000, g_n = 1, [10, 12]: measured
    # 7.46e-5, 1.03e-3, 2.00e-2, 0.998 (exact 1.89e-4, 1.33e-3, 2.06e-2, 1.04): 0.39, 0.78,
    # 0.97, 0.96 x exact (chain4-output without the input: 9.8, 7.9, 3.9, 1.4 x)
    ours, exact, _ = row("chain4-output-known", 1e-2)
    for j in range(4):
        assert ours[j] <= 1.5 * exact[j], j


@pytest.mark.slow
def test_car3_output_known_at_1e_3():
    # implicit, order 2, L = 71.12, g_n = 21.6, [25, 30]: measured 1.06e-3, 1.09e-2, 0.692
    # (exact 1.39e-3, 1.05e-2, 0.589): 0.76, 1.04, 1.17 x exact (car3-output: 0.09, 0.83, 3.3 x)
    ours, exact, _ = row("car3-output-known", 1e-3)
    for j in range(3):
        assert ours[j] <= 1.5 * exact[j], j


@pytest.mark.slow
def test_chain4_output_known_at_1e_4():
    # measured 2.60e-12, 1.87e-9, 3.05e-6, 1.11e-2 (exact 2.74e-12, 1.99e-9, 3.39e-6,
    # 1.12e-2): 0.95, 0.94, 0.90, 0.99 x exact (chain4-output: 30, 11.4, 3.7, 1.8 x)
    ours, exact, _ = row("chain4-output-known", 1e-4)
    for j in range(4):
        assert ours[j] <= 1.5 * exact[j], j
