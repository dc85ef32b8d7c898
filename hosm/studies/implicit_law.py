"""The implicit discretization of Levant's laws against the sampled (explicit) law.

``python -m hosm.studies.implicit_law [--quick] [--out out/implicit_law]`` runs, in process
with hosm_core (scenarios' plants, the real explicit controllers, a study-local controller
component for the implicit law, :class:`ImplicitController`), and prints:

1. **The issue's table** (:func:`issue_table`): x^(r) = u + 0.5 cos t from x = (1, ..., 1),
   exact derivatives, exact ZOH, horizon 20 s, window [16, 20], alpha = 2, 5, 40 for
   r = 2, 3, 4, default beta and p: sup |sigma|, sup |sigma^(r-1)|, TV(u) per second and the
   share of steps at |u| = alpha, explicit -> implicit (:mod:`hosm_core.implicit`), for
   the nested law (r = 2, 3 at tau = 1e-2, r = 4 at 1e-3) and the quasi-continuous r = 4
   (1e-2, 1e-3).
2. **The plant's gain off from g_n** (:func:`gain_table`): the same chain, nested r = 4,
   tau = 1e-2, x^(4) = g u + 0.5 cos t with g / g_n in {0.5, 0.6, 0.7, 1.5, 2}. And the
   linear regime's poles against g / g_n
   (:func:`hosm.studies.implicit_chattering.linear_pole_table`): the critical ratio above
   which u rings at period 2.
3. **The inner layers** (:func:`inner_layer_table`, docs/design/implicit-law.md): the same
   chain; the explicit law, the probe (the outer layer implicit, eq. (3)'s or [L05]'s inner
   terms evaluated at the predicted state, :func:`probe_law`), the implicit inner layers
   with all reach factors 1 and with the shipped ones (poles 1/2).
4. **chain4 and car3** (:func:`done_when`): chain4 (x'''' = u, the paper's reference z,
   x = x' = x'' = x''' = 1, alpha = 40, tau = 1e-2 and 1e-4, horizon 12 s, window [10, 12])
   and car3 (the paper's car from x = y = phi = theta = 0, alpha = 20, u = 0 before 0.5 s,
   Euler, tau = 1e-3 and 2e-5, horizon 30 s, window [25, 30]), each with the plant's exact
   derivatives and with output feedback, explicit -> implicit; car3 also on an RK4 car
   (``solver = 1``), both laws. The explicit output loops are chain4-output and car3-output;
   the implicit ones the scenarios chain4-implicit-output and car3-implicit-output (their
   differentiators fed g_n u: order 6 with n_f = 1, and order 5).
   Then **the output loops' chattering** (docs/design/implicit-law.md): the period-2 cycle
   of the implicit law and the implicit differentiator fed g_n u on the chain
   sigma''' = g u, stepped by explicit Euler or exactly, the output loops' differentiator
   variants against the explicit output loops (chain4 at tau = 1e-2 and 1e-4, car3 at 1e-3),
   and the output loops at g / g_n in {0.5, 0.7, 1.5, 2}: the tables of
   :mod:`hosm.studies.implicit_chattering`.
5. **The slopes** (:func:`slope_table`): sup |sigma^(j)| of implicit chain4 (exact
   derivatives) at tau = 1e-2 .. 1e-3 and the fitted log-log slopes; and
   (:func:`car_slope_table`) car3's sup |sigma| at tau = 2e-3 .. 2.5e-4 per law and per plant
   integrator (Euler, RK4): the Euler car caps the implicit law.
6. **Robustness** (:func:`robustness_table`): the plant's gain g = ratio * g_n, ratio in
   {0.5, 0.7, 1, 1.5, 2} (the control reaching the plant scaled by the ratio,
   :class:`PlantGain`, for both laws), chain4 and car3 with exact derivatives at the first
   tau, explicit and implicit: sup |sigma| and whether each converged (``hosm run``'s rule).

7. **The probe's monotonicity** (:func:`probe_monotonicity`): on random states, whether
   eq. (3)'s phi at the predicted state increases with u (the shipped psi does by
   construction).

``--quick`` keeps the tau = 1e-2 rows of 1 and 3, chain4 at 1e-2 and car3 at 1e-3 in 4 (and
in the variants), and
skips 5; 7 draws 1000 states instead of 6000.

Figure: ``<out>/implicit_law_u.png``, u over 0.05 s at the end of the window, explicit and
implicit, chain4 and car3 (exact derivatives).

Settings not in the paper, chosen here: the implicit law's g_n (chain4: 1, the plant's
exact gain; car3 with exact derivatives: :data:`CAR3_INPUT_GAIN`, the largest d sigma'''/du
over the converged window, so that g / g_n <= 1 there; car3-implicit-output's 21.6 with
output feedback), the default reach (the linear regime's poles at 1/2)
and relaxation 1.

References
----------
A. Levant, IEEE TAC 46(9):1447-1451, 2001 (eq. (3), (4)); IEEE TAC 50(11):1812-1816, 2005.
V. Acary, B. Brogliato, Systems & Control Letters 59(5):284-293, 2010.
"""
import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hosm import scenario as sc
from hosm.report import exact_variant
from hosm.studies import pyplot, save_figure
from hosm.studies.car_study import say, table
from hosm_core import differentiators as diff
from hosm_core import implicit, laws
from hosm_core.closed_loop import simulate
from hosm_core.controller import SlidingController
from hosm_core.errors import ParameterError
from hosm_core.metrics import chattering, loglog_slope, sup_abs
from hosm_core.plants import IntegratorChain

