"""The native (C) FMUs against the Python core: the same doubles and the same messages.

- every closed loop of ``hosm reproduce`` (hosm/scenarios/*.toml, horizons cut to at most
  5000 steps): the native co-simulation through ``hosm.master``, FMI 2.0 and FMI 3.0, gives
  the same u and sigma, bit for bit, as the pythonfmu co-simulation and as the in-process
  hosm_core loop, in Gauss-Seidel and in Jacobi order;
- 200 seeded random closed loops (``tests/helpers/harness.py: random_config``: r = 1..8, both
  laws, eq. (4), the three differentiators and discretizations, control integrators, measured
  and estimated derivatives, both plants, the plants' noise), each native FMU against its
  hosm_core component in ``hosm_core.closed_loop.simulate``: u, the law's output u^(k)
  (``law_output``, u itself without control integrators) and sigma bit for bit (FMI 3.0: the
  first 60 of them);
- 60 seeded random loops on LinearPlant (``random_linear_config``: n = 1..8, relative degree
  1..8, disturbance and reference sines): likewise;
- the filtering differentiator alone (RobustDifferentiator, ``filtering_order``) on every
  differentiation order 1..7, filtering order 0..3 and discretization, on a noisy signal;
- the FMI cross-check experiment of every native model (fmpy's step times, the inputs held):
  the native FMU gives the in-process reference bit for bit;
- every parameter check and step failure: the native FMU fails in the same call as the
  pythonfmu FMU, and its logged line, "<model> '<instance>': <call> failed: <reason>", gives
  the same reason word for word (:func:`harness.same_reason`; the C messages write numbers as
  Python's repr, held equal on 400000 doubles); an overflow in a power names the same error
  in each backend's words.
"""
import math

import numpy as np
import pytest


from helpers.native_cases import BAD_PARAMETERS, BAD_STEPS
from helpers.harness import (LOOP_SIGNALS, Failure, NativeComponent, PyComponent,  # noqa: E402
                             max_rel_diff, random_config, random_linear_config,
                             same_bits, same_reason)
from helpers.harness import controller_loop as _loop  # noqa: E402

from hosm import models, scenario as sc  # noqa: E402
from hosm.toolchains import common, crosscheck  # noqa: E402

pytestmark = pytest.mark.fmus

N_RANDOM = 200
N_LINEAR = 60
MAX_SCENARIO_STEPS = 5000


@pytest.fixture(scope="module")
def native_dir(fmu_dir):
    return fmu_dir / "native"


#: config's repr -> the hosm_core loop's (result, error): the FMI 3.0 test compares the first
#: configurations of the FMI 2.0 test with the same reference, run once per process
_PY_LOOPS = {}


def _python_loop(config):
    key = repr(config)
    if key not in _PY_LOOPS:
        _PY_LOOPS[key] = _loop(PyComponent, config)
    return _PY_LOOPS[key]


def _compare_loops(native_dir, configs):
    """Each config through hosm_core and through the native FMUs: (bit-equal count, count
    failed with the same line, problems)."""
    def native(model, params):
        return NativeComponent(native_dir / f"{model}.fmu", params)

    equal, failed_alike, problems = 0, 0, []
    for seed, config in configs:
        py, py_err = _python_loop(config)
        nat, nat_err = _loop(native, config)
        if py_err or nat_err:
            if same_reason(py_err, nat_err):
                failed_alike += 1
            else:
                problems.append(f"seed {seed}: python {py_err!r} vs native {nat_err!r}")
            continue
        if all(same_bits(py[n], nat[n]) for n in LOOP_SIGNALS):
            equal += 1
        else:
            problems.append(f"seed {seed}: max rel diff " + ", ".join(
                f"{n} {max_rel_diff(py[n], nat[n]):.3g}" for n in LOOP_SIGNALS))
    return equal, failed_alike, problems


