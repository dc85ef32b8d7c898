"""Output feedback with a known input: the controller's differentiator is fed the control it
applied (issue 28, phase 1: in process, hosm_core only).

``python -m hosm.studies.known_input [--quick] [--out out/known_input]`` runs chain4-output
(eq. (4), alpha = 40, tau = 1e-2 and 1e-4, horizon 12 s, window [10, 12]) and car3-output
(alpha = 20, u = 0 before 0.5 s, tau = 1e-3 and 2e-5, horizon 30 s, window [25, 30]) from the
paper's initial conditions, Gauss-Seidel (controller, then plant), no noise, with the
controller's differentiator replaced by one with a known input: ``sigma^(r) = h + g u`` and a
nominal ``g_n``, the differentiator is told ``w = g_n v`` with ``v`` the law's output that
reaches ``sigma^(r)`` (:class:`KnownInputController`), so that ``L`` bounds only the unknown
part ``h + (g - g_n) u``. Every figure is ``sup |sigma^(j)|`` over the window divided by the
same loop fed the plant's exact derivatives (:func:`hosm.report.exact_variant`); the goal is
<= 1.5 for every j at both taus, and <= 3 with g_n off by 25 % either way.

1. **Variants** (:data:`VARIANTS`): the discretization (Euler, Taylor, implicit), the order
   (``n = r - 1``, where ``w`` is the known part of ``f^(n+1)``; ``n = r``, where it is the known
   part of ``f^(n)`` held over each step and ``z_n`` estimates ``h`` too), the filtering
   differentiator, at ``L`` from the rule (:func:`lipschitz_rule`); each ``n = r - 1`` variant
   also without the input (``g_n = 0``) at the rule's ``L`` without it, ``2 (C + K_M alpha)``,
   and the shipped loop (the scenario as it is).
2. **The chosen variant** per case (:data:`CHOSEN`): the ``L`` choices ``L / L_rule`` in
   :data:`MARGINS` or :data:`MARGINS_BY_CASE` (:func:`margin_table`) and the robustness to
   ``g_n / g`` in {0.5, 0.8, 1.25, 2} (:func:`robustness_table`; ``L`` kept as tuned for the
   nominal ``g_n``, as a user who does not know the error would keep it).
3. **Other variants' robustness** (:data:`ROBUST_CANDIDATES`, :func:`robust_candidates`):
   ``g_n / g`` in {1, 0.8, 1.25} for the variants the choice was weighed against (chain4:
   the rule's ``L = 2 C1``, which ``g_n != g`` loses; other ``L`` of order 4; order 3 with the
   rule for a 25 % error).

:class:`KnownInputController` can also feed a loop with control integrators (``feed``), but
no table here measures that (docs/design/known-input.md says what each feed estimates).

The car's ``g_n`` (:func:`car_input_gain`): ``g = (v^2 / l) (cos phi + g'(x) sin phi)
(1 + tan^2 theta)`` (from :func:`hosm_core.plants.car_sigma`); on the path (``y = g(x)``,
``phi = atan g'(x)``, ``tan theta = l kappa``) ``g = (v^2 / l) sqrt(1 + g'^2) (1 + l^2 kappa^2)``,
and over the tuning's operating region (heading within 0.1 rad, ``|theta| <= 0.2``)
``[K_m, K_M]`` (:func:`hosm.tuning.car_bounds`). ``g_n`` is the centre of
``[K_m, K_M]``: it minimises ``max |g - g_n|``, the term of ``L``'s rule; the geometric mean
would minimise the largest ratio ``g / g_n``, which no rule here uses.

Figure: ``<out>/known_input.png`` (the chosen variants: ratio to exact per sigma^(j) against
``L / L_rule`` and against ``g_n / g``, per case and tau).

References
----------
A. Levant, IEEE TAC 46(9):1447-1451, 2001 (condition (2), eq. (3), eq. (4), the car).
A. Levant, Int. J. Control 76(9/10):924-941, 2003 (the differentiator, output feedback).
J. Davila, L. Fridman, A. Levant, IEEE TAC 50(11):1785-1789, 2005 (an observer that uses the
known input).
"""
import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hosm import scenario as sc
from hosm.report import exact_variant
from hosm.studies import pyplot, save_figure
from hosm.studies.differentiators import sine
from hosm.tuning import PLANTS as TUNING_PLANTS
from hosm_core.closed_loop import simulate
from hosm_core.differentiators import EULER, IMPLICIT, TAYLOR, RobustExactDifferentiator
from hosm_core.filtering import make_differentiator
from hosm_core.metrics import loglog_slope, sup_abs
from hosm_core.plants import car_sigma
from hosm_core.zoh import chain_step

