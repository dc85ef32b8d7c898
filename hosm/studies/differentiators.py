"""The three discretizations of the arbitrary-order differentiator, side by side.

``python -m hosm.studies.differentiators`` prints, for explicit Euler (0), the Livne-Levant
Taylor scheme (1) and the implicit scheme (2) of
:class:`hosm_core.differentiators.RobustExactDifferentiator`, on the same signals:

1. the sampling slopes: log-log slope of sup |y_i - f^(i)| against tau (law: n + 1 - i);
2. the noise slopes: the same against the noise amplitude eps (law: (n + 1 - i)/(n + 1));
3. the steady error on polynomials of degree n (constant n-th derivative), and the number of
   sign changes of the increments of the top estimate (switching);
4. the cost per update (us, this machine, this Python);
5. car3 and chain4 in closed loop, in process (:func:`hosm_core.closed_loop.simulate` with the
   models' components, :func:`hosm.models.component`), fed by the differentiator (output feedback).

Every figure states its settings in the printed headings. The tests of
``tests/test_implicit_differentiator.py`` assert figures computed by the functions here.

References
----------
.. [L03] A. Levant, Int. J. Control 76(9/10):924-941, 2003.
.. [LL14] M. Livne and A. Levant, Automatica 50(8):2007-2014, 2014.
.. [S24] R. Seeber, arXiv:2404.02770, 2024.
"""
import argparse
import math
import sys
import time

import numpy as np

from hosm import scenario as scenarios
from hosm_core.closed_loop import simulate
from hosm_core.differentiators import (
    DEFAULT_GAINS,
    EULER,
    IMPLICIT,
    TAYLOR,
    RobustExactDifferentiator,
)
from hosm_core.metrics import convergence_time, loglog_slope, sup_abs

DISCRETIZATIONS = (EULER, TAYLOR, IMPLICIT)
NAMES = {EULER: "euler", TAYLOR: "taylor", IMPLICIT: "implicit"}

OMEGA = 0.5
"""The test signal f(t) = sin(0.5 t) + cos(0.5 t) of tests/test_differentiators.py."""

# Per order n: steps where the sampling error of every scheme stays above the round-off of
# the samples (the implicit outputs are, on the sliding set, a linear formula of the last
# n + 1 samples, so their round-off grows like 2^n ulp / tau^i) and in the asymptotic range.
SLOPE_TAUS = {1: (4e-3, 2e-3, 1e-3), 2: (4e-3, 2e-3, 1e-3), 3: (8e-3, 4e-3, 2e-3),
              4: (3.2e-2, 1.6e-2, 8e-3), 5: (6.4e-2, 3.2e-2, 1.6e-2)}
NOISE_EPS = (1e-2, 1e-3, 1e-4)
NOISE_TAU = 2e-4


def sine(t, j):
    """f^(j)(t) for f(t) = sin(OMEGA t) + cos(OMEGA t)."""
    phase = j * math.pi / 2
    return OMEGA**j * (np.sin(OMEGA * t + phase) + np.cos(OMEGA * t + phase))


def run(diff, samples, tau):
    """Feed ``samples`` at step ``tau``; rows are the returned estimates."""
    return np.array([diff.update(x, tau) for x in samples.tolist()])


def sine_errors(order, tau, discretization, horizon=20.0, lipschitz=1.0, noise=None):
    """(t, err) with err[:, i] = y_i(t_k) - f^(i)(t_k) on the sine, from reset()."""
    t = np.arange(int(round(horizon / tau))) * tau
    samples = sine(t, 0) if noise is None else sine(t, 0) + noise(t)
    y = run(RobustExactDifferentiator(order, lipschitz, discretization), samples, tau)
    return t, y - np.column_stack([sine(t, i) for i in range(order + 1)])


