"""Tuning the output-feedback loop: alpha and the differentiator's L from the plant's bounds.

What a user knows (Levant 2001, condition (2)): ``sigma^(r) = h + g u`` with ``|h| <= C`` and
``0 < K_m <= g <= K_M`` over the operating region. The rule (:func:`suggest`):
``alpha >= a_r C / K_m`` (``a_r``: :data:`hosm.studies.gain_search.SUGGESTED_ALPHA`),
differentiator order ``r - 1`` (also with eq. (4)), ``L = 2 L_rule`` with
``L_rule = C + K_M |alpha|``, the bound of ``|sigma^(r)|`` in the closed loop, which the
differentiator needs (``L >= sup |f^(n+1)|``, Levant 2003). The margins measured on car3 and
chain4 (:func:`margin_sweep`, ``hosm tune ... --measure car3``), the implicit scheme's dead
zone and why the rule's factor 2 is used for every scheme: the documentation's "Tuning" page
(docs/guides/tuning.md). The margin is stated once, as :data:`MEASURED_MARGIN` (the README,
the controller's README and ``hosm tune`` quote it; a test re-measures it).

References
----------
A. Levant, IEEE TAC 46(9):1447-1451, 2001 (condition (2), the car).
A. Levant, Int. J. Control 76(9/10):924-941, 2003 (L >= sup |f^(n+1)|; output feedback).
A. Levant, M. Livne, European Journal of Control, 2020, doi:10.1016/j.ejcon.2019.08.006
(filtering differentiators).
"""
import argparse
import math
import sys

from hosm_core import laws
from hosm_core.differentiators import DEFAULT_GAINS
from hosm_core.errors import ParameterError
from hosm_core.filtering import GAINS as FILTERING_GAINS
from hosm_core.filtering import MAX_FILTERING_ORDER
from hosm_core.validation import as_int, as_nonnegative, as_positive

from .studies.gain_search import suggested_alpha

MARGIN = 2.0
"""The suggested L / L_rule (the middle of the measured plateau, in log scale)."""

MARGIN_RATIOS = (0.5, 0.65, 0.75, 0.85, 1.0, 1.5, 2.0, 3.0, 4.0, 8.0, 16.0)

#: What the margin sweep of car3-output measures (:func:`margin_summary` of
#: ``margin_sweep("car3")``, the scenario's tau = 1e-3, window [25, 30], Euler); quoted by
#: ``hosm tune``, docs/guides/tuning.md and ``fmu_src/HosmController/README.md``, and re-measured by
#: ``tests/test_tuning.py``.
MEASURED_MARGIN = ("L / L_rule 0.5 to 0.85: lost; 1: at the edge (more than 10x the best "
                   "sup |sigma|); 1.5 to 8: within 2x of the best (best at 2); 16: coarser "
                   "(car3-output, tau = 0.001, window [25, 30], Euler, in process)")

#: What the known-input study measures of the L choices (python -m hosm.studies.known_input
#: --quick, the "L choices" table of car3-output; re-measured by tests/test_known_input.py).
MEASURED_KNOWN_MARGIN = ("L / L_rule 0.5 to 2: every sup |sigma^(j)| within 1.5x of the "
                         "exact-derivative loop; 4: up to 1.6x (1.51 on sigma); 8: up to 1.9x "
                         "(car3-output, "
                         "g_n = 21.6, order 2, implicit, tau = 0.001, window [25, 30], in "
                         "process)")

LT0 = DEFAULT_GAINS[1][0]
"""``lt_0`` (1.1 at every order): the implicit scheme's dead zone is ``|f^(n+1)| <= lt_0 L``."""

#: The bounds of the project's plants over their operating region, as a user would state them.
#: car: sigma''' = h + g u from hosm_core.plants.car_sigma, sampled over one period of the path
#: with the heading within 0.1 rad of the path's and |theta| <= 0.2 rad (:func:`car_bounds`);
#: chain: sigma'''' = u - z'''' with |z''''| = |2 sin t - 4 sqrt(2) sin(sqrt(2) t)| <= 2 + 4 sqrt(2).
PLANTS = {
    "car3": dict(r=3, C=1.56, Km=19.9, KM=23.3, alpha=20.0),
    "chain4": dict(r=4, C=2.0 + 4.0 * math.sqrt(2.0), Km=1.0, KM=1.0, alpha=40.0),
}