GOAL = 1.5
"""Every ``sup |sigma^(j)|`` within this factor of the exact-derivative loop."""
ROBUST_GOAL = 3.0
"""The same with ``g_n`` off by 25 % either way."""
GAIN_RATIOS = (0.5, 0.8, 1.25, 2.0)
"""``g_n / g`` of the robustness table."""
MARGINS = (0.5, 0.75, 1.0, 1.5, 2.0, 4.0, 8.0)
"""``L / L_rule`` of the margin table."""

TAUS = {"chain4-output": (1e-2, 1e-4), "car3-output": (1e-3, 2e-5)}


# --- the plants' input gain and the rule for L ------------------------------------------

def car_input_gain(v=10.0, l=5.0, amplitude=10.0, wavenumber=0.05, offset=5.0, points=2000):
    """(min, max) of the car's ``g = d sigma''' / du`` on the path itself: ``y = g(x)``, the
    heading along the path, the steering angle that keeps the car on it.

    Parameters
    ----------
    v, l : float
        Velocity [m/s] and axle distance [m].
    amplitude, wavenumber, offset : float
        A, w and c of the path.
    points : int
        Grid points over one period.
    """
    gains = []
    for i in range(points):
        x = 2.0 * math.pi / wavenumber * i / points
        g1 = amplitude * wavenumber * math.cos(wavenumber * x)
        g2 = -amplitude * wavenumber ** 2 * math.sin(wavenumber * x)
        kappa = g2 / (1.0 + g1 * g1) ** 1.5
        state = (x, amplitude * math.sin(wavenumber * x) + offset, math.atan(g1),
                 math.atan(l * kappa))
        h = car_sigma(state, v, l, amplitude, wavenumber, offset, 0.0)[3]
        gains.append(car_sigma(state, v, l, amplitude, wavenumber, offset, 1.0)[3] - h)
    return min(gains), max(gains)


def _plants():
    chain = dict(TUNING_PLANTS["chain4"])
    car = dict(TUNING_PLANTS["car3"])
    # chain4: sigma'''' = u - z'''' (g = 1); its derivative -z^(5), |z^(5)| <= 2 + 8 = 10
    chain.update(gn=1.0, C1=2.0 + 8.0)
    car.update(gn=0.5 * (car["Km"] + car["KM"]), C1=None)
    return {"chain4-output": chain, "car3-output": car}


PLANTS = _plants()
"""Per case: r, C (``|h| <= C``), Km, KM, alpha (:data:`hosm.tuning.PLANTS`), the
nominal ``gn`` and ``C1``, a bound of the unknown part of ``sigma^(r+1)`` where one exists
(chain4 with ``g_n = g``: ``|z^(5)|``)."""


def lipschitz_rule(name, order, gn=None):
    """``L_rule``: a bound of the unknown part of ``f^(n+1)`` with the known input.

    ``n = r - 1``: ``f^(n+1) = sigma^(r) = g_n u + [h + (g - g_n) u]``, so
    ``L_rule = C + max(K_M - g_n, g_n - K_m) |alpha|``. ``n = r``: ``f^(n+1) = sigma^(r+1)``,
    whose unknown part ``h' + g' u + (g - g_n) u'`` is bounded only where ``g_n = g`` is
    constant (then by ``C1``, chain4's ``|z^(5)| <= 10``); None otherwise.

    Parameters
    ----------
    name : str
        ``chain4-output`` or ``car3-output``.
    order : int
        The differentiator's order n (r - 1 or r).
    gn : float, optional
        The nominal gain (default the case's).
    """
    p = PLANTS[name]
    gn = p["gn"] if gn is None else gn
    if order == p["r"] - 1:
        return p["C"] + max(p["KM"] - gn, gn - p["Km"], 0.0) * abs(p["alpha"])
    if order == p["r"] and p["C1"] is not None and p["Km"] == p["KM"] == gn:
        return p["C1"]
    return None


