"""The accuracy order of the sampled r-sliding mode: sup |sigma^(j)| against tau.

Theorem 2 of [L01]: with sampling step tau, the laws (3) and (4) keep, after a finite time,
|sigma^(j)| < a_j tau^(r-j), j = 0..r-1. :func:`accuracy_table` measures this on the chain
x^(r) = u + a cos(w t) (exact under zero-order hold) closed through the same components that
the FMUs wrap (the models' components, derivatives measured exactly,
``derivative_source = 1``) and the in-process loop :func:`hosm_core.closed_loop.simulate`, and
fits the log-log slope of sup |sigma^(j)| over a late window against tau. The test of the
acceptance criterion (slope within 0.5 of r - j) and ``python -m hosm.studies.accuracy`` both
print the figures of this one function, with the settings of :func:`accuracy_case`.

References
----------
.. [L01] A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
   finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001. Eqs. (3),
   (4), Theorem 2.
.. [L05] A. Levant, "Quasi-continuous high-order sliding-mode controllers", IEEE Trans.
   Automat. Contr. 50(11):1812-1816, 2005.
"""
import argparse
import sys
import time

import numpy as np

from hosm_core import laws
from hosm_core.closed_loop import simulate
from hosm_core.errors import ParameterError
from hosm_core.metrics import loglog_slope, sup_abs
from hosm_core.validation import as_positive

from hosm import models

HosmController = models.component("HosmController")
IntegratorChain = models.component("IntegratorChain")

DEFAULT_DISTURBANCE = (1.0, 1.0)  # d(t) = cos t


def run_chain(r, law, tau, alpha, x0, disturbance=DEFAULT_DISTURBANCE, horizon=10.0,
              discrete=False, beta=None, p=None, time_scale=1.0):
    """Simulate the chain x^(r) = u + a cos(w t) under the r-sliding controller.

    Controller and chain are the FMUs' components (``HosmController`` with exact measured
    derivatives, ``IntegratorChain``), stepped Gauss-Seidel (controller first: no extra
    delay).

    Returns
    -------
    (t, sigma) : numpy.ndarray, numpy.ndarray of shape (N, r)
        Sample times and sigma^(j)(t), j = 0..r-1.
    """
    r = laws.check_order(r)
    law = laws.check_law(law)
    if len(x0) != r:
        raise ParameterError(f"x0 = {tuple(x0)}: expected {r} initial values x, ..., x^({r - 1})")
    beta = laws.check_beta(beta, r, law)
    a, w = disturbance
    ctrl = HosmController(r=r, law=law, alpha=alpha, p=p or 0.0, lambda_time=time_scale,
                          discrete_delta=bool(discrete),
                          derivative_source=HosmController.MEASURED,
                          **{f"beta_{j}": b for j, b in enumerate(beta, start=1)})
    plant = IntegratorChain(n=r, disturbance_amplitude=a, disturbance_frequency=w,
                            **{f"x0_{j}": float(v) for j, v in enumerate(x0)})
    names = ["sigma"] + [f"sigma_d{j}" for j in range(1, r)]
    connections = [("plant", v, "ctrl", v) for v in names] + [("ctrl", "u", "plant", "u")]
    out = simulate({"ctrl": ctrl, "plant": plant}, connections, tau, horizon,
                   record=[("plant", v) for v in names])
    sigma = np.column_stack([out[f"plant.{v}"] for v in names])
    return out["time"], sigma