#: g_n of the car: the largest d sigma'''/du = (v/l)(1 + tan^2 theta)(v cos phi + g'(x) v
#: sin phi) over car3's window [25, 30] with the exact-derivative explicit loop at tau = 1e-3
#: (measured by :func:`car_input_gain`: 22.370; the smallest there is 20.20).
CAR3_INPUT_GAIN = 22.37

TAUS = {"chain4": (1e-2, 1e-4), "car3": (1e-3, 2e-5)}
QUICK_TAUS = {"chain4": (1e-2,), "car3": (1e-3,)}
RATIOS = (0.5, 0.7, 1.0, 1.5, 2.0)
SLOPE_TAUS = (1e-2, 5e-3, 2e-3, 1e-3)
#: the share of a run's window the figure shows at its end [s]
ZOOM = 0.05


class ImplicitController:
    """A study-local controller component: the law of :class:`SlidingController` with
    ``law_discretization = 1`` and, with ``derivative_source = 0``, the arbitrary-order
    differentiator (``differentiator = 1``) fed sigma, as the HosmController FMU does.

    Parameters
    ----------
    input_gain : float
        g_n of the prediction, > 0.
    reach, relaxation, pole
        As in :class:`SlidingController` (``pole`` also from the parameter
        ``implicit_pole``, as the FMU reads it).
    **params
        The HosmController parameters of a scenario (the subset this component reads:
        r, law, alpha, beta_j, p, lambda_time, discrete_delta, control_integrators,
        derivative_source, t_enable, differentiator = 1, differentiator_order,
        differentiator_gain, discretization).

    Outputs ``u`` (the held control), ``w`` (the law's output u^(k)) and ``phi``.
    """

    OUTPUTS = ("u", "w", "phi")

    def __init__(self, input_gain, reach=None, relaxation=1.0, pole=None, **params):
        q = dict(params)
        if pole is None and reach is None and "implicit_pole" in q:
            pole = q["implicit_pole"]
        r = laws.check_order(q.get("r", 3))
        law = laws.check_law(q.get("law", 0))
        beta = [float(q.get(f"beta_{j}", 0.0)) or laws.default_beta(r, law)[j - 1]
                for j in range(1, r)]
        self.controller = SlidingController(
            r, q["alpha"], law=law, beta=beta, p=float(q.get("p", 0.0)) or None,
            time_scale=q.get("lambda_time", 1.0), discrete=bool(q.get("discrete_delta")),
            control_integrators=q.get("control_integrators", 0),
            law_discretization=implicit.IMPLICIT, input_gain=input_gain, reach=reach,
            relaxation=relaxation, pole=pole)
        self.used = self.controller.needed_derivatives
        self.measured = int(q.get("derivative_source", 0)) == 1
        self.t_enable = float(q.get("t_enable", 0.0))
        self.differentiator = None
        if not self.measured and self.used > 1:
            if int(q.get("differentiator", 0)) != 1:
                raise ParameterError(f"differentiator = {q.get('differentiator', 0)}: "
                                     "ImplicitController has the arbitrary-order one (1) only")
            order = int(q.get("differentiator_order", 0)) or self.used - 1
            self.differentiator = diff.RobustExactDifferentiator(
                order, float(q.get("differentiator_gain", 1.0)), int(q.get("discretization", 0)))
        self._out = {"u": 0.0, "w": 0.0, "phi": 0.0}

    def outputs(self):
        return dict(self._out)

    def do_step(self, t, tau, inputs):
        sigma = inputs["sigma"]
        if self.measured:
            d = [sigma] + [inputs[f"sigma_d{j}"] for j in range(1, self.used)]
        elif self.differentiator is None:
            d = [sigma]
        else:
            d = [sigma, *self.differentiator.advance(sigma, tau)[1:]]
        u, phi = self.controller.step(d, tau, t + 1e-9 * tau >= self.t_enable)
        self._out = {"u": u, "w": self.controller._prev_w, "phi": phi}
        return self._out