# --- the controller with a known input ----------------------------------------------------

class KnownInputController:
    """The scenario's controller with its differentiator replaced by one with a known input
    (a study-local component; in process only).

    The law (:class:`hosm_core.controller.SlidingController`, from the scenario's
    ``HosmController`` component) is fed ``sigma`` and the estimates as that component
    feeds them (the filtered ``z_0`` too for the filtering differentiator). Per sample: the
    differentiator's :meth:`~hosm_core.differentiators.RobustExactDifferentiator.estimate` at
    ``t_k``, the
    law's output ``v`` (``u^(k)`` with ``k`` control integrators), the applied ``u``, then
    :meth:`~hosm_core.differentiators.RobustExactDifferentiator.hold` of the known input over
    ``[t_k, t_k + tau)``: ``g_n v`` at degree r (``feed = "law"``), or ``g_n u`` at degree
    ``r - k`` (``"applied"``) or at degree r (``"applied-top"``, wrong for ``k > 0``).

    Parameters
    ----------
    core : HosmController
        The scenario's controller component (fmu_src/HosmController/model.py: its law,
        t_enable, the derivatives it uses).
    order : int
        The differentiator's order n.
    lipschitz : float
        Its L.
    discretization : int
        Euler, Taylor or implicit.
    gn : float
        The nominal input gain ``g_n``.
    filtering_order : int
        0: the standard differentiator; n_f > 0: the filtering one.
    feed : str
        ``"law"``, ``"applied"`` or ``"applied-top"`` (above).
    """

    INPUTS = ("sigma",)
    OUTPUTS = ("u", "phi")

    def __init__(self, core, order, lipschitz, discretization, gn, filtering_order=0,
                 feed="law"):
        self.law = core.controller
        self.t_enable = core.t_enable
        self.used = core.used
        r, k = self.law.r, self.law.control_integrators
        self.feed = feed
        degree = r - k if feed == "applied" else r
        self.differentiator = make_differentiator(order, lipschitz, filtering_order,
                                                  discretization, input_degree=degree)
        self.filtered = filtering_order > 0
        self.gn = gn
        self._out = {"u": 0.0, "phi": 0.0}

    def outputs(self):
        return dict(self._out)

    def do_step(self, t, tau, inputs):
        sigma = inputs["sigma"]
        est = self.differentiator.estimate(sigma, tau)
        d = est[:self.used] if self.filtered else (sigma, *est[1:self.used])
        v, phi = self.law.law_output(d, tau)
        if not t + 1e-9 * tau >= self.t_enable:
            v = 0.0
        u = self.law.integrate(v, tau)
        self.differentiator.hold(self.gn * (v if self.feed == "law" else u))
        out = self._out
        out["u"], out["phi"] = u, phi
        return out


@dataclass(frozen=True)
class Variant:
    """One differentiator: order ``r - 1 + extra``, scheme, ``L`` (absolute, or ``factor``
    times :func:`lipschitz_rule`), filtering order."""

    label: str
    extra: int = 0
    discretization: int = IMPLICIT
    factor: float = 2.0
    lipschitz: float = None
    filtering_order: int = 0

    def order(self, name):
        return PLANTS[name]["r"] - 1 + self.extra

    def gain(self, name, gn=None):
        if self.lipschitz is not None:
            return self.lipschitz
        rule = lipschitz_rule(name, self.order(name), gn)
        return self.factor * rule


_NAMES = {EULER: "Euler", TAYLOR: "Taylor", IMPLICIT: "implicit"}