@pytest.mark.xdist_group("random_loops")  # one worker: the FMI 3.0 test reuses the references
def test_random_closed_loops_bit_equal(native_dir):
    """200 random configurations: native u, u^(k) and sigma equal the hosm_core loop's bit
    for bit (or both fail with the same line)."""
    configs = [(seed, random_config(seed)) for seed in range(N_RANDOM)]
    covered = {(c["r"], c["law"], c["discrete_delta"], plant)
               for _, (c, plant, *_) in configs}
    kinds = {(c["differentiator"], c.get("filtering_order", 0), c["discretization"])
             for _, (c, *_) in configs if c["derivative_source"] == 0 and c["r"] > 1}
    equal, failed_alike, problems = _compare_loops(native_dir, configs)
    print(f"\nnative vs hosm_core: {equal} of {N_RANDOM} configurations bit-equal, "
          f"{failed_alike} failed with the same message")
    assert not problems, "\n".join(problems)
    assert equal + failed_alike == N_RANDOM
    assert equal >= N_RANDOM * 0.9  # the generator makes loops that run, not failures
    # the generator reaches every order, both laws and eq. (4), on both plants
    assert {r for r, *_ in covered} == set(range(1, 9))
    assert {(law, d) for _, law, d, _ in covered} >= {(0, False), (1, False), (0, True)}
    assert {p for *_, p in covered} == {"KinematicCar", "IntegratorChain"}
    # and the filtering differentiator of each filtering order and in each discretization
    # (every combination: test_filtering_differentiator_bit_equal)
    assert {nf for k, nf, _ in kinds if k == 2} >= {1, 2, 3}
    assert {d for k, nf, d in kinds if k == 2 and nf} == {0, 1, 2}


@pytest.mark.xdist_group("random_loops")
def test_random_closed_loops_bit_equal_fmi3(native_dir):
    """The first 60 random configurations through the FMI 3.0 FMUs: as FMI 2.0 (the messages
    but for the calls' names)."""
    configs = [(seed, random_config(seed)) for seed in range(N_RANDOM_FMI3)]
    equal, failed_alike, problems = _compare_loops(native_dir / "fmi3", configs)
    print(f"\nnative FMI 3.0 vs hosm_core: {equal} of {N_RANDOM_FMI3} configurations "
          f"bit-equal, {failed_alike} failed with the same message")
    assert not problems, "\n".join(problems)
    assert equal + failed_alike == N_RANDOM_FMI3 and equal >= N_RANDOM_FMI3 * 0.9


N_RANDOM_FMI3 = 60


def test_random_linear_plant_loops_bit_equal(native_dir):
    """60 random LinearPlant loops (n = 1..8, relative degree 1..8, disturbance and reference
    sines, measured and estimated derivatives): the native u, u^(k) and sigma are hosm_core's
    bit for bit, or both fail with the same line."""
    configs = [(seed, random_linear_config(seed)) for seed in range(N_LINEAR)]
    equal, failed_alike, problems = _compare_loops(native_dir, configs)
    print(f"\nLinearPlant native vs hosm_core: {equal} of {N_LINEAR} loops bit-equal, "
          f"{failed_alike} failed with the same message")
    assert not problems, "\n".join(problems)
    assert equal + failed_alike == N_LINEAR and equal >= N_LINEAR * 0.8
    orders = {cfg[2]["n"] for _, cfg in configs}, {cfg[0]["r"] for _, cfg in configs}
    assert orders[0] == set(range(1, 9)) and len(orders[1]) >= 6, orders


def test_linear_plant_changing_step_sizes_bit_equal(native_dir):
    """LinearPlant stepped with 12 step sizes in turn (more than the 8 transitions it keeps):
    every output of the native FMU is hosm_core's bit for bit, so what is cached never
    changes a value."""
    params = {"n": 3, "A_2_3": 1.0, "A_3_1": -2.0, "A_3_2": -1.0, "A_3_3": -0.3, "B_2": 0.0,
              "B_3": 1.0, "d_amplitude_1": 0.4, "d_frequency_1": 2.0, "d_amplitude_3": 0.1,
              "d_frequency_3": 0.0, "ref_amplitude_2": 1.0, "ref_frequency_2": 0.5}
    runs = []
    for c in (PyComponent("LinearPlant", params),
              NativeComponent(native_dir / "LinearPlant.fmu", params)):
        t, rows = 0.0, [list(c.outputs().values())]
        for k in range(300):
            tau = 1e-3 * (1 + (k * 7) % 12)
            rows.append(list(c.do_step(t, tau, {"u": math.cos(3.0 * t)}).values()))
            t += tau
        runs.append(rows)
        if hasattr(c, "close"):
            c.close()
    assert same_bits(runs[0], runs[1]), max_rel_diff(runs[0], runs[1])