class PlantGain:
    """A controller whose control reaches the plant multiplied by ``ratio`` (the plant's gain
    g = ratio * g_n in the robustness table); ``w`` is the law's output, unscaled.

    Parameters
    ----------
    inner : component
        The controller component.
    ratio : float
        g / g_n.
    """

    def __init__(self, inner, ratio):
        self.inner, self.ratio = inner, float(ratio)
        self.OUTPUTS = tuple(inner.OUTPUTS) + (() if "w" in inner.OUTPUTS else ("w",))
        self._out = self._scaled(inner.outputs())

    def _scaled(self, out):
        out = dict(out)
        out.setdefault("w", out["u"])
        out["u"] = self.ratio * out["u"]
        return out

    def outputs(self):
        return dict(self._out)

    def do_step(self, t, tau, inputs):
        self._out = self._scaled(self.inner.do_step(t, tau, inputs))
        return self._out


# --- the loops ----------------------------------------------------------------------------------

def base_scenario(case, tau, derivatives, stop=None):
    """The scenario of ``case`` ("chain4" or "car3") at ``tau``: with ``derivatives`` "exact"
    the plant's derivatives (chain4 as shipped; car3-output's loop through
    :func:`hosm.report.exact_variant`), with "output" the output-feedback loop (chain4-output,
    car3-output)."""
    name = {"exact": case, "output": f"{case}-output"}[derivatives]
    if case == "car3" and derivatives == "exact":
        name = "car3-output"
    s = sc.load(name).with_overrides(tau=tau, stop=stop)
    if case == "car3" and derivatives == "exact":
        s = exact_variant(s)
    return s


def input_gain_of(case):
    """g_n of the implicit law for ``case``."""
    return {"chain4": 1.0, "car3": CAR3_INPUT_GAIN}[case]


def run_loop(case, tau, derivatives="exact", law="explicit", ratio=1.0, stop=None,
             settings=None, record_plant=False, implicit_options=None, plant=None):
    """One closed loop in process: ``(scenario, record)``.

    ``law`` "explicit" is the scenario's own controller (hosm_core's, unchanged); "implicit"
    with exact derivatives replaces it by :class:`ImplicitController` with the same
    parameters. The implicit law with output feedback is the scenario
    ``<case>-implicit-output`` as shipped, its own HosmController in process: its
    differentiator is fed the known input g_n u (``input_gain != 0``), and so is tuned for it
    (chain4: the filtering differentiator of order 6, n_f = 1, L = 100; car3: order 5,
    L = 100), not
    the explicit output loop's. ``settings`` overrides controller parameters of the scenario for either law (e.g.
    ``discrete_delta``, ``discretization``), ``plant`` the plant's (e.g. ``solver``,
    ``substeps``); ``implicit_options`` are keyword arguments of
    :class:`ImplicitController` (``reach``, ``relaxation``, ``input_gain``). ``ratio`` scales
    the control reaching the plant (:class:`PlantGain`). The record holds time, the
    scenario's metrics, ``controller.u`` and ``controller.w`` (and the plant's state with
    ``record_plant``).
    """
    own = law == "implicit" and derivatives == "output"
    if own:
        if implicit_options:
            raise ParameterError(f"implicit_options = {implicit_options!r}: the implicit "
                                 "output loop is its scenario's HosmController (reach and "
                                 "relaxation are SlidingController's only)")
        s = sc.load(f"{case}-implicit-output").with_overrides(tau=tau, stop=stop)
    else:
        s = base_scenario(case, tau, derivatives, stop)
    sets = [f"controller.{k}={v}" for k, v in (settings or {}).items()]
    sets += [f"plant.{k}={v}" for k, v in (plant or {}).items()]
    if sets:
        s = s.with_overrides(sets=sets)
    comps = s.components()
    params = dict(s.parameters["controller"])
    conns = list(s.connections)
    if law == "implicit" and not own:
        opts = dict(input_gain=input_gain_of(case), **(implicit_options or {}))
        comps["controller"] = ImplicitController(**opts, **params)
    comps["controller"] = PlantGain(comps["controller"], ratio)
    record = [tuple(m.split(".", 1)) for m in s.metrics] + [("controller", "u"),
                                                          ("controller", "w")]
    if record_plant and case == "car3":
        record += [("plant", v) for v in ("x", "y", "phi", "theta")]
    res = simulate(comps, conns, s.tau, s.stop, ordering=s.ordering, order=s.order,
                   record=record)
    return s, res


