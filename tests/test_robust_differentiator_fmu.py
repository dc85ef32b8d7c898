"""The RobustDifferentiator FMU in both tiers: the slave class called directly (fast), and the
built FMU run by fmpy (integration), with the helpers of tests/test_fmu_slaves.py and
tests/test_fmu_integration.py."""
import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

import test_fmu_integration as fmi
import test_fmu_slaves as fast
from hosm import build
from hosm_core.components import COMPONENTS, DifferentiatorCore
from hosm_core.differentiators import RobustExactDifferentiator

MODEL = "RobustDifferentiator"
fast.SCRIPTS.setdefault(MODEL, "robust_differentiator_fmu")
TAU = 2.0 ** -7
PARAMS = dict(order=3, L=2.0, discretization=1)


def signal(t):
    return math.sin(t) + 0.5 * math.cos(0.7 * t)


# --- the component ------------------------------------------------------------------------------

def test_component_is_the_differentiator_with_outputs_after_the_step():
    core = DifferentiatorCore(**PARAMS)
    ref = RobustExactDifferentiator(3, 2.0, 1)
    assert core.outputs() == {f"z_{i}": 0.0 for i in range(8)}
    for k in range(300):
        out = core.do_step(k * TAU, TAU, {"f": signal(k * TAU)})
        ref.update(signal(k * TAU), TAU)
        z = ref.state
        assert [out[f"z_{i}"] for i in range(4)] == [float(v) for v in z[:4]]
        assert all(out[f"z_{i}"] == 0.0 for i in range(4, 8))


def test_component_reference_result():
    # README.md, "Reference result"
    core = DifferentiatorCore(order=1, L=1.0, discretization=0)
    core.do_step(0.0, 0.25, {"f": 0.0})
    out = core.do_step(0.25, 0.25, {"f": 0.25})
    assert out["z_0"] == 0.1875
    assert out["z_1"] == pytest.approx(0.275, abs=1e-15)
    assert all(out[f"z_{i}"] == 0.0 for i in range(2, 8))


def test_estimates_converge_on_a_smooth_signal():
    # |f^(4)| <= 1 + 0.5 * 0.7^4 < L = 2: after 10 s the errors are of order L tau^(4-i)
    core = DifferentiatorCore(**PARAMS)
    derivs = [lambda t, i=i: math.sin(t + i * math.pi / 2) + 0.5 * 0.7 ** i * math.cos(0.7 * t + i * math.pi / 2)
              for i in range(4)]
    worst = [0.0] * 4
    for k in range(int(20 / TAU)):
        out = core.do_step(k * TAU, TAU, {"f": signal(k * TAU)})
        t1 = (k + 1) * TAU
        if t1 >= 10:
            for i in range(4):
                worst[i] = max(worst[i], abs(out[f"z_{i}"] - derivs[i](t1)))
    assert worst[0] < 1e-5 and worst[1] < 1e-3 and worst[2] < 0.02 and worst[3] < 0.1, worst


BAD = [
    (dict(order=0), "order = 0: expected an integer in 1..7"),
    (dict(order=8), "order = 8: expected an integer in 1..7"),
    (dict(L=0.0), "L = 0.0: expected a finite number > 0"),
    (dict(L=-1.0), "L = -1.0: expected a finite number > 0"),
    (dict(discretization=5), "discretization = 5: expected one of 0, 1, 2"),
]


@pytest.mark.parametrize("params,expected", BAD, ids=[str(p) for p, _ in BAD])
def test_bad_parameter_fails_initialization_with_one_line(params, expected):
    s = fast.make(MODEL, **params)
    with pytest.raises(RuntimeError, match="fmi2ExitInitializationMode failed"):
        s.exit_initialization_mode()
    lines = fast.error_lines(s)
    assert len(lines) == 1 and expected in lines[0], lines
    fast.assert_failed_state(s)


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_input_fails_the_step_with_one_line(value):
    s = fast.make(MODEL)
    s.exit_initialization_mode()
    fast.step(s, 0.0, 0.5, f=0.1)
    fast.set_var(s, "f", value)
    with pytest.raises(RuntimeError, match="fmi2DoStep at t = 0.5 failed"):
        s.do_step(0.5, 0.5)
    lines = fast.error_lines(s)
    assert len(lines) == 1 and f"f = {value!r} at t = 0.5: expected a finite measurement" in lines[0]
    fast.assert_failed_state(s)