def car_bounds(v=10.0, l=5.0, amplitude=10.0, wavenumber=0.05, offset=5.0, heading=0.1,
               theta=0.2, points=200):
    """(C, K_m, K_M) of the car's sigma''' = h + g u over one period of the path, the heading
    within ``heading`` rad of the path's and ``|theta| <= theta`` (a grid; a user's estimate).

    Parameters
    ----------
    v, l : float
        The car's velocity [m/s] and axle distance [m].
    amplitude, wavenumber, offset : float
        A, w and c of the path g(x) = A sin(w x) + c.
    heading : float
        The largest heading error phi - atan(g'(x)) of the region [rad].
    theta : float
        The largest steering angle of the region [rad].
    points : int
        Grid points per dimension.
    """
    from hosm_core.plants import car_sigma
    hs, gs = [], []
    period = 2.0 * math.pi / wavenumber
    for i in range(points):
        x = period * i / points
        g1 = amplitude * wavenumber * math.cos(wavenumber * x)
        for dphi in (-heading, 0.0, heading):
            for th in (-theta, -theta / 2, 0.0, theta / 2, theta):
                state = (x, 0.0, math.atan(g1) + dphi, th)
                h = car_sigma(state, v, l, amplitude, wavenumber, offset, 0.0)[3]
                g = car_sigma(state, v, l, amplitude, wavenumber, offset, 1.0)[3] - h
                hs.append(abs(h))
                gs.append(g)
    return max(hs), min(gs), max(gs)


def suggest(r, C, Km, KM, alpha=None, law=laws.NESTED, margin=MARGIN, filtering_order=0,
            C_alpha=0.0, input_gain=0.0):
    """The tuning rule: alpha, the differentiator order and L for a plant's bounds.

    A bound of h that follows the control (``|h| <= C + C_alpha |alpha|``: h holds a state,
    an actuator's, that follows u, and ``|u| <= |alpha|``) makes the rule
    ``alpha >= a_r (C + C_alpha alpha) / K_m``: ``alpha >= a_r C / (K_m - a_r C_alpha)``,
    which exists only when ``a_r C_alpha < K_m`` (docs/guides/tuning.md, "Bounds that
    follow the control").

    Parameters
    ----------
    r : int
        Relative degree 1..8.
    C : float
        ``|h| <= C`` (>= 0), units of sigma / s^r.
    Km, KM : float
        ``0 < K_m <= g <= K_M``.
    alpha : float, optional
        The control magnitude if already chosen; default ``a_r max(C, 1) / K_m`` (see the module
        docstring; ``max(C, 1)`` because a_r was found at C = 1).
    law : int
        0 nested, 1 quasi-continuous (selects a_r).
    margin : float
        L / L_rule, default :data:`MARGIN`.
    filtering_order : int
        ``n_f`` 0..3: 0 the standard differentiator (``differentiator = 1``), otherwise the
        filtering one (``differentiator = 2``, Levant & Livne 2020). ``L`` is the same rule
        (it bounds ``sigma^(r)``, the (order+1)-th derivative of the filtered signal, whatever
        ``n_f``); the gains become those of order ``order + n_f``.
    C_alpha : float
        The part of the bound of ``|h|`` that grows with ``|alpha|`` (>= 0; 0: a fixed bound).
    input_gain : float
        ``g_n >= 0``, the nominal gain fed with the applied control into the differentiator
        (docs/design/known-input.md). 0 (default): none, and ``L_rule`` bounds all of
        ``sigma^(r)``. Otherwise ``L`` bounds only its unknown part ``h + (g - g_n) u``:
        ``L_rule = C_at_alpha + max(K_M - g_n, g_n - K_m) |alpha|``.

    Returns
    -------
    dict
        ``alpha``, ``alpha_min`` (= a_r C / (K_m - a_r C_alpha); inf when no alpha meets
        the rule, which is an error unless ``alpha`` is given), ``order`` (r - 1),
        ``C_alpha``, ``C_at_alpha`` (= C + C_alpha |alpha|), ``L_rule``
        (= C_at_alpha + K_M |alpha|), ``L`` (= margin L_rule), ``margin``, ``L_implicit_min``
        (= L_rule / lt_0: from there on the implicit scheme's converged loop is the same for
        every L, see the module docstring), ``differentiator`` (1 or 2), ``filtering_order``,
        ``gains`` (``lt_0..lt_n`` of order ``order + n_f``), ``input_gain``.
    """
    r = laws.check_order(r)
    C = as_nonnegative("C", C)
    Km = as_positive("Km", Km)
    KM = as_positive("KM", KM)
    if KM < Km:
        raise ParameterError(f"KM = {KM!r}: expected KM >= Km = {Km!r}")
    margin = as_positive("margin", margin)
    nf = as_int("filtering_order", filtering_order, 0, MAX_FILTERING_ORDER)
    C_alpha = as_nonnegative("C_alpha", C_alpha)
    gn = as_nonnegative("input_gain", input_gain)
    a_r = suggested_alpha(r, law)
    room = Km - a_r * C_alpha   # what g leaves for the fixed part of the bound
    if room <= 0 and alpha is None:
        raise ParameterError(f"C_alpha = {C_alpha!r}: expected a_r C_alpha < Km (a_r = "
                             f"{a_r:g}, so {a_r * C_alpha:g} >= Km = {Km:g}): no alpha "
                             "satisfies alpha >= a_r (C + C_alpha alpha) / Km; bound the "
                             "states the loop visits instead (docs/guides/tuning.md, "
                             "'Bounds that follow the control')")
    alpha_min = a_r * C / room if room > 0 else math.inf   # inf: no alpha meets the rule
    if alpha is None:
        alpha = a_r * max(C, 1.0) / room
    alpha = laws.check_alpha(alpha)
    C_at_alpha = C + C_alpha * abs(alpha)
    L_rule = C_at_alpha + (max(KM - gn, gn - Km) if gn else KM) * abs(alpha)
    order = max(r - 1, 1)
    return dict(r=r, C=C, Km=Km, KM=KM, alpha=alpha, alpha_min=alpha_min, order=order,
                C_alpha=C_alpha, C_at_alpha=C_at_alpha,
                L_rule=L_rule, L=margin * L_rule, margin=margin, L_implicit_min=L_rule / LT0,
                differentiator=2 if nf else 1, filtering_order=nf,
                gains=FILTERING_GAINS[order + nf], input_gain=gn)


