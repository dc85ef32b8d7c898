"""The RobustDifferentiator FMU in both tiers: the slave class called directly (fast), and the
built FMU run by fmpy (integration), with the helpers of tests/helpers/slaves.py and
tests/helpers/fmu_run.py."""
import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

from helpers import fmu_run as fmi, slaves as fast
from hosm import builder, models
from hosm_core.differentiators import RobustExactDifferentiator
from hosm_core.zoh import predict

MODEL = "RobustDifferentiator"
RobustDifferentiator = models.component(MODEL)
TAU = 2.0 ** -7
PARAMS = dict(order=3, L=2.0, discretization=1)


def signal(t):
    return math.sin(t) + 0.5 * math.cos(0.7 * t)


def signal_derivative(i, t):
    return math.sin(t + i * math.pi / 2) + 0.5 * 0.7 ** i * math.cos(0.7 * t + i * math.pi / 2)


#: f = 1 + t - t^2/2 + t^3/5: degree 3, so f^(4) = 0 <= lt_0 L (the implicit dead zone)
CUBIC = (1.0, 1.0, -0.5, 0.2)
CUBIC_PARAMS = dict(order=3, L=50.0, discretization=2)


def cubic(i, t):
    return sum(c * math.factorial(m) / math.factorial(m - i) * t ** (m - i)
               for m, c in enumerate(CUBIC) if m >= i)


def assert_exact_on_the_cubic(rows, first):
    """rows[k + 1] (the outputs after the step from t_k) equal f^(i)(t_(k+1)) from step
    ``first`` on, to round-off: 4e-12 on z_0, growing by 1/tau per derivative (the outputs
    are backward differences of the samples divided by tau^i)."""
    for k in range(first, len(rows) - 1):
        t1 = (k + 1) * TAU
        for i in range(4):
            assert abs(rows[k + 1][f"z_{i}"] - cubic(i, t1)) <= 4e-12 / TAU ** i, (k, i)


# --- the component ------------------------------------------------------------------------------

@pytest.mark.parametrize("disc", [0, 1, 2])
def test_component_is_the_differentiator_with_outputs_after_the_step(disc):
    # Euler, Taylor: the state after the step; implicit: its estimates at t_k (which use
    # f(t_k)) carried to t_k + tau by the Taylor polynomial of degree n
    core = RobustDifferentiator(order=3, L=2.0, discretization=disc)
    ref = RobustExactDifferentiator(3, 2.0, disc)
    assert core.outputs() == {f"z_{i}": 0.0 for i in range(8)}
    for k in range(300):
        out = core.do_step(k * TAU, TAU, {"f": signal(k * TAU), "w": 0.0})
        y = ref.update(signal(k * TAU), TAU)
        z = predict(y, TAU) if disc == 2 else [float(v) for v in ref.state[:4]]
        assert [out[f"z_{i}"] for i in range(4)] == z
        assert all(out[f"z_{i}"] == 0.0 for i in range(4, 8))


def test_predict_is_the_taylor_polynomial():
    assert predict([1.0, 2.0, 3.0], 0.5) == [1.0 + 2.0 * 0.5 + 3.0 * 0.125, 2.0 + 3.0 * 0.5, 3.0]
    assert predict([4.0], 0.1) == [4.0]


@pytest.mark.parametrize("disc", [0, 1, 2])
def test_outputs_estimate_the_signal_at_the_end_of_the_step(disc):
    # the documented semantics, for every discretization: after the step from t_k the outputs
    # estimate f^(i)(t_k + tau). Measured at tau = 2^-7, order 3, L = 2, t in [10, 20]: the
    # error of z_0 against f(t_k + tau) is 2e-8 (Euler), 9e-8 (Taylor), 4e-9 (implicit);
    # against f(t_k) it is 8.3e-3 (about tau |f'|) for all three
    core = RobustDifferentiator(order=3, L=2.0, discretization=disc)
    at_end, at_start = 0.0, 0.0
    for k in range(int(20 / TAU)):
        out = core.do_step(k * TAU, TAU, {"f": signal(k * TAU), "w": 0.0})
        if k * TAU >= 10:
            at_end = max(at_end, abs(out["z_0"] - signal((k + 1) * TAU)))
            at_start = max(at_start, abs(out["z_0"] - signal(k * TAU)))
    assert at_end < 1e-6 and at_start > 5e-3, (at_end, at_start)


def test_implicit_outputs_are_exact_on_a_cubic_at_the_end_of_the_step():
    # order 3 on a polynomial of degree 3: once on the sliding set (measured: from step 143
    # at L = 50), the outputs are the derivatives at t_k + tau of the cubic through the last 4
    # samples, i.e. of f itself; the estimates at t_k would be off by tau f^(i+1) (9e-3 on z_2)
    core = RobustDifferentiator(**CUBIC_PARAMS)
    rows = [core.outputs()] + [dict(core.do_step(k * TAU, TAU, {"f": cubic(0, k * TAU),
                                                                 "w": 0.0}))
                               for k in range(256)]
    assert_exact_on_the_cubic(rows, 160)