def figures_of(s, res, alpha):
    """sup |sigma^(j)| over the window and the chattering of u and of the law's output w."""
    t = res["time"]
    sups = [sup_abs(t, res[m], s.window) for m in s.metrics]
    return dict(sups=sups, u=chattering(t, res["controller.u"], alpha, s.window),
                w=chattering(t, res["controller.w"], alpha, s.window))


def car_input_gain(tau=1e-3):
    """(min, max) of d sigma'''/du over car3's window, explicit loop, exact derivatives."""
    s, res = run_loop("car3", tau, record_plant=True)
    mask = (res["time"] >= s.window[0]) & (res["time"] <= s.window[1])
    p = s.parameters["plant"]
    v, ell = float(p["v"]), float(p["l"])
    amp, wn = float(p["path_amplitude"]), float(p["path_wavenumber"])
    g = []
    for x, phi, theta in zip(res["plant.x"][mask], res["plant.phi"][mask],
                             res["plant.theta"][mask]):
        g1 = amp * wn * math.cos(wn * x)
        a = v * math.cos(phi) + g1 * v * math.sin(phi)
        g.append(v / ell * (1.0 + math.tan(theta) ** 2) * a)
    return min(g), max(g)


# --- the disturbed chain: the issue's table, the inner layers, g != g_n -------------------------

#: the chain runs: x^(r) = g u + 0.5 cos t from x = (1, ..., 1), exact derivatives, exact ZOH
CHAIN_STOP, CHAIN_WINDOW, CHAIN_DISTURBANCE = 20.0, (16.0, 20.0), 0.5
CHAIN_ALPHA = {1: 1.0, 2: 2.0, 3: 5.0, 4: 40.0}
#: the probe's bisection: halvings of [-alpha, alpha] (2^-60 alpha, below a double's ulp)
PROBE_HALVINGS = 60


def _bisect(f, mag):
    """The root of the nondecreasing f on [-mag, mag] by PROBE_HALVINGS halvings (the end
    where f keeps its sign throughout)."""
    if f(-mag) >= 0.0:
        return -mag
    if f(mag) <= 0.0:
        return mag
    lo, hi = -mag, mag
    for _ in range(PROBE_HALVINGS):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def probe_law(d, tau, alpha, law, beta, p, gain):
    """The implicit outer layer only (the probe of control-notes-r4): u solves
    u in -alpha Sign(phi(x^(u))) with eq. (3)'s phi, inner signs and all, at the predicted
    state (nested), or u = -alpha Psi(x^(u)) with [L05]'s Psi (quasi-continuous); bisection.
    alpha > 0 here. Returns u."""
    base, slope = implicit.prediction(d, tau, gain)

    def at(v):
        return [b + s * v for b, s in zip(base, slope)]

    if law == laws.NESTED:
        return _bisect(lambda v: laws.nested_phi(at(v), beta, p), alpha)

    def g(v):
        phi, n = laws.qc_phi_n(at(v), beta)
        return v + alpha * (phi / n if n > 0.0 else 0.0)

    return _bisect(g, alpha)


#: the variants of the chain tables: (label, law discretization, reach: None default, 1 all
#: ones, "probe" the outer layer only)
NESTED_VARIANTS = (("explicit", "explicit", None), ("probe: outer layer only", "probe", None),
                   ("implicit layers, reach 1", "implicit", 1.0),
                   ("implicit layers, poles 1/2 (shipped)", "implicit", None))
QC_VARIANTS = (("explicit", "explicit", None), ("probe: outer layer only", "probe", None),
               ("implicit inner step (shipped)", "implicit", None))


def chain_run(r, tau, variant="implicit", law=laws.NESTED, ratio=1.0, reach=None,
              stop=CHAIN_STOP, window=CHAIN_WINDOW):
    """x^(r) = g u + 0.5 cos t, g = ratio (g_n = 1), from x = (1, ..., 1), exact derivatives:
    ``(t, u, sups)`` with sup |sigma^(j)| over ``window``. ``variant``: "explicit",
    "probe" (:func:`probe_law`) or "implicit" (:mod:`hosm_core.implicit`, ``reach`` a float
    for all-equal reach factors, None the default)."""
    alpha = CHAIN_ALPHA[r]
    chain = IntegratorChain(r, [1.0] * r, disturbance_amplitude=CHAIN_DISTURBANCE,
                            disturbance_frequency=1.0)
    beta, p = laws.default_beta(r, law), float(laws.default_p(r))
    if variant == "probe":
        ctrl = None
    else:
        disc = implicit.check_discretization(variant)
        reach_ = None if reach is None else (float(reach),) * (r - 1)
        ctrl = SlidingController(r, alpha, law=law, law_discretization=disc, input_gain=1.0,
                                 reach=reach_)
    n = round(stop / tau)
    t = np.arange(1, n + 1) * tau
    us, sig = np.empty(n), np.empty((n, r))
    for k in range(n):
        d = chain.sigma()
        if ctrl is None:
            u = probe_law(d, tau, alpha, law, beta, p, 1.0)
        else:
            u, _ = ctrl.step(d, tau)
        chain.advance(ratio * u, tau)
        us[k] = u
        sig[k] = chain.sigma()
    return t, us, sup_abs(t, sig, window)