def _variants(name):
    r = PLANTS[name]["r"]
    out = [Variant(f"n = {r - 1}, {_NAMES[d]}, L = 2 L_rule", 0, d) for d in
           (EULER, TAYLOR, IMPLICIT)]
    out.append(Variant(f"n = {r - 1}, filtering n_f = 1, implicit, L = 2 L_rule", 0, IMPLICIT,
                       filtering_order=1))
    if lipschitz_rule(name, r) is not None:
        out += [Variant(f"n = {r}, {_NAMES[d]}, L = 2 C1", 1, d) for d in
                (EULER, TAYLOR, IMPLICIT)]
        out.append(Variant(f"n = {r}, filtering n_f = 1, implicit, L = 2 C1", 1, IMPLICIT,
                           filtering_order=1))
        # L far above C1, for the (g - g_n) u' impulses of a g_n off g (ROBUST_CANDIDATES)
        out.append(Variant(f"n = {r}, implicit, L = 100 C1", 1, IMPLICIT, factor=100.0))
        out.append(Variant(f"n = {r}, filtering n_f = 1, implicit, L = 100 C1", 1, IMPLICIT,
                           factor=100.0, filtering_order=1))
    else:  # no bound: the unknown part of sigma^(r+1) has impulses (g - g_n) du
        out += [Variant(f"n = {r}, {_NAMES[d]}, L = {lip:g}", 1, d, lipschitz=lip)
                for d in (TAYLOR, IMPLICIT) for lip in (1e3, 1e5)]
    return out


VARIANTS = {name: _variants(name) for name in TAUS}
"""The variants tried per case."""


# --- runs ------------------------------------------------------------------------------------

def _scenario(name, tau, stop=None):
    return sc.load(name).with_overrides(tau=tau, stop=stop)


def sups(scenario, components=None, connections=None):
    """sup |sigma^(j)| over the scenario's window, one in-process run (j = 0.. of its
    metrics)."""
    comps = components if components is not None else scenario.components()
    res = simulate(comps, connections or scenario.connections, scenario.tau, scenario.stop,
                   ordering=scenario.ordering, order=scenario.order, record=scenario.record)
    return [sup_abs(res["time"], res[m], tuple(scenario.window)) for m in scenario.metrics]


def exact_sups(name, tau):
    """The exact-derivative loop's sup |sigma^(j)|."""
    return sups(exact_variant(_scenario(name, tau)))


def known_input_sups(name, tau, variant, gn=None, feed="law", stop=None):
    """sup |sigma^(j)| of the loop with the known input; None where it failed (a state went
    non-finite, an overflow).

    Parameters
    ----------
    name : str
        The scenario (``chain4-output``, ``car3-output``, or ``car4`` for the integrators).
    tau : float
        The step.
    variant : Variant
        The differentiator.
    gn : float, optional
        The nominal gain (default the case's).
    feed : str
        What is fed (:class:`KnownInputController`).
    stop : float, optional
        Another horizon.
    """
    s = _scenario(name, tau, stop)
    comps = s.components()
    plant_case = "car3-output" if name == "car4" else name
    gn = PLANTS[plant_case]["gn"] if gn is None else gn
    comps["controller"] = KnownInputController(
        comps["controller"], variant.order(plant_case) + (name == "car4"),
        variant.gain(plant_case), variant.discretization, gn, variant.filtering_order, feed)
    conns = [("plant", "sigma_measured" if name != "car4" else "sigma", "controller", "sigma"),
             ("controller", "u", "plant", "u")]
    try:
        return sups(s, comps, conns)
    except (ArithmeticError, ValueError):
        return None


def ratios(got, exact):
    """got / exact per j, or None (a failed run)."""
    return None if got is None else [g / e for g, e in zip(got, exact)]


def meets(rs, goal=GOAL):
    """True when every ratio is finite and <= goal."""
    return rs is not None and all(math.isfinite(q) and q <= goal for q in rs)


