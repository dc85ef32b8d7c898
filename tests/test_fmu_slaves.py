"""Fast tier: the FMU slave classes called directly, without building or loading an FMU.

Each script is staged as the build stages it (:func:`hosm.builder.pythonfmu.stage`), without
the bundled ``hosm_core`` so that it runs on the source tree's, and imported under a private
module name (never under its own module name, which would shadow the built FMUs' scripts in
the integration tier, since pythonfmu imports a script by its module name once per process).
"""
import math
import re
import sys
from pathlib import Path

import pytest
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real

import hosm_core
from hosm import models

from helpers.fmu_cases import ADAPTER_MODELS as MODELS  # every model over the shared adapter
from helpers.slaves import (FMU_SRC, assert_failed_state, error_lines, make, outputs, set_var,
                            slave_class, slave_module, step, var)

REPO = Path(__file__).resolve().parent.parent

# --- registration ------------------------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_variables_mirror_the_core_tables(model):
    s = slave_class(model)(instance_name="x", resources=str(FMU_SRC))
    cls = models.component(model)
    variables = list(s.vars.values())
    assert [v.name for v in variables] == list(cls.PARAMETERS) + list(cls.INPUTS) + list(cls.OUTPUTS)
    assert len({v.value_reference for v in variables}) == len(variables)
    for v in variables:
        assert v.description, v.name
        if v.name in cls.PARAMETERS:
            default = cls.PARAMETERS[v.name]
            expected = Boolean if isinstance(default, bool) else Integer if isinstance(default, int) else Real
            assert type(v) is expected, v.name
            variability = (Fmi2Variability.tunable if v.name in getattr(cls, "TUNABLE", ())
                           else Fmi2Variability.fixed)
            assert (v.causality, v.variability) == (Fmi2Causality.parameter, variability)
        elif v.name in cls.INPUTS:
            assert type(v) is Real
            assert (v.causality, v.variability) == (Fmi2Causality.input, Fmi2Variability.continuous)
        else:
            assert type(v) is Real
            assert v.causality == Fmi2Causality.output
            assert v.initial == Fmi2Initial.exact


@pytest.mark.parametrize("model", MODELS)
def test_defaults_and_start_values(model):
    s = slave_class(model)(instance_name="x", resources=str(FMU_SRC))
    s.to_xml()  # applies the start values, as the builder does
    s.setup_experiment(0.0, None, None)
    s.enter_initialization_mode()  # FMI 2.0: values are read from initialization mode on
    cls = models.component(model)
    for name, default in cls.PARAMETERS.items():
        v = var(s, name)
        getter = {Real: s.get_real, Integer: s.get_integer, Boolean: s.get_boolean}[type(v)]
        assert getter([v.value_reference]) == [default]
        assert v.start == default
    expected = cls().outputs()
    for name in cls.OUTPUTS:
        assert var(s, name).start == expected[name]



@pytest.mark.parametrize("model", MODELS)
def test_pythonfmu_getters_and_setters_reach_the_same_values(model):
    # the adapter keeps its values in dicts, not attributes; pythonfmu's ScalarVariable
    # getter/setter must read and write those same values
    params, input_name, signal = CASES[model]
    s = make(model, **params)
    s.exit_initialization_mode()
    step(s, 0.0, TAU, **{input_name: signal(0.0)})
    for v in s.vars.values():
        getter = {Real: s.get_real, Integer: s.get_integer, Boolean: s.get_boolean}[type(v)]
        assert [v.getter()] == getter([v.value_reference]), v.name
    v = var(s, input_name)
    v.setter(0.25)
    assert s.get_real([v.value_reference]) == [0.25]
    assert all(v.setter is None for v in s.vars.values() if v.causality == Fmi2Causality.output)

def test_model_options_and_class_attributes():
    s = slave_class("HosmController")(instance_name="x", resources=str(FMU_SRC))
    xml = s.to_xml()
    assert xml.get("modelName") == "HosmController"
    assert xml.get("description")
    assert not s._wrapped  # created by Python, not by pythonfmu's C wrapper