def chain_figures(r, tau, variant, law=laws.NESTED, ratio=1.0, reach=None):
    """sup |sigma|, sup |sigma^(r-1)|, TV(u) / s and the saturated share of :func:`chain_run`."""
    t, u, sups = chain_run(r, tau, variant, law, ratio, reach)
    ch = chattering(t, u, CHAIN_ALPHA[r], CHAIN_WINDOW)
    return dict(sigma=float(sups[0]), top=float(sups[-1]), tv=ch["tv_per_s"],
                sat=ch["saturated_share"], t=t, u=u)


ISSUE_ROWS = ((laws.NESTED, 2, 1e-2), (laws.NESTED, 3, 1e-2), (laws.NESTED, 4, 1e-3),
              (laws.QUASI_CONTINUOUS, 4, 1e-2), (laws.QUASI_CONTINUOUS, 4, 1e-3))
QUICK_ISSUE_ROWS = tuple(row for row in ISSUE_ROWS if row[2] == 1e-2)
GAIN_RATIOS = (0.5, 0.6, 0.7, 1.5, 2.0)


def _arrow(a, b, fmt="{:.2g}"):
    return f"{fmt.format(a)} -> {fmt.format(b)}"


def _pct(x):
    return f"{100 * x:.0f} %"


def issue_table(rows=ISSUE_ROWS):
    """The issue's table, explicit -> implicit (shipped), per (law, r, tau)."""
    out = []
    for law, r, tau in rows:
        ex = chain_figures(r, tau, "explicit", law)
        im = chain_figures(r, tau, "implicit", law)
        out.append((laws.LAW_NAMES[law], r, f"{tau:g}", CHAIN_ALPHA[r],
                    _arrow(ex["sigma"], im["sigma"]), _arrow(ex["top"], im["top"]),
                    _arrow(ex["tv"], im["tv"], "{:.3g}"), f"{_pct(ex['sat'])} -> "
                    f"{_pct(im['sat'])}"))
    return table(("law", "r", "tau", "alpha", "sup |sigma|", "sup |sigma^(r-1)|", "TV(u) / s",
                  "steps at |u| = alpha"), out)


def gain_table(r=4, tau=1e-2, ratios=GAIN_RATIOS):
    """Nested r = 4, the plant's gain g = ratio g_n (g_n = 1): explicit -> implicit."""
    out = []
    for ratio in ratios:
        ex = chain_figures(r, tau, "explicit", ratio=ratio)
        im = chain_figures(r, tau, "implicit", ratio=ratio)
        out.append((f"{ratio:g}", _arrow(ex["sigma"], im["sigma"]),
                    _arrow(ex["top"], im["top"]), _arrow(ex["tv"], im["tv"], "{:.3g}"),
                    f"{_pct(ex['sat'])} -> {_pct(im['sat'])}"))
    return table(("g / g_n", "sup |sigma|", "sup |sigma'''|", "TV(u) / s",
                  "steps at |u| = alpha"), out)


def inner_layer_table(cases):
    """The inner-layer candidates per (law, r, tau) of ``cases``."""
    out = []
    for law, r, tau in cases:
        for label, variant, reach in (NESTED_VARIANTS if law == laws.NESTED else QC_VARIANTS):
            f = chain_figures(r, tau, variant, law, reach=reach)
            out.append((laws.LAW_NAMES[law], r, f"{tau:g}", label, f"{f['sigma']:.2g}",
                        f"{f['top']:.2g}", f"{f['tv']:.3g}", _pct(f["sat"])))
    return table(("law", "r", "tau", "variant", "sup |sigma|", "sup |sigma^(r-1)|",
                  "TV(u) / s", "steps at |u| = alpha"), out)