def for_plant(name, margin=MARGIN, filtering_order=0):
    """:func:`suggest` for one of :data:`PLANTS` with its scenario's alpha.

    Parameters
    ----------
    name : str
        ``car3`` or ``chain4`` (:data:`PLANTS`).
    margin : float
        L / L_rule.
    filtering_order : int
        0: the arbitrary-order differentiator; n_f > 0: the filtering one of that order.
    """
    p = PLANTS[name]
    return suggest(p["r"], p["C"], p["Km"], p["KM"], alpha=p["alpha"], margin=margin,
                   filtering_order=filtering_order)


def output_scenario(name, tau=None, stop=None, window=None, L=None, discretization=None,
                    filtering_order=0):
    """The output-only scenario ``<name>-output`` with overrides (in process or FMUs).

    Parameters
    ----------
    name : str
        ``car3`` or ``chain4``.
    tau, stop : float, optional
        Step and horizon [s].
    window : (float, float), optional
        The window of the sups.
    L : float, optional
        The differentiator's gain.
    discretization : int, optional
        The differentiator's discretization.
    filtering_order : int
        ``> 0`` puts the filtering differentiator of that order in the controller.
    """
    from hosm import scenario as sc
    sets = []
    if filtering_order:
        sets += ["controller.differentiator=2", f"controller.filtering_order={filtering_order}"]
    if L is not None:
        sets.append(f"controller.differentiator_gain={L!r}")
    if discretization is not None:
        sets.append(f"controller.discretization={int(discretization)}")
    if window is not None:
        sets.append(f"window={window[0]}:{window[1]}")
    return sc.load(f"{name}-output").with_overrides(tau=tau, stop=stop, sets=sets)


