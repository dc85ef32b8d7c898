"""The interface tables (fmu_src/<Model>/interface.csv): read once, everything derived from
them, the single-variable checks among it."""
import math

import pytest

from hosm import modeldocs, models
from hosm_core import interface
from hosm_core.errors import MeasurementError, ParameterError

MODELS = models.names()


def test_every_model_folder_has_a_table_and_a_component():
    assert modeldocs.models() == MODELS


@pytest.mark.parametrize("model", MODELS)
def test_components_take_their_variables_from_the_table(model):
    rows = interface.read_table(models.get(model).table)
    cls = models.component(model)
    assert cls.TABLE == rows and cls.MODEL == model
    assert cls.PARAMETERS == {v.name: v.start for v in rows if v.causality == "parameter"}
    assert cls.INPUTS == tuple(v.name for v in rows if v.causality == "input")
    assert cls.OUTPUTS == tuple(v.name for v in rows if v.causality == "output")
    assert tuple(cls().outputs()) == cls.OUTPUTS
    for v in rows:
        assert v.description and v.unit, v.name
        if v.causality == "parameter":  # tunable: those the component retunes between steps
            tunable = v.name in cls.TUNABLE
            assert v.variability == ("tunable" if tunable else "fixed"), v.name
            assert type(v.start) is {"Real": float, "Integer": int, "Boolean": bool}[v.type]
        else:
            assert (v.type, v.variability) == ("Real", "continuous"), v.name


@pytest.mark.parametrize("model", MODELS)
def test_table_ranges_hold_for_the_defaults(model):
    for v in models.variables(model):
        if v.start is not None and v.min is not None:
            assert v.start >= v.min, v.name
        if v.start is not None and v.max is not None:
            assert v.start <= v.max, v.name
        if v.causality != "output":  # every default passes its own rule
            assert interface.check_value(v, v.start) == v.start, v.name


@pytest.mark.parametrize("model", MODELS)
def test_every_real_parameter_is_checked_finite(model):
    """A NaN or infinite gain is a mistake wherever it is: every Real parameter's check says
    finite (TrivialFloor's input and the controller's sigma_d* are the inputs that do not:
    y = u copies anything, and sigma_d* are read only with derivative_source = 1)."""
    rows = [v for v in models.variables(model) if v.type == "Real" and v.causality != "output"]
    unchecked = {v.name for v in rows if "finite" not in v.check}
    assert {v.name for v in rows if v.causality == "parameter"}.isdisjoint(unchecked)
    assert unchecked <= {"u"} | {f"sigma_d{j}" for j in range(1, 8)}, unchecked


def _row(kind="Real", check=(), lo=None, hi=None, causality="parameter", name="a"):
    return interface.Variable(name, causality, "fixed", kind, 1, "1", lo, hi, check, "x")


@pytest.mark.parametrize("row, text", [
    (_row(check=("finite", "nonzero")), "a finite nonzero number"),
    (_row(check=("finite", "positive"), lo=0.0), "a finite positive number"),
    (_row(check=("finite",)), "a finite number"),
    (_row(), "a real number"),
    (_row(check=("finite",), causality="input"), "a finite measurement"),
    (_row("Integer", lo=1, hi=8), "an integer in 1..8"),
    (_row("Integer", lo=1), "an integer >= 1"),
    (_row("Boolean"), "true or false"),
])
def test_each_rule_is_said_in_one_phrase(row, text):
    assert interface.expected(row) == text


@pytest.mark.parametrize("row, value, message", [
    (_row(check=("finite", "nonzero")), math.nan, "a = nan: expected a finite nonzero number"),
    (_row(check=("finite", "nonzero")), 0.0, "a = 0.0: expected a finite nonzero number"),
    (_row(check=("finite", "nonzero")), -math.inf, "a = -inf: expected a finite nonzero"),
    (_row(check=("finite", "positive"), lo=0.0), 0.0, "a = 0.0: expected a finite positive"),
    (_row(check=("finite", "nonnegative"), lo=0.0), -1e-300, "a = -1e-300: expected a finite "
     "nonnegative number"),
    (_row(check=("finite",)), "3", "a = '3': expected a finite number"),
    (_row(check=("finite",)), True, "a = True: expected a finite number"),
    (_row("Integer", lo=1, hi=8), 9, "a = 9: expected an integer in 1..8"),
    (_row("Integer", lo=1, hi=8), 2.5, "a = 2.5: expected an integer in 1..8"),
    (_row("Integer", lo=1, hi=8), math.nan, "a = nan: expected an integer in 1..8"),
    (_row("Boolean"), 2, "a = 2: expected true or false"),
])
def test_a_refused_value_names_itself_and_the_rule(row, value, message):
    with pytest.raises(ParameterError) as info:
        interface.check_value(row, value)
    assert str(info.value).startswith(message)


