"""The controller's known input (issue 28 item 2) through real HosmController FMUs.

With ``input_gain = g_n != 0`` and its internal differentiator, the controller holds
``w = g_n v`` (``v = u^(k)``, the law's output; signed as ``alpha``) over each step in its
differentiator (docs/design/known-input.md, "Control integrators"). Checked here:

- chain4-output (``hosm/scenarios/chain4-output.toml``: r = 4, eq. (4), order 3, implicit
  differentiator, L = 95.31, tau = 1e-2) with ``input_gain = 1``, 1200 steps: u and sigma of
  the native FMI 2.0 and FMI 3.0 FMUs equal the hosm_core loop's bit for bit, and they differ
  from the loop with ``input_gain = 0`` (the input is fed);
- hosm/scenarios/chain4-output-known.toml's controller (order 4 = r, filtering n_f = 1,
  implicit, L = 1000), 1200 steps at tau = 1e-2;
- the same with one control integrator (IntegratorChain n = 3, r = 4, k = 1, the law's
  output is u'), the filtering differentiator and each explicit scheme, 600 steps at
  tau = 1e-3;
- the pythonfmu FMU on the chain4-output case.
"""
import pytest

from helpers.harness import NativeComponent, PyComponent, same_bits
from helpers.harness import controller_loop as _loop
from hosm import scenario as sc

pytestmark = pytest.mark.fmus

CHAIN4_OUTPUT = {"r": 4, "law": 0, "alpha": 40.0, "discrete_delta": True,
                 "derivative_source": 0, "differentiator": 1, "differentiator_order": 3,
                 "differentiator_gain": 95.31, "discretization": 2}
CHAIN4_PLANT = {"n": 4, "reference": 1, "x0_0": 1.0, "x0_1": 1.0, "x0_2": 1.0, "x0_3": 1.0}
LINKS = [("plant", "sigma", "controller", "sigma"), ("controller", "u", "plant", "u")]


def _config(ctrl, pp, tau, steps, gain):
    return dict(ctrl, input_gain=gain), "IntegratorChain", pp, LINKS, tau, steps


CASES = {
    "chain4-output": (CHAIN4_OUTPUT, CHAIN4_PLANT, 1e-2, 1200),
    # the shipped chain4-output-known: order 4 = r, filtering n_f = 1, implicit, L = 1000
    "chain4-output-known": ({k: v for k, v in sc.load("chain4-output-known").parameters[
        "controller"].items() if k != "input_gain"}, CHAIN4_PLANT, 1e-2, 1200),
    "k=1 filtering implicit": (
        {"r": 4, "alpha": 20.0, "control_integrators": 1, "differentiator": 2,
         "filtering_order": 1, "differentiator_order": 3, "differentiator_gain": 50.0,
         "discretization": 2},
        {"n": 3, "x0_0": 0.5, "x0_1": -0.3, "x0_2": 0.1}, 1e-3, 600),
    "k=1 Taylor alpha<0": (
        {"r": 4, "alpha": -20.0, "control_integrators": 1, "differentiator": 1,
         "differentiator_gain": 50.0, "discretization": 1},
        {"n": 3, "x0_0": 0.5, "x0_1": -0.3, "x0_2": 0.1}, 1e-3, 600),
    "k=1 Euler order 4": (
        {"r": 4, "alpha": 20.0, "control_integrators": 1, "differentiator": 1,
         "differentiator_order": 4, "differentiator_gain": 50.0, "discretization": 0},
        {"n": 3, "x0_0": 0.5, "x0_1": -0.3, "x0_2": 0.1}, 1e-3, 600),
}


@pytest.mark.parametrize("case", list(CASES))
def test_native_equals_core_with_input_gain(fmu_dir, case):
    ctrl, pp, tau, steps = CASES[case]
    core, err = _loop(PyComponent, _config(ctrl, pp, tau, steps, 1.0))
    assert err is None, err
    blind, err = _loop(PyComponent, _config(ctrl, pp, tau, steps, 0.0))
    assert err is None, err
    # the known input changes the loop (sigma moves apart once u has switched)
    assert not same_bits(core["plant.sigma"], blind["plant.sigma"])
    subs = {"native FMI 2.0": "native", "native FMI 3.0": "native/fmi3"}
    if case == "chain4-output":
        subs["pythonfmu"] = ""
    for name, sub in subs.items():
        d = fmu_dir / sub
        res, err = _loop(lambda m, p, d=d: NativeComponent(d / f"{m}.fmu", p),
                         _config(ctrl, pp, tau, steps, 1.0))
        assert err is None, f"{name}: {err}"
        assert same_bits(res["controller.u"], core["controller.u"]), name
        assert same_bits(res["plant.sigma"], core["plant.sigma"]), name