def test_source_tree_adapter_uses_the_importable_hosm_core():
    adapter = slave_module("HosmController")._fmu
    assert adapter.hosm_core is hosm_core  # no bundled copy next to fmu_src/


def test_trivial_floor_copies_u_to_y():
    s = slave_class("TrivialFloor")(instance_name="x", resources=str(FMU_SRC))
    assert [v.name for v in s.vars.values()] == ["u", "y"]
    s.set_real([0], [2.5])
    assert s.do_step(0.0, 0.1) is True
    assert s.get_real([1]) == [2.5]


# --- the mapping equals the core -----------------------------------------------------------------

from helpers.fmu_cases import CASES  # noqa: E402  (shared with the other FMU test tier)
TAU = 2.0 ** -7


@pytest.mark.parametrize("model", MODELS)
def test_do_step_equals_the_core_bitwise(model):
    params, input_name, signal = CASES[model]
    s = make(model, **params)
    s.exit_initialization_mode()
    cls = models.component(model)
    core = cls(**params)
    assert outputs(s) == core.outputs()
    inputs = dict.fromkeys(cls.INPUTS, 0.0)
    for k in range(200):
        t = k * TAU
        inputs[input_name] = signal(t)
        expected = dict(core.do_step(t, TAU, inputs))
        assert step(s, t, TAU, **{input_name: signal(t)}) == expected, f"step {k}"


def test_measured_derivatives_are_read_from_the_inputs():
    # the reference result of fmu_src/HosmController/README.md: u = -sign(sigma' + |sigma|^(1/2) sign(sigma))
    s = make("HosmController", r=2, derivative_source=1)
    s.exit_initialization_mode()
    out = step(s, 0.0, 0.01, sigma=1.0, sigma_d1=-2.0)
    assert (out["phi"], out["u"], out["sigma_hat_0"], out["sigma_hat_1"]) == (-1.0, 1.0, 1.0, -2.0)
    out = step(s, 0.01, 0.01, sigma=4.0, sigma_d1=-1.0)
    assert (out["phi"], out["u"]) == (1.0, -1.0)


def test_kinematic_car_reference_result():
    s = make("KinematicCar")
    s.exit_initialization_mode()
    for k in range(4):
        out = step(s, k * 0.25, 0.25, u=0.0)
    expected = dict(x=10.0, y=0.0, phi=0.0, theta=0.0, sigma=-(10 * math.sin(0.5) + 5),
                    sigma_d1=-5 * math.cos(0.5), sigma_d2=2.5 * math.sin(0.5),
                    sigma_d3=1.25 * math.cos(0.5))
    for name, value in expected.items():
        assert out[name] == pytest.approx(value, abs=1e-12), name


def test_integrator_chain_reference_result():
    s = make("IntegratorChain", n=2, x0_0=1.0)
    s.exit_initialization_mode()
    for k in range(4):
        out = step(s, k * 0.25, 0.25, u=-1.0)
    assert out == {"sigma": 0.5, "sigma_measured": 0.5, "sigma_d1": -1.0,
                   **{f"sigma_d{j}": 0.0 for j in range(2, 8)}}


# --- bad input: one line naming variable, value and what is allowed; the call fails ---------------