def test_check_value_converts_and_names_inputs_and_instances():
    assert interface.check_value(_row(check=("finite",)), 3) == 3.0
    assert interface.check_value(_row("Integer", lo=1, hi=8), 3.0) == 3
    assert interface.check_value(_row("Boolean"), 1) is True
    with pytest.raises(MeasurementError, match=r"^u = nan at t = 0.5: expected a finite "
                                               r"measurement$"):
        interface.check_value(_row(check=("finite",), causality="input", name="u"), math.nan,
                              t=0.5)
    with pytest.raises(ParameterError, match=r"^controller\.a = 0\.0: expected"):
        interface.check_value(_row(check=("finite", "nonzero")), 0.0, "controller.a")


def test_readme_variable_tables_are_generated_from_the_tables():
    assert modeldocs.stale(check_only=True) == []


@pytest.mark.parametrize("text, kind, value", [
    ("true", "Boolean", True), ("Off", "Boolean", False), ("1", bool, True),
    ("3", "Integer", 3), ("3.0", int, 3), ("-2", "Integer", -2),
    ("1e-3", "Real", 1e-3), ("5", float, 5.0), (" 2.5 ", "Real", 2.5),
])
def test_parse_value(text, kind, value):
    got = interface.parse_value(text, kind)
    assert got == value and type(got) is type(value)


@pytest.mark.parametrize("text, kind, match", [
    ("maybe", "Boolean", "r = 'maybe': expected true or false"),
    ("2.5", "Integer", "r = '2.5': expected an integer"),
    ("fast", "Real", "r = 'fast': expected a real number"),
    ("1", "String", "expected one of Real, Integer, Boolean"),
])
def test_parse_value_names_the_value_and_what_is_allowed(text, kind, match):
    with pytest.raises(ParameterError, match=match):
        interface.parse_value(text, kind, "r")


HEADER = ",".join(interface.COLUMNS) + "\n"


@pytest.mark.parametrize("body, match", [
    ("a,parameter,fixed,Real,1.0,1,,,,x\na,input,continuous,Real,0.0,1,,,,y\n", "'a' declared twice"),
    ("a,state,fixed,Real,1.0,1,,,,x\n", "causality 'state'"),
    ("a,parameter,fixed,Float,1.0,1,,,,x\n", "type 'Float'"),
    ("a,parameter,fixed,Integer,1.5,1,,,,x\n", "expected an integer"),
    ("a,parameter,fixed,Real,,1,,,,x\n", "a needs a start value"),
    ("y,output,continuous,Real,0.0,1,,,,x\n", "output y has a start value"),
    ("a,parameter,fixed,Real,1.0,1,,,finite | small,x\n", "check 'finite | small': expected "
     "words among finite, positive, nonnegative, nonzero"),
    ("a,parameter,fixed,Real,1.0,1,0,,finite | positive | nonnegative,x\n",
     "positive or nonnegative, not both"),
    ("a,parameter,fixed,Integer,1,1,0,,nonzero,x\n", "check words on Real parameters and "
     "inputs only"),
    ("y,output,continuous,Real,,1,,,finite,x\n", "on a Real output"),
    ("a,parameter,fixed,Real,1.0,1,,,finite | positive,x\n", "expected min = 0 exactly when "
     "the check is positive or nonnegative"),
    ("a,parameter,fixed,Real,1.0,1,0,,finite,x\n", "min = 0.0, max = None with check 'finite'"),
    ("a,parameter,fixed,Real,1.0,1,,5,finite,x\n", "and no max"),
])
def test_bad_tables_are_rejected_with_the_line(tmp_path, body, match):
    path = tmp_path / "interface.csv"
    path.write_text(HEADER + body)
    with pytest.raises(ParameterError, match=match):
        interface.read_table(path)


def test_wrong_columns_and_missing_file(tmp_path):
    path = tmp_path / "interface.csv"
    path.write_text("name,type\na,Real\n")
    with pytest.raises(ParameterError, match="columns \\['name', 'type'\\], expected"):
        interface.read_table(path)
    with pytest.raises(ParameterError, match="cannot be read"):
        interface.read_table(tmp_path / "nope.csv")