def variant_table(name, taus=None, variants=None):
    """{tau: (exact sups, [(variant, L, ratios or None)])}."""
    out = {}
    for tau in taus or TAUS[name]:
        exact = exact_sups(name, tau)
        rows = []
        for v in variants or VARIANTS[name]:
            rows.append((v, v.gain(name), ratios(known_input_sups(name, tau, v), exact)))
        out[tau] = (exact, rows)
    return out


# --- the sampling law with a known input ------------------------------------------------

SAMPLING_AMPLITUDE = 20.0
"""The known input's magnitude A in :func:`known_sampling_errors` (a chattering control)."""


def known_signal(tau, steps, degree, amplitude=SAMPLING_AMPLITUDE, period=0.9):
    """A known part K of a signal: ``K^(m) = v_k`` on ``[t_k, t_{k+1})``, integrated exactly
    over each step (the zero-order hold, :func:`hosm_core.zoh.chain_step`).

    ``v_k = A s_k`` switches at irregular instants: over a period of ``P`` steps (``P`` even,
    about ``period / tau``) ``s_k = sign(cos(2 pi k/P) + 0.6 cos(6 pi k/P + 0.3))`` on the first
    half and ``s_(k+P/2) = -s_k``, so that its mean over a period is 0. ``K`` starts on the
    periodic solution of the sampled chain (solved from one period's transition), so it stays
    of the size of ``A (period / 2 pi)^m`` instead of drifting as a polynomial.

    Parameters
    ----------
    tau : float
        The step [s].
    steps : int
        The number of samples.
    degree : int
        ``m``.
    amplitude : float
        ``A``.
    period : float
        About the period of the switching [s].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``v`` (shape (steps,)) and ``K^(i)(t_k)`` (shape (steps, m + 1)); for ``i = m`` the
        value held over the step that ends at ``t_k`` (``v_(P-1)`` at ``t_0``), the left limit.
    """
    half = max(1, int(round(period / tau / 2.0)))
    k = np.arange(half)
    first = np.where(np.cos(math.pi * k / half) + 0.6 * np.cos(3.0 * math.pi * k / half + 0.3)
                     >= 0.0, 1.0, -1.0)
    pattern = amplitude * np.concatenate([first, -first])
    v = np.resize(pattern, steps)

    def period_map(y):
        for w in pattern.tolist():
            y = chain_step(y, w, tau)
        return np.array(y)

    zero = (0.0,) * degree
    c = period_map(zero)
    e = np.column_stack([period_map(tuple(np.eye(degree)[j])) - c for j in range(degree)])
    y0 = np.linalg.lstsq(e - np.eye(degree), -c, rcond=None)[0]
    y = tuple(float(x) for x in y0)
    out = np.zeros((steps, degree + 1))
    out[0, :degree] = y
    out[0, degree] = pattern[-1]
    for j in range(1, steps):
        y = chain_step(y, float(v[j - 1]), tau)
        out[j, :degree] = y
        out[j, degree] = v[j - 1]
    return v, out


def known_sampling_errors(order, degree, discretization, tau, horizon=20.0, lipschitz=1.0):
    """``(t, err)``: ``err[:, i] = y_i(t_k) - f^(i)(t_k)`` for ``f = K + g`` with ``K``
    (:func:`known_signal`) fed as the known input and ``g = sin 0.5 t + cos 0.5 t`` unknown
    (``|g^(n+1)| <= sqrt(2) 0.5^(n+1) <= L = 1``), from reset().

    Parameters
    ----------
    order : int
        n.
    degree : int
        m, 1..n+1.
    discretization : int
        Euler, Taylor or implicit.
    tau : float
        The step [s].
    horizon : float
        The run [s].
    lipschitz : float
        L.
    """
    steps = int(round(horizon / tau))
    t = np.arange(steps) * tau
    v, k = known_signal(tau, steps, degree)
    d = RobustExactDifferentiator(order, lipschitz, discretization, input_degree=degree)
    samples = (k[:, 0] + sine(t, 0)).tolist()
    y = np.empty((steps, order + 1))
    for j, (f, w) in enumerate(zip(samples, v.tolist())):
        y[j] = d.estimate(f, tau)
        d.hold(w)
    known = np.zeros((steps, order + 1))
    top = min(degree, order)
    known[:, :top + 1] = k[:, :top + 1]
    return t, y - known - np.column_stack([sine(t, i) for i in range(order + 1)])