def test_component_reference_result():
    # README.md, "Reference result"
    core = RobustDifferentiator(order=1, L=1.0, discretization=0)
    core.do_step(0.0, 0.25, {"f": 0.0, "w": 0.0})
    out = core.do_step(0.25, 0.25, {"f": 0.25, "w": 0.0})
    assert out["z_0"] == 0.1875
    assert out["z_1"] == pytest.approx(0.275, abs=1e-15)
    assert all(out[f"z_{i}"] == 0.0 for i in range(2, 8))


@pytest.mark.parametrize("disc", [1, 2])
def test_estimates_converge_on_a_smooth_signal(disc):
    # |f^(4)| <= 1 + 0.5 * 0.7^4 < L = 2: after 10 s the errors are of order L tau^(4-i)
    # (Taylor and implicit; Euler keeps an O(tau) bias on z_1, z_2)
    core = RobustDifferentiator(order=3, L=2.0, discretization=disc)
    worst = [0.0] * 4
    for k in range(int(20 / TAU)):
        out = core.do_step(k * TAU, TAU, {"f": signal(k * TAU), "w": 0.0})
        t1 = (k + 1) * TAU
        if t1 >= 10:
            for i in range(4):
                worst[i] = max(worst[i], abs(out[f"z_{i}"] - signal_derivative(i, t1)))
    assert worst[0] < 1e-5 and worst[1] < 1e-3 and worst[2] < 0.02 and worst[3] < 0.1, worst


BAD = [
    (dict(order=0), "order = 0: expected an integer in 1..7"),
    (dict(order=8), "order = 8: expected an integer in 1..7"),
    (dict(L=0.0), "L = 0.0: expected a finite positive number"),
    (dict(L=-1.0), "L = -1.0: expected a finite positive number"),
    (dict(discretization=5), "discretization = 5: expected an integer in 0..2"),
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
    cls = models.component(MODEL)
    assert [v.name for v in s.vars.values()] == list(cls.PARAMETERS) + list(cls.INPUTS) + list(cls.OUTPUTS)
    s.to_xml()
    assert [var.start for var in s.vars.values() if var.name in cls.OUTPUTS] == [0.0] * 8


@pytest.mark.parametrize("params", [PARAMS, CUBIC_PARAMS], ids=["taylor", "implicit"])
def test_slave_equals_the_core_bitwise_and_restores_its_state(params):
    s = fast.make(MODEL, **params)
    s.exit_initialization_mode()
    core = RobustDifferentiator(**params)
    for k in range(100):
        x = {"f": signal(k * TAU), "w": 0.0}
        assert fast.step(s, k * TAU, TAU, **x) == core.do_step(k * TAU, TAU, x)
    saved = s._get_fmu_state()
    first = [fast.step(s, k * TAU, TAU, f=signal(k * TAU)) for k in range(100, 150)]
    s._set_fmu_state(saved)
    second = [fast.step(s, k * TAU, TAU, f=signal(k * TAU)) for k in range(100, 150)]
    assert first == second


# --- integration tier: the built FMU through fmpy ----------------------------------------------------

def simulate(path, params, values):
    log = fmi.Log()
    res = simulate_fmu(str(path), start_time=0.0, stop_time=len(values) * fmi.H,
                       output_interval=fmi.H, start_values=params,
                       input=fmi.stepwise_input(MODEL, "f", values),
                       output=list(models.component(MODEL).OUTPUTS), debug_logging=True, logger=log)
    assert log.errors() == []
    return res


@pytest.mark.fmus
@pytest.mark.parametrize("params", [PARAMS, CUBIC_PARAMS], ids=["taylor", "implicit"])
def test_built_fmu_equals_the_core_and_validates(fmu_dir, params):
    path = builder.ensure(fmu_dir, names=[MODEL])[MODEL]
    builder.validate(path)
    values = [signal(k * fmi.H) for k in range(256)]
    res = simulate(path, params, values)
    expected = fmi.reference(MODEL, params, "f", values)
    for name in models.component(MODEL).OUTPUTS:
        assert np.array_equal(res[name], np.array([row[name] for row in expected])), name


@pytest.mark.fmus
def test_built_fmu_state_and_bad_input(fmu_dir):
    path = builder.ensure(fmu_dir, names=[MODEL])[MODEL]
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


@pytest.mark.fmus
def test_built_fmu_implicit_outputs_are_the_cubic_at_the_end_of_the_step(fmu_dir):
    # the row at t_(k+1) holds the outputs of the step from t_k: f^(i)(t_(k+1)) to round-off
    assert fmi.H == TAU
    path = builder.ensure(fmu_dir, names=[MODEL])[MODEL]
    res = simulate(path, CUBIC_PARAMS, [cubic(0, k * fmi.H) for k in range(256)])
    assert np.array_equal(res["time"], np.arange(257) * fmi.H)
    rows = [{f"z_{i}": float(res[f"z_{i}"][k]) for i in range(8)} for k in range(257)]
    assert_exact_on_the_cubic(rows, 160)