def probe_monotonicity(cases=6000, seed=1, grid=2001):
    """Whether the probe's phi(x^(u)) (eq. (3) at the predicted state, :func:`probe_law`)
    increases with u: random states (r = 2..5, tau in [1e-4, 1e-1], alpha in [1, 100],
    g_n = 1, each sigma^(j) 1e-3 .. 1e3 times the sampling scale alpha tau^(r-j), or 0, with
    probability 0.15), phi on a ``grid``-point grid of u in [-alpha, alpha]. A case is
    non-monotone where phi falls by more than 1e-9 of its largest |phi| between neighbours.
    Returns rows ``(r, cases, non-monotone, with more than one sign change)``."""
    rng = np.random.default_rng(seed)
    counts = {}
    for _ in range(cases):
        r = int(rng.integers(2, 6))
        tau, mag = 10.0 ** rng.uniform(-4, -1), 10.0 ** rng.uniform(0, 2)
        d = [0.0 if rng.random() < 0.15 else
             rng.uniform(-1, 1) * mag * tau ** (r - j) * 10.0 ** rng.uniform(-3, 3)
             for j in range(r)]
        beta, p = laws.default_beta(r), float(laws.default_p(r))
        base, slope = implicit.prediction(d, tau, 1.0)
        phi = np.array([laws.nested_phi([b + s * v for b, s in zip(base, slope)], beta, p)
                        for v in np.linspace(-mag, mag, grid)])
        row = counts.setdefault(r, [0, 0, 0])
        row[0] += 1
        if np.any(np.diff(phi) < -1e-9 * np.max(np.abs(phi))):
            row[1] += 1
            signs = np.sign(phi[phi != 0.0])
            row[2] += int(np.sum(signs[1:] != signs[:-1]) > 1)
    return [(r, *counts[r]) for r in sorted(counts)]


def monotonicity_table(rows):
    """:func:`probe_monotonicity`'s rows as a table."""
    return table(("r", "random states", "phi(x^(u)) not monotone", "more than one sign change"),
                 rows)


# --- the scenarios: chain4 and car3 ------------------------------------------------------------

#: the done-when loops per case: (label, derivatives, plant overrides); car3's RK4 plant
#: (solver = 1) is the test of the Euler floor (docs/design/implicit-law.md), both laws on it
DONE_WHEN_LOOPS = {"chain4": (("exact", "exact", None), ("output", "output", None)),
                   "car3": (("exact", "exact", None), ("output", "output", None),
                            ("exact, RK4 plant", "exact", {"solver": 1}))}


def done_when(quick=False):
    """chain4 and car3, exact derivatives and output feedback (and car3 on an RK4 plant),
    explicit -> implicit."""
    out = []
    for case in ("chain4", "car3"):
        alpha = float(sc.load(case if case == "chain4" else "car3-output")
                      .parameters["controller"]["alpha"])
        for tau in (QUICK_TAUS if quick else TAUS)[case]:
            for label, derivatives, plant in DONE_WHEN_LOOPS[case]:
                s, ex = run_loop(case, tau, derivatives, "explicit", plant=plant)
                _, im = run_loop(case, tau, derivatives, "implicit", plant=plant)
                fe, fi = figures_of(s, ex, alpha), figures_of(s, im, alpha)
                sups = " / ".join(_arrow(a, b) for a, b in zip(fe["sups"], fi["sups"]))
                out.append((case, label, f"{tau:g}", f"[{s.window[0]:g}, {s.window[1]:g}]",
                            sups, f"{fe['sups'][0] / fi['sups'][0]:.3g}",
                            _arrow(fe["u"]["tv_per_s"], fi["u"]["tv_per_s"], "{:.3g}"),
                            f"{_pct(fe['u']['saturated_share'])} -> "
                            f"{_pct(fi['u']['saturated_share'])}"))
    return table(("case", "derivatives", "tau", "window", "sup |sigma^(j)|, j = 0.. "
                  "(explicit -> implicit)", "sigma ratio", "TV(u) / s", "steps at |u| = alpha"),
                 out)


def slope_table(taus=SLOPE_TAUS):
    """sup |sigma^(j)| of implicit chain4 (exact derivatives) against tau and the slopes."""
    rows = []
    sups = []
    for tau in taus:
        s, res = run_loop("chain4", tau, "exact", "implicit")
        f = figures_of(s, res, 40.0)["sups"]
        sups.append(f)
        rows.append((f"{tau:g}", *(f"{x:.2g}" for x in f)))
    sups = np.array(sups)
    rows.append(("slope", *(f"{loglog_slope(taus, sups[:, j]):.2f}" for j in range(4))))
    return table(("tau", "sigma", "sigma'", "sigma''", "sigma'''"), rows)


