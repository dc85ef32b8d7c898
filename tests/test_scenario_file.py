"""A scenario file is checked as the component tables are, before anything runs (issue 26):
an unknown key, section or ``[[paper]]`` field is one line naming it with the allowed keys and
the nearest one, a missing key is named as missing; ``differentiator_gain = "rule"`` makes L
follow alpha by the tuning rule; the convergence verdict of ``hosm run`` is the sweep's."""
import math
import re

import numpy as np
import pytest

from hosm import scenario as sc
from hosm import sweep
from hosm.report import case_record
from hosm.tuning import suggest
from hosm_core.errors import ScenarioError

CHAIN4 = sc.find("chain4")[0]
TOP = ("name, description, tau, stop, window, ordering, order, metrics, connections, "
       "components, paper, record, converged_below, tuning")


def load(text):
    return sc.loads(text, "my.toml")


def edit(old, new, text=CHAIN4):
    assert old in text, old
    return text.replace(old, new, 1)


@pytest.mark.parametrize("text, message", [
    # the typo: Gauss-Seidel ran in silence where Jacobi was asked for
    (edit('ordering = "gauss-seidel"', 'odering = "jacobi"'),
     f"scenario file my.toml: unknown key 'odering': did you mean 'ordering'? expected one of "
     f"{TOP}"),
    (edit("[[paper]]", "[[papre]]"), "unknown key 'papre': did you mean 'paper'?"),
    (CHAIN4.replace("name = ", 'colour = "red"\nname = ', 1),
     f"unknown key 'colour': expected one of {TOP}"),
    (edit("values = ", "vlaues = "), "[[paper]] entry 1: unknown key 'vlaues': did you mean "
                                     "'values'? expected one of tau, values"),
    (edit("stop = 12.0", "sotp = 12.0"), "unknown key 'sotp': did you mean 'stop'?"),
    (edit('model = "IntegratorChain"', 'model = "IntegratorChain"\nparamters = {}'),
     "instance 'plant': unknown key 'paramters': did you mean 'parameters'? expected one of "
     "model, fmu, parameters"),
    (edit("alpha = 40.0", "alhpa = 40.0"), "unknown parameter 'controller.alhpa' of "
                                           "HosmController: did you mean 'alpha'?"),
    (edit('model = "HosmController"', 'model = "HosmControler"'),
     "model 'HosmControler': did you mean 'HosmController'?"),
    (CHAIN4 + "\n[tuning]\nC = 1.0\nKm = 1.0\nKM = 1.0\nmargn = 2.0\n",
     "[tuning]: unknown key 'margn': did you mean 'margin'? expected one of C, Km, KM, "
     "margin, C_alpha"),
    # a missing key is named as missing (was: malformed (KeyError: 'stop'))
    (edit("stop = 12.0\n", ""), "scenario file my.toml: missing key 'stop': expected tau, stop, "
                                "window, metrics, components (and optionally name,"),
    (edit("values = [1.3e-4, 1.7e-3, 3.0e-2, 0.95]\n", ""),
     "[[paper]] entry 1: missing key 'values'"),
    (CHAIN4 + "\n[tuning]\nC = 1.0\nKM = 1.0\n", "[tuning]: missing key 'Km'"),
    (edit("tau = 1e-2", 'tau = "fast"'), "scenario file my.toml: tau = 'fast': expected a number"),
    (edit('metrics = ["plant.sigma", "plant.sigma_d1", "plant.sigma_d2", "plant.sigma_d3"]',
          'metrics = "plant.sigma"'), "metrics = 'plant.sigma': expected a list of strings"),
    (edit('["controller.u", "plant.u"]', '["controller.u"]'),
     "connection ['controller.u']: expected a pair"),
    (edit('ordering = "gauss-seidel"', 'ordering = "jacobl"'),
     "scenario file my.toml: ordering = 'jacobl': expected one of"),
    (edit("tau = 1e-2", "tau = 1e-2\nconverged_below = 0"), "converged_below = 0: expected a "
                                                            "number > 0"),
    (edit("derivative_source = 1", 'derivative_source = 0, differentiator = 1, '
                                   'differentiator_gain = "rule"'),
     "controller.differentiator_gain = 'rule': expected a [tuning] table with the plant's "
     "bounds C, Km, KM"),
])
def test_each_mistake_in_the_file_is_one_line_before_anything_runs(text, message):
    with pytest.raises(ScenarioError) as e:
        load(text)
    assert message in str(e.value) and "\n" not in str(e.value), str(e.value)
    assert "malformed" not in str(e.value)