def sampling_slopes(order, discretization, taus=None, window=(10.0, 20.0)):
    """Slopes of sup |y_i - f^(i)| over ``window`` against tau, the sups, the convergence time.

    f = sin 0.5t + cos 0.5t, L = 1, from reset(), horizon 20 s. Returns
    ``(slopes, sups, t_conv)``: ``sups[k, i]`` at ``taus[k]``; ``t_conv`` is the largest,
    over the taus, first time after which every error of index >= 1 stays below twice its
    sup over the window.
    """
    taus = SLOPE_TAUS[order] if taus is None else taus
    sups, t_conv = [], 0.0
    for tau in taus:
        t, err = sine_errors(order, tau, discretization)
        sup = sup_abs(t, err, window)
        t_conv = max(t_conv, convergence_time(t, err[:, 1:], 2.0 * sup[1:].max()))
        sups.append(sup)
    sups = np.array(sups)
    slopes = np.array([loglog_slope(taus, sups[:, i]) for i in range(order + 1)])
    return slopes, sups, t_conv


def noise_slopes(order, discretization, eps=NOISE_EPS, tau=NOISE_TAU, kind="sine"):
    """Slopes of sup |y_i - f^(i)| over [10, 20] against the noise amplitude eps.

    Noise ``eps sin(2000 t)`` (``kind = "sine"``) or i.i.d. uniform on [-eps, eps]
    (``"uniform"``, numpy default_rng(1)); tau = 2e-4, L = 1, horizon 20 s, from reset().
    Returns ``(slopes, sups)``.
    """
    sups = []
    for e in eps:
        if kind == "sine":
            def noise(t, e=e):
                return e * np.sin(2000.0 * t)
        else:
            draw = e * np.random.default_rng(1).uniform(-1.0, 1.0, int(round(20.0 / tau)) + 1)

            def noise(t, draw=draw):
                return draw[: t.size]
        t, err = sine_errors(order, tau, discretization, noise=noise)
        sups.append(sup_abs(t, err, (10.0, 20.0)))
    sups = np.array(sups)
    return np.array([loglog_slope(eps, sups[:, i]) for i in range(order + 1)]), sups


def polynomial(degree, center=10.0, scale=4.0):
    """p(t) = sum_{j <= degree} ((t - center)/scale)^j / j!, as a numpy Polynomial."""
    base = np.polynomial.Polynomial([1.0 / math.factorial(j) for j in range(degree + 1)])
    return base(np.polynomial.Polynomial([-center / scale, 1.0 / scale]))


def polynomial_run(order, degree, discretization, tau, lipschitz=1.0, horizon=20.0):
    """(t, y, exact) for the polynomial of :func:`polynomial` of ``degree``, from reset()."""
    p = polynomial(degree)
    t = np.arange(int(round(horizon / tau))) * tau
    y = run(RobustExactDifferentiator(order, lipschitz, discretization), p(t), tau)
    exact = np.column_stack([p.deriv(i)(t) if i else p(t) for i in range(order + 1)])
    return t, y, exact


def switches(x, step):
    """Switches of ``x``: reversals of sign between successive increments larger than
    ``step / 2`` (smaller increments, e.g. round-off, are skipped). With ``step = lt_0 L
    tau``, the change of the top state when the sign of its correction flips, this counts
    discretization chattering."""
    d = np.diff(np.asarray(x, dtype=float))
    s = np.sign(d[np.abs(d) > 0.5 * step])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def steady_polynomial(order, discretization, tau, window=(10.0, 20.0)):
    """On the degree-``order`` polynomial (f^(n) constant): (sup |y_i - f^(i)| per i over the
    window, :func:`switches` of y_n over the window). L = 1, horizon 20 s, from reset()."""
    t, y, exact = polynomial_run(order, order, discretization, tau)
    keep = (t >= window[0]) & (t <= window[1])
    step = DEFAULT_GAINS[order][0] * tau
    return np.abs(y - exact)[keep].max(axis=0), switches(y[keep, order], step)


