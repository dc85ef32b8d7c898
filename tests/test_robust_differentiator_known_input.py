"""The RobustDifferentiator FMU's known input ``w`` (issue 28, item 3): the known part of
``f^(n+1)``, held over the step (docs/design/known-input.md).

- The component is the core differentiator built with ``input_degree = n + 1``, fed ``w``
  (every scheme, with and without filtering); ``w = 0`` is the differentiator without a known
  input bit for bit (also the existing tests of tests/test_robust_differentiator_fmu.py,
  tests/test_filtering_fmu.py and tests/test_native_equal.py, which feed ``w = 0``).
- The figure: on ``f = sin t + K`` with ``K''' = w`` a square wave of amplitude 20, the
  differentiator told ``w`` needs ``L`` to bound ``|sin'''| = 1`` only, and its errors are
  12 to 21 times smaller than those of the differentiator that must take ``L = 21``.
- The built FMUs run by fmpy with a nonzero ``w``: native (FMI 2.0 and 3.0) equals the
  hosm_core component bit for bit, and so does the pythonfmu FMU.
"""
import math
import random

import numpy as np
import pytest
from fmpy import simulate_fmu

from helpers import fmu_run as fmi
from helpers.harness import NativeComponent, PyComponent, max_rel_diff, same_bits
from hosm import builder, models
from hosm_core.filtering import make_differentiator
from hosm_core.known_input import zoh_weights
from hosm_core.zoh import chain_step, predict

MODEL = "RobustDifferentiator"
RobustDifferentiator = models.component(MODEL)

#: the amplitude of the known input K''' of the figure's signal
AMPLITUDE = 20.0


def switching_input(t):
    """The known input of the figure: +-20, switching at the zeros of sin 2t."""
    return AMPLITUDE if math.sin(2.0 * t) >= 0.0 else -AMPLITUDE


def random_inputs(rng, tau, steps):
    """A noisy sine and a known input that switches at random and drifts: both nonzero."""
    rows, w = [], rng.uniform(-5, 5)
    for k in range(steps):
        if rng.random() < 0.05:
            w = rng.uniform(-50, 50)
        rows.append({"f": math.sin(1.3 * k * tau) + 0.2 * (k * tau) ** 2
                     + rng.uniform(-1e-3, 1e-3),
                     "w": w + 0.1 * math.cos(k * tau)})
    return rows


# --- the component ------------------------------------------------------------------------------

CASES = [(disc, nf) for disc in (0, 1, 2) for nf in (0, 2)]


@pytest.mark.parametrize("disc,nf", CASES, ids=[f"d{d}-nf{n}" for d, n in CASES])
def test_component_is_the_core_differentiator_fed_w(disc, nf):
    # explicit: the state after estimate + hold(w); implicit: its estimates at t_k carried to
    # t_k + tau by the Taylor polynomial, plus w's exact zero-order hold over the step
    n, tau = 3, 1e-2
    core = RobustDifferentiator(order=n, L=5.0, discretization=disc, filtering_order=nf)
    ref = make_differentiator(n, 5.0, nf, disc, input_degree=n + 1)
    for k, x in enumerate(random_inputs(random.Random(disc + 10 * nf), tau, 400)):
        out = core.do_step(k * tau, tau, x)
        y = ref.update(x["f"], tau, x["w"])
        if disc == 2:
            z = [a + x["w"] * b for a, b in zip(predict(y, tau), zoh_weights(tau, n + 1, n))]
        else:
            z = [float(v) for v in ref.state[:n + 1]]
        assert [out[f"z_{i}"] for i in range(n + 1)] == z, k
        assert all(out[f"z_{i}"] == 0.0 for i in range(n + 1, 8))


@pytest.mark.parametrize("disc,nf", CASES, ids=[f"d{d}-nf{n}" for d, n in CASES])
def test_w_zero_is_the_differentiator_without_a_known_input(disc, nf):
    # the component's differentiator takes the known input; fed w = 0 it gives the doubles of
    # the core differentiator built without one (the digest test of tests/test_known_input.py
    # holds that one to the code before the known input)
    n, tau = 4, 1e-2
    core = RobustDifferentiator(order=n, L=3.0, discretization=disc, filtering_order=nf)
    ref = make_differentiator(n, 3.0, nf, disc)
    for k, x in enumerate(random_inputs(random.Random(7), tau, 400)):
        out = core.do_step(k * tau, tau, {"f": x["f"], "w": 0.0})
        y = ref.update(x["f"], tau)
        z = predict(y, tau) if disc == 2 else [float(v) for v in ref.state[:n + 1]]
        assert [out[f"z_{i}"] for i in range(n + 1)] == z, k


def errors_on_the_known_input_signal(disc, tau, lipschitz, told, stop=20.0, window=10.0):
    """sup over t in [window, stop] of |z_i - f^(i)(t_(k+1))|, i = 0..2, order 2, for
    ``f = sin t + K``, ``K''' = switching_input`` held over each step (K integrated exactly,
    K(0) = K'(0) = K''(0) = 0); ``told``: the FMU gets ``w = K'''``, else ``w = 0``."""
    core = RobustDifferentiator(order=2, L=lipschitz, discretization=disc)
    known = (0.0, 0.0, 0.0)
    worst = [0.0] * 3
    for k in range(int(round(stop / tau))):
        t = k * tau
        w = switching_input(t)
        out = core.do_step(t, tau, {"f": math.sin(t) + known[0], "w": w if told else 0.0})
        known = chain_step(known, w, tau)
        t1 = t + tau
        if t1 >= window:
            for i in range(3):
                exact = math.sin(t1 + i * math.pi / 2) + known[i]
                worst[i] = max(worst[i], abs(out[f"z_{i}"] - exact))
    return worst


