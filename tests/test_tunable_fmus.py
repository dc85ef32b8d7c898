"""Tunable alpha and L through the FMUs: the pythonfmu FMU (FMI 2.0) and the native FMI 2.0
and FMI 3.0 FMUs, each set between two steps of an open loop, against the Python component's
:meth:`HosmController.retune` at the same point.

- a new alpha at step 150 and a new L at step 250 (tau = 1e-3 s, sigma = sin 3t + 0.2 cos 7t,
  400 steps, r = 3 nested law, the arbitrary-order differentiator with the Taylor scheme, the
  paper's cascade and the filtering differentiator, n_f = 1): u and the estimates of every
  FMU equal the Python component's bit for bit; u takes the values of +-alpha, the old before the set and the new after it; the estimates
  equal the unchanged run's up to the new L and differ after it;
- a rejected value (alpha = 0, L = -1, NaN): the native FMUs return Discard with one logged
  line naming the parameter the pythonfmu FMU's line names (the table's rule; each backend
  writes its own digits), keep the old value and continue as the unchanged run; the
  pythonfmu FMU fails with its line (it cannot return Discard: every refused call of
  pythonfmu 0.7 is fmi2Fatal, after which it is in its error state).
"""
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from helpers.harness import (LOG, Failure, NativeComponent, TunedCore, gist, same_bits,
                             tuned_open_loop)
from hosm import models

HosmController = models.component("HosmController")

pytestmark = pytest.mark.fmus

TAU = 1e-3
STEPS = 400
CHANGES = {150: {"alpha": 2.5}, 250: {"differentiator_gain": 6.0}}
CASES = {"arbitrary-order": {"r": 3, "differentiator": 1, "discretization": 1},
         "cascade": {"r": 3},
         "filtering": {"r": 3, "differentiator": 2, "filtering_order": 1, "discretization": 1}}
FLAVOURS = ("python", "native", "native-fmi3")


def _path(fmu_dir, flavour):
    sub = {"python": "", "native": "native", "native-fmi3": "native/fmi3"}[flavour]
    return fmu_dir / sub / "HosmController.fmu"


def _sigma(k):
    return math.sin(3.0 * k * TAU) + 0.2 * math.cos(7.0 * k * TAU)


def Core(params):  # noqa: N802 (the component as the harness drives it)
    return TunedCore("HosmController", params)


def _open_loop(c, changes):
    return tuned_open_loop(c, changes, STEPS, TAU, _sigma, ("u", "sigma_hat_1", "sigma_hat_2"))


@pytest.mark.parametrize("case", CASES)
def test_tuned_between_steps_bit_equal_in_every_backend(case, fmu_dir):
    params = CASES[case]
    core = _open_loop(Core(params), CHANGES)
    unchanged = _open_loop(Core(params), {})
    for flavour in FLAVOURS:
        run = _open_loop(NativeComponent(_path(fmu_dir, flavour), params), CHANGES)
        assert same_bits(run, core), flavour
    u = core[:, 0]
    assert set(np.abs(u[1:150])) == {1.0}           # alpha = 1 until the set
    assert set(np.abs(u[150:])) == {2.5}            # the next step uses alpha = 2.5
    est = core[:, 1:]
    assert same_bits(est[:250], unchanged[:250, 1:])  # alpha does not reach the estimates
    change = np.abs(est[251:] - unchanged[251:, 1:]).max(axis=0)
    print(f"\n{case}: |u| {sorted(map(float, set(np.abs(u[1:150]))))} before step 150, "
          f"{sorted(map(float, set(np.abs(u[150:]))))} after; L 1 -> 6 at step 250: "
          f"max |change| of sigma_hat_1, sigma_hat_2 over steps 251..399 = "
          f"{change[0]:.3g}, {change[1]:.3g}")
    assert (change > 0).all()
    assert not same_bits(est[250:], unchanged[250:, 1:])


def _line(fmu_dir, flavour, values):
    """Set ``values`` on an initialized instance after 100 steps: (status, logged lines,
    the instance)."""
    c = NativeComponent(_path(fmu_dir, flavour), CASES["arbitrary-order"])
    for k in range(100):
        c.do_step(k * TAU, TAU, {"sigma": _sigma(k)})
    (name, value), = values.items()
    before = len(LOG)
    status = 0
    try:
        c.setReal([c.vars[name].valueReference], [value])
    except FMICallException as e:
        status = e.status
    return status, LOG[before:], c


@pytest.mark.parametrize("values", [{"alpha": 0.0}, {"alpha": math.nan},
                                    {"differentiator_gain": -1.0},
                                    {"differentiator_gain": math.inf}],
                         ids=lambda v: "-".join(f"{k}={x}" for k, x in v.items()))
def test_rejected_value_is_kept_out(values, fmu_dir):
    (name, value), = values.items()
    status, py_log, py = _line(fmu_dir, "python", values)
    py_lines = [m for s, m in py_log if s == 3]  # pythonfmu adds a FATAL line of its own
    assert status == 4 and len(py_lines) == 1, py_log  # pythonfmu: fmi2Fatal
    with pytest.raises(Failure):  # ... and its error state
        py.do_step(100 * TAU, TAU, {"sigma": 0.0})
    py.close()
    reason = py_lines[0].split("fmi2SetReal failed: ", 1)[1]
    assert reason.startswith(f"{name} = ")
    untouched = _open_loop(Core(CASES["arbitrary-order"]), {})
    for flavour, call in (("native", "fmi2SetReal"), ("native-fmi3", "fmi3SetFloat64")):
        status, lines, c = _line(fmu_dir, flavour, values)
        assert status == 2, flavour                     # Discard: the instance is unchanged
        # the same call refused for the same parameter (each backend writes its own digits)
        assert [s for s, _ in lines] == [2] and gist(lines[0][1]) == gist(
            f"HosmController 'c': {call} failed: {reason}"), (flavour, lines)
        assert c.getReal([c.vars[name].valueReference]) == [1.0]   # the old value
        rows = []
        for k in range(100, STEPS):
            out = c.do_step(k * TAU, TAU, {"sigma": _sigma(k)})
            rows.append([out["u"], out["sigma_hat_1"], out["sigma_hat_2"]])
        c.close()
        assert same_bits(np.array(rows), untouched[100:]), flavour