#: the car's slopes: taus and the plants (label, plant overrides)
CAR_SLOPE_TAUS = (2e-3, 1e-3, 5e-4, 2.5e-4)
CAR_PLANTS = (("Euler", {"solver": 0}), ("RK4", {"solver": 1}))


def car_slopes(taus=CAR_SLOPE_TAUS):
    """sup |sigma| of car3 (exact derivatives) per tau, per plant integrator (Euler as the
    paper, classical RK4) and law: ``{(plant, law): [sup per tau]}``."""
    out = {}
    for plant, over in CAR_PLANTS:
        for law in ("explicit", "implicit"):
            out[(plant, law)] = [figures_of(*run_loop("car3", tau, "exact", law, plant=over),
                                            1.0)["sups"][0] for tau in taus]
    return out


def car_slope_table(taus=CAR_SLOPE_TAUS):
    """:func:`car_slopes` as a table, with the fitted log-log slopes."""
    sl = car_slopes(taus)
    keys = [(p, law) for p, _ in CAR_PLANTS for law in ("explicit", "implicit")]
    rows = [(f"{tau:g}", *(f"{sl[k][i]:.3g}" for k in keys)) for i, tau in enumerate(taus)]
    rows.append(("slope", *(f"{loglog_slope(taus, sl[k]):.2f}" for k in keys)))
    return table(("tau", *(f"{law}, {p} plant" for p, law in keys)), rows)


def robustness(ratios=RATIOS):
    """chain4 (tau = 1e-2) and car3 (tau = 1e-3), exact derivatives, g = ratio g_n, both
    laws: rows ``(case, tau, ratio, {law: (sup |sigma|, converged)})``, converged by the
    rule of ``hosm run`` (:func:`hosm.scenario.convergence`: every sup finite and |sigma|
    below the band of the scenario chain4 or car3 from the window's start on)."""
    out = []
    for case in ("chain4", "car3"):
        tau, band = TAUS[case][0], sc.load(case).converged_below
        for ratio in ratios:
            got = {}
            for law in ("explicit", "implicit"):
                s, res = run_loop(case, tau, "exact", law, ratio=ratio)
                got[law] = (sup_abs(res["time"], res[s.metrics[0]], s.window),
                            sc.convergence(res, s, band)[0])
            out.append((case, tau, ratio, got))
    return out


def robustness_table(ratios=RATIOS):
    """:func:`robustness` as a table: sup |sigma| and converged, explicit -> implicit, and
    whether the implicit law converges wherever the explicit one does."""
    out = []
    for case, tau, ratio, got in robustness(ratios):
        (a, ca), (b, cb) = got["explicit"], got["implicit"]
        yes = {True: "yes", False: "no"}
        out.append((case, f"{tau:g}", f"{ratio:g}", _arrow(a, b),
                    f"{yes[ca]} -> {yes[cb]}", yes[cb or not ca]))
    return table(("case", "tau", "g / g_n", "sup |sigma| (explicit -> implicit)",
                  "converged (explicit -> implicit)", "implicit converges where explicit does"),
                 out)


