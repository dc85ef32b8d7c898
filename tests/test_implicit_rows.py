"""The implicit-law rows of `hosm reproduce` and their explicit twins (issue 29).

car3-implicit-rk4: the paper's car (v = 10 m/s, l = 5 m, x = y = phi = theta = 0 at t = 0,
alpha = 20, u = 0 before 0.5 s, exact derivatives, input_gain = g_n = 22.37) stepped by RK4
(solver = 1), horizon 30 s, window [25, 30]; its explicit twin is the same loop with
law_discretization = 0 (hosm.report.explicit_variant).
"""
from dataclasses import fields

import numpy as np
import pytest

from hosm import reproduce, scenario as sc
from hosm.report import (IMPLICIT_ROWS, explicit_variant, format_implicit_table,
                         implicit_goal_checks, plant_integration)
from hosm_core.errors import ScenarioError

IMPLICIT_SCENARIOS = sorted({case for case, _, _ in IMPLICIT_ROWS})


@pytest.mark.parametrize("name", IMPLICIT_SCENARIOS)
def test_the_explicit_variant_changes_the_law_and_nothing_else(name):
    s = sc.load(name)
    v = explicit_variant(s)
    for f in fields(s):
        if f.name != "parameters":
            assert getattr(v, f.name) == getattr(s, f.name), f.name
    assert s.parameters["controller"]["law_discretization"] == 1
    expected = {inst: dict(p) for inst, p in s.parameters.items()}
    expected["controller"]["law_discretization"] = 0
    assert v.parameters == expected
    assert s.parameters["controller"]["law_discretization"] == 1   # the scenario untouched


def test_the_explicit_variant_of_an_explicit_scenario_is_refused():
    with pytest.raises(ScenarioError, match=r"^scenario car3: no component has "
                                            r"law_discretization = 1: expected"):
        explicit_variant(sc.load("car3"))


def test_the_explicit_law_with_exact_derivatives_does_not_read_input_gain():
    """The twin keeps input_gain = 22.37; with 0 instead the loop is the same to the bit
    (tau = 1e-3, 3 s, so that the law has run 2.5 s)."""
    s = explicit_variant(sc.load("car3-implicit-rk4")).with_overrides(
        stop=3.0, sets=["window=0:3"])
    a = sc.run_in_process(s)
    b = sc.run_in_process(s.with_overrides(sets=["controller.input_gain=0"]))
    assert a.dtype.names == b.dtype.names
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name
    assert np.abs(a["controller.u"]).max() > 0


def test_the_plant_integration_is_named_from_the_solver_parameter():
    assert plant_integration(sc.load("car3-implicit")) == "explicit Euler"
    assert plant_integration(sc.load("car3-implicit-rk4")) == "classical RK4"
    assert plant_integration(sc.load("car3").with_overrides(sets=["plant.substeps=16"])) \
        == "explicit Euler x16"
    assert plant_integration(sc.load("chain4-implicit")) == "exact"


def test_the_rk4_rows_run_the_scenario_and_its_explicit_twin():
    rows = reproduce.plan(only=["car3-implicit-rk4"])
    assert [(r.case, r.tau, r.kind, r.figures) for r in rows] == [
        ("car3-implicit-rk4", 1e-3, "implicit", True),
        ("car3-implicit-rk4", 1e-3, "explicit", False),
        ("car3-implicit-rk4", 2e-5, "implicit", True),
        ("car3-implicit-rk4", 2e-5, "explicit", False)]
    assert rows[1].label == "car3-implicit-rk4 tau=0.001 explicit law"


def test_car3_on_the_rk4_car_meets_the_10x_goal_at_1e_3():
    """Through hosm reproduce's rows, in process (the FMUs equal it bit for bit,
    tests/test_native_equal.py): sup |sigma| at least 10x below the explicit twin (measured
    1.36e-3 -> 4.14e-9), every sigma^(j) below the twin's, no step at abs(u) = alpha (the
    explicit law: every step). The 2e-5 rows (1.5e6 steps each, 53 s in process for the
    four rows) are measured by `hosm reproduce --only car3-implicit-rk4`, not here."""
    rows = [r for r in reproduce.plan(only=["car3-implicit-rk4"]) if r.tau == 1e-3]
    results, _ = reproduce.run(rows, serial=True, quiet=True, in_process=True)
    (rec,) = reproduce.implicit_records(rows, results)
    assert rec["explicit_case"] == "car3-implicit-rk4 (explicit)"
    assert rec["explicit"] == results[1]["sups"] and rec["ours"] == results[0]["sups"]
    assert rec["plant"] == "classical RK4" and rec["sigma_goal_factor"] == 10.0
    q = rec["explicit_over_implicit"]
    assert q[0] >= 10 and all(x >= 1 for x in q[1:]), q
    assert all(met for met, _ in implicit_goal_checks(rec))
    assert rec["chattering"]["saturated_share"] == 0.0
    assert rec["explicit_chattering"]["saturated_share"] == 1.0
    assert rec["converged"]
    table = format_implicit_table([rec])
    assert "MISSED" not in table and "classical RK4" in table


def test_the_table_names_a_missed_goal_and_where_its_reason_is():
    """A record whose sigma is 1.01x (the Euler car at 2e-5) and whose sigma' is 0.9x."""
    rec = dict(case="car3-implicit", tau=2e-5, window=[25.0, 30.0], ours=[1.0, 1.0, 1.0],
               explicit=[1.01, 0.9, 590.0], explicit_over_implicit=[1.01, 0.9, 590.0],
               chattering=None, explicit_chattering=None, plant="explicit Euler",
               sigma_goal_factor=10.0)
    assert [m for m, _ in implicit_goal_checks(rec)] == [False, False, True]
    lines = format_implicit_table([rec]).splitlines()
    assert "MISSED (>= 10x)" in lines[1] and "explicit Euler" in lines[1]
    assert "MISSED (>= 1x)" in lines[2] and "met (>= 1x)" in lines[3]
    assert lines[4] == ("Implicit-law goals missed (the reasons measured in "
                        "docs/design/implicit-law.md):")
    assert lines[5:] == [
        "  - car3-implicit tau=2e-05 (explicit Euler plant): sup |sigma| explicit / implicit "
        "= 1.01 (goal >= 10x)",
        "  - car3-implicit tau=2e-05 (explicit Euler plant): sup |sigma'| explicit / "
        "implicit = 0.9 (goal >= 1x)"]
