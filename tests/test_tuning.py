"""The tuning rule (hosm.tuning): L = 2 (C + K_M alpha) keeps the output-feedback loop
converged where L well below C + K_M alpha loses it, on the car, the chain and a third-order
plant the rule was not fitted on."""
import math

import pytest

from hosm import tuning
from hosm_core.closed_loop import simulate
from hosm import models
from hosm_core.metrics import sup_abs
from hosm_core.plants import car_sigma  # noqa: F401  (the car's bounds come from it)

HosmController = models.component("HosmController")


def test_rule_formula_and_bad_input():
    rec = tuning.suggest(3, C=0.5, Km=1.0, KM=3.0, alpha=6.0)
    assert rec["L_rule"] == 0.5 + 3.0 * 6.0 and rec["L"] == 2 * rec["L_rule"]
    assert rec["order"] == 2 and rec["alpha"] == 6.0 and rec["alpha_min"] == 5.0
    assert rec["L_implicit_min"] == rec["L_rule"] / 1.1
    assert tuning.suggest(3, C=0.5, Km=1.0, KM=3.0)["alpha"] == 10.0  # a_3 max(C, 1) / K_m
    with pytest.raises(ValueError, match="KM = 0.5: expected KM >= Km = 1.0"):
        tuning.suggest(3, C=1.0, Km=1.0, KM=0.5)
    with pytest.raises(ValueError, match="Km = 0.0: expected a finite number > 0"):
        tuning.suggest(3, C=1.0, Km=0.0, KM=1.0)


def test_hosm_tune_is_its_own_module_and_the_old_name_is_the_same_module():
    import subprocess
    import sys

    import hosm.studies.tuning as old
    from hosm.studies.tuning import suggest
    assert old is tuning and suggest is tuning.suggest and tuning.__name__ == "hosm.tuning"
    for module in ("hosm.tuning", "hosm.studies.tuning"):
        out = subprocess.run([sys.executable, "-m", module, "--r", "2", "--C", "1", "--Km",
                              "0.5", "--KM", "2"], capture_output=True, text=True, check=True)
        assert out.stdout.splitlines()[1].startswith("alpha       = 10 "), out.stdout


def test_rule_with_the_filtering_differentiator():
    # the same alpha and L, differentiator = 2, the gains of order (r - 1) + n_f
    std = tuning.suggest(3, C=0.5, Km=1.0, KM=3.0, alpha=6.0)
    rec = tuning.suggest(3, C=0.5, Km=1.0, KM=3.0, alpha=6.0, filtering_order=2)
    assert (std["differentiator"], std["filtering_order"]) == (1, 0)
    assert (rec["differentiator"], rec["filtering_order"]) == (2, 2)
    assert rec["L"] == std["L"] and rec["alpha"] == std["alpha"]
    assert rec["gains"] == (1.1, 4.57, 9.30, 10.03, 5.0)
    assert "filtering_order = 2" in tuning.format_suggestion(rec)
    with pytest.raises(ValueError, match="filtering_order = 4: expected an integer in 0..3"):
        tuning.suggest(3, C=0.5, Km=1.0, KM=3.0, filtering_order=4)


@pytest.mark.slow
def test_rule_on_the_car_with_the_filtering_differentiator():
    # n_f = 1, Euler, tau = 1e-3, no noise: the cliff is where it was (0.75 lost, measured
    # 5.3 m), the rule's L converges (4.7e-4, 0.13 x the paper)
    rows = dict((q, s) for q, _, s in tuning.margin_sweep("car3", ratios=(0.75, 2.0),
                                                         filtering_order=1))
    assert rows[0.75] is None or rows[0.75][0] > 1.0
    assert rows[2.0][0] < 1e-3


def test_car_bounds_are_those_stated():
    C, km, kM = tuning.car_bounds()
    p = tuning.PLANTS["car3"]
    assert C == pytest.approx(p["C"], abs=0.01)
    assert km == pytest.approx(p["Km"], abs=0.05) and kM == pytest.approx(p["KM"], abs=0.05)


@pytest.mark.slow
def test_rule_on_the_car():
    rows = dict((q, s) for q, _, s in tuning.margin_sweep("car3", ratios=(0.5, 2.0)))
    assert rows[0.5] is None or rows[0.5][0] > 1.0          # half the rule: the loop is lost
    assert rows[2.0][0] < 3.6e-3 / 10                       # the rule: 10x below the paper