def figure_u(path):
    """u over the last ZOOM seconds of the window, explicit and implicit, chain4 and car3."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5))
    for ax, case in zip(axes, ("chain4", "car3")):
        tau = TAUS[case][0]
        for law, style in (("explicit", "C0-"), ("implicit", "C3-")):
            s, res = run_loop(case, tau, "exact", law)
            t = res["time"]
            sel = t >= s.window[1] - ZOOM
            ax.step(t[sel], res["controller.u"][sel], style, where="post", lw=0.9, label=law)
        ax.set_title(f"{case}, exact derivatives, tau = {tau:g}: u over the window's last "
                     f"{ZOOM:g} s", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    return save_figure(fig, path)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m hosm.studies.implicit_law",
                                description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out/implicit_law", help="folder of the figure")
    p.add_argument("--quick", action="store_true",
                   help="tau = 1e-2 rows only for the chains, chain4 1e-2 and car3 1e-3 only")
    a = p.parse_args(argv)
    from hosm.studies import implicit_chattering as chat  # it imports this module
    say(f"The issue's table: x^(r) = u + {CHAIN_DISTURBANCE:g} cos t from x = (1, ..., 1), "
        "exact derivatives, exact ZOH",
        issue_table(QUICK_ISSUE_ROWS if a.quick else ISSUE_ROWS),
        f"Horizon {CHAIN_STOP:g} s, window [{CHAIN_WINDOW[0]:g}, {CHAIN_WINDOW[1]:g}], "
        "default beta and p, g_n = g = 1; implicit = hosm_core.implicit (reach poles 1/2, "
        "relaxation 1).")
    say("The plant's gain off from g_n = 1 (nested, r = 4, tau = 1e-2, alpha = 40)",
        gain_table(), "Same chain, IC, horizon and window.")
    say("The plant's gain above g_n: the linear regime's poles (nested, shipped reach)",
        chat.linear_pole_table(), "Above the critical g / g_n a real pole passes -1 and u rings at "
        "period 2, bounded by the clamps; the poles do not depend on tau.")
    cases = [(laws.NESTED, 2, 1e-2), (laws.NESTED, 3, 1e-2), (laws.NESTED, 4, 1e-2),
             (laws.QUASI_CONTINUOUS, 4, 1e-2)]
    if not a.quick:
        cases.insert(3, (laws.NESTED, 4, 1e-3))
    say("The inner layers (docs/design/implicit-law.md)", inner_layer_table(cases),
        f"Same chain, IC, horizon and window; the probe bisects {PROBE_HALVINGS} times.")
    say("The probe's monotonicity: eq. (3)'s phi at the predicted state, against u",
        monotonicity_table(probe_monotonicity(1000 if a.quick else 6000)),
        "Random states (probe_monotonicity); the shipped law is monotone by construction.")
    say("chain4 and car3 (the paper's cases, their scenarios' IC, horizon and window)",
        done_when(a.quick),
        f"Implicit g_n: chain4 1, car3 {CAR3_INPUT_GAIN:g} (output: 21.6); output feedback: "
        "explicit chain4-output, car3-output; implicit chain4-implicit-output, "
        "car3-implicit-output (differentiators fed g_n u)." + (" --quick: chain4 at 1e-2 and car3 at 1e-3 only."
                                       if a.quick else ""))
    say("The output loops' chattering: the period-2 cycle (r = 3, sigma''' = g u, "
        f"g = g_n = {chat.CYCLE_GAIN:g}, alpha = {chat.CYCLE_ALPHA:g}, tau = {chat.CYCLE_TAU:g})",
        chat.cycle_table(),
        "3000 steps from sigma = 1e-30, sigma' = sigma'' = 0; the implicit law; the implicit "
        "differentiator fed g_n u. Growth: steps 10 to 30 at L = 1e6 (the linear regime).")
    say("The output loops' variants (implicit law, implicit differentiator fed g_n u; "
        "against the explicit output loops chain4-output, car3-output at the same tau)",
        chat.variant_table(a.quick),
        "chain4: horizon 12 s, x = x' = x'' = x''' = 1, g_n = 1; car3: horizon 30 s, the car "
        "from rest, Euler unless said, g_n = 21.6." + (" --quick: chain4 at 1e-2 and car3 "
                                                         "at 1e-3 only." if a.quick else ""))
    say("The output loops at g = ratio g_n (the differentiator fed g_n u)",
        chat.output_robustness_table(),
        "chain4 tau = 1e-2, car3 tau = 1e-3, windows and ICs as above; converged: hosm run's "
        "rule (chain4 1e-2, car3 5e-2).")
    say("chain4 at g = ratio g_n over 40 s: when the loops converge, and to what",
        chat.late_window_table(),
        "tau = 1e-2, x = (1, 1, 1, 1), g_n = 1; the implicit output loop is "
        "chain4-implicit-output as shipped.")
    if not a.quick:
        say("chain4 at tau = 1e-4, exact derivatives: the poles of the implicit law's linear "
            "regime (reach factors) and its relaxation", chat.rounding_table(),
            "Horizon 12 s, window [10, 12], x = (1, 1, 1, 1), g_n = g = 1; the shipped law "
            "has poles 1/2 and kappa 1; the pole is the FMU's implicit_pole, kappa < 1 "
            "SlidingController(relaxation=...) in hosm_core only.")
        say("Slopes: implicit chain4, exact derivatives (horizon 12 s, window [10, 12])",
            slope_table())
    if not a.quick:
        say("Slopes: car3, exact derivatives, sup |sigma| by the plant's integrator "
            "(horizon 30 s, window [25, 30])", car_slope_table(),
            "The car's Euler step caps the implicit law (tau^1.5); RK4 lifts the cap.")
    say("Robustness: the plant's gain g = ratio g_n", robustness_table(),
        "chain4 tau = 1e-2 (window [10, 12]), car3 tau = 1e-3 (window [25, 30], Euler), exact "
        "derivatives; converged: sup |sigma| finite and |sigma| inside the scenario's band "
        "(chain4 1e-2, car3 5e-2) from the window's start.")
    print(f"\nwrote {figure_u(Path(a.out) / 'implicit_law_u.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