def accuracy_table(r, law, taus, alpha, x0, disturbance=DEFAULT_DISTURBANCE, horizon=10.0,
                   window=None, discrete=False, beta=None, p=None):
    """sup |sigma^(j)| over a late window for each tau, and the fitted log-log slopes.

    Parameters
    ----------
    r : int
        Relative degree 1..8 (chain length = sliding order).
    law : int or str
        0 / "nested" (eq. (3), or eq. (4) with ``discrete``), 1 / "quasi-continuous" [L05].
    taus : sequence of float
        Sampling steps (s), at least two distinct; each must divide ``horizon``.
    alpha : float
        Control magnitude.
    x0 : sequence of float
        x(0), ..., x^(r-1)(0).
    disturbance : (a, w)
        d(t) = a cos(w t) (w = 0: the constant d = a).
    horizon : float
        Simulated time (s).
    window : (t0, t1), optional
        Window of the sup; default the last quarter of the horizon.
    discrete : bool
        Eq. (4) (nested law, r >= 2): sigma^(r-1) replaced by a backward difference.
    beta, p
        Gains and exponent (default: the law's defaults).

    Returns
    -------
    dict
        ``sup`` (array (len(taus), r): sup |sigma^(j)| per tau), ``slopes`` (r floats: the
        least-squares slope of log sup |sigma^(j)| against log tau), ``expected``
        (r - j), ``taus`` and the settings (``r``, ``law``, ``alpha``, ``x0``,
        ``disturbance``, ``horizon``, ``window``, ``discrete``, ``beta``, ``p``).
    """
    r = laws.check_order(r)
    law = laws.check_law(law)
    taus = tuple(as_positive("tau", t) for t in taus)
    if len(set(taus)) < 2:
        raise ParameterError(f"taus = {taus}: expected at least two distinct steps")
    horizon = as_positive("horizon", horizon)
    window = (0.75 * horizon, horizon) if window is None else tuple(window)
    beta = laws.check_beta(beta, r, law)
    sup = np.empty((len(taus), r))
    for k, tau in enumerate(taus):
        t, sigma = run_chain(r, law, tau, alpha, x0, disturbance, horizon, discrete, beta, p)
        sup[k] = sup_abs(t, sigma, window)
    slopes = [loglog_slope(taus, sup[:, j]) for j in range(r)]
    return dict(r=r, law=law, taus=taus, alpha=alpha, x0=tuple(x0),
                disturbance=tuple(disturbance), horizon=horizon, window=window,
                discrete=bool(discrete), beta=beta, p=p, sup=sup, slopes=slopes,
                expected=[r - j for j in range(r)])


#: The settings the acceptance tests use, per (law, discrete) and r: the CLI prints these.
#: A factor-2 ladder of four steps (a factor 8 in tau; for r = 5 nine steps about a factor
#: sqrt 2 apart over a factor 16) and a window of half the horizon (r = 5: [30, 120]): the
#: sup over one window varies by a factor 2 (the nested r = 5 law: up to 10, its sampled
#: mode has bursts) with the phase of d(t) and of the chattering, which over a factor 4 in
#: tau alone would move a slope by 0.5. The nested law uses alpha = 20 and 40 (the paper's)
#: for r = 3, 4: with 10 and 20 its sigma slope came out 0.06 to 0.4 below r over
#: x0 = 1 +- 1e-4 (0.06 to 0.34 with 20 and 40). Every case has
#: converged well before its window, and sup |sigma| stays far above round-off (larger tau
#: for larger r: tau^5 at tau = 1e-3 is 1e-15). x0 = (1, 0, ..., 0), d(t) = cos t.
_LADDER = {1: (8e-3, 4e-3, 2e-3, 1e-3), 2: (8e-3, 4e-3, 2e-3, 1e-3),
           3: (8e-3, 4e-3, 2e-3, 1e-3), 4: (1.6e-2, 8e-3, 4e-3, 2e-3),
           5: (1.6e-2, 1.2e-2, 8e-3, 6e-3, 4e-3, 3e-3, 2e-3, 1.5e-3, 1e-3)}
_WINDOW = {1: (2.0, 4.0), 2: (5.0, 10.0), 3: (10.0, 20.0), 4: (15.0, 30.0), 5: (30.0, 120.0)}


def _cases(alphas, orders):
    return {r: dict(taus=_LADDER[r], alpha=alphas[r], x0=(1.0,) + (0.0,) * (r - 1),
                    horizon=_WINDOW[r][1], window=_WINDOW[r])
            for r in orders}


#: r = 7, 8: three steps a factor 2 apart and a window of the second half (r = 8: the last
#: two thirds) of a horizon past the convergence from x0 = e_0. alpha is
#: :data:`hosm.studies.gain_search.SUGGESTED_ALPHA` but for the quasi-continuous r = 8, 3000
#: (inside its converging window 300..3000): with 1000 its slopes at j = 0..2 came out 0.6
#: to 0.7 below 8 - j for x0 = 1 +- 1e-4 (7.99, 6.94, 6.04 at x0 = 1 exactly), with 3000
#: within 0.15 for all three starts. The quasi-continuous steps are 4x the nested ones:
#: with alpha = 1.2e5 the nested sampled mode is coarser (sup |sigma| at tau = 4e-3 is
#: 7e-2 against 2e-10 for the quasi-continuous r = 7), and on 1.6e-2 .. 4e-3 it has not
#: converged at the largest step (sup |sigma| = 361). Nested r = 8 has no converging default
#: (gain_search), so no case.
_HIGH = {(laws.QUASI_CONTINUOUS, 7): dict(taus=(1.6e-2, 8e-3, 4e-3), alpha=300.0,
                                          window=(75.0, 150.0)),
         (laws.QUASI_CONTINUOUS, 8): dict(taus=(1.6e-2, 8e-3, 4e-3), alpha=3000.0,
                                          window=(100.0, 300.0)),
         (laws.NESTED, 7): dict(taus=(4e-3, 2e-3, 1e-3), alpha=120000.0,
                                window=(150.0, 300.0))}