@pytest.mark.slow
def test_implicit_scheme_in_its_dead_zone_does_not_depend_on_L():
    # car3-output at tau = 1e-3 with discretization = 2: from L = L_rule / lt_0 on, every step
    # of the converged loop lands on the sliding set and the estimates are the derivatives of
    # the parabola through the last 3 samples, whatever L (measured: the same sups for
    # L / L_rule = 0.9 to 16, bit for bit at 1 and 4); at 0.75 the loop is lost (as with Euler)
    rows = dict((q, s) for q, _, s in tuning.margin_sweep("car3", ratios=(0.75, 1.0, 4.0),
                                                         discretization=2))
    assert rows[1.0] == pytest.approx(rows[4.0], rel=1e-9)
    assert rows[1.0][0] < 2e-3                              # converged (1.1e-3)
    assert rows[0.75] is None or rows[0.75][0] > 1.0        # lost


@pytest.mark.slow
def test_rule_on_the_chain():
    rows = dict((q, s) for q, _, s in tuning.margin_sweep("chain4", ratios=(0.5, 2.0), tau=1e-3,
                                                          stop=20.0, window=(15.0, 20.0)))
    assert rows[2.0][0] < 1e-3          # converged (1.9e-7 measured, implicit scheme)
    assert rows[0.5] is None or rows[0.5][0] > 1000 * rows[2.0][0]  # lost


class ThirdOrderPlant:
    """x''' = h(t) + g(x) u, sigma = x, with g = 2 + sin(x) in [1, 3] and h = 0.5 cos(2 t)
    (|h| <= 0.5): not a plant the rule was fitted on. Classical RK4 with u held, 4 sub-steps."""

    PARAMETERS = {}
    INPUTS = ("u",)
    OUTPUTS = ("sigma", "sigma_d1", "sigma_d2")

    def __init__(self):
        self.x = (1.0, 0.0, 0.0)

    def _rhs(self, t, x, u):
        return (x[1], x[2], 0.5 * math.cos(2.0 * t) + (2.0 + math.sin(x[0])) * u)

    def outputs(self):
        return dict(zip(self.OUTPUTS, self.x))

    def do_step(self, t, tau, inputs):
        u, h, x = inputs["u"], tau / 4, self.x
        for i in range(4):
            s = t + i * h
            k1 = self._rhs(s, x, u)
            k2 = self._rhs(s + h / 2, [a + h / 2 * b for a, b in zip(x, k1)], u)
            k3 = self._rhs(s + h / 2, [a + h / 2 * b for a, b in zip(x, k2)], u)
            k4 = self._rhs(s + h, [a + h * b for a, b in zip(x, k3)], u)
            x = tuple(a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4))
        self.x = x
        return self.outputs()


def third_order_loop(L, alpha, tau=1e-3, stop=30.0):
    comps = {"controller": HosmController(r=3, alpha=alpha, differentiator=1,
                                          differentiator_order=2, differentiator_gain=L),
             "plant": ThirdOrderPlant()}
    conns = [("plant", "sigma", "controller", "sigma"), ("controller", "u", "plant", "u")]
    try:
        res = simulate(comps, conns, tau, stop, record=[("plant", "sigma"), ("plant", "sigma_d1")])
    except ValueError:
        return math.inf
    return sup_abs(res["time"], res["plant.sigma"], (25.0, 30.0))


@pytest.mark.slow
def test_rule_on_a_third_order_plant_it_was_not_fitted_on():
    rec = tuning.suggest(3, C=0.5, Km=1.0, KM=3.0)   # alpha = 10, L_rule = 30.5, L = 61
    good = third_order_loop(rec["L"], rec["alpha"])
    lost = third_order_loop(0.5 * rec["L_rule"], rec["alpha"])
    # measured: 1.3e-5 at L = 2 L_rule (4.9e-6 at L_rule, 1.1e-5 at 4 L_rule); 64 at L_rule / 2
    assert good < 1e-4, good
    assert not lost < 100 * good, (lost, good)


# --- the margin: measured once, stated once ------------------------------------------------

REPO = __import__("pathlib").Path(__file__).resolve().parent.parent


def test_the_margin_is_stated_once_in_the_same_words():
    """hosm tune prints MEASURED_MARGIN; the tuning guide and the controller's README quote it."""
    text = tuning.MEASURED_MARGIN
    assert text in tuning.format_suggestion(tuning.for_plant("car3"))
    for doc in ("docs/guides/tuning.md", "fmu_src/HosmController/README.md"):
        assert text in (REPO / doc).read_text(), doc


@pytest.mark.slow
def test_the_stated_margin_is_what_the_margin_sweep_measures():
    rows = tuning.margin_sweep("car3")
    assert tuning.margin_summary(rows, tuning.output_scenario("car3")) == tuning.MEASURED_MARGIN