# --- fast tier: the slave class -------------------------------------------------------------------

def test_variables_mirror_the_interface_table():
    # the README's table is generated from the same table (tests/test_interface.py checks it)
    s = fast.slave_class(MODEL)(instance_name="x", resources=str(fast.FMU_SRC))
    cls = COMPONENTS[MODEL]
    assert [v.name for v in s.vars.values()] == list(cls.PARAMETERS) + list(cls.INPUTS) + list(cls.OUTPUTS)
    s.to_xml()
    assert [var.start for var in s.vars.values() if var.name in cls.OUTPUTS] == [0.0] * 8


def test_slave_equals_the_core_bitwise_and_restores_its_state():
    s = fast.make(MODEL, **PARAMS)
    s.exit_initialization_mode()
    core = DifferentiatorCore(**PARAMS)
    for k in range(100):
        assert fast.step(s, k * TAU, TAU, f=signal(k * TAU)) == core.do_step(k * TAU, TAU, {"f": signal(k * TAU)})
    saved = s._get_fmu_state()
    first = [fast.step(s, k * TAU, TAU, f=signal(k * TAU)) for k in range(100, 150)]
    s._set_fmu_state(saved)
    second = [fast.step(s, k * TAU, TAU, f=signal(k * TAU)) for k in range(100, 150)]
    assert first == second


# --- integration tier: the built FMU through fmpy ----------------------------------------------------

@pytest.mark.integration
def test_built_fmu_equals_the_core_and_validates(fmu_dir):
    path = build.ensure_fmus(fmu_dir, names=[MODEL])[MODEL]
    build.validate(path)
    n = 256
    values = [signal(k * fmi.H) for k in range(n)]
    log = fmi.Log()
    res = simulate_fmu(str(path), start_time=0.0, stop_time=n * fmi.H, output_interval=fmi.H,
                       start_values=PARAMS, input=fmi.stepwise_input(MODEL, "f", values),
                       output=list(COMPONENTS[MODEL].OUTPUTS), debug_logging=True, logger=log)
    assert log.errors() == []
    expected = fmi.reference(MODEL, PARAMS, "f", values)
    for name in COMPONENTS[MODEL].OUTPUTS:
        assert np.array_equal(res[name], np.array([row[name] for row in expected])), name


@pytest.mark.integration
def test_built_fmu_state_and_bad_input(fmu_dir):
    path = build.ensure_fmus(fmu_dir, names=[MODEL])[MODEL]
    values = [signal(k * fmi.H) for k in range(80)]
    with fmi.slave(path, PARAMS) as fmu:
        fmi.run_steps(fmu, MODEL, "f", values[:40])
        state = fmu.getFMUstate()
        try:
            first = fmi.run_steps(fmu, MODEL, "f", values[40:], k0=40)
            fmu.setFMUstate(state)
            second = fmi.run_steps(fmu, MODEL, "f", values[40:], k0=40)
        finally:
            fmu.freeFMUstate(state)
    assert first == second == fmi.reference(MODEL, PARAMS, "f", values)[41:]
    log = fmi.Log()
    with fmi.slave(path, log=log) as fmu:
        fmi.run_steps(fmu, MODEL, "f", [0.1])
        fmu.setReal([fmu.variables["f"].valueReference], [math.nan])
        with pytest.raises(FMICallException):
            fmu.doStep(fmi.H, fmi.H)
        lines = log.errors()
        assert len(lines) == 1 and "f = nan at t = 0.0078125: expected a finite measurement" in lines[0]
    log = fmi.Log()
    with fmi.slave(path, log=log, initialize=False) as fmu:
        fmi.setup(fmu, {"order": 9})
        with pytest.raises(FMICallException):
            fmu.exitInitializationMode()
        lines = log.errors()
        assert len(lines) == 1 and "order = 9: expected an integer in 1..7" in lines[0]