def test_the_shipped_scenarios_use_only_known_keys():
    for name in sc.available():
        s = sc.load(name)
        assert s.name == name and s.converged_below > 0


# --- differentiator_gain = "rule" --------------------------------------------------------

RULED = edit("derivative_source = 1", 'derivative_source = 0, differentiator = 1, '
                                      'differentiator_order = 3, differentiator_gain = "rule"') + \
    "\n[tuning]\nC = 7.66\nKm = 1.0\nKM = 1.0\n"


def test_a_rule_gain_is_the_tuning_rules_L_at_every_alpha():
    s = load(RULED)
    assert s.rule_gains == ("controller",)
    for alpha in (40.0, 10.0, 80.0):
        t = s.with_overrides(sets=[f"controller.alpha={alpha}"])
        L = t.parameters["controller"]["differentiator_gain"]
        assert L == suggest(4, 7.66, 1.0, 1.0, alpha=alpha)["L"] == 2 * (7.66 + alpha)
    # an explicit L wins over the rule, and the copy no longer follows alpha
    t = s.with_overrides(sets=["controller.differentiator_gain=50"])
    assert t.parameters["controller"]["differentiator_gain"] == 50.0 and t.rule_gains == ()
    assert t.with_overrides(sets=["controller.alpha=10"]).parameters["controller"][
        "differentiator_gain"] == 50.0
    # the margin and a bound that follows the control, from the [tuning] table
    u = load(RULED + "margin = 3.0\nC_alpha = 0.05\n")
    assert math.isclose(u.parameters["controller"]["differentiator_gain"],
                        3.0 * (7.66 + 0.05 * 40.0 + 40.0), rel_tol=1e-15)


def test_a_bound_that_follows_the_control_gives_the_least_alpha_or_says_there_is_none():
    a_3 = suggest(3, 1.0, 1.0, 1.0)["alpha"]          # a_r max(C, 1) / K_m at C = K_m = 1
    rec = suggest(3, C=5.0, Km=16.0, KM=25.0, C_alpha=0.5)
    assert math.isclose(rec["alpha_min"], a_3 * 5.0 / (16.0 - a_3 * 0.5), rel_tol=1e-15)
    # alpha = a_r (C + C_alpha alpha) / K_m holds at the least alpha
    assert math.isclose(rec["alpha"], a_3 * (5.0 + 0.5 * rec["alpha"]) / 16.0, rel_tol=1e-12)
    assert rec["L_rule"] == 5.0 + 0.5 * rec["alpha"] + 25.0 * rec["alpha"]
    with pytest.raises(ValueError, match=r"C_alpha = 25\.0: expected a_r C_alpha < Km"):
        suggest(3, C=5.0, Km=16.0, KM=25.0, C_alpha=25.0)
    given = suggest(3, C=5.0, Km=16.0, KM=25.0, C_alpha=25.0, alpha=20.0)   # L still defined
    assert given["alpha_min"] == math.inf and given["L"] == 2 * (5.0 + (25.0 + 25.0) * 20.0)


def test_a_sweep_over_alpha_says_whether_L_follows_it():
    base = load(edit("derivative_source = 1", "derivative_source = 0, differentiator = 1, "
                                              "differentiator_gain = 95.31"))
    notes = sweep.gain_notes(_plan(base, {"controller.alpha": [20.0, 40.0]}))
    assert len(notes) == 1 and notes[0].startswith(
        "note: controller.alpha changes while controller.differentiator_gain stays L = 95.31, "
        "the scenario's value for alpha = 40")
    # L swept too, or no differentiator in use, or alpha not swept: nothing to say
    assert sweep.gain_notes(_plan(base, {"controller.alpha": [20.0],
                                         "controller.differentiator_gain": [50.0, 90.0]})) == []
    # L given one value (--set, a grid of one) stays fixed too, at that value, even where the
    # scenario's L follows the rule
    for scenario in (base, load(RULED)):
        assert sweep.gain_notes(_plan(scenario, {"controller.alpha": [20.0, 40.0],
                                                 "controller.differentiator_gain": [50.0]})) \
            == ["note: controller.alpha changes while controller.differentiator_gain stays "
                "L = 50 at every point (the tuning rule's L = 2 (C + K_M alpha) grows with "
                "alpha)"]
    assert sweep.gain_notes(_plan(load(CHAIN4), {"controller.alpha": [20.0, 40.0]})) == []
    assert sweep.gain_notes(_plan(base, {"tau": [1e-2, 5e-3]})) == []
    ruled = sweep.gain_notes(_plan(load(RULED), {"controller.alpha": [20.0, 40.0]}))
    assert ruled == ["controller.differentiator_gain follows controller.alpha by the tuning "
                     "rule: L = 2 (C + K_M |alpha|), C = 7.66, K_M = 1 ([tuning] of the "
                     "scenario)"]