#: (discretization, tau) -> the least ratio of errors (without / with w) asserted; measured:
#: Taylor 16.4 / 13.9 / 12.7 at tau = 1e-2 and 18.6 / 15.2 / 13.0 at 1e-3 (its errors follow
#: L tau^(3-i), L = 21 against 2); implicit 21.0 on every z_i at both taus (on its sliding set
#: the outputs are the polynomial through the last samples, whose error follows the size of
#: the f''' left to estimate: 21 without w, 1 with it, whatever L)
RATIO = {(1, 1e-2): 12.0, (1, 1e-3): 12.0, (2, 1e-2): 20.0, (2, 1e-3): 20.0}


@pytest.mark.parametrize("disc,tau", list(RATIO), ids=[f"d{d}-tau{t:g}" for d, t in RATIO])
def test_known_input_lets_L_bound_the_unknown_part_and_shrinks_the_errors(disc, tau):
    # order 2; f = sin t + K, K''' = +-20 switching with sin 2t; horizon 20 s, window [10, 20],
    # z(0) = (f(0), 0, 0). Without w the differentiator needs L >= |f'''| = 21; told w, L
    # bounds the unknown |sin'''| = 1, and L = 2 leaves a margin (RATIO: what the errors
    # shrink by, and why).
    without = errors_on_the_known_input_signal(disc, tau, 1.0 + AMPLITUDE, told=False)
    with_w = errors_on_the_known_input_signal(disc, tau, 2.0, told=True)
    ratios = [a / b for a, b in zip(without, with_w)]
    print(f"\ndisc {disc}, tau {tau:g}: errors without w (L = 21) {without}, with w (L = 2) "
          f"{with_w}, ratios {ratios}")
    assert min(ratios) >= RATIO[disc, tau], ratios
    # and the estimates with w keep the sampling law's accuracy, L tau^(3-i) within 20x
    assert all(e < 20 * 2.0 * tau ** (3 - i) for i, e in enumerate(with_w)), with_w


# --- integration tier: the built FMUs run by fmpy -------------------------------------------------

NATIVE = [(disc, nf, fmi3) for disc in (0, 1, 2) for nf in (0, 1) for fmi3 in (False, True)]


@pytest.mark.fmus
@pytest.mark.parametrize("disc,nf,fmi3", NATIVE,
                         ids=[f"d{d}-nf{n}-{'fmi3' if v else 'fmi2'}" for d, n, v in NATIVE])
def test_native_fmu_equals_the_core_with_a_known_input(disc, nf, fmi3, fmu_dir):
    rng = random.Random(100 + 10 * disc + nf)
    params = {"order": rng.randint(1, 7), "L": rng.choice([0.5, 10.0, 100.0]),
              "discretization": disc, "filtering_order": nf}
    tau = rng.choice([1e-3, 1e-2])
    inputs = random_inputs(rng, tau, 500)
    path = fmu_dir / "native" / ("fmi3" if fmi3 else "") / f"{MODEL}.fmu"
    runs = []
    for c in (PyComponent(MODEL, params), NativeComponent(path, params)):
        runs.append([list(c.do_step(k * tau, tau, x).values()) for k, x in enumerate(inputs)])
        if hasattr(c, "close"):
            c.close()
    assert all(math.isfinite(v) for row in runs[0] for v in row)
    assert any(row[1] != 0.0 for row in runs[0])
    assert same_bits(runs[0], runs[1]), max_rel_diff(runs[0], runs[1])


def stepwise_inputs(columns):
    """fmpy's input signal holding each column's values[k] over [t_k, t_(k+1))
    (:func:`helpers.fmu_run.stepwise_input`, for several inputs)."""
    names = list(models.component(MODEL).INPUTS)
    rows = []
    for k in range(len(columns["f"])):
        row = [columns[name][k] for name in names]
        rows.append((k * fmi.H, *row))
        rows.append(((k + 1) * fmi.H, *row))
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])


@pytest.mark.fmus
@pytest.mark.parametrize("backend", ["python", "native"])
@pytest.mark.parametrize("disc", [1, 2])
def test_built_fmu_run_by_simulate_fmu_equals_the_core_with_a_known_input(backend, disc,
                                                                         fmu_dir):
    path = (builder.ensure(fmu_dir, names=[MODEL])[MODEL] if backend == "python"
            else fmu_dir / "native" / f"{MODEL}.fmu")
    params = {"order": 2, "L": 2.0, "discretization": disc}
    steps = 512
    t = np.arange(steps) * fmi.H
    columns = {"f": np.sin(t).tolist(), "w": [switching_input(x) for x in t]}
    log = fmi.Log()
    res = simulate_fmu(str(path), start_time=0.0, stop_time=steps * fmi.H,
                       output_interval=fmi.H, start_values=params,
                       input=stepwise_inputs(columns), output=list(RobustDifferentiator.OUTPUTS),
                       debug_logging=True, logger=log)
    assert log.errors() == []
    core = RobustDifferentiator(**params)
    rows = [core.outputs()]
    for k in range(steps):
        rows.append(dict(core.do_step(k * fmi.H, fmi.H, {"f": columns["f"][k],
                                                          "w": columns["w"][k]})))
    for name in RobustDifferentiator.OUTPUTS:
        assert np.array_equal(res[name], np.array([row[name] for row in rows])), name
    # w reached the outputs: the core fed w = 0 differs
    plain = RobustDifferentiator(**params)
    for k in range(steps):
        last = plain.do_step(k * fmi.H, fmi.H, {"f": columns["f"][k], "w": 0.0})
    assert last["z_2"] != rows[-1]["z_2"]