def margin_sweep(name, ratios=MARGIN_RATIOS, tau=None, stop=None, window=None,
                 discretization=None, filtering_order=0):
    """sup |sigma^(j)| over the window against L / L_rule, in process.

    Returns a list of (ratio, L, sups) with sups None where the loop failed (non-finite state).

    Parameters
    ----------
    name : str
        ``car3`` or ``chain4``.
    ratios : sequence of float
        The values of L / L_rule to run.
    tau, stop : float, optional
        Step and horizon [s] (default: the scenario's).
    window : (float, float), optional
        The window of the sups (default: the scenario's).
    discretization : int, optional
        The differentiator's discretization (default: the scenario's).
    filtering_order : int
        ``> 0``: the filtering differentiator of that order.
    """
    from hosm import scenario as sc
    rule = for_plant(name)
    rows = []
    for q in ratios:
        L = q * rule["L_rule"]
        s = output_scenario(name, tau, stop, window, L, discretization, filtering_order)
        try:
            res = sc.run_in_process(s)
            sups = sc.accuracy(res, s)
            if not all(math.isfinite(v) for v in sups):
                sups = None
        except (ValueError, OverflowError, ZeroDivisionError):
            sups = None
        rows.append((q, L, sups))
    return rows


def classify(rows, worse=10.0):
    """Label each row: "not converged" (failed or sup |sigma| > 1e-2 and 100x the best), 'edge'
    (more than ``worse`` x the best sup |sigma|), 'best' (the smallest), 'coarse' (above the
    best L and more than 2x the best), or 'good'.

    Parameters
    ----------
    rows : list of dict
        What :func:`margin_sweep` returned.
    worse : float
        The factor to the best sup above which a row is at the edge.
    """
    ok = [r for r in rows if r[2] is not None]
    best = min(ok, key=lambda r: r[2][0]) if ok else None
    labels = []
    for q, L, sups in rows:
        if sups is None or (best and sups[0] > max(1e-2, 100 * best[2][0])):
            labels.append("not converged")
        elif (q, L, sups) == best:
            labels.append("best")
        elif sups[0] > worse * best[2][0]:
            labels.append("edge" if q < best[0] else "coarse")
        elif q > best[0] and sups[0] > 2 * best[2][0]:
            labels.append("coarse")
        else:
            labels.append("good")
    return labels


def _span(qs):
    return f"{qs[0]:g}" if len(qs) == 1 else f"{qs[0]:g} to {qs[-1]:g}"


def margin_summary(rows, scenario):
    """The margin sweep's rows (:func:`margin_sweep`) in one sentence: the spans of L / L_rule
    that lose the loop, sit at the edge, stay within 2x of the best and coarsen it, and where
    they were measured (the form of :data:`MEASURED_MARGIN`).

    Parameters
    ----------
    rows : list
        From :func:`margin_sweep`.
    scenario : hosm.scenario.Scenario
        The scenario it ran (:func:`output_scenario`).
    """
    labels = classify(rows)
    spans = {}
    for (q, _, _), lab in zip(rows, labels):
        key = {"not converged": "lost", "edge": "edge", "coarse": "coarse"}.get(lab, "good")
        spans.setdefault(key, []).append(q)
    best = next(r for r, lab in zip(rows, labels) if lab == "best")
    within = max(sups[0] / best[2][0] for (q, _, sups), lab in zip(rows, labels)
                 if lab in ("good", "best"))
    text = {"lost": "lost", "edge": "at the edge (more than 10x the best sup |sigma|)",
            "good": f"within {within:.2g}x of the best (best at {best[0]:g})",
            "coarse": "coarser"}
    parts = sorted(spans.items(), key=lambda kv: kv[1][0])
    c = scenario.parameters["controller"]
    scheme = {0: "Euler", 1: "Taylor", 2: "implicit"}[c.get("discretization", 0)]
    return ("L / L_rule " + "; ".join(f"{_span(qs)}: {text[k]}" for k, qs in parts)
            + f" ({scenario.name}, tau = {scenario.tau:g}, window [{scenario.window[0]:g}, "
              f"{scenario.window[1]:g}], {scheme}, in process)")


def format_suggestion(rec):
    """The lines ``hosm tune`` prints for a rule's result.

    Parameters
    ----------
    rec : dict
        What :func:`suggest` returned.

    Returns
    -------
    str
    """
    ca = rec.get("C_alpha", 0.0)
    bound = (f"C = {rec['C']:g}" if not ca else
             f"C + C_alpha |alpha| = {rec['C']:g} + {ca:g} |alpha| = {rec['C_at_alpha']:.4g} "
             "at this alpha")
    minimum = "a_r C / K_m" if not ca else "a_r C / (K_m - a_r C_alpha)"
    return "\n".join([
        f"relative degree r = {rec['r']}, |h| <= {bound}, "
        f"{rec['Km']:g} <= g <= {rec['KM']:g}",
        f"alpha       = {rec['alpha']:g}   " + (
            f"(minimum {minimum} = {rec['alpha_min']:.4g}; larger converges faster)"
            if math.isfinite(rec["alpha_min"]) else
            "(no alpha meets the rule: a_r C_alpha >= K_m; measure the loop)"),
        f"order       = {rec['order']}   (differentiator_order = r - 1, differentiator = "
        f"{rec['differentiator']})",
        *_rule_lines(rec, "C" if not ca else "|h| bound"),
        _filtering_line(rec),
    ])


