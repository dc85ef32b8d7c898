"""The in-process sampled-data loop: the paper's x'''' = u case, orderings, bad input."""
import numpy as np
import pytest

from hosm import models, scenario as sc
from hosm_core.closed_loop import simulate, step_count
from hosm_core.errors import MeasurementError, ParameterError

IntegratorChain = models.component("IntegratorChain")
HosmController = models.component("HosmController")


@pytest.mark.parametrize("tau", [1e-2, pytest.param(1e-4, marks=pytest.mark.slow)])
def test_chain4_in_process_within_3x_of_the_paper(tau):
    """x'''' = u, sigma = x - z, x(0) = x'(0) = x''(0) = x'''(0) = 1, 4-sliding nested law with
    eq. (4), alpha = 40, exact ZOH, Gauss-Seidel (controller first, no extra delay),
    horizon [0, 12], sup over t in [10, 12] (the paper's window)."""
    s = sc.load("chain4").with_overrides(tau=tau)
    ours = sc.accuracy(sc.run_in_process(s), s)
    for j, (o, p) in enumerate(zip(ours, s.paper_values(tau))):  # the scenario file's figures
        assert 1 / 3 <= o / p <= 3, (j, o, p)


def test_jacobi_adds_one_step_of_delay():
    """In Jacobi order the plant steps with the control computed from the previous sample."""
    s = sc.load("chain4").with_overrides(tau=1e-2, stop=2.0, sets=["window=1:2"])
    gs = sc.run_in_process(s)
    jac = sc.run_in_process(s.with_overrides(sets=["ordering=jacobi"]))
    # replay Jacobi by hand: the plant receives the u computed one sample earlier
    c = s.components()
    ctrl, plant = c["controller"], c["plant"]
    u_prev = 0.0
    for i in range(200):
        t = i * 1e-2
        out = plant.outputs()
        u_new = ctrl.do_step(t, 1e-2, dict(out))["u"]
        plant.do_step(t, 1e-2, {"u": u_prev})
        u_prev = u_new
        assert plant.outputs()["sigma"] == jac["plant.sigma"][i + 1]
    assert not np.array_equal(gs["plant.sigma"], jac["plant.sigma"])


def test_step_count_is_integer_and_checked():
    assert step_count(1e-4, 12.0) == 120_000
    with pytest.raises(ParameterError, match=r"tau = 0\.0"):
        step_count(0.0, 1.0)
    with pytest.raises(ParameterError, match=r"tau = 2\.0: expected a step no larger than the horizon"):
        step_count(2.0, 1.0)
    with pytest.raises(ParameterError, match=r"tau = 0\.3: expected a step that divides"):
        step_count(0.3, 1.0)


def test_non_finite_measurement_stops_the_loop_with_a_clear_error():
    ctrl = HosmController(r=2, alpha=1.0, derivative_source=1)
    with pytest.raises(MeasurementError, match=r"sigma_d1 = nan at t = 0\.5"):
        ctrl.do_step(0.5, 1e-3, {"sigma": 1.0, "sigma_d1": float("nan")})


@pytest.mark.parametrize("params, match", [
    (dict(r=0), r"r = 0: expected an integer in 1\.\.8"),
    (dict(alpha=0.0), r"alpha = 0\.0"),
    (dict(r=3, beta_2=-1.0), r"beta_2 = -1\.0: expected a finite nonnegative number"),
    (dict(differentiator_gain=-2.0), r"differentiator_gain = -2\.0"),
    (dict(cascade_mu_1=-1.0), r"cascade_mu_1 = -1\.0"),
    (dict(r=2, cascade_mu_5=-1.0), r"cascade_mu_5 = -1\.0"),
    (dict(r=2, beta_6=-1.0), r"beta_6 = -1\.0"),
    (dict(r=4, differentiator_order=2), r"differentiator_order = 2: expected 0 \(automatic\) or at least 3"),
    (dict(derivative_source=2), r"derivative_source = 2"),
    (dict(gain=1.0), r"unknown parameter\(s\) \['gain'\] of HosmController"),
])
def test_controller_component_bad_parameters(params, match):
    with pytest.raises(ParameterError, match=match):
        HosmController(**params)


