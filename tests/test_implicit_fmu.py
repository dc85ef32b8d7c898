"""The implicit law through the HosmController FMUs: ``law_discretization`` and ``input_gain``
in the pythonfmu FMU (FMI 2.0) and the native FMI 2.0 and FMI 3.0 FMUs.

- 40 seeded random closed loops (``helpers.harness.random_config``: r = 1..8, both laws,
  eq. (4), control integrators, lambda, measured and estimated derivatives, both plants) with
  ``law_discretization = 1`` and g_n in {0.5, 1, 2, 22.37}: u, the law's output u^(k)
  (``law_output``) and sigma of the native FMUs (both FMI versions) equal the hosm_core
  loop's bit for bit, or both fail with the same line; the first 5 through the pythonfmu FMU
  too;
- ``input_gain`` tuned between two steps (open loop, r = 3): every FMU equals the component's
  retune at the same step;
- ``law_discretization = 1`` with ``input_gain = 0``: every backend refuses it with one line
  naming ``input_gain``.
"""
import math
import random

import numpy as np
import pytest

from helpers.harness import (LOG, LOOP_SIGNALS, Failure, NativeComponent, PyComponent,
                             TunedCore, gist, random_config, same_bits, tuned_open_loop)
from helpers.harness import controller_loop as _loop

pytestmark = pytest.mark.fmus

N_LOOPS, N_PYTHONFMU = 40, 5
TAU, STEPS = 1e-3, 400


def _implicit_config(seed):
    ctrl, plant, pp, connections, tau, steps = random_config(seed)
    ctrl = dict(ctrl, law_discretization=1,
                input_gain=random.Random(seed).choice([0.5, 1.0, 2.0, 22.37]))
    return ctrl, plant, pp, connections, tau, min(steps, 1500)


def test_random_implicit_loops_bit_equal(fmu_dir):
    dirs = {"native": fmu_dir / "native", "native-fmi3": fmu_dir / "native" / "fmi3",
            "python": fmu_dir}
    equal, failed_alike, problems, moved = 0, 0, [], 0
    for seed in range(N_LOOPS):
        config = _implicit_config(seed)
        py, py_err = _loop(PyComponent, config)
        for flavour, d in dirs.items():
            if flavour == "python" and seed >= N_PYTHONFMU:
                continue
            res, err = _loop(lambda m, p, d=d: NativeComponent(d / f"{m}.fmu", p), config)
            if py_err or err:
                if gist(py_err) == gist(err):
                    failed_alike += 1
                else:
                    problems.append(f"seed {seed} {flavour}: {py_err!r} vs {err!r}")
            elif all(same_bits(py[n], res[n]) for n in LOOP_SIGNALS):
                equal += 1
            else:
                problems.append(f"seed {seed} {flavour}: u, u^(k) or sigma differ")
        if py is not None:
            u = py["controller.u"]
            moved += bool(np.any(u[1:] != 0.0))
    print(f"\nimplicit loops: {equal} bit-equal runs, {failed_alike} failed alike")
    assert not problems, "\n".join(problems)
    assert equal >= 0.9 * (2 * N_LOOPS + N_PYTHONFMU)
    assert moved >= 0.8 * N_LOOPS  # the loops apply a control


def _sigma(k):
    return math.sin(3.0 * k * TAU) + 0.2 * math.cos(7.0 * k * TAU)


def _open_loop(c, changes):
    return tuned_open_loop(c, changes, STEPS, TAU, _sigma, ("u", "phi"))


def test_input_gain_tuned_between_steps(fmu_dir):
    params = {"r": 3, "differentiator": 1, "discretization": 1, "alpha": 5.0,
              "differentiator_gain": 20.0, "law_discretization": 1, "input_gain": 1.0}
    changes = {150: {"input_gain": 3.0}}
    core = _open_loop(TunedCore("HosmController", params), changes)
    unchanged = _open_loop(TunedCore("HosmController", params), {})
    for sub in ("", "native", "native/fmi3"):
        run = _open_loop(NativeComponent(fmu_dir / sub / "HosmController.fmu", params), changes)
        assert same_bits(run, core), sub or "python"
    assert same_bits(core[:150], unchanged[:150])
    assert not same_bits(core[150:], unchanged[150:])
    assert np.all(np.abs(core[:, 0]) <= 5.0)


@pytest.mark.parametrize("sub", ["", "native", "native/fmi3"])
def test_implicit_without_input_gain_is_refused(fmu_dir, sub):
    params = {"r": 3, "alpha": 5.0, "law_discretization": 1}
    with pytest.raises(Failure) as py:
        PyComponent("HosmController", params)
    assert "input_gain = 0.0: the implicit law (law_discretization = 1) needs the nominal " \
           "gain g_n > 0" in str(py.value)
    before = len(LOG)
    with pytest.raises(Failure) as fmu:
        NativeComponent(fmu_dir / sub / "HosmController.fmu", params)
    assert fmu.value.gist == py.value.gist
    assert fmu.value.gist[1] == "input_gain"
    assert len([m for s, m in LOG[before:] if "input_gain" in m]) >= 1