BAD_PARAMETERS = [
    ("HosmController", dict(r=0), "r = 0: expected an integer in 1..8"),
    ("HosmController", dict(r=9), "r = 9: expected an integer in 1..8"),
    ("HosmController", dict(alpha=0.0), "alpha = 0.0: expected a finite nonzero number"),
    ("HosmController", dict(alpha=math.nan), "alpha = nan: expected a finite nonzero number"),
    ("HosmController", dict(differentiator_gain=-1.0),
     "differentiator_gain = -1.0: expected a finite positive number"),
    ("HosmController", dict(beta_1=-1.0), "beta_1 = -1.0: expected a finite nonnegative number"),
    ("HosmController", dict(cascade_mu_1=-2.0), "cascade_mu_1 = -2.0: expected a finite nonnegative number"),
    ("HosmController", dict(lambda_time=0.0), "lambda_time = 0.0: expected a finite positive number"),
    ("HosmController", dict(r=3, differentiator_order=1),
     "differentiator_order = 1: expected 0 (automatic) or at least 2"),
    ("IntegratorChain", dict(n=0), "n = 0: expected an integer in 1..8"),
    ("IntegratorChain", dict(n=9), "n = 9: expected an integer in 1..8"),
    ("IntegratorChain", dict(n=2, x0_3=1.0), "x0_3 = 1.0: expected 0 for a chain of length n = 2"),
    ("KinematicCar", dict(l=0.0), "l = 0.0: expected a finite positive number"),
    ("KinematicCar", dict(substeps=0), "substeps = 0: expected an integer in 1.."),
    ("KinematicCar", dict(solver=2), "solver = 2: expected an integer in 0..1"),
    ("LinearPlant", dict(n=9), "n = 9: expected an integer in 1..8"),
    ("LinearPlant", dict(C_1=0.0), "C = 0 (C_1..C_2 all zero, n = 2): expected a nonzero "
     "output row C"),
]


@pytest.mark.parametrize("model,params,expected", BAD_PARAMETERS,
                         ids=[f"{m}-{next(iter(p))}={list(p.values())[-1]}"
                              for m, p, _ in BAD_PARAMETERS])
def test_bad_parameter_fails_initialization_with_one_line(model, params, expected):
    s = make(model, **params)
    refcount = sys.getrefcount(s)
    with pytest.raises(RuntimeError, match="fmi2ExitInitializationMode failed"):
        s.exit_initialization_mode()
    lines = error_lines(s)
    assert len(lines) == 1 and "\n" not in lines[0]
    assert expected in lines[0]
    assert sys.getrefcount(s) == refcount  # no reference compensation outside the C wrapper
    assert_failed_state(s)


BAD_INPUTS = [
    ("HosmController", {}, dict(sigma=math.nan), "sigma = nan at t = 0.5: expected a finite measurement"),
    ("HosmController", {}, dict(sigma=math.inf), "sigma = inf at t = 0.5: expected a finite measurement"),
    ("HosmController", dict(r=2, derivative_source=1), dict(sigma=0.0, sigma_d1=-math.inf),
     "sigma_d1 = -inf at t = 0.5: expected a finite measurement"),
    ("KinematicCar", {}, dict(u=math.inf), "u = inf at t = 0.5: expected a finite measurement"),
    ("IntegratorChain", {}, dict(u=math.nan), "u = nan at t = 0.5: expected a finite measurement"),
    ("LinearPlant", {}, dict(u=-math.inf), "u = -inf at t = 0.5: expected a finite measurement"),
]


@pytest.mark.parametrize("model,params,inputs,expected", BAD_INPUTS,
                         ids=[f"{m}-{list(i)[-1]}={list(i.values())[-1]}" for m, _, i, _ in BAD_INPUTS])
def test_non_finite_input_fails_the_step_with_one_line(model, params, inputs, expected):
    s = make(model, **params)
    s.exit_initialization_mode()
    step(s, 0.0, 0.5, **{n: 0.1 for n in inputs})
    for name, value in inputs.items():
        set_var(s, name, value)
    with pytest.raises(RuntimeError, match="fmi2DoStep at t = 0.5 failed"):
        s.do_step(0.5, 0.5)
    lines = error_lines(s)
    assert len(lines) == 1 and expected in lines[0]
    assert_failed_state(s)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("tau", [0.0, -1e-3, math.nan, math.inf])
def test_non_positive_step_fails_with_one_line(model, tau):
    s = make(model)
    s.exit_initialization_mode()
    with pytest.raises(RuntimeError, match="fmi2DoStep"):
        s.do_step(0.0, tau)
    lines = error_lines(s)
    assert len(lines) == 1
    assert f"communicationStepSize = {tau!r}: expected a finite number > 0" in lines[0]
    assert_failed_state(s)