def cost_per_update(order, discretizations=DISCRETIZATIONS, tau=1e-3, count=20000, noise=1e-3,
                    rounds=5):
    """Wall time of one update (us), best of ``rounds`` interleaved rounds, per discretization.

    On the sine plus i.i.d. uniform noise of 1e-3 (default_rng(2)), tau = 1e-3, L = 1: the
    implicit scheme then leaves its dead zone and solves for the root in most steps. The
    rounds alternate between the schemes so that a load change hits all of them alike.
    """
    t = np.arange(count) * tau
    x = (sine(t, 0) + noise * np.random.default_rng(2).uniform(-1, 1, count)).tolist()
    best = {d: math.inf for d in discretizations}
    for _ in range(rounds):
        for d in discretizations:
            diff = RobustExactDifferentiator(order, 1.0, d)
            update = diff.update
            t0 = time.perf_counter()
            for v in x:
                update(v, tau)
            best[d] = min(best[d], time.perf_counter() - t0)
    return {d: best[d] / count * 1e6 for d in discretizations}


# --- closed loop ---------------------------------------------------------------------------

CLOSED_LOOP = {
    # scenario: (differentiator order, L, taus) -- L for car3 from issue 12 (800); for chain4
    # |sigma''''| <= alpha + max |z''''| = 40 + 2 + 4 sqrt(2) = 47.7, L = 100 (about 2x).
    "car3": (2, 800.0, (1e-3, 2e-5)),
    "chain4": (3, 100.0, (1e-2, 1e-4)),
}


def closed_loop(name, discretization, tau, lipschitz=None, order=None, stop=None):
    """sup |sigma^(j)| over the scenario's window with the differentiator in the loop.

    The scenario file's loop with the controller switched to output feedback:
    ``derivative_source = 0``, ``differentiator = 1`` (arbitrary order, ``order`` and
    ``L = lipschitz`` as in :data:`CLOSED_LOOP` unless given), ``discretization``; ``stop``
    shortens the run (the window then is the last 5 s, or the last 2 s for chain4, before it).
    ``discretization = None`` runs the same loop with the exact derivatives of the plant
    instead (``derivative_source = 1``, sigma_d1.. connected). Returns ``(sups, scenario)``.
    """
    default_order, default_lip, _ = CLOSED_LOOP[name]
    order = default_order if order is None else order
    lipschitz = default_lip if lipschitz is None else lipschitz
    sc = scenarios.load(name)
    if discretization is None:
        sets = ["controller.derivative_source=1"]
    else:
        sets = ["controller.derivative_source=0", "controller.differentiator=1",
                f"controller.differentiator_order={order}",
                f"controller.differentiator_gain={lipschitz!r}",
                f"controller.discretization={discretization}"]
    if stop is not None:
        span = sc.window[1] - sc.window[0]
        sets.append(f"window={stop - span}:{stop}")
    sc = sc.with_overrides(tau=tau, stop=stop, sets=sets)
    connections = list(sc.connections)
    if discretization is None:
        r = sc.parameters["controller"]["r"]
        for j in range(1, r):
            link = ("plant", f"sigma_d{j}", "controller", f"sigma_d{j}")
            if link not in connections:
                connections.append(link)
    res = simulate(sc.components(), connections, sc.tau, sc.stop, ordering=sc.ordering,
                   order=sc.order, record=[tuple(m.split(".", 1)) for m in sc.metrics])
    return [sup_abs(res["time"], res[m], sc.window) for m in sc.metrics], sc


# --- the command ---------------------------------------------------------------------------