def _high(law):
    return {r: dict(taus=c["taus"], alpha=c["alpha"], x0=(1.0,) + (0.0,) * (r - 1),
                    horizon=c["window"][1], window=c["window"])
            for (lw, r), c in _HIGH.items() if lw == law}


ACCURACY_CASES = {
    (laws.NESTED, False): {**_cases({1: 2.0, 2: 5.0, 3: 20.0, 4: 40.0, 5: 100.0},
                                    range(1, 6)), **_high(laws.NESTED)},
    (laws.QUASI_CONTINUOUS, False): {**_cases({1: 2.0, 2: 5.0, 3: 10.0, 4: 20.0, 5: 50.0},
                                              range(1, 6)), **_high(laws.QUASI_CONTINUOUS)},
    (laws.NESTED, True): _cases({2: 5.0, 3: 20.0, 4: 40.0, 5: 100.0}, range(2, 6)),
}


def accuracy_case(r, law, discrete=False):
    """The settings of :data:`ACCURACY_CASES` for (r, law, discrete), with d = cos t."""
    key = (laws.check_law(law), bool(discrete))
    r = laws.check_order(r)
    try:
        case = ACCURACY_CASES[key][r]
    except KeyError:
        raise ParameterError(f"r = {r} with law = {laws.LAW_NAMES[key[0]]}, discrete = "
                             f"{key[1]}: expected one of the tabulated cases "
                             f"{sorted(ACCURACY_CASES[key]) if key in ACCURACY_CASES else []}"
                             ) from None
    return dict(case, disturbance=DEFAULT_DISTURBANCE)


def format_table(table):
    """The lines ``python -m hosm.studies.accuracy`` prints for an :func:`accuracy_table` dict."""
    r = table["r"]
    a, w = table["disturbance"]
    eq = "(4)" if table["discrete"] else ("(3)" if table["law"] == laws.NESTED else "[L05]")
    lines = [f"r={r} law={laws.LAW_NAMES[table['law']]} eq. {eq} beta={table['beta']} "
             f"alpha={table['alpha']:g} x0={table['x0']} d={a:g}cos({w:g}t) "
             f"horizon={table['horizon']:g} window={tuple(table['window'])}",
             f"{'tau':>10} " + " ".join(f"{'sup|s^(%d)|' % j:>12}" for j in range(r))]
    for tau, row in zip(table["taus"], table["sup"]):
        lines.append(f"{tau:10.3g} " + " ".join(f"{v:12.3e}" for v in row))
    lines.append(f"{'slope':>10} " + " ".join(f"{s:12.2f}" for s in table["slopes"]))
    lines.append(f"{'r - j':>10} " + " ".join(f"{e:12d}" for e in table["expected"]))
    return lines


def _floats(text):
    return tuple(float(v) for v in text.split(","))


def main(argv=None):
    """``python -m hosm.studies.accuracy --r 3 --law qc [--discrete] [--taus ...] ...``."""
    ap = argparse.ArgumentParser(prog="python -m hosm.studies.accuracy",
                                 description="sup |sigma^(j)| against tau, and the slopes")
    ap.add_argument("--r", type=int, default=3)
    ap.add_argument("--law", default="nested", help="nested | qc (quasi-continuous)")
    ap.add_argument("--discrete", action="store_true", help="eq. (4) (nested law)")
    ap.add_argument("--taus", type=_floats)
    ap.add_argument("--alpha", type=float)
    ap.add_argument("--x0", type=_floats)
    ap.add_argument("--disturbance", type=_floats, help="a,w of d = a cos(w t)")
    ap.add_argument("--horizon", type=float)
    ap.add_argument("--window", type=_floats)
    ap.add_argument("--beta", type=_floats)
    ap.add_argument("--p", type=float)
    args = ap.parse_args(argv)
    law = laws.check_law("quasi-continuous" if args.law.lower() == "qc" else args.law)
    try:
        case = accuracy_case(args.r, law, args.discrete)
    except ParameterError:
        case = dict(taus=(4e-3, 2e-3, 1e-3), alpha=10.0, x0=(1.0,) + (0.0,) * (args.r - 1),
                    horizon=10.0, disturbance=DEFAULT_DISTURBANCE)
    for name in ("taus", "alpha", "x0", "disturbance", "horizon", "window", "beta", "p"):
        value = getattr(args, name)
        if value is not None:
            case[name] = value
    start = time.time()
    table = accuracy_table(args.r, law, discrete=args.discrete, **case)
    print("\n".join(format_table(table)))
    print(f"# {time.time() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