def test_changing_a_fixed_parameter_after_initialization_fails():
    s = make("HosmController", r=3)
    s.exit_initialization_mode()
    set_var(s, "r", 3)  # the same value: no change, allowed
    assert error_lines(s) == []
    with pytest.raises(RuntimeError, match="fmi2SetInteger failed"):
        set_var(s, "r", 4)
    lines = error_lines(s)
    assert len(lines) == 1
    assert "r = 4: expected no change after fmi2ExitInitializationMode" in lines[0]
    assert s.get_integer([var(s, "r").value_reference]) == [3]
    assert_failed_state(s)


def test_wrong_type_access_fails_with_one_line():
    s = make("HosmController")
    with pytest.raises(RuntimeError, match="fmi2SetReal failed"):
        s.set_real([var(s, "r").value_reference], [3.0])
    lines = error_lines(s)
    assert len(lines) == 1
    assert "r (value reference 0) is of type Integer: expected fmi2SetInteger" in lines[0]


# --- FMU state ---------------------------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_restoring_a_state_restores_the_internal_state_bitwise(model):
    params, input_name, signal = CASES[model]
    s = make(model, **params)
    s.exit_initialization_mode()
    for k in range(30):
        step(s, k * TAU, TAU, **{input_name: signal(k * TAU)})
    saved = s._get_fmu_state()

    def rerun():
        return [step(s, k * TAU, TAU, **{input_name: signal(k * TAU)}) for k in range(30, 60)]

    first = rerun()
    s._set_fmu_state(saved)
    second = rerun()
    s._set_fmu_state(saved)  # the saved state is not consumed or aliased by a restore
    third = rerun()
    assert first == second == third


def test_state_from_another_model_is_rejected():
    s = make("KinematicCar")
    s.exit_initialization_mode()
    other = make("IntegratorChain")
    other.exit_initialization_mode()
    with pytest.raises(RuntimeError, match="fmi2SetFMUstate failed"):
        s._set_fmu_state(other._get_fmu_state())
    lines = error_lines(s)
    assert len(lines) == 1 and "'IntegratorChain'" in lines[0]


def test_restoring_a_state_saved_before_a_failure_recovers():
    s = make("IntegratorChain", n=2)
    s.exit_initialization_mode()
    step(s, 0.0, 0.1, u=1.0)
    saved = s._get_fmu_state()
    expected = step(s, 0.1, 0.1, u=1.0)
    s._set_fmu_state(saved)
    with pytest.raises(RuntimeError):
        s.do_step(0.1, 0.0)
    s._set_fmu_state(saved)
    assert step(s, 0.1, 0.1, u=1.0) == expected


def test_two_instances_are_independent():
    params, _, signal = CASES["HosmController"]
    a = make("HosmController", **params)
    b = make("HosmController", **{**params, "alpha": 5.0})
    a.exit_initialization_mode()
    b.exit_initialization_mode()
    ca = models.component("HosmController")(**params)
    cb = models.component("HosmController")(**{**params, "alpha": 5.0})
    inputs = dict.fromkeys(ca.INPUTS, 0.0)
    for k in range(100):
        t = k * TAU
        out_a = step(a, t, TAU, sigma=signal(t))
        out_b = step(b, t, TAU, sigma=-signal(t))
        assert out_a == ca.do_step(t, TAU, {**inputs, "sigma": signal(t)})
        assert out_b == cb.do_step(t, TAU, {**inputs, "sigma": -signal(t)})


# --- documentation next to the source ----------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_markdown_table_matches_the_variables(model):
    text = (FMU_SRC / model / "README.md").read_text()
    rows = re.findall(r"^\| `(\w+)` \| (\w+) \| (\w+) \| (\w+) \| ([^|]+) \|", text, re.M)
    s = slave_class(model)(instance_name="x", resources=str(FMU_SRC))
    s.to_xml()
    expected = [(v.name, v.causality.name, v.variability.name, type(v).__name__,
                 str(v.start).lower() if isinstance(v.start, bool) else repr(v.start))
                for v in s.vars.values()]
    assert [(n, c, va, ty, d.strip()) for n, c, va, ty, d in rows] == expected