def _rule_lines(rec, bound):
    gn = rec.get("input_gain", 0.0)
    if not gn:
        return [f"L_rule      = {bound} + K_M alpha = {rec['L_rule']:.4g}   (= sup |sigma^(r)| "
                "in the loop)",
                f"L           = {rec['margin']:g} L_rule = {rec['L']:.4g}   (differentiator_gain)",
                f"margin      measured: {MEASURED_MARGIN}",
                f"implicit    (discretization = 2): every L >= L_rule / {LT0:g} = "
                f"{rec['L_implicit_min']:.4g} gives the same converged loop (dead zone); larger "
                "L only shortens the transient"]
    centre = 0.5 * (rec["Km"] + rec["KM"])
    return [f"input_gain  = g_n = {gn:g}   (the controller feeds g_n u into the "
            "differentiator)",
            f"g_n choice  = the centre (K_m + K_M) / 2 = {centre:.4g} minimises max |g - g_n|, "
            "the rule's term (the geometric mean would minimise the largest g / g_n, which "
            "no rule uses)",
            f"L_rule      = {bound} + max(K_M - g_n, g_n - K_m) alpha = {rec['L_rule']:.4g}   "
            "(bounds only the unknown part h + (g - g_n) u of sigma^(r))",
            f"L           = {rec['margin']:g} L_rule = {rec['L']:.4g}   (differentiator_gain; "
            "discretization = 2, implicit)",
            f"margin      measured: {MEASURED_KNOWN_MARGIN}"]


def _filtering_line(rec):
    nf = rec["filtering_order"]
    if not nf:
        return ("filtering   (differentiator = 2, filtering_order = n_f): for noise of large "
                "amplitude but small local average; the same L, the gains of order "
                f"{rec['order']} + n_f (python -m hosm.studies.filtering)")
    gains = ", ".join(f"{g:g}" for g in rec["gains"])
    return (f"filtering   differentiator = 2, filtering_order = {nf}: the same L, gains "
            f"lt_0..lt_{rec['order'] + nf} of order {rec['order']} + {nf} = ({gains}); "
            "without noise the implicit scheme gives the loop of the standard one")


def _nf(scenario):
    c = scenario.parameters["controller"]
    return c.get("filtering_order", 0) if c.get("differentiator") == 2 else 0


def format_sweep(name, rows, scenario):
    """The table of a margin sweep, with each row classified (:func:`classify`).

    Parameters
    ----------
    name : str
        ``car3`` or ``chain4``.
    rows : list of dict
        What :func:`margin_sweep` returned.
    scenario : hosm.scenario.Scenario
        The output-feedback scenario the sweep ran.

    Returns
    -------
    str
    """
    labels = classify(rows)
    j = len(scenario.metrics)
    head = (f"{name}-output, tau = {scenario.tau:g}, horizon {scenario.stop:g} s, window "
            f"[{scenario.window[0]:g}, {scenario.window[1]:g}], differentiator order "
            f"{scenario.parameters['controller'].get('differentiator_order', 0) or 'r-1'}, "
            f"discretization {scenario.parameters['controller'].get('discretization', 0)}, "
            f"filtering order {_nf(scenario)}, in process")
    lines = [head, f"{'L/L_rule':>8} {'L':>9}  " + "  ".join(f"{'s^(%d)' % i:>9}" for i in range(j))
             + "  verdict"]
    for (q, L, sups), lab in zip(rows, labels):
        vals = "  ".join(f"{v:>9.2e}" for v in sups) if sups else "  ".join(["      nan"] * j)
        lines.append(f"{q:>8g} {L:>9.4g}  {vals}  {lab}")
    return "\n".join(lines)