@pytest.mark.parametrize("model", crosscheck.cross_check_models("native"))
def test_cross_check_input_bit_equal(model, native_dir):
    """The cross-check experiment (fmpy's step times (k+1) h - k h, the inputs sampled and
    held): the native FMU gives the in-process reference bit for bit (the pythonfmu FMU does,
    by tests/test_toolchains.py)."""
    ref, inputs, opts = crosscheck.cross_check_reference(model)
    n = len(ref["time"]) - 1
    tk, hk = common.step_times("fmpy", opts["step"], n)
    c = NativeComponent(native_dir / f"{model}.fmu", {})
    try:
        outputs = models.get(model).crosscheck["outputs"]
        rows = [[c.outputs()[name] for name in outputs]]
        for k in range(n):
            out = c.do_step(float(tk[k]), float(hk[k]),
                            {name: float(inputs[name][k]) for name in inputs if name != "time"})
            rows.append([out[name] for name in outputs])
    finally:
        c.close()
    assert same_bits(rows, [[ref[name][k] for name in outputs] for k in range(n + 1)])


@pytest.mark.parametrize("ordering", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", sc.available())
def test_reproduce_scenarios_bit_equal(name, ordering, fmu_dir, native_dir):
    """Each closed loop of `hosm reproduce` through hosm.master: native FMI 2.0 == native
    FMI 3.0 == pythonfmu == in-process, bit for bit, on every recorded output (u and sigma
    among them)."""
    s = sc.load(name)
    steps = min(round(s.stop / s.tau), MAX_SCENARIO_STEPS)
    stop = steps * s.tau
    s = s.with_overrides(stop=stop, sets=[f"window=0:{stop!r}", f"ordering={ordering}"])
    native = sc.run_fmus(s, fmu_dir, backend="native")
    native3 = sc.run_fmus(s, fmu_dir, backend="native", fmi=3)
    python = sc.run_fmus(s, fmu_dir)
    in_process = sc.run_in_process(s)
    assert native.dtype.names == python.dtype.names == native3.dtype.names
    fields = [f for f in native.dtype.names if f != "time"]
    assert any(f.endswith(".u") for f in fields) and any(f.endswith(".sigma") for f in fields)
    for f in fields:
        assert same_bits(native[f], native3[f]), (f, max_rel_diff(native[f], native3[f]))
        assert same_bits(native[f], python[f]), (f, max_rel_diff(native[f], python[f]))
        assert same_bits(native[f], in_process[f]), (f, max_rel_diff(native[f], in_process[f]))
    assert len(native) == steps + 1


@pytest.mark.parametrize("model,params", BAD_PARAMETERS,
                         ids=[f"{m}-{'-'.join(f'{k}={v}' for k, v in p.items())}"
                              for m, p in BAD_PARAMETERS])
def test_parameter_messages_equal(model, params, native_dir):
    """fmi2ExitInitializationMode fails (or succeeds) exactly when the Python component does,
    and the logged line gives the same reason word for word (FMI 2.0 and 3.0)."""
    def attempt(make):
        try:
            c = make()
        except Failure as f:
            return str(f)
        if hasattr(c, "close"):
            c.close()
        return None

    py = attempt(lambda: PyComponent(model, params))
    nat = attempt(lambda: NativeComponent(native_dir / f"{model}.fmu", params))
    nat3 = attempt(lambda: NativeComponent(native_dir / "fmi3" / f"{model}.fmu", params))
    assert same_reason(nat, py) and same_reason(nat3, py), (py, nat, nat3)
    if params not in ({"alpha": 1e-320},):
        assert py is not None and py.startswith(f"{model} 'c': fmi2ExitInitializationMode "
                                                "failed: ")


@pytest.mark.parametrize("model,params,tau,inputs", BAD_STEPS,
                         ids=[f"{m}-{k}" for k, (m, *_) in enumerate(BAD_STEPS)])
def test_step_failures_equal(model, params, tau, inputs, native_dir):
    """Runtime failures (non-finite inputs and estimates, a state that leaves the doubles):
    the same step fails with the same reason, and the outputs before it are the same bits."""
    def run(c):
        seen = []
        try:
            for k, values in enumerate(inputs):
                out = c.do_step(k * tau, tau, values)
                seen.append([out[n] for n in c.OUTPUTS])
            return seen, None
        except Failure as f:
            return seen, str(f)
        finally:
            if hasattr(c, "close"):
                c.close()

    py_seen, py_err = run(PyComponent(model, params))
    nat_seen, nat_err = run(NativeComponent(native_dir / f"{model}.fmu", params))
    assert same_reason(nat_err, py_err), (py_err, nat_err)
    assert py_err is not None and " fmi2DoStep at t = " in py_err
    assert same_bits(nat_seen, py_seen)


@pytest.mark.parametrize("seed", range(60))
def test_robust_differentiator_bit_equal(seed, native_dir):
    """The RobustDifferentiator FMU against its Python component: n = 1..7, every
    discretization, a noisy polynomial-plus-sine signal; every output bit for bit."""
    import random
    rng = random.Random(1000 + seed)
    params = {"order": rng.randint(1, 7), "L": rng.choice([0.5, 1.0, 10.0, 100.0]),
              "discretization": seed % 3}
    tau = rng.choice([1e-3, 1e-2, 5e-2])
    a, w = rng.uniform(-2, 2), rng.uniform(0.5, 3)
    inputs = [{"f": a * (k * tau) ** 2 + math.sin(w * k * tau) + rng.uniform(-1e-3, 1e-3),
               "w": 0.0} for k in range(400)]
    runs = []
    for c in (PyComponent("RobustDifferentiator", params),
              NativeComponent(native_dir / "RobustDifferentiator.fmu", params)):
        runs.append([list(c.do_step(k * tau, tau, x).values()) for k, x in enumerate(inputs)])
        if hasattr(c, "close"):
            c.close()
    assert same_bits(runs[0], runs[1]), max_rel_diff(runs[0], runs[1])


FILTERING_CASES = [(nd, nf, disc) for nd in range(1, 8) for nf in range(4) for disc in range(3)]


@pytest.mark.parametrize("nd,nf,disc", FILTERING_CASES,
                         ids=[f"nd{a}-nf{b}-d{c}" for a, b, c in FILTERING_CASES])
def test_filtering_differentiator_bit_equal(nd, nf, disc, native_dir):
    """The RobustDifferentiator FMU against its Python component with filtering_order = nf: a
    sine with a square wave and uniform noise, every output bit for bit."""
    import random
    rng = random.Random(7 + 100 * nd + 10 * nf + disc)
    params = {"order": nd, "L": rng.choice([0.5, 1.0, 10.0, 100.0]), "discretization": disc,
              "filtering_order": nf}
    tau = rng.choice([1e-3, 1e-2, 5e-2])
    inputs = [{"f": math.sin(2 * k * tau) + (0.1 if (k // 3) % 2 else -0.1)
               + rng.uniform(-1e-3, 1e-3), "w": 0.0} for k in range(500)]
    runs = []
    for c in (PyComponent("RobustDifferentiator", params),
              NativeComponent(native_dir / "RobustDifferentiator.fmu", params)):
        runs.append([list(c.do_step(k * tau, tau, x).values()) for k, x in enumerate(inputs)])
        if hasattr(c, "close"):
            c.close()
    assert all(math.isfinite(v) for row in runs[0] for v in row)
    assert same_bits(runs[0], runs[1]), max_rel_diff(runs[0], runs[1])


#: (r, law, discrete_delta, control_integrators, lambda_time, law_discretization, input_gain,
#: implicit_pole) of the law-output test: every k of r = 4 with the nested law, eq. (4), the
#: quasi-continuous law, a time scale and the implicit law (at the default pole and two
#: others); k = 0 (law_output is u) on the plain nested law, the one path that does not store
#: the held output
LAW_OUTPUT_CASES = [(4, 0, False, 1, 1.0, 0, 0.0, 0.5), (4, 0, False, 2, 1.0, 0, 0.0, 0.5),
                    (4, 0, True, 3, 1.0, 0, 0.0, 0.5), (4, 1, False, 2, 2.0, 0, 0.0, 0.5),
                    (3, 0, True, 1, 1.0, 1, 2.0, 0.5), (5, 1, False, 4, 0.5, 1, 1.0, 0.5),
                    (3, 0, False, 0, 1.0, 0, 0.0, 0.5), (3, 1, False, 0, 1.0, 0, 0.0, 0.5),
                    (4, 0, False, 0, 1.0, 1, 1.0, 0.55), (5, 1, False, 1, 1.0, 1, 3.0, 0.8)]


@pytest.mark.parametrize("r,law,discrete,k,lam,disc,gain,pole", LAW_OUTPUT_CASES,
                         ids=[f"r{c[0]}-law{c[1]}-d{int(c[2])}-k{c[3]}-lam{c[4]:g}-impl{c[5]}"
                              f"-pole{c[7]:g}" for c in LAW_OUTPUT_CASES])
def test_law_output_is_the_cores_u_k_bit_for_bit(r, law, discrete, k, lam, disc, gain, pole,
                                                 fmu_dir):
    """The HosmController output law_output is the law's output v = u^(k) of hosm_core's
    SlidingController, bit for bit, in the native FMI 2.0 and 3.0 FMUs and the pythonfmu FMU,
    open loop on measured derivatives of sigma = sin 3t + 0.2 cos 7t (tau = 1e-3, 600 steps,
    enabled from t = 0.05 s); u is the controller's too, and with k = 0 law_output is u."""
    from hosm_core import laws
    from hosm_core.controller import SlidingController
    tau, steps, t_enable = 1e-3, 600, 0.05
    alpha = 5.0
    params = {"r": r, "law": law, "discrete_delta": discrete, "control_integrators": k,
              "lambda_time": lam, "law_discretization": disc, "input_gain": gain,
              "implicit_pole": pole, "alpha": alpha, "derivative_source": 1, "t_enable": t_enable}
    core = SlidingController(r, alpha, law=law, beta=laws.default_beta(r, law),
                             time_scale=lam, discrete=discrete, control_integrators=k,
                             law_discretization=disc, input_gain=gain, pole=pole)

    def derivative(j, t):   # sigma^(j) of sin 3t + 0.2 cos 7t
        return (3.0 ** j * math.sin(3.0 * t + j * math.pi / 2)
                + 0.2 * 7.0 ** j * math.cos(7.0 * t + j * math.pi / 2))

    samples = [[derivative(j, i * tau) for j in range(8)] for i in range(steps)]
    want = []
    for i, d in enumerate(samples):
        u, _ = core.step(d[:core.needed_derivatives], tau, i * tau + 1e-9 * tau >= t_enable)
        want.append((u, core.held_output if k else u))
    want = np.array(want)
    assert np.any(want[:, 1] != 0.0) and (k == 0 or np.any(want[:, 0] != want[:, 1]))
    for path in (fmu_dir / "native", fmu_dir / "native" / "fmi3", fmu_dir):
        c = NativeComponent(path / "HosmController.fmu", params)
        try:
            got = []
            for i, d in enumerate(samples):
                inputs = {"sigma": d[0], **{f"sigma_d{j}": d[j] for j in range(1, 8)}}
                out = c.do_step(i * tau, tau, inputs)
                got.append((out["u"], out["law_output"]))
        finally:
            c.close()
        assert same_bits(np.array(got), want), (path, max_rel_diff(np.array(got), want))