def known_sampling_slopes(order, degree, discretization, taus, window=(10.0, 20.0)):
    """Slopes of ``sup |y_i - f^(i)|`` over ``window`` against tau (:func:`known_sampling_errors`),
    and the sups (``sups[k, i]`` at ``taus[k]``).

    Parameters
    ----------
    order, degree, discretization
        As :func:`known_sampling_errors`.
    taus : sequence of float
        The steps.
    window : (float, float)
        The window of the sups [s].
    """
    sups = np.array([sup_abs(*known_sampling_errors(order, degree, discretization, tau),
                             window) for tau in taus])
    return np.array([loglog_slope(taus, sups[:, i]) for i in range(order + 1)]), sups


# --- the chosen variants, the margin of L and the robustness to g_n ---------------------

CHOSEN = {
    "chain4-output": Variant("n = 4, filtering n_f = 1, implicit, L = 100 C1", 1, IMPLICIT,
                             factor=100.0, filtering_order=1),
    "car3-output": Variant("n = 2, implicit, L = 2 L_rule", 0, IMPLICIT),
}
"""The variant per case that meets the goal at both taus (:func:`variant_table`) and 3x with
g_n off by 25 % (:func:`robustness_table`). chain4 needs the order n = r (its z_4 estimates
sigma'''' = u - z'''' itself; at n = r - 1 the implicit scheme meets the goal at tau = 1e-2
and misses it at 1e-4 at every L screened). With g_n = g, L need bound only |z^(5)| <= C1 =
10, and L = 2 C1 meets the goal; with g_n off g the unknown part of sigma^(5) holds the
impulses (g - g_n) u' that no L bounds, and L = 2 C1 is lost at g_n / g = 0.8 and tau = 1e-4
(:data:`ROBUST_CANDIDATES`). L = 100 C1 = 1000 with the filtering differentiator (n_f = 1)
is a variant of the screen that holds both goals at both taus; neighbours of its L miss 3x at
g_n / g = 1.25 and tau = 1e-4 (docs/guides/output-feedback.md). The car meets both at
n = r - 1 with the rule's L."""

MARGINS_BY_CASE = {"chain4-output": (2.0, 5.0, 10.0, 30.0, 50.0, 100.0, 300.0)}
"""``L / L_rule`` of the margin table where it is not :data:`MARGINS` (chain4's chosen
``L = 100 C1``)."""

ROBUST_CANDIDATES = {
    "chain4-output": (
        Variant("n = 4, implicit, L = 2 C1 (chosen before)", 1, IMPLICIT),
        Variant("n = 4, implicit, L = 100 C1", 1, IMPLICIT, factor=100.0),
        Variant("n = 4, filtering n_f = 1, implicit, L = 30 C1", 1, IMPLICIT, factor=30.0,
                filtering_order=1),
        Variant("n = 4, filtering n_f = 1, implicit, L = 50 C1", 1, IMPLICIT, factor=50.0,
                filtering_order=1),
        Variant("n = 3, implicit, L = 2 (C + 0.25 alpha), the rule for 25 %", 0, IMPLICIT,
                lipschitz=2.0 * (PLANTS["chain4-output"]["C"] + 0.25 * 40.0)),
    ),
}
"""Other variants whose robustness to ``g_n / g`` in {0.8, 1.25} the study prints beside the
chosen one's (:func:`robust_candidates`, L kept): the trade-off of the choice."""

INITIAL_CONDITIONS = {
    "chain4-output": "x(0) = (1, 1, 1, 1), the paper's reference z",
    "car3-output": "x = y = phi = theta = 0, v = 10 m/s, l = 5 m, u = 0 before 0.5 s",
}