def add_arguments(p):
    """Add the options of ``hosm tune`` (and ``python -m hosm.tuning``) to a parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser.
    """
    p.add_argument("--r", type=int, help="relative degree")
    p.add_argument("--C", type=float, help="bound of |h| in sigma^(r) = h + g u")
    p.add_argument("--Km", type=float, help="lower bound of g > 0")
    p.add_argument("--KM", type=float, help="upper bound of g")
    p.add_argument("--C-alpha", type=float, default=0.0, metavar="C_ALPHA",
                   help="the part of the bound of |h| that grows with |alpha| (|h| <= C + "
                        "C_alpha |alpha|: h holds a state that follows the control, an "
                        "actuator's; default 0)")
    p.add_argument("--alpha", type=float, help="alpha if already chosen")
    p.add_argument("--margin", type=float, default=MARGIN, help="L / L_rule (default %(default)s)")
    p.add_argument("--plant", choices=sorted(PLANTS), help="the bounds of a project plant")
    p.add_argument("--input-gain", type=float, default=0.0, metavar="G",
                   help="g_n, the nominal g fed with the applied control into the "
                        "differentiator: L bounds only |h| + max|g - g_n| alpha (default 0: "
                        "none)")
    p.add_argument("--measure", action="append", choices=sorted(PLANTS), metavar="PLANT",
                   help="also run the margin sweep of car3 or chain4 in process (repeatable)")
    p.add_argument("--tau", type=float, help="tau of the sweep (default: the scenario's)")
    p.add_argument("--filtering-order", type=int, default=0, choices=(0, 1, 2, 3),
                   help="n_f of the filtering differentiator (differentiator = 2) in the "
                        "suggestion and the sweep; 0 (default): the standard one")
    p.add_argument("--discretization", type=int, choices=(0, 1, 2),
                   help="the differentiator's discretization in the sweep (0 Euler, 1 Taylor, "
                        "2 implicit; default: the scenario's)")


def run(r=None, C=None, Km=None, KM=None, alpha=None, margin=MARGIN, plant=None, measure=(),
        tau=None, discretization=None, filtering_order=0, C_alpha=0.0, input_gain=0.0):
    """``hosm tune``: print the rule's suggestion for the bounds (or for ``plant``, one of
    :data:`PLANTS`) and, for each name in ``measure``, the margin sweep. Returns 0.

    Parameters
    ----------
    r, C, Km, KM, alpha, margin, C_alpha
        As for :func:`suggest`.
    plant : str, optional
        One of :data:`PLANTS`: its bounds.
    measure : sequence of str
        Run the margin sweep of these plants (:func:`margin_sweep`).
    tau : float, optional
        tau of the sweep.
    discretization : int, optional
        The differentiator's discretization in the sweep.
    filtering_order : int
        0: the arbitrary-order differentiator; n_f > 0: the filtering one of that order (its
        gains of order r - 1 + n_f), in the suggestion and in the sweep.
    input_gain : float
        ``g_n`` of :func:`suggest` (the suggestion only; the sweep is that of the scenario).
    """
    if plant:
        p = PLANTS[plant]
        rec = suggest(p["r"], p["C"], p["Km"], p["KM"],
                      alpha=alpha if alpha is not None else p["alpha"], margin=margin,
                      filtering_order=filtering_order, input_gain=input_gain)
    elif None in (r, C, Km, KM):
        if not measure:
            raise ParameterError("--r, --C, --Km and --KM: expected all four (or --plant "
                                 f"{'/'.join(sorted(PLANTS))})")
        rec = None
    else:
        rec = suggest(r, C, Km, KM, alpha=alpha, margin=margin,
                      filtering_order=filtering_order, C_alpha=C_alpha, input_gain=input_gain)
    if rec:
        print(format_suggestion(rec))
    for name in measure or ():
        rows = margin_sweep(name, tau=tau, discretization=discretization,
                            filtering_order=filtering_order)
        print()
        print(format_sweep(name, rows, output_scenario(name, tau=tau,
                                                       discretization=discretization,
                                                       filtering_order=filtering_order)))
    return 0


def main(argv=None):
    """``python -m hosm.tuning``: the rule, and with ``--measure`` the margin sweep.

    Parameters
    ----------
    argv : list of str, optional
        The command line (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (2 for bad input, with one line on stderr).
    """
    p = argparse.ArgumentParser(prog="python -m hosm.tuning",
                                description=__doc__.split("\n")[0])
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run(**vars(args))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
