"""The one validator of a system (hosm.system.check_system), on the interface tables."""
import pytest

from hosm.system import check_system, model_variables
from hosm_core.errors import ScenarioError

VARS = model_variables({"ctrl": "HosmController", "plant": "IntegratorChain"})
CONNS = [("plant", "sigma", "ctrl", "sigma"), ("ctrl", "u", "plant", "u")]


def test_a_good_system_is_typed_and_ordered():
    s = check_system(VARS, CONNS, {"ctrl": {"r": "3", "alpha": 2, "discrete_delta": "true"}},
                     [("plant", "sigma")], ["plant", "ctrl"])
    assert s.start_values == {"ctrl": {"r": 3, "alpha": 2.0, "discrete_delta": True}}
    assert s.order == ("plant", "ctrl") and s.record == (("plant", "sigma"),)


@pytest.mark.parametrize("kw, match", [
    (dict(connections=[("plant", "sigmaa", "ctrl", "sigma")]),
     r"unknown variable 'plant\.sigmaa' \(connection source\): did you mean 'sigma'\? "
     r"expected one of sigma, "),
    (dict(connections=[("brake", "y", "ctrl", "sigma")]),
     r"connection source 'brake\.y' names an unknown instance 'brake'"),
    (dict(connections=[("plant", "sigma", "ctrl", "u")]),
     r"plant\.sigma -> ctrl\.u: expected an output to an input, got output -> output"),
    (dict(connections=CONNS + [("plant", "sigma_d1", "ctrl", "sigma")]),
     r"connection target ctrl\.sigma: connected twice"),
    (dict(start_values={"ctrl": {"r": 1.5}}), r"ctrl\.r = '1\.5': expected an integer"),
    (dict(start_values={"ctrl": {"u": 1.0}}), r"'ctrl\.u' is an output"),
    (dict(start_values={"x": {"u": 1.0}}), r"start values for unknown instance 'x'"),
    (dict(record=[("plant", "nope")]), r"unknown variable 'plant\.nope' \(record\)"),
    (dict(order=["ctrl"]), r"order = \['ctrl'\]: expected a permutation"),
])
def test_each_mistake_is_one_line_naming_it(kw, match):
    args = dict(connections=CONNS)
    args.update(kw)
    with pytest.raises(ScenarioError, match=match):
        check_system(VARS, **args)


def test_the_error_class_is_the_callers():
    class Mine(Exception):
        pass
    with pytest.raises(Mine, match="expected at least one"):
        check_system(VARS, CONNS, record=[], error=Mine, require_record=True)


def test_an_unknown_variable_lists_what_its_role_allows_and_the_nearest():
    """A connection's source lists the outputs only, its target the inputs only, a start
    value the parameters and inputs: never a name that the role would refuse next."""
    outputs = {n for n, v in VARS["plant"].items() if v.causality == "output"}
    inputs = {n for n, v in VARS["ctrl"].items() if v.causality == "input"}
    settable = {n for n, v in VARS["plant"].items() if v.causality in ("parameter", "input")}
    cases = [(dict(connections=[("plant", "sigmaa", "ctrl", "sigma")]), outputs,
              "'sigma'", "(outputs)"),
             (dict(connections=[("plant", "sigma", "ctrl", "sigmaa"), ("ctrl", "u", "plant",
                                                                         "u")]), inputs,
              "'sigma'", "(inputs)"),
             (dict(start_values={"plant": {"noise_ampltude": 1.0}}), settable, "'noise_amplitude'",
              "(parameters or inputs)")]
    for kw, allowed, near, what in cases:
        args = dict(connections=CONNS)
        args.update(kw)
        with pytest.raises(ScenarioError) as e:
            check_system(VARS, **args)
        message = str(e.value)
        assert f"did you mean {near}? " in message and message.endswith(what), message
        listed = set(message.split("expected one of ")[1][:-len(what) - 1].split(", "))
        assert listed == allowed, message