def _with(variant, **changes):
    return replace(variant, **changes)


def without_input(name, variant):
    """The same differentiator without the known input (``g_n = 0``: ``hold(0.0)``, the
    arithmetic of no input) at the rule's L without it, ``2 (C + K_M alpha)``; None where the
    rule gives no L (order r)."""
    rule = lipschitz_rule(name, variant.order(name), 0.0)
    if rule is None:
        return None
    return _with(variant, label=variant.label.split(", L =")[0] + ", no w, L = 2 (C + K_M alpha)",
                 lipschitz=variant.factor * rule)


def shipped_ratios(name, tau, exact):
    """The scenario's own loop (no known input) over the exact loop."""
    return ratios(sups(_scenario(name, tau)), exact)


def margin_table(name, tau, exact, margins=None):
    """[(L / L_rule, L, ratios)] for the chosen variant at ``L = margin L_rule`` (default
    margins: the case's :data:`MARGINS_BY_CASE`, else :data:`MARGINS`)."""
    margins = margins or MARGINS_BY_CASE.get(name, MARGINS)
    v = CHOSEN[name]
    base = v.gain(name) / v.factor
    return [(m, m * base, ratios(known_input_sups(name, tau, _with(v, factor=m)), exact))
            for m in margins]


def robustness_table(name, tau, exact, gain_ratios=GAIN_RATIOS):
    """[(g_n / g, ratios)] for the chosen variant: g_n scaled from the nominal, L kept."""
    v = CHOSEN[name]
    gn = PLANTS[name]["gn"]
    fixed = _with(v, lipschitz=v.gain(name))
    return [(q, ratios(known_input_sups(name, tau, fixed, gn=q * gn), exact))
            for q in gain_ratios]


def robust_candidates(name, tau, exact, gain_ratios=(1.0, 0.8, 1.25)):
    """[(variant, L, [(g_n / g, ratios)])] for the case's :data:`ROBUST_CANDIDATES`, L kept
    as tuned for the nominal g_n."""
    gn = PLANTS[name]["gn"]
    out = []
    for v in ROBUST_CANDIDATES.get(name, ()):
        fixed = _with(v, lipschitz=v.gain(name))
        out.append((v, fixed.lipschitz,
                    [(q, ratios(known_input_sups(name, tau, fixed, gn=q * gn), exact))
                     for q in gain_ratios]))
    return out


def _fmt(rs, goal=GOAL):
    if rs is None:
        return "failed"
    return " ".join(f"{q:8.3g}" for q in rs) + ("" if meets(rs, goal) else f"   (misses {goal:g})")


def _car_gain_line(name, p):
    if name != "car3-output":
        return []
    lo, hi = car_input_gain()
    return [f"  the car's g = d sigma'''/du on the path: [{lo:.4g}, {hi:.4g}]; [K_m, K_M] over "
            f"the operating region: [{p['Km']:.4g}, {p['KM']:.4g}], g_n = its centre"]