def test_chain_component_rejects_extra_initial_values():
    with pytest.raises(ParameterError, match=r"x0_3 = 1\.0: expected 0 for a chain of length n = 2"):
        IntegratorChain(n=2, x0_3=1.0)


def test_internal_differentiator_drives_the_chain():
    """r = 3 nested law on x''' = u + 0.5 cos t, derivatives from the internal arbitrary-order
    differentiator (n = 2, Taylor, L = 30): converges; tau = 1e-3, horizon 20 s, window [15, 20]."""
    comps = {"controller": HosmController(r=3, alpha=30.0, differentiator=1, discretization=1,
                                          differentiator_gain=30.0),
             "plant": IntegratorChain(n=3, x0_0=1.0, disturbance_amplitude=0.5)}
    res = simulate(comps, [("plant", "sigma", "controller", "sigma"),
                           ("controller", "u", "plant", "u")], 1e-3, 20.0,
                   order=["controller", "plant"], record=[("plant", "sigma")])
    late = np.abs(res["plant.sigma"][res["time"] >= 15.0])
    assert late.max() < 1e-3


# --- the one coupling schedule ------------------------------------------------------------

from hosm_core.closed_loop import couple, every_for, hosm_times  # noqa: E402


def _trace_units(names, log):
    return [((lambda n=n: log.append(("pull", n))),
             (lambda t, h, n=n: log.append(("step", n, t, h)))) for n in names]


@pytest.mark.parametrize("ordering, initial, expected", [
    ("gauss-seidel", True, [("pull", "a"), ("step", "a", 0.0, 0.5), ("pull", "b"),
                            ("step", "b", 0.0, 0.5), ("pull", "a"), ("step", "a", 0.5, 0.5),
                            ("pull", "b"), ("step", "b", 0.5, 0.5)]),
    ("jacobi", True, [("pull", "a"), ("pull", "b"), ("step", "a", 0.0, 0.5),
                      ("step", "b", 0.0, 0.5), ("pull", "a"), ("pull", "b"),
                      ("step", "a", 0.5, 0.5), ("step", "b", 0.5, 0.5)]),
    ("jacobi", False, [("step", "a", 0.0, 0.5), ("step", "b", 0.0, 0.5), ("pull", "a"),
                       ("pull", "b"), ("step", "a", 0.5, 0.5), ("step", "b", 0.5, 0.5)]),
])
def test_couple_orders_the_calls(ordering, initial, expected):
    log, done = [], []
    k = couple(_trace_units("ab", log), hosm_times(0.5, 2), ordering, initial, done.append)
    assert log == expected and k == 2 and done == [1, 2]


def test_couple_passes_the_times_it_is_given():
    """Another tool's arithmetic (an accumulated float) reaches the units unchanged."""
    log = []
    times = [(0.0, 0.1), (0.1, 0.1), (0.2, 0.1), (0.30000000000000004, 0.1)]
    couple(_trace_units("a", log), times, "jacobi")
    assert [e[2] for e in log if e[0] == "step"] == [0.0, 0.1, 0.2, 0.30000000000000004]


def test_every_for_bounds_the_rows():
    for n, rows in ((10, 11), (1_000_000, 50_000), (7, 2), (99, 10)):
        k = every_for(n, rows)
        assert n // k + 1 <= rows and (k == 1 or n // (k - 1) + 1 > rows)


def test_couple_with_steps_that_pull_equals_pull_then_step():
    """Gauss-Seidel units given as (None, step) (the step pulls first): the same calls in the
    same order as (pull, step), and the same step count and after_step calls."""
    log_a, log_b, done_a, done_b = [], [], [], []
    units = _trace_units("ab", log_a)
    fused = [(None, (lambda t, h, p=p, s=s: (p(), s(t, h)))) for p, s in _trace_units("ab", log_b)]
    ka = couple(units, hosm_times(0.5, 3), "gauss-seidel", True, done_a.append)
    kb = couple(fused, hosm_times(0.5, 3), "gauss-seidel", True, done_b.append)
    assert log_a == log_b and len(log_a) == 12 and ka == kb == 3 and done_a == done_b == [1, 2, 3]