def _fmt(x):
    return f"{x:9.2e}"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m hosm.studies.differentiators",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="shorten the tau = 2e-5 car3 run to 10 s (window [5, 10])")
    ap.add_argument("--skip-closed-loop", action="store_true")
    a = ap.parse_args(argv)
    out = sys.stdout

    out.write("1. Sampling slopes of sup|y_i - f^(i)| vs tau (law n+1-i); f = sin 0.5t + cos 0.5t, "
              "L = 1, from reset, horizon 20 s, window [10, 20]\n")
    for n in range(1, 6):
        out.write(f"  n={n} taus={SLOPE_TAUS[n]}\n")
        for d in DISCRETIZATIONS:
            slopes, sups, tc = sampling_slopes(n, d)
            out.write(f"    {NAMES[d]:8s} slopes i=0..{n}: "
                      + " ".join(f"{s:5.2f}" for s in slopes)
                      + f"   sup at tau={SLOPE_TAUS[n][-1]:g}: "
                      + " ".join(_fmt(s) for s in sups[-1]) + f"  (t_conv {tc:.2f} s)\n")
    out.write("\n2. Noise slopes vs eps = 1e-2, 1e-3, 1e-4 (law (n+1-i)/(n+1)); noise eps sin(2000 t), "
              f"tau = {NOISE_TAU:g}, L = 1, window [10, 20]\n")
    for n in range(1, 6):
        law = " ".join(f"{(n + 1 - i) / (n + 1):5.2f}" for i in range(n + 1))
        out.write(f"  n={n} law: {law}\n")
        for d in DISCRETIZATIONS:
            slopes, sups = noise_slopes(n, d)
            out.write(f"    {NAMES[d]:8s} " + " ".join(f"{s:5.2f}" for s in slopes)
                      + "   sup at eps=1e-4: " + " ".join(_fmt(s) for s in sups[-1]) + "\n")
    out.write("\n3. Steady error on the degree-n polynomial sum_j ((t-10)/4)^j/j! (f^(n) constant), "
              "L = 1, from reset, horizon 20 s, window [10, 20]: max_i sup|y_i - f^(i)|, "
              "sup|y_n - f^(n)|, switches of y_n\n")
    for tau in (5e-2, 1e-2):
        out.write(f"  tau = {tau:g}\n")
        for n in range(1, 8):
            cells = []
            for d in DISCRETIZATIONS:
                err, sw = steady_polynomial(n, d, tau)
                cells.append(f"{NAMES[d]}: {err.max():8.1e} {err[-1]:8.1e} {sw:5d}")
            out.write(f"    n={n}  " + "  |  ".join(cells) + "\n")
    out.write("\n4. Cost per update (us, this Python; sine + uniform noise 1e-3, tau = 1e-3, "
              "best of 5 interleaved rounds of 20000 updates; ratio to Euler in brackets)\n")
    for n in (1, 2, 3, 5, 7):
        cost = cost_per_update(n)
        out.write(f"    n={n}  " + "  ".join(
            f"{NAMES[d]}: {cost[d]:6.2f} ({cost[d] / cost[EULER]:4.1f}x)"
            for d in DISCRETIZATIONS) + "\n")
    if a.skip_closed_loop:
        return 0
    out.write("\n5. Closed loop in process (hosm_core.closed_loop.simulate, Gauss-Seidel), output "
              "feedback through the arbitrary-order differentiator: sup |sigma^(j)| on the window\n")
    for name, (order, lip, taus) in CLOSED_LOOP.items():
        sc = scenarios.load(name)
        for tau in taus:
            stop = None
            if a.quick and name == "car3" and tau < 1e-4:
                stop = 10.0
            paper = sc.paper_values(tau)
            head = (f"  {name}: order {order}, L = {lip:g}, tau = {tau:g}, "
                    f"stop = {stop or sc.stop:g} s")
            out.write(head + (f"; paper: {' '.join(_fmt(v) for v in paper)}" if paper else "")
                      + "\n")
            for d in DISCRETIZATIONS + (None,):
                t0 = time.perf_counter()
                sups, run_sc = closed_loop(name, d, tau, stop=stop)
                dt = time.perf_counter() - t0
                label = NAMES[d] if d is not None else "exact"
                out.write(f"    {label:8s} window {list(run_sc.window)}: "
                          + " ".join(_fmt(s) for s in sups) + f"   ({dt:.0f} s wall)\n")
            out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