def case_report(name, tau, margins=None, gain_ratios=GAIN_RATIOS):
    """The tables of one case at one tau as text lines, and the figures' data."""
    s = _scenario(name, tau)
    exact = exact_sups(name, tau)
    p = PLANTS[name]
    lines = [f"{name}, tau = {tau:g}, horizon {s.stop:g} s, window [{s.window[0]:g}, "
             f"{s.window[1]:g}], {INITIAL_CONDITIONS[name]}, Gauss-Seidel (controller, then "
             f"plant), no noise; r = {p['r']}, alpha = {p['alpha']:g}, g_n = {p['gn']:.4g}",
             *_car_gain_line(name, p),
             "  exact-derivative loop, sup |sigma^(j)|: " +
             " ".join(f"{v:.3e}" for v in exact),
             f"  ratio to it, j = 0..{p['r'] - 1} (goal <= {GOAL:g}):",
             f"  {'shipped loop (scenario, no w)':<78} {_fmt(shipped_ratios(name, tau, exact))}"]
    for v in VARIANTS[name]:
        lines.append(f"  {v.label:<64} L = {v.gain(name):<9.4g} "
                     f"{_fmt(ratios(known_input_sups(name, tau, v), exact))}")
        bare = without_input(name, v)
        if bare is not None:
            lines.append(f"  {bare.label:<64} L = {bare.lipschitz:<9.4g} "
                         f"{_fmt(ratios(known_input_sups(name, tau, bare, gn=0.0), exact))}")
    chosen = CHOSEN[name]
    margin = margin_table(name, tau, exact, margins)
    lines.append(f"  L choices, {chosen.label.split(', L =')[0]} (L_rule = "
                 f"{chosen.gain(name) / chosen.factor:.4g}):")
    lines += [f"    L / L_rule = {m:<5g} L = {lip:<9.4g} {_fmt(rs)}" for m, lip, rs in margin]
    robust = robustness_table(name, tau, exact, gain_ratios)
    lines.append(f"  g_n off, L kept at {chosen.gain(name):.4g} (goal <= {ROBUST_GOAL:g} for "
                 f"g_n / g in 0.8, 1.25):")
    lines += [f"    g_n / g = {q:<5g} {_fmt(rs, ROBUST_GOAL)}" for q, rs in robust]
    others = robust_candidates(name, tau, exact)
    if others:
        lines.append(f"  other variants, g_n off with L kept (goal <= {GOAL:g} at g_n / g = "
                     f"1, <= {ROBUST_GOAL:g} at 0.8 and 1.25):")
    for v, lip, rows in others:
        lines += [f"    {v.label:<60} L = {lip:<7.4g} g_n / g = {q:<5g} "
                  f"{_fmt(rs, GOAL if q == 1.0 else ROBUST_GOAL)}" for q, rs in rows]
    return lines, margin, robust


def figure(data, path):
    """Ratio to exact per sigma^(j) of the chosen variants: against L / L_rule and against
    g_n / g (``data``: {(name, tau): (margin, robust)})."""
    plt = pyplot()
    fig = plt.figure(figsize=(10, 3.4 * len(data)), layout="constrained")
    rows = fig.subfigures(len(data), 1, squeeze=False)[:, 0]
    for sub, ((name, tau), (margin, robust)) in zip(rows, data.items()):
        # one title per row: the variant's label is too long for half the width
        sub.suptitle(f"{name}, tau = {tau:g}: {CHOSEN[name].label}", fontsize=10)
        row = sub.subplots(1, 2)
        for ax, pts, xlabel in ((row[0], [(m, rs) for m, _, rs in margin], "L / L_rule"),
                                (row[1], robust, "g_n / g")):
            r = PLANTS[name]["r"]
            for j in range(r):
                xs = [x for x, rs in pts if rs is not None]
                ys = [rs[j] for _, rs in pts if rs is not None]
                ax.loglog(xs, ys, "o-", label=f"sigma^({j})")
            ax.axhline(GOAL, color="k", lw=0.8, ls="--")
            ax.tick_params(axis="x", which="minor", bottom=False, labelbottom=False)
            ax.set_xticks([x for x, _ in pts], [f"{x:g}" for x, _ in pts])
            ax.set_xlabel(xlabel)
            ax.set_ylabel("ratio to exact")
            ax.set_title(f"against {xlabel}", fontsize=9)
            ax.legend(fontsize=7)
    return save_figure(fig, path)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m hosm.studies.known_input",
                                description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out/known_input", help="folder of the figure")
    p.add_argument("--quick", action="store_true",
                   help="the larger tau of each case only (1e-2, 1e-3); the full run adds "
                        "1e-4 and 2e-5 (about 1.5e6 steps per car3 run)")
    a = p.parse_args(argv)
    data = {}
    for name in TAUS:
        for tau in TAUS[name][:1] if a.quick else TAUS[name]:
            lines, margin, robust = case_report(name, tau)
            print("\n".join(lines), flush=True)
            print()
            data[(name, tau)] = (margin, robust)
    print(f"wrote {figure(data, Path(a.out) / 'known_input.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
