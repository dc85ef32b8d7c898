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
     r"unknown variable 'plant\.sigmaa' \(connection source\): expected one of"),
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