def _plan(scenario, grid):
    return sweep.Plan(scenario, "", [], grid, {}, 0, 0, 1e-2)


def test_sweep_set_is_a_grid_of_one_value():
    p = sweep.plan("chain4", grid=["tau=1e-2,5e-3"], sets=["controller.alpha=30"])
    assert p.grid == {"controller.alpha": [30.0], "tau": [1e-2, 5e-3]}
    assert [pt.sets for pt in p.points] == [["controller.alpha=30.0", "tau=0.01"],
                                            ["controller.alpha=30.0", "tau=0.005"]]
    with pytest.raises(sweep.SweepError, match=r"--set 'controller\.alpha=1,2': expected one "
                                               r"value \(several: --grid"):
        sweep.plan("chain4", sets=["controller.alpha=1,2"])
    with pytest.raises(sweep.SweepError, match=r"--grid controller\.alpha: both in --set and "
                                               r"--grid: expected it in one"):
        sweep.plan("chain4", sets=["controller.alpha=1"], grid=["controller.alpha=2,3"])


# --- the convergence verdict ---------------------------------------------------------------

def _record(sigma, t):
    out = np.zeros(len(t), dtype=[("time", float)] + [(m, float) for m in
                                                     sc.load("chain4").metrics])
    out["time"] = t
    out["plant.sigma"] = sigma
    return out


def test_convergence_is_the_sweeps_rule_and_null_when_not_converged():
    s = sc.load("chain4")        # window [10, 12], band 1e-2
    t = np.linspace(0.0, 12.0, 1201)
    settles = _record(np.where(t < 4.0, 1.0, 1e-4), t)
    assert sc.convergence(settles, s) == (True, 4.0)
    # a loop that never converges (the issue: convergence_time 0.0 and no word)
    stays = _record(np.full(t.size, 0.5), t)
    assert sc.convergence(stays, s) == (False, None)
    late = _record(np.where(t < 11.0, 1.0, 1e-4), t)          # inside the band after 10 s
    assert sc.convergence(late, s) == (False, 11.0)
    assert sc.convergence(stays, s, threshold=1.0) == (True, 0.0)
    nan = _record(np.where(t < 4.0, 1.0, 1e-4), t)
    nan["plant.sigma_d2"][-1] = np.nan
    assert sc.convergence(nan, s)[0] is False
    rec = case_record(s, sc.accuracy(stays, s), 1.0, sc.convergence(stays, s))
    assert rec["converged"] is False and rec["convergence_time"] is None
    assert rec["converged_below"] == 1e-2
    rec = case_record(s, sc.accuracy(late, s), 1.0, sc.convergence(late, s))
    assert rec["convergence_time"] is None       # t_c = 11 s is not before the window
    # the scenario's band, and --converged-below over it
    assert sc.load("car3").converged_below == 0.05
    assert s.with_overrides(converged_below=0.5).converged_below == 0.5
    with pytest.raises(ScenarioError, match=r"--converged-below = -1: expected a number > 0"):
        s.with_overrides(converged_below=-1)


def test_the_figures_units_fill_a_power_named_by_a_parameter():
    from hosm.figures import units_of
    u = units_of(sc.load("chain4"))          # IntegratorChain's u is x/s^n, n = 4
    assert u["plant.u"] == u["controller.u"] == "x/s^4" and u["plant.sigma_d3"] == "x/s^3"
    u = units_of(sc.load("chain4").with_overrides(sets=["plant.n=2", "controller.r=2"]))
    assert u["controller.u"] == "x/s^2"
    assert not any(re.search(r"\^[a-z]", v) for v in u.values())
